"""The pair benchmark's decks and their timed runs: a 2D triangular lattice, intact or
fracturing, under lj/break, lj/cut, a bond emulation or BPM (bench/bench_pair.py; the GPU
variants of bench/gpu_bench.py and the instruction counts of bench/callgrind.py run the
same decks)."""

import re
from pathlib import Path

from ljbreak.deck import LOAD_LINE
from ljbreak.logio import parse_log
from ljbreak.potential import bond_energy, bond_force, critical_distance

# Model constants (a = D = 1, LJ units).
A = 1.0
B = critical_distance(A)                          # 1.1086834...: inflection, critical distance
B_STR = "1.1086834"                          # the value written into the decks
SIGMA = 2.0 ** (-1.0 / 6.0)                  # LJ sigma with its minimum at a
SIGMA_STR = "0.8908987181403393"
LATTICE_RHO = "1.1547005383792515"           # hex lattice density 2/sqrt(3): spacing a = 1
K_BOND = 72.0                                # Pi''(a) = 72 D / a^2
STRAIN_C = (float(B_STR) - A) / A            # 0.1086834
SKIN = 0.3
DT = 0.005
TEMP = 0.01
assert B is None or abs(float(B_STR) - B) < 1e-7
assert abs(float(SIGMA_STR) - SIGMA) < 1e-15

SIZES = {
    # name: lattice cells nx, ny (2 atoms per cell), warm-up and timed steps, thermo interval
    "full": dict(nx=200, ny=100, warmup=100, steps=2000, thermo=1000),
    "quick": dict(nx=100, ny=50, warmup=50, steps=500, thermo=250),
}
SCENES = ("intact", "fracturing")
VARIANTS = ("ljbreak", "ljcut", "emulation", "bpm")


def lattice_block(c, atom_style, periodic_x, create_box_extra=""):
    """Lattice, box and atoms: 2 nx ny atoms (non-periodic x: the lattice plane at
    x = nx, which create_atoms would add to a non-periodic box, is left out)."""
    xhi = c['nx'] if periodic_x else c['nx'] - 0.25
    return f"""\
units lj
dimension 2
atom_style {atom_style}
lattice hex {LATTICE_RHO}
region box block 0 {c['nx']} 0 {c['ny']} -0.5 0.5
region atoms block 0 {xhi} 0 {c['ny']} -0.5 0.5
create_box 1 box{create_box_extra}
create_atoms 1 region atoms
mass 1 1.0
"""


def interaction_block(variant, c):
    """Pair/bond styles; returns (text, thermo columns, names of those columns)."""
    if variant == "ljbreak":
        text = """\
pair_style lj/break
pair_coeff 1 1 1.0 1.0
compute pb all pair lj/break
"""
        return text, "c_pb[1] c_pb[2] c_pb[4]", ["intact", "broken", "formed"]
    if variant == "ljcut":
        text = f"""\
pair_style lj/cut {B_STR}
pair_coeff 1 1 1.0 {SIGMA_STR} {B_STR}
"""
        return text, "", []
    if variant == "emulation":
        text = f"""\
bond_style table linear {c['table_n']}
bond_coeff 1 {c['table_file']} LJBOND
pair_style lj/cut 1.0
pair_coeff 1 1 1.0 {SIGMA_STR} 1.0
pair_modify shift yes
create_bonds many all all 1 0.0 {B_STR}
fix bb all bond/break 1 1 {B_STR}
"""
        return text, "bonds f_bb[2]", ["intact", "broken"]
    if variant == "bpm":
        text = f"""\
comm_modify vel yes
pair_style bpm/spring
pair_coeff 1 1 {K_BOND} 1.0 0.0
# as in examples/bpm: bonds first (create_bonds wants 1-2 weights 0), then the
# weights of breakable BPM bonds without pair overlay (1-2 pairs stay in the
# neighbor list, excluded by the special list), then the bond style
create_bonds many all all 1 0.0 {B_STR}
special_bonds lj 0.0 1.0 1.0 coul 1.0 1.0 1.0
bond_style bpm/spring smooth no
bond_coeff 1 {K_BOND} {c['bpm_strain']:.7f} 0.0
compute nb all nbond/atom
compute nbsum all reduce sum c_nb
variable bpm_intact equal c_nbsum/2
"""
        return text, "v_bpm_intact", ["intact"]
    raise ValueError(variant)


