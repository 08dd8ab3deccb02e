"""The plugin's errors take LAMMPS's error path, so that a Python caller survives them.

A refusal of ``ljbreak/deck`` (a value that is not a number, an unknown ``-var``, a folder
that cannot be written) and an error of the pair style are LAMMPS errors (``error->all``):
with a LAMMPS built with exceptions (the 2025 wheel) ``lmp.command`` raises them in Python
with the message, and the interpreter and the instance live on; Debian's 2021 library has
no exceptions, where LAMMPS's error path ends the process with exit status 1 and the
``ERROR`` line (never an abort or a signal). Each case runs in its own Python process.
"""

import json
import subprocess
import sys
import textwrap

import pytest

from ljbreak.logio import error_lines, log_text

#: Runs ``commands`` one by one in a LAMMPS instance with the plugin loaded (its log in
#: log.lammps, no screen). Prints two JSON lines: first whether this LAMMPS has exceptions,
#: then the text of the exception each command raised (None: none) and whether the instance
#: still takes a command.
SCRIPT = textwrap.dedent("""
    import json, sys
    from lammps import lammps
    import ljbreak

    lmp = lammps(cmdargs=["-log", "log.lammps", "-screen", "none", "-nocite"])
    ljbreak.load(lmp)
    print(json.dumps(lmp.has_exceptions), flush=True)
    raised = []
    for command in json.loads(sys.argv[1]):
        try:
            lmp.command(command)
            raised.append(None)
        except Exception as err:
            raised.append(str(err))
    lmp.command("variable alive equal 6*7")
    print(json.dumps({"raised": raised, "alive": lmp.extract_variable("alive")}))
""")


def run_commands(commands, cwd):
    """Run ``commands`` through :data:`SCRIPT`; return the process."""
    return subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(commands)], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def assert_refused(tmp_path, commands, message):
    """The last of ``commands`` fails with ``message``: an exception in Python where LAMMPS
    has exceptions (the instance then takes the next command), else exit status 1."""
    p = run_commands(commands, tmp_path)
    lines = p.stdout.splitlines()
    assert lines, p.stderr[-2000:]
    if json.loads(lines[0]):
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
        result = json.loads(lines[-1])
        assert result["raised"][:-1] == [None] * (len(commands) - 1), result
        assert result["raised"][-1] is not None, f"{commands[-1]!r} raised nothing"
        assert result["raised"][-1].startswith(f"ERROR: {message}"), result["raised"][-1]
        assert result["alive"] == 42.0
    else:
        # without exceptions LAMMPS logs the error and exits 1 (error->all), never aborts
        assert p.returncode == 1, p.stdout[-2000:] + p.stderr[-2000:]
        errors = error_lines(log_text(tmp_path / "log.lammps"))
        assert len(errors) == 1 and errors[0].startswith(f"ERROR: {message}"), errors


def test_a_number_refused_in_python(tmp_path):
    """``ljbreak/deck number``: text that is not a number is refused with the deck's label,
    the variable and its value."""
    assert_refused(tmp_path, ["variable D index 1,5", "ljbreak/deck mine.in number D"],
                   "mine.in: D = 1,5: not a number")


def test_an_unknown_variable_refused_in_python(tmp_path):
    """``ljbreak/deck known``: a variable the deck does not know, with the closest name."""
    assert_refused(tmp_path, ["variable extra index none", "variable gapp index 40",
                              "ljbreak/deck mine.in known extra gap"],
                   "mine.in: gapp = 40: not a variable of this deck (did you mean gap?)")


def test_an_unwritable_folder_refused_in_python(tmp_path):
    """``ljbreak/deck writable``: a path through a file is not a folder."""
    (tmp_path / "file").write_text("")
    assert_refused(tmp_path, [f"variable outdir index {tmp_path}/file/out",
                              "ljbreak/deck mine.in writable outdir"],
                   f"mine.in: outdir = {tmp_path}/file/out: {tmp_path}/file exists and is "
                   "not a folder")


def test_a_pair_style_error_in_python(tmp_path):
    """The pair style's own errors take the same path, prefixed with the style."""
    assert_refused(tmp_path, ["pair_style lj/break maxbond 0"],
                   "Pair style lj/break: maxbond 0 must be an integer >= 1")


@pytest.mark.parametrize("commands", [
    pytest.param(["variable D index 2", "ljbreak/deck mine.in number within 1 10 D"],
                 id="number"),
    pytest.param(["variable n index 7", "ljbreak/deck mine.in integer 1 9 n"], id="integer"),
])
def test_accepted_values_raise_nothing(tmp_path, commands):
    """The control: values the checks accept pass without an exception."""
    p = run_commands(commands, tmp_path)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    result = json.loads(p.stdout.splitlines()[-1])
    assert result["raised"] == [None] * len(commands) and result["alive"] == 42.0, result
