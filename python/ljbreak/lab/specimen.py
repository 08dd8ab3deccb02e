"""Virtual laboratory tests on the deck's own packings, 2D and 3D, at any D and a
(studies/lab.py, the round trip of ``ljbreak calibrate``; docs/calibration.md).

A specimen is the deck's stage-1 packing made geometrically similar at (D, a): in 2D the
small size, W = 100 a, H = 10 a (12 rows); in 3D (``dimension=3``) a W x W = 16 a x 16 a
layer of H = 10 a (12 close-packed layers, periodic in x and z); m = 1, D_stack = D, and
gravity g = 0.02 D/(m a), so that the stacking load per bond m g a/D and every time in units
of tau = a sqrt(m/D) are those of the deck's small size at D = a = 1 (``ke_rest`` and
``stack_tmax`` scale with them). The tests then run at rates and damping given in those
units, so a material that obeys the scaling E, sigma ∝ D/a^d (d = 2: force per length; 3:
per area) gives the same E a^d/D at every (D, a): what studies/lab.py checks.

* :func:`tension_test`: uniaxial tension along x (a periodic axis), free surfaces top and
  bottom (in 3D the periodic z held at zero stress): E (chord over 0-1 % strain, as
  studies/tension.py), the initial slope E0, the strength sigma_t, Poisson's ratio nu (from
  the thickness; in 3D also nu_z, from the box across z).
* :func:`compression_test`: compression along y between two platens (the bottom and the
  top 1.2 a of the specimen, held in y, free across), the periodic x (and z) held at a
  lateral stress (0: unconfined, the UCS; > 0: the biaxial test, in 3D the triaxial one with
  sigma_2 = sigma_3) by a Berendsen barostat.
"""

import math
import statistics

from .common import run_deck
from .packing import bonded_packing, thermo_rows
from ljbreak.logio import log_text

#: The lab specimen in units of a (2D: the deck's small size) and its stacking load m g a / D.
SPECIMEN = dict(W=100.0, H=10.0, load=0.02)
#: The 3D specimen: W x W in x and z (about 3,600 particles; the 2D W = 100 a would be 1.4e5).
SPECIMEN_3D = dict(W=16.0, H=10.0, load=0.02)
#: Rates and damping in units of tau = a sqrt(m/D): the tension rate of docs/data/packings.md
#: (3e-3, near the supports' 1-2e-3 in the deck), the pair damping of studies/tension.py.
RATE, GAMMA, DT = 3e-3, 0.5, 0.005
#: The tension run's end by dimension: 2D packings peak below 4 %, 3D ones near 6 % and then
#: soften over tens of percent (a coordination of 8: damage spreads before a crack runs).
TENSION_STRAIN_MAX = {2: 0.06, 3: 0.15}
#: The compression run's end by dimension: 3D specimens under a lateral stress harden without
#: a peak, and the soil laboratory's convention (ASTM D4767) takes failure at 15 % axial strain.
COMPRESSION_STRAIN_MAX = {2: 0.3, 3: 0.15}
#: The chord over which E and nu are fitted (studies/tension.py's), and the initial slope's.
STRAIN_FIT, STRAIN_E0 = 0.01, 0.002


def tau(D, a, m=1.0):
    """The time unit a sqrt(m/D) of a specimen at (D, a, m)."""
    return a * math.sqrt(m / D)


def stacking_vars(seed, D=1.0, a=1.0, m=1.0, dimension=2):
    """The deck's ``-var`` set of a specimen's stage 1 at (D, a, m), geometrically similar to
    the small size at D = a = m = 1 (in 2D it reproduces the small size's values exactly
    there). In 3D the cavity's disc (gap, a third of W) only passes the deck's checks: stage 1
    stacks on the whole obstacle."""
    spec = SPECIMEN_3D if dimension == 3 else SPECIMEN
    variables = dict(stage=1, size="small", seed=seed, a=a, m=m, D_stack=D, W=spec["W"] * a,
                     H=spec["H"] * a, g=spec["load"] * D / (m * a), ke_rest=1e-12 * D,
                     stack_tmax=2000 * tau(D, a, m))
    if dimension == 3:
        variables.update(dimension=3, gap=spec["W"] * a / 3)
    return variables


