"""The force-style driver: what ``test_force_styles.py`` (CPU ``lj/break``) and
``test_gpu_force_styles.py`` (``lj/break/gpu``) run and check for every case."""

import re

import numpy as np

from force_styles import cases, deck
from ljbreak_testlib import read_dump, run_deck, thermo_blocks

GRID = re.compile(r"(\d+) by (\d+) by (\d+) MPI processor grid")
#: Dumped with the forces: the state, unwrapped (a restart reneighbours, wrapping atoms
#: at another step than the run straight through does).
STATE = ["xu", "yu", "zu", "vx", "vy", "vz"]


class Observed:
    """What one deck gave at one point: thermo row and ``write_dump`` columns by ID."""

    def __init__(self, row, dump, case):
        sys = cases.system(case)
        self.row, self.dump = row, dump
        self.vdwl = row["PotEng"]
        # compute pressure divides the virial by the volume (the area in 2D)
        self.stress = np.array([row[c] for c in deck.VIRIAL]) * cases.volume(sys, case["dimension"])
        self.forces = np.column_stack([dump[c] for c in deck.FORCES])
        self.network = [row.get(c) for c in deck.NETWORK]
        self.sums = [row.get(c) for c in deck.PER_ATOM_SUMS]
        self.peratom = (np.column_stack([dump[c] for c in deck.PER_ATOM])
                        if deck.PER_ATOM[0] in dump else None)


