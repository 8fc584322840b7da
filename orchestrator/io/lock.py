"""One writer at a time: an advisory lock on every results file being written.

The lock is ``fcntl.flock`` on a sidecar file ``.<name>.lock`` beside the results file. The
holder writes its pid, host and command line into it, so a second writer is refused at once
with a one-line :class:`~orchestrator.errors.BusyError` naming the holder, or waits for it
(``wait=True``). The kernel releases the lock when its process dies, whatever the signal, so a
lock file left by a dead process is stale by construction: the next writer takes it and
overwrites the holder line. A writer removes the lock file when it is done (still holding the
lock; a waiter that then holds a removed file opens the new one). Child processes forked
while the lock is held (pool workers) close their copy of the descriptor at once, so a leftover
worker never keeps the lock.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import socket
import stat
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from ..errors import BusyError, one_line

log = logging.getLogger(__name__)
_HELD: dict[str, int] = {}   # resolved results path -> lock file descriptor (this process)
_POLL_S = 0.1


def _close_in_child() -> None:
    for fd in _HELD.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


os.register_at_fork(after_in_child=_close_in_child)


def lock_path(path: str | Path) -> Path:
    """The sidecar lock file of a results file."""
    p = Path(path)
    return p.parent / f".{p.name}.lock"


def pid_alive(pid: int) -> bool:
    """Whether a process with this pid exists on this host."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _holder(fd: int) -> dict:
    try:
        raw = os.pread(fd, 4096, 0)
        info = json.loads(raw.decode("utf-8", "replace") or "{}")
    except (OSError, ValueError):
        return {}
    return info if isinstance(info, dict) else {}


def describe_holder(info: dict) -> str:
    """``pid 123 on host h (foldwing sweep a.yaml --out b.h5)``, shortened to one line."""
    if not info:
        return "another process (it has not written its details yet)"
    text = (f"pid {one_line(info.get('pid', '?'), 20)} on host "
            f"{one_line(info.get('host', '?'), 64)} ({one_line(info.get('command', '?'), 120)})")
    try:
        pid = int(info.get("pid", -1))
    except (TypeError, ValueError):
        pid = -1
    if info.get("host") == socket.gethostname() and not pid_alive(pid):
        text += ", which has exited; a process it started still holds the lock"
    return text


def _try_lock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


@contextlib.contextmanager
def writer_lock(path: str | Path, *, wait: bool = False, command: str | None = None
                ) -> Iterator[None]:
    """Hold the writer lock of ``path`` for the block (re-entrant within one process).

    Raises BusyError naming the holder if another process holds it and ``wait`` is false;
    with ``wait``, prints one line on stderr and waits until the holder is done."""
    key = str(Path(path).absolute())
    if key in _HELD:
        yield
        return
    lp = lock_path(path)
    fd = _open_locked(path, lp, wait)
    try:
        # Ours now: any holder line in the file is stale (its process released the lock).
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "command": command or " ".join(sys.argv), "since": time.time()}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        _HELD[key] = fd
        try:
            yield
        finally:
            _HELD.pop(key, None)
            with contextlib.suppress(OSError):
                os.unlink(lp)  # while still locked: a waiter then finds it unlinked, reopens
    finally:
        os.close(fd)  # releases the lock


def _open_locked(path: str | Path, lp: Path, wait: bool) -> int:
    """A descriptor of the lock file ``lp``, locked, and still the file at ``lp``."""
    announced = False
    while True:
        try:
            fd = os.open(lp, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise BusyError(f"{path}: cannot create the lock file {lp.name} "
                            f"({exc.strerror})") from None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise BusyError(f"{path}: the lock file {lp.name} is not a regular file (a "
                                "FIFO, a device?); remove it and retry")
            if not _try_lock(fd):
                holder = describe_holder(_holder(fd))
                if not wait:
                    raise BusyError(f"{path}: being written by {holder}; retry when it is "
                                    "done, or pass --wait")
                if not announced:
                    log.info("waiting for %s: being written by %s", path, holder)
                    announced = True
                while not _try_lock(fd):
                    time.sleep(_POLL_S)
            if _same_file(fd, lp):
                log.debug("%s: writer lock %s taken", path, lp.name)
                return fd
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)  # the holder removed it on release: take the new one


def _same_file(fd: int, lp: Path) -> bool:
    try:
        st = os.stat(lp, follow_symlinks=False)
    except FileNotFoundError:
        return False
    fst = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (fst.st_dev, fst.st_ino)
