"""What the benchmark tests share: running a bench script and judging its check file
(bench/benchlib.py's ``report_check``)."""

import json
import math
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BENCH = REPO / "bench"
HANG = 1800          # seconds: a guard against a hang, not a speed requirement


def run(cmd, **kwargs):
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=HANG,
                          stdin=subprocess.DEVNULL, **kwargs)


def assert_check(folder, script, proc, name="check.json"):
    """The benchmark exited 0 and its check file holds no failure, only numbers in range."""
    tail = (proc.stdout + proc.stderr)[-3000:]
    assert proc.returncode == 0, f"{script} exited {proc.returncode}:\n{tail}"
    path = Path(folder) / name
    assert path.is_file(), f"{script} wrote no {path}:\n{tail}"
    check = json.loads(path.read_text())
    assert check["script"] == script.removesuffix(".py")
    assert check["failed"] == [], check["failed"]
    assert check["checks"], f"{script} checked no number"
    for c in check["checks"]:
        value = c["value"]
        assert value is not None and math.isfinite(value), c
        assert c["lo"] <= value <= c["hi"], c
    assert check["ok"]