def specimen(work, seed, D=1.0, a=1.0, m=1.0, stage1=None, dimension=2):
    """The stage-1 restart of a specimen, computed once into work/cache.

    Parameters
    ----------
    work : pathlib.Path
        The study's work folder (its ``cache/`` holds the restarts).
    seed : int
        The deck's jitter seed.
    D, a, m : float
        The specimen's bond energy (also D_stack), bond length and mass.
    stage1 : dict, optional
        Overrides of :func:`stacking_vars` (another stacking load: ``g``, ``stack_factor``,
        ``D_stack``); g and stack_factor are in the cache's folder name, and the deck's own
        cache key holds every value.
    dimension : int
        2 or 3 (:data:`SPECIMEN_3D`).

    Returns
    -------
    pathlib.Path
        The restart.

    Raises
    ------
    RuntimeError
        Stage 1 of the deck failed (its log named).
    """
    variables = dict(stacking_vars(seed, D, a, m, dimension), **(stage1 or {}))
    tag = ("3d_" if dimension == 3 else "") + "_".join(f"{k}{variables[k]:.6g}" for k in ("a", "m", "D_stack", "g")) + f"_seed{seed}"
    if "stack_factor" in variables:
        tag += f"_sf{variables['stack_factor']:.6g}"
    cache = work / "cache" / tag
    found = sorted(cache.glob("stage1-*.restart"))
    if not found:
        cache.parent.mkdir(parents=True, exist_ok=True)
        log = work / f"stage1-{tag}.log"
        run = run_deck(dict(variables, outdir=work / f"s1-{tag}", cache=cache), log, timeout=3600)
        found = sorted(cache.glob("stage1-*.restart"))
        if run.rc != 0 or not found:
            raise RuntimeError(f"lab: stage 1 of the deck failed (rc {run.rc}), see {log}:\n{run.out[-500:]}")
    return found[-1]


def _bonded(restart, log, D, a, m):
    """The bonded specimen with the thickness measure: ``thick`` = sqrt(12 var(y)) of the soil
    (H for a uniform slab; it follows the lateral strain without the top row's noise).
    The specimen is first relaxed (FIRE: the force jumps where a bond breaks or the
    obstacle's pull is gone stall a line search) without its obstacle and gravity: its spring-back
    from the weight it carried (0.7 % strain at the bottom) would otherwise ride on the
    lateral strain and the first percent of the curve. The minimization also evaluates
    ``thick``, which a variable between runs reads only from a compute thermo ran."""
    lmp = bonded_packing(restart, log, D, a, GAMMA * math.sqrt(m * D) / a)
    lmp.commands_string(f"""
variable yy atom y*y
compute ym soil reduce ave y
compute y2 soil reduce ave v_yy
variable thick equal sqrt(12*(c_y2-c_ym^2))
timestep {DT * tau(D, a, m)!r}
thermo_style custom step v_thick
thermo_modify norm no lost ignore
min_style fire
minimize 0 {1e-4 * D / a!r} 20000 100000
""")
    return lmp


def _finish(lmp, log):
    """Close the test's LAMMPS; the specimen's height and the thermo rows of its curve."""
    height = lmp.extract_variable("height", None, 0)
    lmp.close()
    return height, thermo_rows(log_text(log), "v_sigma")


def _slope(x, y):
    return statistics.linear_regression(x, y).slope if len(x) > 2 else None


def _across(lmp, D, a, t, stress, height, axes):
    """The commands that keep a 2D specimen in its plane (``fix enforce2d``) and hold the
    periodic ``axes`` (``""``, ``"x"``, ``"z"``, ``"x z"``) at the lateral ``stress`` (D/a^d,
    compressive > 0) by a Berendsen barostat. LAMMPS's pressure divides by the whole box, of
    which the soil fills ``height`` of L_y: the target is the stress times height / L_y, and so
    is the stiffness the barostat sees (that of the layer, about 30 D/a^d)."""
    d = lmp.extract_setting("dimension")
    head = "fix e2d all enforce2d\n" if d == 2 else ""
    if not axes:
        return head
    lo, hi = lmp.extract_box()[:2]
    fill = height / (hi[1] - lo[1])
    target = stress * D / a ** d * fill
    spec = " ".join(f"{ax} {target!r} {target!r} {0.1 * t!r}" for ax in axes.split())
    return head + (f"fix baro all press/berendsen {spec}{' couple none' if ' ' in axes else ''} "
                   f"modulus {30 * D / a ** d * fill!r} dilate all\n")


def tension_test(restart, log, D=1.0, a=1.0, m=1.0, rate=RATE, strain_max=None):
    """Uniaxial tension along x of the specimen of ``restart`` (2D or 3D, as it was stacked).

    sigma = -pxx L_y / H, H the stacked height (studies/tension.py's); nu = -d eps_y / d eps_x
    with eps_y from ``thick`` over the same chord as E. In 3D the periodic z is held at zero
    stress, and nu_z = -d eps_z / d eps_x is read from the box across z.

    Parameters
    ----------
    restart, log : pathlib.Path
        The specimen (:func:`specimen`) and the LAMMPS log to write.
    D, a, m : float
    rate : float
        Strain rate in 1/tau.
    strain_max : float, optional
        The run's end (default :data:`TENSION_STRAIN_MAX` of the specimen's dimension).

    Returns
    -------
    dict
        ``E`` (chord over 0-1 %), ``E0`` (0-0.2 %), ``sigma_t`` (the peak), all in D/a^d;
        ``nu``; ``nu_z`` (3D; None in 2D); ``strain_peak``; ``broken_at_peak``; ``height``
        (in a).
    """
    t = tau(D, a, m)
    every = max(1, int(round(2e-4 / rate / DT)))
    lmp = _bonded(restart, log, D, a, m)
    d = lmp.extract_setting("dimension")
    strain_max = strain_max or TENSION_STRAIN_MAX[d]
    lmp.commands_string(f"""
fix nve all nve
{_across(lmp, D, a, t, 0.0, lmp.extract_variable("height", None, 0), "z" if d == 3 else "")}
variable strain equal lx/$(lx)-1
variable sigma equal -pxx*ly/v_height
variable lateral equal v_thick/$(v_thick)-1
variable lateral_z equal lz/$(lz)-1
thermo_style custom step v_strain v_sigma c_net[2] v_lateral pxx v_lateral_z
thermo_modify norm no lost ignore
thermo {every}
fix pull all deform 1 x erate {rate / t!r} remap x
run {int(round(strain_max / rate / DT))}
""")
    height, curve = _finish(lmp, log)
    peak = max(curve, key=lambda c: c[2])
    rise, start = ([c for c in curve if c[1] <= min(end, peak[1])] for end in (STRAIN_FIT, STRAIN_E0))
    scale = a ** d / D                     # the results in units of D/a^d
    strain = [c[1] for c in rise]
    return dict(E=_slope(strain, [c[2] * scale for c in rise]),
                E0=_slope([c[1] for c in start], [c[2] * scale for c in start]),
                sigma_t=peak[2] * scale, strain_peak=peak[1], broken_at_peak=peak[3],
                nu=-_slope(strain, [c[4] for c in rise]),
                nu_z=-_slope(strain, [c[6] for c in rise]) if d == 3 else None, height=height / a)