def close(got, want, eps, what):
    """``got`` within ``eps`` of ``want``, relative to the largest entry (at least 1)."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = max(np.max(np.abs(want)), 1.0)
    err = np.max(np.abs(got - want))
    assert err <= eps * scale, f"{what}: max difference {err:.3g} (scale {scale:.3g})"


def check(obs, case, prefix, eps=None):
    """An :class:`Observed` against the case's ``prefix`` references (``init``, ``run``...),
    within ``eps`` (default: the case's ``epsilon``)."""
    eps = case["epsilon"] if eps is None else eps
    close(obs.vdwl, case[f"{prefix}_vdwl"], eps, f"{prefix} energy")
    close(obs.forces, case[f"{prefix}_forces"], eps, f"{prefix} forces")
    if case["dimension"] == 2:
        assert np.all(obs.forces[:, 2] == 0.0), f"{prefix}: a force out of the plane"
    close(obs.stress, case[f"{prefix}_stress"], eps, f"{prefix} stress")
    want = case[f"{prefix}_network"]
    got = obs.network
    assert [got[k] for k in (0, 1, 3)] == [want[k] for k in (0, 1, 3)], (prefix, got, want)
    close(got[2], want[2], eps, f"{prefix} released energy")
    # per-atom array: whole bond counts exactly, damage and released within eps
    pa, ref = obs.peratom, np.array(case[f"{prefix}_peratom"])
    np.testing.assert_array_equal(pa[:, :2], ref[:, :2])
    close(pa[:, 2:], ref[:, 2:], eps, f"{prefix} damage and released per atom")
    # and its sums (compute reduce) fit the global vector: each bond has two ends
    assert obs.sums[0] == 2 * got[0] and obs.sums[1] == 2 * got[1], (obs.sums, got)
    close(obs.sums[3], got[2], eps, f"{prefix} per-atom released sum")


def observe(result, folder, case, blocks, dumps):
    """:class:`Observed` of thermo block ``blocks[k]``'s last row with dump ``dumps[k]``."""
    rows = thermo_blocks(result.log)
    return [Observed(rows[b][-1], read_dump(folder / d), case) for b, d in zip(blocks, dumps)]


def lammps(tmp_path, lines, nprocs, name):
    """Run deck ``lines`` in ``tmp_path`` on ``nprocs`` ranks; it must succeed on that many
    (and a deck with ``suffix gpu`` on the device)."""
    result = run_deck(tmp_path, "\n".join(lines) + "\n", nprocs=nprocs, name=name)
    assert result.returncode == 0, result.output[-3000:]
    if "suffix gpu" in lines:
        assert "Using acceleration for lj/break" in result.output, result.output[-3000:]
    grid = GRID.search(result.log)
    assert grid and np.prod([int(g) for g in grid.groups()]) == nprocs, result.output[-3000:]
    return result


def straight_runs(tmp_path_factory, device="cpu"):
    """Cached runs of a case straight through, on ``device`` (:func:`force_styles.deck.head`).

    Returns ``get(name, style="lj/break", newton="on", nprocs=1)``: the ``(init, run)``
    :class:`Observed`, the run's folder (with ``final.data``) and the thermo rows of the run.
    """
    done = {}

    def get(name, style="lj/break", newton="on", nprocs=1):
        key = (name, style, newton, nprocs)
        if key not in done:
            case = cases.load(name)
            where = tmp_path_factory.mktemp(
                f"{name}-{style.replace('/', '')}-{device}-{newton}-{nprocs}")
            deck.write_system(case, where / "case.data")
            lines = deck.head(case, style=style, newton=newton, device=device) + [
                "run 0", deck.dump_line("init.dump", style, STATE),
                f"run {case['run_steps']}", deck.dump_line("run.dump", style, STATE),
                "write_data final.data pair ij"]
            result = lammps(where, lines, nprocs, "in.straight")
            done[key] = (observe(result, where, case, [0, -1], ["init.dump", "run.dump"]), where,
                         thermo_blocks(result.log)[-1])
        return done[key]

    return get


def init_and_run(straight, name, newton, nprocs, eps=None):
    """First setup and the state after the run equal the model's (``straight``: from
    :func:`straight_runs`), and the network is consistent at every thermo step between."""
    case = cases.load(name)
    eps = case["epsilon"] if eps is None else eps
    (init, run), _, rows = straight(name, newton=newton, nprocs=nprocs)
    check(init, case, "init", eps)
    check(run, case, "run", eps)
    formed = case["init_network"][3]
    for row in rows:  # between the two: what the network must satisfy at every thermo step
        intact, broken, released, total = (row[c] for c in deck.NETWORK)
        assert intact + broken == total == formed, row
        assert row["c_red[1]"] == 2 * intact and row["c_red[2]"] == 2 * broken, row
        close(row["c_red[4]"], released, eps, f"per-atom released, {row['Step']}")


def restart_round_trip(straight, folder, name, nprocs, device="cpu", newton="on", eps=None):
    """``run K; write_restart`` + (new process) ``read_restart; run N-K``: the same end state.

    Undamped the reference is the run straight through (its thermo rows after ``K`` too:
    bond counts exactly); damped it is the split run, whose second setup evaluates damping
    with on-step velocities (every velocity-dependent pair style does). Cases that break
    bonds break some before and some after the restart.
    """
    case = cases.load(name)
    eps = case["epsilon"] if eps is None else eps
    K, N = case["restart_step"], case["run_steps"]
    deck.write_system(case, folder / "case.data")
    first = lammps(folder, deck.head(case, newton=newton, device=device)
                   + [f"run {K}", "write_restart state.restart"], nprocs, "in.first")
    at_write = thermo_blocks(first.log)[-1][-1]
    assert at_write["Step"] == K
    if case["run_network"][1]:
        assert 0 < at_write["c_pr[2]"] < case["run_network"][1], "design: breaks on both sides"
    second = lammps(folder, deck.head(case, source="state.restart", newton=newton, device=device)
                    + [f"run {N - K}", deck.dump_line("end.dump", columns=STATE)], nprocs,
                    "in.second")
    (end,) = observe(second, folder, case, [-1], ["end.dump"])
    assert end.row["Step"] == N
    if "restart_vdwl" in case:
        check(end, case, "restart", eps)
        return
    check(end, case, "run", eps)
    (_, ref), _, ref_rows = straight(name, newton=newton, nprocs=nprocs)
    for column in STATE:
        close(end.dump[column], ref.dump[column], eps, f"{column} at the end")
    want = {row["Step"]: row for row in ref_rows}
    rows = thermo_blocks(second.log)[-1]
    assert [row["Step"] for row in rows] == [s for s in want if s >= K]
    for row in rows:
        ref = want[row["Step"]]
        assert [row[c] for c in deck.NETWORK[:2]] == [ref[c] for c in deck.NETWORK[:2]], row
        close(row["PotEng"], ref["PotEng"], eps, f"pe at step {row['Step']}")
        close(row["c_pr[3]"], ref["c_pr[3]"], eps, f"released at {row['Step']}")


def write_data_round_trip(straight, folder, name, device="cpu", newton="on", eps=None):
    """``write_data`` keeps the coefficients to the last bit, not the bonds.

    ``read_data`` of the file written after the run and ``run 0``: a fresh network of
    every pair within ``b`` of those positions, nothing broken (``data_*``).
    """
    case = cases.load(name)
    eps = case["epsilon"] if eps is None else eps
    where = straight(name, newton=newton)[1]
    text = (where / "final.data").read_text()
    rows = re.findall(r"^(\d+) (\d+) (\S+) (\S+) (\S+) gamma (\S+)$", text, re.M)
    want = cases.pair_coeffs(case)
    ntypes = len(case["types"])
    assert len(rows) == ntypes * (ntypes + 1) // 2
    for i, j, *values in rows:
        assert tuple(map(float, values)) == tuple(want[int(i), int(j)]), (i, j)
    (folder / "final.data").write_text(text)
    result = lammps(folder, deck.head(case, source="final.data", coeffs=False, newton=newton,
                                      device=device) + ["run 0", deck.dump_line("data.dump")],
                    1, "in.data")
    (obs,) = observe(result, folder, case, [-1], ["data.dump"])
    check(obs, case, "data", eps)
    assert obs.network[1] == 0 == case["data_network"][1]
