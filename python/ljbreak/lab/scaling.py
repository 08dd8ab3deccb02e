"""Parallel runs in their own folders and the communication model fitted to them
(bench/scaling.py; bench/decomposition.py reuses both)."""

import math
import shutil

from ljbreak.potential import B_OVER_A

from .common import run_deck, run_lmp

B = B_OVER_A                         # the critical distance at a = 1: the pair cutoff
SKIN = 0.3
RHO = 2.0 / math.sqrt(3.0)           # atoms per a^2, triangular packing


def fresh_folder(work, tag):
    d = work / tag
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    return d


def run_case(work, tag, n, args, timeout):
    """``lmp ARGS`` on n ranks in the fresh folder work/TAG (its log there): rc, output,
    wall seconds and the folder."""
    d = fresh_folder(work, tag)
    rc, out, wall = run_lmp(args, d / "log.lammps", timeout, cwd=d, nprocs=n)
    return rc, out, wall, d


def run_deck_case(work, tag, n, variables, timeout):
    """The soil-layer deck (:func:`~ljbreak.lab.common.run_deck`) on n ranks in the fresh
    folder work/TAG: its :class:`~ljbreak.lab.common.DeckRun` and the folder."""
    d = fresh_folder(work, tag)
    return run_deck(variables, d / "log.lammps", timeout, nprocs=n, cwd=d), d


# ------------------------------------------------------------------ model
ALPHA = 2e-6        # s, latency per message
BETA = 10e9         # bytes/s


def model(N, W, H, P, t_a, rc=B, skin=SKIN, grid="best", fwd_bytes=24, rev_bytes=24,
          neigh_every=10):
    """Time per step on P ranks; returns dict(eff, t_comp, t_comm, px, py, halo)."""
    delta = rc + skin
    best = None
    pys = [1] if grid == "slab" else [py for py in range(1, P + 1) if P % py == 0]
    for py in pys:
        px = P // py
        w, h = W / px, H / py
        if w < delta or h < delta:           # a subdomain thinner than the ghost cutoff:
            hops = math.ceil(delta / min(w, h))   # LAMMPS needs multi-hop comm (cutoff > sub-domain)
        else:
            hops = 1
        # ghost atoms per rank: left/right faces of height h (px > 1 or periodic x:
        # always, x is periodic), top/bottom faces only inside the layer (py > 1),
        # corners for 2D grids
        faces_y = 2 if py > 2 else (1 if py == 2 else 0)
        ghosts = RHO * delta * (2 * h + faces_y * w) + (faces_y * 2 * RHO * delta * delta if py > 1 else 0)
        nmsg = (2 + 2 * (faces_y > 0)) * hops     # swaps per direction (send+recv counted once)
        # forward (x) each step, reverse (f, newton on) each step; exchange+borders at rebuilds
        bytes_step = ghosts * (fwd_bytes + rev_bytes)
        t_comm = 2 * nmsg * ALPHA + bytes_step / BETA
        t_comm += (2 * nmsg * ALPHA + ghosts * 40 / BETA) / neigh_every   # borders at rebuilds
        t_comp = t_a * N / P
        # pair work on ghosts is not duplicated with newton on; the neighbor binning of the
        # ghosts is: t_a * ghosts * 0.1 (a tenth of an atom-step per ghost, measured order)
        t_ghost = 0.1 * t_a * ghosts
        t = t_comp + t_ghost + t_comm
        r = dict(P=P, px=px, py=py, eff=t_comp / t, t_step=t, t_comp=t_comp, t_comm=t_comm,
                 ghosts=ghosts, atoms_per_rank=N / P, hops=hops)
        if best is None or r["t_step"] < best["t_step"]:
            best = r
    return best