def compression_test(restart, log, D=1.0, a=1.0, m=1.0, confining=0.0, rate=RATE, strain_max=None):
    """Compression along y between platens at ``rate`` (1/tau), lateral stress ``confining``
    (D/a^d, compressive > 0) held on x (and in 3D on z: sigma_2 = sigma_3) by a barostat.

    Returns a dict: ``sigma_1`` (the peak axial stress, D/a^d), ``strain_peak``,
    ``broken_at_peak``, ``lateral_at_peak`` (sigma_xx there, tension > 0: about
    -``confining``), ``confining`` and ``completed`` (the peak was passed).

    The platens (soil within 1.2 a of the specimen's bottom and top) are held in y (fix move,
    the top one moving at rate L0 / tau) and free in x, so they do not restrain the lateral
    expansion. The axial stress is the mean of the y-force on the two platens over the width
    (their ringing cancels, as in studies/shear.py), the strain the change of their distance
    (mean y of each) over L0, its initial value. The barostat's target is held on L0
    (:func:`_across`), so the lateral stress falls short by the axial strain (a few %). The
    run stops past the peak (axial stress below 0.7 of it) or at ``strain_max`` (default
    :data:`COMPRESSION_STRAIN_MAX` of the specimen's dimension).
    """
    t = tau(D, a, m)
    lmp = _bonded(restart, log, D, a, m)
    d = lmp.extract_setting("dimension")
    strain_max = strain_max or COMPRESSION_STRAIN_MAX[d]
    area = "lx" if d == 2 else "(lx*lz)"
    lmp.commands_string(f"""
variable ylo equal $(bound(soil,ymin))
variable yhi equal $(bound(soil,ymax))
region rbot block INF INF INF $(v_ylo+1.2*{a!r}) INF INF units box
region rtop block INF INF $(v_yhi-1.2*{a!r}) INF INF INF units box
group bot region rbot
group top region rtop
group platens union bot top
group inner subtract soil platens
compute ybot bot reduce ave y
compute ytop top reduce ave y
thermo_style custom step c_ybot c_ytop
thermo_modify norm no lost ignore
run 0 post no
variable L0 equal $(c_ytop-c_ybot)
variable v equal {rate / t!r}*v_L0
compute fbot bot reduce sum fy
compute ftop top reduce sum fy
variable sigma equal (c_ftop-c_fbot)/2/{area}*{a ** d / D!r}
variable strain equal 1-(c_ytop-c_ybot)/v_L0
variable lateral equal -pxx*ly/v_L0*{a ** d / D!r}
velocity all set 0 0 0
fix nve inner nve
fix mb bot move linear NULL 0 NULL
fix mt top move linear NULL $(-v_v) NULL
""")
    lmp.commands_string(_across(lmp, D, a, t, confining, lmp.extract_variable("L0", None, 0),
                                "x" if d == 2 else "x z") + f"""
thermo_style custom step v_strain v_sigma c_net[2] v_lateral pxx
thermo_modify norm no lost ignore
thermo {max(1, int(round(1e-3 / rate / DT)))}
""")
    chunk, peak, done, curve = int(round(0.01 / rate / DT)), 0.0, 0, []
    while done < strain_max / rate / DT:
        lmp.command(f"run {chunk}")
        done += chunk
        curve = thermo_rows(log_text(log), "v_sigma")
        peak = max(peak, max(c[2] for c in curve))
        if curve[-1][2] < 0.7 * peak:
            break
    _, curve = _finish(lmp, log)
    top = max(curve, key=lambda c: c[2])
    return dict(sigma_1=top[2], strain_peak=top[1], broken_at_peak=top[3], lateral_at_peak=top[4],
                confining=confining, completed=curve[-1][2] < 0.7 * peak)
