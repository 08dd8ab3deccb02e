"""The newcomer's hour: what README.md and docs/*.md tell a newcomer is there and works.

A repeatable walkthrough of what does not depend on the machine's speed: every link and every
repository path of the documentation resolves inside the repository (none leaves it), every
``#anchor`` names a heading, every "FILE, Section" pointer of an error message names a
section that exists; the pip route's pins and its missing-MPICH message; ``scripts/main.sh``'s
folder (size, build, the sweep's deck identity) and its settings; the plain shell's
``python3 -m ljbreak``, ``/usr/local/bin/ljbreak`` and ``bench/gpu_device.sh``; what
``plugin list`` and ``-sf gpu`` print, as the docs quote them.
"""

import hashlib
import os
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

from ljbreak_sweeplib import ljbreak
from ljbreak_testlib import HANG

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
WITH_LAMMPS = REPO / "scripts" / "with-lammps"
SYSTEM_PYTHON = Path("/usr/bin/python3")


def tracked():
    out = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True).stdout.split()
    return [REPO / p for p in out if (REPO / p).is_file()]


def bare_env(**extra):
    """A plain shell's environment: no venv, no project variable."""
    return {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root"), **extra}


def run(cmd, env=None, cwd=REPO, timeout=HANG):
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def has_module(python, name):
    return run([python, "-s", "-c", f"import {name}"], env=bare_env()).returncode == 0


# -- links, paths, anchors, pointers ---------------------------------------------------------

def slug(heading):
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def headings(md):
    return [re.sub(r"^#+\s*", "", line).strip() for line in md.read_text().splitlines()
            if re.match(r"#{1,6} ", line) and not line.startswith("#!")]


def outside_code(text):
    """The Markdown text without its fenced code blocks (whose lines are commands, not links)."""
    return re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


@pytest.mark.python_only
@pytest.mark.parametrize("md", DOCS, ids=lambda p: p.name)
def test_every_relative_link_and_anchor_resolves_inside_the_repo(md):
    bad = []
    for target in LINK.findall(outside_code(md.read_text())):
        if re.match(r"[a-z]+:", target):
            continue                                        # a web address
        path, _, anchor = target.partition("#")
        dest = (md.parent / path).resolve() if path else md
        if REPO.resolve() not in dest.parents and dest != REPO.resolve():
            bad.append(f"{target}: outside the repository")
        elif not dest.exists():
            bad.append(f"{target}: no such file")
        elif anchor and anchor not in {slug(h) for h in headings(dest)}:
            bad.append(f"{target}: no heading #{anchor} in {dest.relative_to(REPO)}")
    assert not bad, f"{md.name}: {bad}"


PLACEHOLDER = re.compile(r"[<>{}$…]|\.\.\.|\b(PREC|FLAVOR|NAME|ID|OUT|DIR|RUN|N|SIZE|HASH)\b")
GENERATED = ("build/", "output/", ".venv/")


def repo_paths(text, tops):
    """Paths into the repository that ``text`` names: in backticks, and bare in the prose."""
    words = [w for m in re.finditer(r"`([^`\n]+)`", text) for w in m.group(1).split()]
    words += re.findall(rf"(?<![\w/.`-])(?:{'|'.join(map(re.escape, tops))})/[\w./*-]+", text)
    for word in words:
        word = word.lstrip("('\"[").rstrip(".,;:)'\"]").split("::")[0]
        if word.split("/")[0] in tops and "/" in word:
            yield word


@pytest.mark.python_only
@pytest.mark.parametrize("md", DOCS, ids=lambda p: p.name)
def test_every_repository_path_the_docs_name_exists(md):
    tops = sorted({p.relative_to(REPO).parts[0] for p in tracked() if len(p.relative_to(REPO).parts) > 1})
    missing = []
    for word in repo_paths(md.read_text(), tops):
        if PLACEHOLDER.search(word) or word.startswith(GENERATED):
            continue
        found = list(REPO.glob(word.rstrip("/"))) if "*" in word else (REPO / word).exists()
        if not found:
            missing.append(word)
    assert not missing, f"{md.name} names paths the repository does not have: {missing}"


@pytest.mark.python_only
def test_no_reference_leaves_the_repository():
    """The paper and the machine notes were files of a folder beside the checkout (``..`` then ``shared``), which a clone does not have."""
    outside = "../" + "shared"
    hits = []
    for path in tracked():
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        hits += [f"{path.relative_to(REPO)}:{n}" for n, line in enumerate(text.splitlines(), 1)
                 if outside in line]
    assert not hits, hits


POINTER = re.compile(r"\b(README|docs/\w+\.md), \\?\"?([A-Z][\w' .:-]*?[\w])\\?\"?\)")


def pointers():
    """(file, line, document, section) of each "DOC, Section" pointer in the messages."""
    files = [*sorted((REPO / "inputs").glob("*.in")), *sorted((REPO / "python" / "ljbreak").glob("*.py")),
             *sorted((REPO / "plugin").glob("*.cpp")), REPO / "scripts" / "main.sh",
             REPO / "scripts" / "setup.sh"]
    for f in files:
        for n, line in enumerate(f.read_text().splitlines(), 1):
            for doc, section in POINTER.findall(line):
                yield f.relative_to(REPO), n, doc, section


@pytest.mark.python_only
def test_every_pointer_in_a_message_names_a_section_that_exists():
    """The deck's "no plugin" error ended "README, Installing", a section README did not have."""
    found = list(pointers())
    assert any(f.name == "soil_layer.in" for f, *_ in found), "the deck's pointer is not seen"
    bad = []
    for f, n, doc, section in found:
        md = REPO / ("README.md" if doc == "README" else doc)
        names = [re.sub(r"[`*]", "", h).lower() for h in headings(md)] if md.is_file() else []
        if not any(h.startswith(section.lower()) for h in names):
            bad.append(f"{f}:{n}: {doc}, {section}")
    assert not bad, bad


# -- the pip route ---------------------------------------------------------------------------

def pyproject():
    return tomllib.loads((REPO / "pyproject.toml").read_text())


def pins(requirements):
    return {r.split("==")[0]: r for r in requirements if "==" in r}


@pytest.mark.python_only
def test_the_pip_install_pulls_the_wheel_it_is_built_for_and_its_mpi():
    """``pip install <checkout>`` alone must give a venv whose lmp, Python and sweep start: the
    wheel's liblammps.so needs MPICH's libmpi.so.12, which the lammps wheel does not pull in."""
    from ljbreak import loader
    from ljbreak.__main__ import REQUIRED
    data = pyproject()
    deps = data["project"]["dependencies"]
    built = pins(data["build-system"]["requires"])
    assert pins(deps)["lammps"] == built["lammps"] and pins(deps)["mpich"] == built["mpich"]
    assert loader.MPICH_REQUIREMENT == built["mpich"]
    setup = (REPO / "scripts" / "setup.sh").read_text()
    assert f"make_venv current -- {built['lammps']} {built['mpich']} " in setup
    rest = [d for d in deps if d.split("==")[0] not in ("lammps", "mpich")]
    assert sorted(REQUIRED.values()) == sorted(rest)     # what __main__ checks is what pip installs
    doc = (REPO / "docs" / "install.md").read_text()
    assert "~/ljbreak-venv/bin/pip install /path/to/ljbreak\n" in doc


def fake_wheel_without_mpich(tmp_path):
    """A ``lammps`` package holding the PyPI wheel's real liblammps.so, and no ``mpich``."""
    import lammps
    real = Path(lammps.__file__).parent / "liblammps.so"
    if not real.is_file():
        pytest.skip("needs the PyPI wheel's liblammps.so")
    fake = tmp_path / "site" / "lammps"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text(
        f"import ctypes\ndef lammps(*a, **k):\n    ctypes.CDLL({str(real)!r}, mode=ctypes.RTLD_GLOBAL)\n")
    (fake / "liblammps.so").symlink_to(real)
    return fake.parent


@pytest.mark.flavor("current", reason="the PyPI wheel's liblammps.so")
def test_a_wheel_without_mpich_says_what_to_install(tmp_path):
    """The pip route with ``pip install lammps`` alone: LAMMPS cannot start (libmpi.so.12); the
    package says so with the command, and ``ljbreak sweep`` stops before writing anything."""
    python = REPO / ".venv" / "debian" / "bin" / "python"          # the command's modules, no mpich
    if not python.is_file() or has_module(python, "mpich"):
        pytest.skip("needs .venv/debian (scripts/setup.sh), without the mpich package")
    site = fake_wheel_without_mpich(tmp_path)
    env = bare_env(PYTHONPATH=f"{site}:{REPO / 'python'}")
    p = run([python, "-c", "import ljbreak; from lammps import lammps; lammps()"], env=env, cwd=tmp_path)
    assert p.returncode != 0 and "libmpi.so.12: cannot open shared object file" in p.stderr, p.stderr
    assert "needs MPICH's libmpi.so.12" in p.stderr and "Fix: pip install mpich==5.0.2" in p.stderr
    out = tmp_path / "sweep"
    p = run([python, "-m", "ljbreak", "sweep", out, "--set", "size=small"], env=env, cwd=tmp_path)
    assert p.returncode == 2, p.stdout + p.stderr
    assert re.search(r"^ljbreak: error: the PyPI lammps wheel \(\S+liblammps.so\) needs MPICH's "
                     r"libmpi.so.12, .* Fix: pip install mpich==5.0.2", p.stderr, re.M), p.stderr
    assert not out.exists()
    p = run([python, "-m", "ljbreak", "--version"], env=env, cwd=tmp_path)  # no LAMMPS needed: runs
    assert p.returncode == 0 and p.stdout.startswith("ljbreak "), p.stderr


# -- scripts/main.sh -------------------------------------------------------------------------

def main_sh(repo=REPO, args=(), **env):
    """``scripts/main.sh`` in a dry run (or, with LJBREAK_MAIN_DRY_RUN=0, without the setup)."""
    text = (repo / "scripts" / "main.sh").read_text()
    # a main.sh without these would run scripts/setup.sh and the whole sweep: never from a test
    assert "LJBREAK_MAIN_DRY_RUN" in text and "LJBREAK_MAIN_SETUP" in text, "main.sh has no dry run"
    e = {**os.environ, "LJBREAK_MAIN_DRY_RUN": "1", **env}
    for k in ("VIRTUAL_ENV", "PYTHONPATH", "LAMMPS_PLUGIN_PATH"):
        e.pop(k, None)
    return run(["bash", repo / "scripts" / "main.sh", *args], env=e, cwd=repo)


def main_folder(proc):
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return Path(re.search(r"^\[main\] .* -> (\S+)$", proc.stdout, re.M).group(1))


@pytest.mark.python_only
def test_main_names_its_folder_by_size_build_and_the_sweeps_deck_hash():
    """``LJBREAK_MAIN_SIZE=small`` after a default run was refused: the folder left out the size."""
    from ljbreak.sweep import deck_hash
    digest = deck_hash(REPO / "inputs" / "soil_layer.in")[:8]
    default = main_folder(main_sh())
    small = main_folder(main_sh(LJBREAK_MAIN_SIZE="small"))
    debian = main_folder(main_sh(LJBREAK_MAIN_FLAVOR="debian", LJBREAK_MAIN_SIZE="small"))
    assert default.name == f"soil-layer-presets-current-default-{digest}"
    assert small.name == f"soil-layer-presets-current-small-{digest}"
    assert debian.name == f"soil-layer-presets-debian-small-{digest}"
    assert "--size small" in main_sh(LJBREAK_MAIN_SIZE="small").stdout


@pytest.mark.python_only
def test_main_gets_a_new_folder_when_an_include_changes(tmp_path):
    """main.sh hashed soil_layer.in alone, the sweep the includes too: after an edit of
    inputs/stage2.in the sweep refused main.sh's own folder."""
    copy = tmp_path / "repo"
    for part in ("scripts", "inputs", "python"):
        shutil.copytree(REPO / part, copy / part, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / ".venv").symlink_to((REPO / ".venv").resolve())
    before = main_folder(main_sh(copy))
    entry = hashlib.sha256((copy / "inputs" / "soil_layer.in").read_bytes()).hexdigest()
    with open(copy / "inputs" / "stage2.in", "a") as f:
        f.write("# an edit\n")
    after = main_folder(main_sh(copy))
    assert entry == hashlib.sha256((copy / "inputs" / "soil_layer.in").read_bytes()).hexdigest()
    assert before != after
    from ljbreak.sweep import deck_hash
    assert after.name.endswith("-" + deck_hash(copy / "inputs" / "soil_layer.in")[:8])


@pytest.mark.python_only
def test_deck_hash_is_the_sweeps_identity_of_the_deck(tmp_path):
    """``ljbreak deck-hash`` (what main.sh names its folder by) prints sweep.json's
    deck_sha256: the SHA-256 of the deck and its includes, which an edited include changes."""
    deck = tmp_path / "deck.in"
    deck.write_text("include part.in\n")
    (tmp_path / "part.in").write_text("variable x equal 1\n")
    whole = ljbreak("deck-hash", "--deck", deck)
    short = ljbreak("deck-hash", "--deck", deck, "--short")
    assert whole.returncode == 0 and short.returncode == 0, whole.stderr + short.stderr
    expected = hashlib.sha256(deck.read_bytes() + (tmp_path / "part.in").read_bytes()).hexdigest()
    assert whole.stdout.strip() == expected and short.stdout.strip() == expected[:8]
    (tmp_path / "part.in").write_text("variable x equal 2\n")
    assert ljbreak("deck-hash", "--deck", deck).stdout.strip() != expected
    gone = ljbreak("deck-hash", "--deck", tmp_path / "none.in")
    assert gone.returncode == 2 and "no such file" in gone.stderr and "Traceback" not in gone.stderr


@pytest.mark.python_only
def test_main_refused_prints_no_old_report(tmp_path):
    """A refused sweep (exit status 2) printed the folder's old report as if this run made it."""
    folder = tmp_path / "not-a-sweep"
    folder.mkdir()
    (folder / "report.html").write_text("an old report\n")
    p = main_sh(args=[folder], LJBREAK_MAIN_DRY_RUN="0", LJBREAK_MAIN_SETUP="0", LJBREAK_MAIN_SIZE="small")
    assert p.returncode == 2, p.stdout + p.stderr
    assert "not a sweep folder" in p.stderr
    assert "report.html" not in p.stdout and "no report from this run" in p.stdout


@pytest.mark.python_only
def test_mains_settings_are_documented_in_the_readme():
    names = set(re.findall(r"LJBREAK_MAIN_\w+", (REPO / "scripts" / "main.sh").read_text()))
    readme = (REPO / "README.md").read_text()
    table = readme[readme.index("### The main job's settings"):readme.index("## Installing")]
    assert len(names) >= 5 and all(f"`{n}`" in table for n in names), sorted(names)


# -- the plain shell -------------------------------------------------------------------------

@pytest.mark.python_only
def test_a_plain_python_names_the_modules_it_lacks():
    """``python3 -m ljbreak`` with Debian's Python stopped on a raw ModuleNotFoundError: tqdm."""
    if not SYSTEM_PYTHON.is_file() or has_module(SYSTEM_PYTHON, "tqdm"):
        pytest.skip("needs a system python3 without tqdm")
    p = run([SYSTEM_PYTHON, "-s", "-m", "ljbreak", "--help"], env=bare_env(PYTHONPATH=str(REPO / "python")))
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    line = p.stderr.strip()
    assert line.startswith(f"ljbreak: error: this Python ({SYSTEM_PYTHON}) lacks the ljbreak "
                           f"command's modules ") and "tqdm" in line, line
    assert f"{WITH_LAMMPS} current ljbreak ..." in line and "VENV/bin/pip install" in line
    assert '(README, "The ljbreak command in any shell")' in line


@pytest.mark.python_only
def test_the_missing_modules_message_for_an_installed_package(monkeypatch):
    from ljbreak import __main__ as m
    monkeypatch.setattr(m.loader, "CHECKOUT", None)
    text = m.modules_problem(["tqdm", "yaml"])
    assert "modules tqdm, yaml (PyYAML);" in text and "VENV/bin/pip install tqdm PyYAML" in text
    assert "with-lammps" not in text
    assert m.modules_problem([]) is None


def setup_wrapper(tmp_path):
    """/usr/local/bin/ljbreak as scripts/setup.sh writes it (its printf line, run here)."""
    text = (REPO / "scripts" / "setup.sh").read_text()
    m = re.search(r"^ *(printf '#!/bin/sh\\n.*?\\\n.*?)> /usr/local/bin/ljbreak\.new$", text, re.M | re.S)
    assert m, "setup.sh writes no /usr/local/bin/ljbreak"
    dest = tmp_path / "ljbreak"
    p = run(["bash", "-c", f'repo={REPO}; {m.group(1)} > {dest}'], env=bare_env())
    assert p.returncode == 0, p.stderr
    dest.chmod(0o755)
    # the mark by which a later setup knows the file as its own (and replaces it)
    assert re.search(r"^# written by .*/scripts/setup\.sh$", dest.read_text(), re.M)
    return dest


@pytest.mark.python_only
def test_setup_installs_a_command_that_runs_in_a_plain_shell(tmp_path):
    wrapper = setup_wrapper(tmp_path)
    from ljbreak import __version__
    for flavor in (None, "debian"):
        env = bare_env(**({"LJBREAK_FLAVOR": flavor} if flavor else {}))
        p = run([wrapper, "--version"], env=env, cwd=tmp_path)
        assert p.returncode == 0 and p.stdout.startswith(f"ljbreak {__version__} (git "), p.stderr
    p = run([wrapper, "variables"], env=bare_env(), cwd=tmp_path)
    assert p.returncode == 0 and "preset" in p.stdout, p.stderr


@pytest.mark.python_only
def test_the_documented_with_lammps_command_runs():
    p = run([WITH_LAMMPS, "current", "ljbreak", "--help"], env=bare_env())
    assert p.returncode == 0 and "usage: ljbreak" in p.stdout, p.stderr


@pytest.mark.python_only
def test_gpu_device_run_names_numpy_first(tmp_path):
    """``bench/gpu_device.sh run quick`` in a plain shell died with ModuleNotFoundError: numpy."""
    if has_module("python3", "numpy"):
        pytest.skip("the plain shell's python3 has numpy")
    p = run(["bash", REPO / "bench" / "gpu_device.sh", "run", "quick"],
            env=bare_env(LJBREAK_GPU_PACK=str(tmp_path / "no-pack"), OUT=str(tmp_path)))
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    assert p.stderr.startswith("[gpu_device] bench/gpu_bench.py needs numpy, which /usr/bin/python3 lacks")
    assert "apt-get install python3-numpy" in p.stderr
    assert "LJBREAK_GPU_PYTHON=.venv/gpu/bin/python bash bench/gpu_device.sh run quick" in p.stderr


# -- what LAMMPS prints, as the docs quote it --------------------------------------------------

def lmp_output(flavor, tmp_path, text, *switches):
    deck = tmp_path / f"in.{flavor}"
    deck.write_text(text)
    p = run([WITH_LAMMPS, flavor, "lmp", *switches, "-in", deck, "-log", "none"], env=bare_env(),
            cwd=tmp_path)
    return p.stdout + p.stderr


@pytest.mark.flavor("current", reason="the plugin command exists on the current build only")
def test_plugin_list_prints_what_install_md_quotes(tmp_path):
    doc = (REPO / "docs" / "install.md").read_text()
    quoted = re.search(r"```\n(Currently loaded plugins:.*?)\n```", doc, re.S).group(1).splitlines()
    out = lmp_output("current", tmp_path, "plugin list\n")
    lines = [line.rstrip() for line in out.splitlines()]
    start = lines.index(quoted[0])
    assert lines[start:start + len(quoted)] == quoted, out
    assert "v0." not in "\n".join(quoted)                  # no version there: the docs say so


@pytest.mark.flavor("current", reason="runs both builds' lmp once; not once per build")
def test_the_gpu_switch_errors_are_as_gpu_md_quotes(tmp_path):
    table = (REPO / "docs" / "gpu.md").read_text()
    rows = {(sw, where): msg for sw, where, msg in re.findall(
        r"^\| `(-sf gpu[^`]*)`(?: alone)? on (debian or current|debian|current)(?: \(no GPU package\))? "
        r"\| LAMMPS: `([^`]+)` \|$", table, re.M)}
    assert len(rows) == 3, rows
    for (switches, where), message in rows.items():
        for flavor in re.findall(r"debian|current", where):
            out = lmp_output(flavor, tmp_path, "units lj\n", *switches.split())
            errors = [line for line in out.splitlines() if line.startswith("ERROR")]
            assert errors and errors[0].startswith(f"ERROR: {message} ("), (flavor, switches, out[-800:])
