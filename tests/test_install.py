"""The install: a plain ``lmp -in soil_layer.in`` in a shell with no project variables.

Debian's LAMMPS: ``scripts/setup.sh`` (as root) ran ``cmake --install build/debian
--prefix /usr/local``; without root, a prefix and ``PYTHONPATH``. The PyPI wheel:
``pip install <checkout>`` into a fresh virtual environment (docs/install.md's two lines,
literally: the package pulls the wheel and MPICH) builds the plugin and installs it inside
the package, where the wheel's ``lmp`` finds it
through the ``lammps.plugins`` entry point. Each runs the TINY soil-layer problem in an
environment that holds only ``PATH=/usr/bin:/bin`` and ``HOME``.
"""

import re
import subprocess
import sys

import pytest

from ljbreak.logio import log_text, parse_log
from ljbreak.record import read_record
from ljbreak_testlib import FLAVOR, HANG
from ljbreak_sweeplib import DECK, REPO, TINY

TINY_ARGS = [w for k, v in {**TINY, "preset": "weak"}.items() for w in ("-var", k, v)]
INSTALLED = "/usr/local/lib/python3.11/dist-packages/ljbreak"


def bare_env(home, **extra):
    return {"PATH": "/usr/bin:/bin", "HOME": str(home), **extra}


def run(cmd, home, cwd, **extra):
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=bare_env(home, **extra),
                          capture_output=True, text=True, timeout=HANG, stdin=subprocess.DEVNULL)


def _finished(proc, outdir):
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    rec = read_record(outdir)
    assert rec.completed and rec.result is not None, rec.events
    assert isinstance(rec.result["intact"], int) and isinstance(rec.result["broken"], int), rec.result
    assert parse_log(log_text(outdir / "log.lammps")).plugin_version, "no lj/break version line"


def assert_deck_shipped(data):
    """The installed deck: the entry file and every include file beside it and the resume rule, as in inputs/."""
    files = sorted([*DECK.parent.glob("*.in"), *DECK.parent.glob("*.sh")])
    assert DECK in files and len(files) > 1
    for f in files:
        assert (data / f.name).read_text() == f.read_text(), f.name


debian_only = pytest.mark.flavor("debian", reason="the install for Debian's LAMMPS")


@debian_only
@pytest.mark.parametrize("how", ["from-inputs", "by-path", "mpirun"])
def test_plain_lmp_runs_the_deck_after_setup(tmp_path, how):
    import os
    if not os.path.isfile(f"{INSTALLED}/plugin/ljbreakplugin.so"):
        pytest.skip(f"no system install in {INSTALLED} (setup.sh installs it as root only)")
    out = tmp_path / "out"
    args = [*TINY_ARGS, "-var", "outdir", out, "-var", "cache", tmp_path / "cache", "-log", "none"]
    if how == "from-inputs":
        proc = run(["lmp", "-in", DECK.name, *args], tmp_path, DECK.parent)
    elif how == "by-path":
        proc = run(["lmp", "-in", DECK, *args], tmp_path, tmp_path)
    else:
        proc = run(["mpirun", "--allow-run-as-root", "-np", "2", "lmp", "-in", DECK, *args],
                   tmp_path, tmp_path)
    _finished(proc, out)


@debian_only
def test_prefix_install_without_root(tmp_path):
    """cmake --install into a folder of one's own, and one variable: PYTHONPATH."""
    prefix = tmp_path / "prefix"
    p = subprocess.run(["cmake", "--install", REPO / "build" / "debian", "--prefix", prefix],
                       capture_output=True, text=True, timeout=HANG)
    assert p.returncode == 0, p.stderr
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "dist-packages"
    for part in ("ljbreak/__init__.py", "ljbreak/plugin/ljbreakplugin.so", "ljbreak/data/soil_layer.in",
                 "ljbreak/_build_info.py"):
        assert (site / part).is_file(), part
    assert_deck_shipped(site / "ljbreak" / "data")
    out = tmp_path / "out"
    proc = run(["lmp", "-in", site / "ljbreak" / "data" / "soil_layer.in", *TINY_ARGS,
                "-var", "outdir", out, "-var", "cache", tmp_path / "cache", "-log", "none"],
               tmp_path, tmp_path, PYTHONPATH=str(site))
    _finished(proc, out)