def make_deck(scene, variant, c):
    """The input deck of one run."""
    bonded = variant in ("emulation", "bpm")
    out = [LOAD_LINE, f"# lj/break benchmark: scene {scene}, variant {variant}"]
    if bonded:
        # 6 bonds per atom in the triangular lattice; with newton bond off (BPM)
        # every bond is stored on both atoms.
        out.append("newton on off" if variant == "bpm" else "newton on on")
        extra = " bond/types 1 extra/bond/per/atom 6 extra/special/per/atom 8"
    else:
        extra = ""
    out.append(f"boundary {'p' if scene == 'intact' else 's'} p p")
    out.append(lattice_block(c, "bond" if bonded else "atomic", scene == "intact", extra))
    if bonded:
        # create_bonds needs 1-2 weights 0 (fix bond/break needs 0,1,1 for lj and coul)
        out.append("special_bonds lj/coul 0.0 1.0 1.0")
    out.append(f"neighbor {SKIN} bin")
    out.append(f"timestep {DT}")
    inter, cols, _ = interaction_block(variant, c)
    out.append(inter)
    out.append(f"thermo_style custom step temp pe etotal atoms {cols}".rstrip())
    out.append("thermo_modify norm no lost error")
    out.append(f"thermo {c['thermo']}")
    if scene == "intact":
        out.append(f"velocity all create {TEMP} {c['seed']} loop geom")
    else:
        # Set up the network (lj/break, BPM reference lengths) on the unstretched
        # lattice, then pre-stretch it homogeneously and impose a uniform strain
        # rate; the edge columns keep their velocity (setforce 0).
        out.append(f"""\
run 0 post no
variable xc equal 0.5*(xlo+xhi)
variable xc0 equal $(v_xc)
change_box all x scale {c['prestrain']} remap
variable xlo0 equal $(xlo)
variable xhi0 equal $(xhi)
region lreg block INF $(v_xlo0+0.75) INF INF INF INF units box
region rreg block $(v_xhi0-0.75) INF INF INF INF INF units box
group left region lreg
group right region rreg
group edges union left right
velocity all create {TEMP} {c['seed']} loop geom
variable vprof atom {c['rate']}*(x-v_xc0)
velocity all set v_vprof NULL NULL sum yes units box
velocity left set $(-{c['rate']}*(v_xc0-v_xlo0)) 0 0 units box
velocity right set $({c['rate']}*(v_xhi0-v_xc0)) 0 0 units box
fix hold edges setforce 0.0 0.0 0.0""")
    out.append("fix integrate all nve")
    out.append("fix twod all enforce2d")
    out.append(f"run {c['warmup']}")
    out.append("print BENCH_TIMED_RUN")
    out.append(f"run {c['steps']}")
    return "\n".join(out) + "\n"


def write_bond_table(path, n, rlo, rhi):
    """LJ bond Pi(r) = D[(a/r)^12 - 2(a/r)^6] and f = -dPi/dr, for bond_style table."""
    lines = [
        "# LJ bond for the lj/break benchmark: Pi(r) = D[(a/r)^12 - 2(a/r)^6], D = a = 1",
        f"# r from {rlo} to {rhi} (beyond b = {B_STR} only for the steps until fix bond/break",
        "# has broken the bond: it breaks at most one bond per atom and step)",
        "",
        "LJBOND",
        f"N {n} EQ {A}",
        "",
    ]
    for i in range(n):
        r = rlo + (rhi - rlo) * i / (n - 1)
        e, f = bond_energy(r, 1.0, A), bond_force(r, 1.0, A)
        lines.append(f"{i + 1} {r:.10f} {e:.12e} {f:.12e}")
    Path(path).write_text("\n".join(lines) + "\n")


