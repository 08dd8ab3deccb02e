"""Agreement with the built-in ``lj/cut`` where the network is intact.

With every pair within ``b`` bonded and none breaking, ``lj/break`` is
``Pi(r) = D [(a/r)^12 - 2 (a/r)^6]`` cut at ``b``: that is ``lj/cut`` with
``epsilon = D``, ``sigma = a 2^(-1/6)`` and cutoff ``b`` (and ``pair_modify
shift yes`` shifts both at the cutoff). Both mix epsilon/D geometrically and
sigma/a and the cutoff/b by the mixing rule, so mixed type pairs agree too.

Configurations: a periodic lattice with nearest-neighbour distance 1,
jittered, with two atom types; all neighbour distances are below ``b`` and
all others beyond ``b + 0.05`` (checked). Each style runs in its own LAMMPS
instance (in-process), or in its own ``lmp`` process on two MPI ranks.
"""

import math

import numpy as np
import pytest
from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR

from conftest import run_deck
from ljbreak_testlib import fmt, read_dump

RTOL = 1e-10
TWO_M16 = 2.0 ** (-1.0 / 6.0)

# per-type (D, a, b)
TYPES = {1: (1.0, 1.0, (13.0 / 7.0) ** (1.0 / 6.0)), 2: (0.6, 0.97, 1.2)}

CASES = [
    dict(id="3d-newton-on", dim=3, newton="on", shift=False, mix="geometric", steps=0),
    dict(id="3d-newton-off-shift", dim=3, newton="off", shift=True, mix="arithmetic", steps=0),
    dict(id="2d-newton-on-shift", dim=2, newton="on", shift=True, mix="geometric", steps=0),
    dict(id="2d-newton-off", dim=2, newton="off", shift=False, mix="arithmetic", steps=0),
    # a short cold NVE run: the trajectories must stay together
    dict(id="3d-newton-on-run", dim=3, newton="on", shift=True, mix="geometric", steps=25),
    dict(id="2d-newton-off-run", dim=2, newton="off", shift=False, mix="geometric", steps=25),
]


def mixed(ti, tj, rule):
    """``(D, a, b)`` of a type pair under ``pair_modify mix rule``."""
    (D1, a1, b1), (D2, a2, b2) = TYPES[ti], TYPES[tj]
    dist = (lambda p, q: math.sqrt(p * q)) if rule == "geometric" else (lambda p, q: 0.5 * (p + q))
    return math.sqrt(D1 * D2), dist(a1, a2), dist(b1, b2)


def configuration(dim, rule, seed=5):
    """A jittered periodic lattice with a clear gap around every ``b``.

    Parameters
    ----------
    dim : int
        3 (fcc, 3x3x3 cells, 108 atoms) or 2 (triangular, 6x4 cells, 48 atoms).
    rule : str
        Mixing rule, for the ``b`` of mixed pairs.
    seed : int
        Seed of the jitter and of the type assignment.

    Returns
    -------
    dict
        ``x``, ``types``, ``lengths`` (box) and ``nbonds`` (pairs within ``b``).
    """
    rng = np.random.default_rng(seed)
    if dim == 3:
        c = math.sqrt(2.0)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * c
        cell, cells = np.array([c, c, c]), (3, 3, 3)
    else:
        h = math.sqrt(3.0)
        basis = np.array([[0.25, 0.25 * h, 0], [0.75, 0.75 * h, 0]])
        cell, cells = np.array([1.0, h, 1.0]), (6, 4, 1)
    grid = np.array([(i, j, k) for i in range(cells[0]) for j in range(cells[1])
                     for k in range(cells[2])], float)
    x = (grid[:, None, :] * cell + basis[None]).reshape(-1, 3)
    lengths = cell * np.array(cells)
    n = len(x)
    jitter = rng.uniform(-0.025, 0.025, (n, 3))
    if dim == 2:
        jitter[:, 2] = 0.0
    x = (x + jitter) % lengths
    if dim == 2:
        x[:, 2] = 0.0
    types = rng.integers(1, 3, n)

    d = x[:, None, :] - x[None, :, :]
    d -= lengths * np.round(d / lengths)
    if dim == 2:
        d[..., 2] = 0.0
    r = np.sqrt((d ** 2).sum(-1))
    b = np.vectorize(lambda i, j: mixed(i, j, rule)[2])(types[:, None], types[None, :])
    iu = np.triu_indices(n, 1)
    r, b = r[iu], b[iu]
    inside = r < b
    # nothing near b: neighbours well inside, the rest beyond b + 0.05
    assert np.all(r[inside] < b[inside] - 0.01)
    assert np.all(r[~inside] > b[~inside] + 0.05)
    return dict(x=x, types=types, lengths=lengths, nbonds=int(inside.sum()))


def style_lines(style, case):
    """``pair_style``/``pair_coeff``/``pair_modify`` lines of one style."""
    if style == "lj/break":
        lines = ["pair_style lj/break"]
        lines += [f"pair_coeff {t} {t} {fmt(D)} {fmt(a)} {fmt(b)}"
                  for t, (D, a, b) in TYPES.items()]
    else:
        lines = ["pair_style lj/cut 2.0"]
        lines += [f"pair_coeff {t} {t} {fmt(D)} {fmt(a * TWO_M16)} {fmt(b)}"
                  for t, (D, a, b) in TYPES.items()]
    lines.append(f"pair_modify mix {case['mix']} shift {'yes' if case['shift'] else 'no'}")
    return lines


