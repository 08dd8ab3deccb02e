"""The processes of a sweep's runs: start one in its own process group, stop it, stop leftovers.

Each run is a process group of its own (``start_new_session``), led by the
process the sweep starts; its id is written to the run folder
(:data:`ljbreak.layout.PGID`) while it runs, so that a sweep continued after
a crash stops what an earlier sweep left running in that folder by that
group, before it clears the folder.
"""

import errno
import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

from . import layout

#: Set by the ``ljbreak sweep`` command's SIGTERM and SIGINT handler, which also raises
#: KeyboardInterrupt: an exception raised by a signal handler while Python runs a
#: destructor is printed and lost, so the sweep's loops ask :func:`check_stop` too.
STOP = threading.Event()


def check_stop():
    """Raise KeyboardInterrupt if a stop was asked for (:data:`STOP`)."""
    if STOP.is_set():
        raise KeyboardInterrupt


def _die_with_parent():
    """In the child: get SIGTERM when the sweep process dies, even by SIGKILL (Linux)."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def start(cmd, run_dir):
    """Start ``cmd`` for a run folder: output to ``stdout.txt``, its group id recorded.

    The child writes its group id itself, before it runs anything, so no
    runner exists without its record.

    Returns
    -------
    subprocess.Popen
    """
    run_dir = Path(run_dir)
    record = run_dir / layout.PGID

    def in_child():
        _die_with_parent()
        record.write_text(f"{os.getpgrp()}\n")

    with open(run_dir / layout.STDOUT, "w") as out:
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True,
                                preexec_fn=in_child)


def stop(proc):
    """Stop a run's process group: SIGTERM, then SIGKILL after 5 s."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    except ProcessLookupError:
        pass


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


def stop_leftovers(run_dir, timeout=30.0):
    """Kill the process group recorded in ``run_dir`` if it still runs there.

    A sweep killed outright (SIGKILL) leaves its runners to the parent-death
    signal, which a runner may outlive for a while; one that still runs would
    write into the folder that the continued sweep clears and reuses. The group
    is killed only while its leader's command line still names ``run_dir``
    (a recycled process id belongs to someone else).
    """
    path = Path(run_dir) / layout.PGID
    try:
        pgid = int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return
    try:
        cmdline = Path(f"/proc/{pgid}/cmdline").read_bytes()
    except OSError:
        cmdline = None
    if cmdline is not None and f"\0{run_dir}\0".encode() not in cmdline + b"\0":
        return                      # the id now belongs to another process
    deadline = time.time() + timeout
    while _group_alive(pgid) and time.time() < deadline:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except OSError:
            pass
        time.sleep(0.1)


def reason_from_output(path):
    """The telling line of a dead run's output: an ERROR, a signal, a Python error."""
    try:
        lines = [s.strip() for s in Path(path).read_text(errors="replace").splitlines() if s.strip()]
    except OSError:
        return None
    for pattern in (r"^ERROR", r"Segmentation fault|signal \d+|Killed|Aborted",
                    r"^\w*(Error|Exception)\b.*:"):
        hits = [s for s in lines if re.search(pattern, s)]
        if hits:
            return hits[-1]
    return lines[-1] if lines else None


#: Errors of the machine a run ran on, not of the run: a full disk or quota, a read-only
#: file system (errno name: its number and the C library's message).
ENVIRONMENT_ERRNOS = {name: (getattr(errno, name), os.strerror(getattr(errno, name)))
                      for name in ("ENOSPC", "EDQUOT", "EROFS")}

#: Signals sent from outside a run: a kill by hand, the OOM killer, a batch system, a
#: shutdown. A crash (SIGSEGV, SIGABRT, SIGFPE, SIGBUS) is the run's own failure.
OUTSIDE_SIGNALS = (signal.SIGKILL, signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGQUIT)


def tail(path, size=65536):
    """The last ``size`` bytes of a file as text ('' if there is none)."""
    try:
        with open(path, "rb") as f:
            f.seek(max(0, os.path.getsize(path) - size))
            return f.read().decode(errors="replace")
    except OSError:
        return ""


def environment_cause(rc, run_dir, texts, vanished=False):
    """Why a failed run failed because of its environment, in words; None: it failed itself.

    Parameters
    ----------
    rc : int
        Its exit status (negative: the signal that killed it; 128 + N from a shell or mpirun).
    run_dir : pathlib.Path
        Its folder (on a full file system: no space, or no inodes, left).
    texts : list of str
        What it left: its reason, the tails of its output and logs. An error of
        :data:`ENVIRONMENT_ERRNOS` there (by message, name or ``[Errno N]``), or a file of
        ``run_dir`` not found (the folder went while it ran), is the environment's.
    vanished : bool
        The run folder was gone when the run ended.
    """
    if vanished:
        return "its run folder vanished while it ran"
    sig = -rc if rc < 0 else rc - 128 if 128 < rc < 128 + 65 else None
    if sig in OUTSIDE_SIGNALS:
        return f"killed by signal {sig} ({signal.Signals(sig).name}) from outside the run"
    text = "\n".join(texts)
    for name, (number, message) in ENVIRONMENT_ERRNOS.items():
        if re.search(rf"{re.escape(message)}|\b{name}\b|\[Errno {number}\]|errno {number}\b", text):
            return f"{message} ({name})"
    gone = re.escape(str(run_dir))
    if re.search(rf"{gone}\S*[^\n]*No such file or directory|No such file or directory[^\n]*{gone}",
                 text):
        return "a folder of the run vanished while it ran (No such file or directory)"
    try:
        st = os.statvfs(run_dir)
    except OSError:
        return None
    if st.f_bavail == 0 or (st.f_files and st.f_favail == 0):
        return f"{ENVIRONMENT_ERRNOS['ENOSPC'][1]} (ENOSPC): its file system is full"
    return None