def timed_run(text):
    """Numbers of the timed run (the last run in the log)."""
    idx = text.rfind("BENCH_TIMED_RUN")
    if idx < 0:
        raise RuntimeError("the timed run did not start")
    log = parse_log(text[idx:])
    if not log.timings:
        raise RuntimeError("the timed run did not end (no timing breakdown in its log)")
    t = log.timings[0]
    if t.steps_per_s is None:
        raise RuntimeError("no 'Performance:' line in the timed run")
    res = {"loop_s": t.loop, "steps": t.steps, "atoms": t.atoms, "steps_per_s": t.steps_per_s,
           "cpu_percent": t.cpu, "mem_mb": t.memory_mb, "neigh_builds": t.neigh_builds}
    # steps per second of CPU time: less sensitive to a busy machine than wall time
    res["steps_per_cpu_s"] = t.steps_per_s * 100.0 / t.cpu if t.cpu else None
    res["sections"] = {name: {"time_s": v["avg"], "percent": v["pct"]}
                       for name, v in t.sections.items()}
    res["pair_percent"] = res["sections"].get("Pair", {}).get("percent")
    # thermo rows of the timed run
    block = log.blocks[0] if log.blocks else None
    if block is not None:
        res["thermo_header"] = block.columns
    res["thermo_rows"] = block.data.tolist() if block is not None else []
    return res


def bond_counts(variant, parsed, text):
    """Bond numbers at the start and end of the timed run (None where n/a)."""
    rows = parsed["thermo_rows"]
    if not rows or variant == "ljcut":
        return {}
    first, last = rows[0], rows[-1]
    h = parsed["thermo_header"]
    out = {}
    if variant == "ljbreak":
        i1, i2, i4 = h.index("c_pb[1]"), h.index("c_pb[2]"), h.index("c_pb[4]")
        out = {"formed": int(last[i4]), "intact_start": int(first[i1]),
               "intact_end": int(last[i1]), "broken_before": int(first[i2]),
               "broken_end": int(last[i2])}
    elif variant == "emulation":
        ib, ik = h.index("Bonds"), h.index("f_bb[2]")
        m = re.search(r"(?:Created|Added) (\d+) bonds", text)
        out = {"formed": int(m.group(1)) if m else None, "intact_start": int(first[ib]),
               "intact_end": int(last[ib]), "broken_before": int(first[ik]),
               "broken_end": int(last[ik])}
    elif variant == "bpm":
        ii = h.index("v_bpm_intact")
        m = re.search(r"(?:Created|Added) (\d+) bonds", text)
        formed = int(m.group(1)) if m else None
        out = {"formed": formed, "intact_start": int(round(first[ii])),
               "intact_end": int(round(last[ii]))}
        if formed is not None:
            out["broken_before"] = formed - out["intact_start"]
            out["broken_end"] = formed - out["intact_end"]
    if "broken_end" in out and "broken_before" in out:
        out["broken_timed"] = out["broken_end"] - out["broken_before"]
    return out


def check_run(scene, variant, rec, c):
    """Sanity checks of one run: atoms, bond network, breaking. Returns problems."""
    probs = []
    natoms = 2 * c["nx"] * c["ny"]
    if rec["atoms"] != natoms:
        probs.append(f"{rec['atoms']} atoms, expected {natoms}")
    b = rec.get("bonds", {})
    expected_formed = 3 * natoms if scene == "intact" else 3 * natoms - 4 * c["ny"]
    if variant in ("ljbreak", "emulation", "bpm"):
        if b.get("formed") != expected_formed:
            probs.append(f"{b.get('formed')} bonds formed, expected {expected_formed}")
        if scene == "intact" and b.get("broken_end") not in (0, None):
            probs.append(f"{b.get('broken_end')} bonds broke in the intact lattice")
        if (scene == "fracturing" and variant != "bpm"
                and (b.get("broken_timed") or 0) < 0.01 * expected_formed):
            probs.append(f"only {b.get('broken_timed')} bonds broke during the timed run "
                         "(expected a fracture)")
    return probs
