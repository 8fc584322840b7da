"""Programs foldwing starts (a flow-solver peer, an OpenFOAM ``Allrun``) are owned for their
whole life: each runs under a keeper (:mod:`orchestrator.watchdog`) that leads a session of
its own, so that stopping it stops everything it started (a wrapper's children, ``mpirun``
and its ranks, a ``timeout`` in a group of its own), on every path: its normal end, an error,
a timeout, Ctrl-C, SIGTERM, foldwing itself or its whole process group dying by SIGKILL (the
keeper sees its parent go and ends the tree within a second), and the keeper dying by SIGKILL
(foldwing ends the session: :func:`stop`, :func:`end_session`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from .watchdog import session_members

_KEEPER = Path(__file__).with_name("watchdog.py")
STOP_WAIT = 5.0   # [s] for the keeper to end the group after SIGTERM before it is killed


def start_owned(argv: list[str], *, status: tuple[Path, str] | None = None,
                **popen) -> subprocess.Popen:
    """``argv`` started under a keeper (see the module docstring); ``popen`` as for
    :class:`subprocess.Popen` (pipes, cwd, env). ``status``: (file, line) the keeper writes
    if foldwing dies while the program runs. The Popen is the keeper's: its exit code is
    the program's (negative: killed by that signal); end it with :func:`stop`."""
    _check_runnable(argv[0], popen.get("cwd"), (popen.get("env") or os.environ).get("PATH"))
    keeper = [sys.executable, "-I", str(_KEEPER), str(os.getpid())]
    if status is not None:
        keeper += ["--status", str(status[0]), status[1]]
    return subprocess.Popen(keeper + ["--", *argv], start_new_session=True, **popen)


def _check_runnable(program: str, cwd, path: str | None) -> None:
    """OSError, as :class:`subprocess.Popen` would raise it, when ``program`` cannot be
    executed (the keeper starts it, so its own failure would only be an exit code)."""
    if "/" not in program:
        if shutil.which(program, path=path) is None:
            raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), program)
        return
    full = Path(cwd or ".") / program
    if not full.exists():
        raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), program)
    if full.is_dir() or not os.access(full, os.X_OK):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), program)


def program_pid(process: subprocess.Popen) -> int | None:
    """The pid of the program an owned process's keeper runs (Linux /proc), or None: the
    keeper's child that leads a process group of its own (its sentinel does not)."""
    try:
        kids = Path(f"/proc/{process.pid}/task/{process.pid}/children").read_text().split()
    except OSError:
        return None
    for kid in kids:
        try:
            pgrp = Path(f"/proc/{kid}/stat").read_text().rsplit(")", 1)[1].split()[2]
        except (OSError, IndexError):
            continue
        if pgrp == kid:
            return int(kid)
    return None


def wait_owned(process: subprocess.Popen, timeout: float | None) -> int | None:
    """The exit code of an owned program's keeper (negative: killed by that signal) once it
    has ended, waiting up to ``timeout`` s (None: without limit); None while it still runs.

    Use this, not ``Popen.wait``/``poll``: CPython's Popen takes its wait lock before the
    ``try`` that releases it, so an interrupt landing just after that acquire (a Ctrl-C or
    SIGTERM while foldwing polls its peer at every step) leaves the lock held for ever; from
    then on ``poll`` reports the process running and ``wait`` blocks without limit. Here the
    status is first read without reaping (``WNOWAIT``), kept in ``process.returncode``, and
    only then reaped, so an interrupt at any point loses nothing (at worst an ended keeper
    stays a zombie until foldwing exits)."""
    deadline = None if timeout is None else time.monotonic() + timeout
    delay = 0.001
    while process.returncode is None:
        try:
            info = os.waitid(os.P_PID, process.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:   # reaped elsewhere (as Popen itself reports it: code 0)
            info = None
            if process.returncode is None:
                process.returncode = 0
            break
        if info is not None:
            process.returncode = (info.si_status if info.si_code == os.CLD_EXITED
                                  else -info.si_status)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(process.pid, 0)   # returns at once: the keeper has ended
            break
        if deadline is not None and time.monotonic() >= deadline:
            return None
        time.sleep(delay if deadline is None else min(delay, max(0.0, deadline - time.monotonic())))
        delay = min(2 * delay, 0.05)
    return process.returncode


def stop(process: subprocess.Popen | None, wait: float = STOP_WAIT) -> None:
    """End an owned program and everything it started: SIGTERM to the keeper (which ends the
    tree: SIGTERM, then SIGKILL), SIGKILL to the keeper itself if it is still there after
    ``wait`` s, then SIGKILL to whatever is left in the keeper's session (all of it, when the
    keeper was killed by someone else and could not end the tree itself). Reaps the keeper.
    Safe to call again after an interrupt stopped it half-way (:func:`wait_owned`)."""
    if process is None:
        return
    if wait_owned(process, 0) is None:
        with contextlib.suppress(ProcessLookupError):
            os.kill(process.pid, signal.SIGTERM)
        if wait_owned(process, wait) is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(process.pid, signal.SIGKILL)
            wait_owned(process, None)
    end_session(process)


def end_session(process: subprocess.Popen) -> int:
    """SIGKILL to every process left in an owned program's session (the keeper's pid is the
    session id); returns how many there were."""
    left = session_members(process.pid)
    for pid in left:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    return len(left)