def documented_pip_route():
    """The commands of docs/install.md's "Installing with pip", as a newcomer types them."""
    doc = (REPO / "docs" / "install.md").read_text()
    section = doc[doc.index("### Installing with pip"):]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    return [line.split("#")[0].split() for line in block.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    """A new venv with ``pip install <checkout>`` and nothing else: the documented commands,
    literally (docs/install.md), which must bring the LAMMPS wheel and its MPICH too."""
    venv = tmp_path_factory.mktemp("pip") / "venv"
    commands = documented_pip_route()
    assert commands == [["python3", "-m", "venv", "~/ljbreak-venv"],
                        ["~/ljbreak-venv/bin/pip", "install", "/path/to/ljbreak"]], commands
    for words in commands:
        cmd = [w.replace("~/ljbreak-venv", str(venv)).replace("/path/to/ljbreak", str(REPO)) for w in words]
        if cmd[0] == "python3":
            cmd[0] = "/usr/bin/python3"
        else:
            cmd[1:2] = ["-q", "--disable-pip-version-check", cmd[1]]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=HANG)
        assert p.returncode == 0, (p.stdout + p.stderr)[-4000:]
    wheel = subprocess.run([sys.executable, "-c", "import importlib.metadata as m; "
                            "print(m.version('lammps'), m.version('mpich'))"],
                           capture_output=True, text=True).stdout.split()
    got = subprocess.run([venv / "bin" / "python", "-c", "import importlib.metadata as m; "
                          "print(m.version('lammps'), m.version('mpich'))"],
                         capture_output=True, text=True).stdout.split()
    assert got == wheel, (got, wheel)          # the wheel the setup's venv runs, and its MPICH
    return venv


current_only = pytest.mark.flavor("current", reason="pip install builds against the wheel")


@current_only
def test_pip_install_gives_the_wheels_lmp_the_style(wheel_venv, tmp_path):
    site = next((wheel_venv / "lib").glob("python3*/site-packages"))
    deck = site / "ljbreak" / "data" / "soil_layer.in"
    assert_deck_shipped(deck.parent)                     # the deck ships with the package
    out = tmp_path / "out"
    proc = run([wheel_venv / "bin" / "lmp", "-in", deck, *TINY_ARGS, "-var", "outdir", out,
                "-var", "cache", tmp_path / "cache", "-log", "none"], tmp_path, tmp_path)
    _finished(proc, out)
    assert f"Loaded 1 plugins from {site / 'ljbreak' / 'plugin'}" in proc.stdout


@current_only
def test_pip_installed_package_needs_no_checkout(wheel_venv, tmp_path):
    python = wheel_venv / "bin" / "python"
    code = ("import ljbreak, ljbreak.scenario as s; from lammps import lammps; "
            "lmp = ljbreak.load(lammps(cmdargs=['-log', 'none', '-screen', 'none'])); "
            "print(lmp.has_style('pair', 'lj/break'), s.DECK, ljbreak.__file__)")
    # the wheel's Python module finds MPICH's libmpi.so.12 only on LD_LIBRARY_PATH (its lmp
    # launcher sets it): import ljbreak loads it as the launcher finds it; nothing is set here
    p = run([python, "-c", code], tmp_path, tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    ok, deck, where = p.stdout.split()
    assert ok == "True" and str(REPO) not in deck + where
    p = run([wheel_venv / "bin" / "ljbreak", "--version"], tmp_path, tmp_path)
    from ljbreak import __version__
    assert re.fullmatch(rf"ljbreak {re.escape(__version__)} \(git [0-9a-f]{{12}}(-dirty)?\)\n",
                        p.stdout), p.stdout + p.stderr
    p = run([wheel_venv / "bin" / "ljbreak", "variables"], tmp_path, tmp_path)
    assert p.returncode == 0 and "preset" in p.stdout, p.stderr


@current_only
def test_the_ljbreak_command_of_a_pip_install_runs_a_sweep(wheel_venv, tmp_path):
    """The installed ``ljbreak`` command, nothing set by hand (no LD_LIBRARY_PATH): a sweep."""
    out = tmp_path / "sweep"
    p = run([wheel_venv / "bin" / "ljbreak", "sweep", out, "--set", "preset=weak",
             *(w for k, v in TINY.items() for w in ("--set", f"{k}={v}")), "--no-report",
             "--no-progress"], tmp_path, tmp_path)
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    (summary,) = out.glob("runs/*/summary.json")
    assert '"status": "ok"' in summary.read_text()


@current_only
def test_a_missing_plugin_says_what_fixes_it(wheel_venv, tmp_path):
    python = wheel_venv / "bin" / "python"
    code = ("import ljbreak.loader as l; l.INSTALLED_PLUGIN_DIR = l.INSTALLED_PLUGIN_DIR / 'gone'\n"
            "try:\n    l.plugin_path(20250722)\nexcept FileNotFoundError as e:\n    print(e)")
    p = run([python, "-c", code], tmp_path, tmp_path)
    assert "no ljbreakplugin.so built for LAMMPS 20250722" in p.stdout, p.stdout + p.stderr
    assert "Fix: pip install" in p.stdout


def test_the_version_has_one_place():
    from ljbreak import __version__
    from ljbreak._version import full_version
    text = (REPO / "CMakeLists.txt").read_text()
    assert "project(ljbreak VERSION ${ljbreak_version}" in text and "_version.py" in text
    assert 'dynamic = ["version"]' in (REPO / "pyproject.toml").read_text()
    assert full_version().startswith(__version__ + " (git ")
    info = (REPO / "build" / FLAVOR / "ljbreakplugin.so")
    if info.is_file():
        assert f"lj/break v{__version__} (git ".encode() in info.read_bytes()