def deck_lines(style, case, conf):
    """The whole input (without the load line) for one style."""
    dim, L = case["dim"], conf["lengths"]
    zlo, zhi = (-0.5, 0.5) if dim == 2 else (0.0, L[2])
    lines = [
        "units lj",
        f"dimension {dim}",
        f"newton {case['newton']}",
        "atom_style atomic",
        "atom_modify map array",
        "boundary p p p",
        f"region box block 0 {fmt(L[0])} 0 {fmt(L[1])} {zlo} {zhi}",
        "create_box 2 box",
        "mass * 1.0",
    ]
    lines += [f"create_atoms {t} single {fmt(p[0])} {fmt(p[1])} {fmt(p[2])}"
              for t, p in zip(conf["types"], conf["x"])]
    lines += style_lines(style, case)
    columns = "step pe " + " ".join(f"c_vir[{k}]" for k in range(1, 7))
    lines.append("compute vir all pressure NULL virial")
    if style == "lj/break":
        lines.append("compute pr all pair lj/break")
        columns += " c_pr[1] c_pr[2] c_pr[3] c_pr[4]"
    # thermo_style resets thermo_modify: this order
    lines += [f"thermo_style custom {columns}", "thermo_modify norm no format float %.17g",
              "timestep 0.002"]
    if case["steps"]:
        # same velocities in both (loop geom: independent of the ordering)
        lines += ["velocity all create 0.02 4928 loop geom", "fix nve all nve",
                  f"thermo {case['steps']}", f"run {case['steps']}"]
    else:
        lines.append("run 0")
    return lines


def run_inprocess(make_lmp, style, case, conf):
    """Run the deck of ``style`` in-process; energy, forces, positions, virial."""
    lmp = make_lmp()
    for line in deck_lines(style, case, conf):
        lmp.command(line)
    n = len(conf["x"])
    out = dict(
        pe=lmp.get_thermo("pe"),
        f=np.array(lmp.gather_atoms("f", 1, 3)[:3 * n]).reshape(n, 3),
        x=np.array(lmp.gather_atoms("x", 1, 3)[:3 * n]).reshape(n, 3),
        virial=np.array(lmp.numpy.extract_compute("vir", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)),
    )
    if style == "lj/break":
        out["network"] = np.array(
            lmp.numpy.extract_compute("pr", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR))
    return out


def assert_agree(got, want, case, conf):
    """lj/break results ``got`` against lj/cut's ``want``."""
    n = conf["nbonds"]
    # every pair within b bonded, and nothing broke
    assert list(got["network"][[0, 1, 3]]) == [n, 0, n]
    assert got["network"][2] == 0.0
    assert abs(got["pe"] - want["pe"]) <= RTOL * abs(want["pe"]), (got["pe"], want["pe"])
    fnorm = np.linalg.norm(want["f"], axis=1)
    ferr = np.linalg.norm(got["f"] - want["f"], axis=1) / fnorm
    assert ferr.max() < RTOL, f"atom {ferr.argmax() + 1}: {got['f'][ferr.argmax()]} vs " \
                              f"{want['f'][ferr.argmax()]}"
    vscale = np.max(np.abs(want["virial"]))
    assert np.max(np.abs(got["virial"] - want["virial"])) <= RTOL * vscale, \
        (got["virial"], want["virial"])
    if case["dim"] == 2:
        assert np.all(got["f"][:, 2] == 0.0)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c["id"])
def test_agrees_with_lj_cut(make_lmp, case):
    """Energy, forces and virial equal lj/cut's (and the run follows the same path)."""
    conf = configuration(case["dim"], case["mix"])
    want = run_inprocess(make_lmp, "lj/cut", case, conf)
    got = run_inprocess(make_lmp, "lj/break", case, conf)
    assert_agree(got, want, case, conf)
    if case["steps"]:
        assert np.max(np.abs(got["x"] - want["x"])) < 1e-10
        # and the atoms did move: the run compared more than the start
        assert np.max(np.abs(got["x"] - conf["x"])) > 1e-4


def read_forces(path):
    """Forces of a ``write_dump ... id fx fy fz`` file, by atom ID."""
    cols = read_dump(path)
    return np.column_stack([cols["fx"], cols["fy"], cols["fz"]])


@pytest.mark.parametrize("newton", ["on", "off"])
def test_agrees_with_lj_cut_two_ranks(tmp_path, newton):
    """The same on two MPI ranks: pairs across the subdomain boundary too."""
    case = dict(dim=3, newton=newton, shift=True, mix="geometric", steps=25)
    conf = configuration(3, "geometric", seed=8)
    results = {}
    for style in ("lj/cut", "lj/break"):
        name = style.replace("/", "_")
        body = "\n".join(deck_lines(style, case, conf)) + (
            f"\nwrite_dump all custom {name}.dump id fx fy fz modify format float %.17g\n")
        run = run_deck(tmp_path, body, nprocs=2, name=f"in.{name}", timeout=120)
        assert run.returncode == 0, run.output[-3000:]
        assert "2 by 1 by 1 MPI processor grid" in run.log or "1 by 2 by 1" in run.log \
            or "1 by 1 by 2" in run.log, "not on two ranks"
        row = run.thermo()[-1]
        results[style] = dict(
            pe=row["PotEng"],
            virial=np.array([row[f"c_vir[{k}]"] for k in range(1, 7)]),
            f=read_forces(tmp_path / f"{name}.dump"),
            network=np.array([row.get(f"c_pr[{k}]", np.nan) for k in range(1, 5)]),
        )
    assert_agree(results["lj/break"], results["lj/cut"], case, conf)
