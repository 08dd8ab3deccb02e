"""scripts/setup.sh in a moved checkout: it rebuilds the plugins and repoints the venvs.

A copy of the set-up checkout (with build/ and .venv/) in a new folder still
names the old one everywhere: CMakeCache.txt (its source and build folders),
the venv scripts' shebangs and pyvenv.cfg, the editable install. setup.sh run
there must notice and redo exactly those, then a second run redoes nothing.
The copy is ~1.2 GB of venvs; the test runs once, with the Debian flavour.
"""

import os
import re
import shutil
import subprocess

import pytest

from ljbreak_testlib import HANG
from ljbreak_sweeplib import REPO

pytestmark = pytest.mark.flavor("debian", reason="setup.sh is tested once, with the Debian "
                                                  "flavour (it sets up both builds)")

#: What setup.sh reuses from a set-up checkout (build/ holds other work too).
KEPT_BUILDS = ("debian", "current", "lammps-20210929-src")
FLAVORS = ("debian", "current")


@pytest.fixture
def moved(tmp_path):
    """A copy of the set-up checkout in a new folder, removed afterwards (it is large)."""
    new = tmp_path / "elsewhere" / "ljbreak"
    new.mkdir(parents=True)
    for entry in REPO.iterdir():
        if entry.name not in (".git", "build"):
            subprocess.run(["cp", "-a", str(entry), str(new)], check=True)
    (new / "build").mkdir()
    for name in KEPT_BUILDS:
        subprocess.run(["cp", "-a", str(REPO / "build" / name), str(new / "build")], check=True)
    yield new
    shutil.rmtree(tmp_path / "elsewhere", ignore_errors=True)


def bare_env():
    """The environment without the running flavour's venv, PYTHONPATH and plugin path."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "LAMMPS_PLUGIN_PATH", "LJBREAK_FLAVOR")}
    env["PATH"] = ":".join(p for p in env["PATH"].split(":") if not p.startswith(str(REPO)))
    env["LJBREAK_NO_SYSTEM_INSTALL"] = "1"     # a test leaves /usr/local as it is
    return env


def setup(checkout):
    proc = subprocess.run(["bash", str(checkout / "scripts" / "setup.sh")], capture_output=True,
                          text=True, timeout=HANG, stdin=subprocess.DEVNULL, env=bare_env())
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    return proc.stdout


def cache_dirs(build):
    text = (build / "CMakeCache.txt").read_text()
    return [re.search(rf"^{key}:INTERNAL=(.*)$", text, re.M).group(1)
            for key in ("CMAKE_HOME_DIRECTORY", "CMAKE_CACHEFILE_DIR")]


def test_setup_in_a_moved_checkout_rebuilds_what_moved(moved):
    plugins = {f: moved / "build" / f / "ljbreakplugin.so" for f in FLAVORS}
    copied = {f: p.stat().st_mtime_ns for f, p in plugins.items()}
    out = setup(moved)
    for flavor in FLAVORS:
        for step in ("venv", "build"):       # each says what it redid and why
            said = rf"^\[setup\] {step} {flavor}: the checkout moved.*{re.escape(str(REPO))}"
            assert re.search(said, out, re.M), out
        build = moved / "build" / flavor
        assert cache_dirs(build) == [str(moved), str(build)]
        assert plugins[flavor].stat().st_mtime_ns != copied[flavor], f"{flavor} plugin not rebuilt"

        venv = moved / ".venv" / flavor
        assert str(REPO) not in (venv / "pyvenv.cfg").read_text()
        # the venv's python, a console script (shebang) and the editable install
        probe = subprocess.run(
            [str(venv / "bin" / "python"), "-c",
             "import sys, ljbreak; print(sys.prefix); print(ljbreak.__file__)"],
            capture_output=True, text=True, env=bare_env(), timeout=HANG)
        assert probe.returncode == 0, probe.stderr
        assert probe.stdout.split() == [str(venv), str(moved / "python" / "ljbreak" / "__init__.py")]
        for script in ("pip", "ljbreak"):
            p = subprocess.run([str(venv / "bin" / script), "--help"], capture_output=True,
                               text=True, env=bare_env(), timeout=HANG)
            assert p.returncode == 0, f"{script}: {p.stderr[-1000:]}"

        # the rebuilt plugin loads into that build's LAMMPS, from the new folder
        load = subprocess.run(
            [str(moved / "scripts" / "with-lammps"), flavor, "python", "-c",
             "import ljbreak; from lammps import lammps\n"
             "lmp = lammps(cmdargs=['-log', 'none', '-screen', 'none', '-nocite'])\n"
             "ljbreak.load(lmp)\n"
             "print(ljbreak.plugin_path(lmp.version()), lmp.has_style('pair', 'lj/break'))"],
            capture_output=True, text=True, env=bare_env(), timeout=HANG)
        assert load.returncode == 0, load.stderr[-2000:]
        assert load.stdout.split()[-2:] == [str(plugins[flavor]), "True"], load.stdout

    # idempotent again: a second run in the new place redoes nothing
    rebuilt = {f: p.stat().st_mtime_ns for f, p in plugins.items()}
    again = setup(moved)
    assert "the checkout moved" not in again, again
    assert {f: p.stat().st_mtime_ns for f, p in plugins.items()} == rebuilt
