"""A private one-node SLURM cluster on this machine, for the tests.

:class:`SlurmCluster` starts Debian's ``munged``, ``slurmctld`` and ``slurmd``
(packages ``munge`` and ``slurm-wlm``, installed by ``scripts/setup.sh``; this
module installs nothing) with a configuration, a munge key, state, spool and
logs under one temporary folder: one node, this machine with its CPUs, one
partition ``debug``, ports on 127.0.0.1 chosen free at start, no accounting
database. Clients find it through ``SLURM_CONF`` (:meth:`SlurmCluster.env`).
:meth:`SlurmCluster.stop` cancels what is left and stops the daemons, by
their process ids.
"""

import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

DAEMONS = ("munged", "slurmctld", "slurmd")
#: squeue's %T of a job that has ended for good (MinJobAge keeps ended jobs listed).
ENDED = {"COMPLETED", "CANCELLED", "FAILED", "TIMEOUT", "NODE_FAIL", "PREEMPTED", "BOOT_FAIL",
         "DEADLINE", "OUT_OF_MEMORY"}


class ClusterError(RuntimeError):
    """A daemon could not start; the message says which and why."""


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tail(path, n=15):
    try:
        return "\n".join(Path(path).read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return "(no log)"


class SlurmCluster:
    """Start with :meth:`start`, use :meth:`env` for clients, end with :meth:`stop`."""

    def __init__(self, root):
        self.root = Path(root)
        self.conf = self.root / "slurm.conf"
        self.socket = self.root / "munge.socket"
        self.host = socket.gethostname().split(".")[0]
        self.procs = {}
        self.squeue_error = ""

    # -- the daemons ---------------------------------------------------------------
    def _binaries(self):
        found = {d: shutil.which(d) or shutil.which(d, path="/usr/sbin:/sbin") for d in DAEMONS}
        missing = [d for d, p in found.items() if not p]
        if missing:
            raise ClusterError(f"{', '.join(missing)} not installed (Debian packages munge and "
                               f"slurm-wlm; scripts/setup.sh installs them)")
        if os.geteuid() != 0:
            raise ClusterError("slurmd must run as root to start jobs (the tests run as "
                               f"uid {os.geteuid()})")
        return found

    def _write_config(self):
        r = self.root
        for d in ("state", "spool", "log"):
            (r / d).mkdir(parents=True, exist_ok=True)
        key = r / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o600)
        self.cpus = os.cpu_count() or 1
        self.conf.write_text(f"""\
ClusterName=ljbreaktest
SlurmctldHost={self.host}(127.0.0.1)
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={self.socket}
SlurmUser=root
SlurmdUser=root
StateSaveLocation={r}/state
SlurmdSpoolDir={r}/spool
SlurmctldPidFile={r}/slurmctld.pid
SlurmdPidFile={r}/slurmd.pid
SlurmctldLogFile={r}/log/slurmctld.log
SlurmdLogFile={r}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
MailProg=/bin/true
KillWait=5
MinJobAge=600
SlurmdParameters=config_overrides
NodeName={self.host} NodeAddr=127.0.0.1 CPUs={self.cpus} State=UNKNOWN
PartitionName=debug Nodes={self.host} Default=YES MaxTime=INFINITE State=UP
""")

    def _spawn(self, name, cmd):
        out = open(self.root / "log" / f"{name}.out", "w")
        self.procs[name] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, env=self.env())
        out.close()

    def _wait(self, name, ready, timeout, log):
        end = time.time() + timeout
        while time.time() < end:
            if self.procs[name].poll() is not None:
                break
            if ready():
                return
            time.sleep(0.2)
        state = (f"exited with status {self.procs[name].returncode}"
                 if self.procs[name].poll() is not None else f"not ready after {timeout} s")
        raise ClusterError(f"{name} {state}; its log:\n{_tail(self.root / 'log' / f'{name}.out')}"
                           f"\n{_tail(log) if log else ''}")

    def start(self, timeout=600):
        """Start the three daemons; wait until the node is idle (``timeout``: a guard against a
        hang per daemon; one that exits fails at once).

        Raises
        ------
        ClusterError
            With the daemon's name and the end of its log.
        """
        bins = self._binaries()
        self._write_config()
        r = self.root
        self._spawn("munged", [bins["munged"], "--foreground", "--force", f"--socket={self.socket}",
                               f"--key-file={r}/munge.key", f"--pid-file={r}/munged.pid",
                               f"--seed-file={r}/munged.seed", f"--log-file={r}/log/munged.log"])
        self._wait("munged", self.socket.exists, timeout, r / "log" / "munged.log")
        self._spawn("slurmctld", [bins["slurmctld"], "-D", "-c", "-f", str(self.conf)])
        self._wait("slurmctld", lambda: self._sinfo() is not None, timeout,
                   r / "log" / "slurmctld.log")
        self._spawn("slurmd", [bins["slurmd"], "-D", "-N", self.host, "-f", str(self.conf)])
        self._wait("slurmd", lambda: (self._sinfo() or "").strip() == "idle", timeout,
                   r / "log" / "slurmd.log")

    def _sinfo(self):
        try:
            p = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True,
                               timeout=10, env=self.env(), stdin=subprocess.DEVNULL)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return p.stdout if p.returncode == 0 else None

    def stop(self):
        """Cancel every job left, wait for them, stop the daemons (newest first)."""
        if "slurmd" in self.procs and self.procs["slurmd"].poll() is None:
            subprocess.run(["scancel", "-u", "root"], env=self.env(),
                           capture_output=True, timeout=30)
            end = time.time() + 120
            while time.time() < end and not self.idle():
                time.sleep(0.3)
        for name in reversed(DAEMONS):
            proc = self.procs.pop(name, None)
            if proc is None or proc.poll() is not None:
                continue
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()

    # -- clients -------------------------------------------------------------------
    def env(self, base=None):
        """``base`` (default ``os.environ``) with ``SLURM_CONF`` naming this cluster."""
        return {**(os.environ if base is None else base), "SLURM_CONF": str(self.conf)}

    def squeue(self, fmt="%i|%T", states=None):
        """Lines of ``squeue`` (pending, running and completing jobs, or ``states``: squeue's
        ``-t``; array tasks one per line).

        None when squeue does not answer (a controller busy on a loaded machine times out),
        which is not an empty queue; the last such error is in :meth:`logs`.
        """
        cmd = ["squeue", "-h", "-r", "-o", fmt, *(["-t", states] if states else [])]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True,
                               env=self.env(), timeout=60, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            self.squeue_error = "squeue: no answer in 60 s"
            return None
        if p.returncode != 0:
            self.squeue_error = p.stderr.strip() or f"squeue: exit status {p.returncode}"
            return None
        return p.stdout.split()

    def idle(self):
        """Has every job ended? squeue answered, and lists each job (ended ones too) as ended:
        not pending, running or completing (a job's end is not over until its tasks are)."""
        states = self.squeue("%T", states="all")
        return states is not None and set(states) <= ENDED

    def logs(self):
        """The ends of the daemons' logs, for a failing test's message."""
        text = "\n".join(f"--- {n}\n{_tail(self.root / 'log' / f'{n}.log')}" for n in DAEMONS)
        return text + (f"\n--- last squeue error: {self.squeue_error}" if self.squeue_error else "")
