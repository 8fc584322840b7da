"""Executors for sweeps: in-process, a local process pool, or a dask.distributed cluster.

All three expose the ``concurrent.futures.Executor`` interface; workers only compute and return
picklable results, the parent process is the one writer of the results file.

Ctrl-C: :func:`interruptible` replaces the SIGINT handler by one that sets a flag, and
:func:`completed` turns the flag into ``KeyboardInterrupt`` between tasks, after the task that
has just finished was handed over (so it is kept), at a point where no file is being written
(a KeyboardInterrupt raised at an arbitrary bytecode, e.g. inside a weakref callback of h5py,
can be swallowed by the interpreter or leave a write half done). A task running in-process is
not a result yet: Ctrl-C during it raises at once. A second Ctrl-C exits the process at once
(every file is written to a temporary name and renamed, so nothing half-written remains).
Local worker processes ignore SIGINT (the parent decides), exit within a second when their
parent dies, whatever the signal, and are terminated when the run is interrupted
(:func:`abandon`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait

from ..errors import SpecError

log = logging.getLogger(__name__)

_STOP = threading.Event()
_COMPUTING = threading.Event()   # an in-process task is running (Ctrl-C aborts it)


class _Deferred(Future):
    """A task of the :class:`SerialExecutor`: runs when :func:`completed` (or result) asks."""

    def __init__(self, fn, args, kwargs):
        super().__init__()
        self._call = (fn, args, kwargs)

    def run_now(self) -> None:
        if self.done():
            return
        fn, args, kwargs = self._call
        _COMPUTING.set()
        try:
            value = fn(*args, **kwargs)
        except Exception as exc:  # delivered through the future, as a pool would
            _COMPUTING.clear()
            self.set_exception(exc)
            return
        finally:
            _COMPUTING.clear()
        self.set_result(value)

    def result(self, timeout=None):
        self.run_now()
        return super().result(timeout)


class SerialExecutor(Executor):
    """Runs each task in the calling process, one at a time, when its result is wanted."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        return _Deferred(fn, args, kwargs)


def completed(futures: Iterable[Future] | dict) -> Iterator[Future]:
    """Futures as they finish (in-process ones run here, in submission order); raises
    KeyboardInterrupt between tasks once Ctrl-C was pressed inside :func:`interruptible`
    (the tasks finished by then are yielded first).
    Pass a dict (futures as keys) to add tasks while iterating: ``pending[f] = None``."""
    pending = futures if isinstance(futures, dict) else dict.fromkeys(futures)
    while pending:
        if _STOP.is_set():
            raise KeyboardInterrupt
        lazy = next((f for f in pending if isinstance(f, _Deferred)), None)
        if lazy is not None:
            lazy.run_now()
            done = [lazy]
        else:
            done, _ = wait(list(pending), timeout=0.1, return_when=FIRST_COMPLETED)
        for f in done:
            pending.pop(f, None)
            yield f


def _on_sigint(signum, frame) -> None:
    if _STOP.is_set():  # the second Ctrl-C
        _exit_now(signum, frame)
    _STOP.set()
    if _COMPUTING.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Ctrl-C sets a flag that :func:`completed` checks (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STOP.clear()
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        # after a Ctrl-C the process is on its way out: a second one (even while the first
        # unwinds and the pool shuts down) exits at once instead of raising at a random place
        signal.signal(signal.SIGINT, _exit_now if _STOP.is_set() else previous)
        _STOP.clear()


def kept_result(exc: BaseException):
    """The ``run_result`` an interrupt carries (``cosim.loop.run``), also when a second
    interrupt raised while the first unwound replaced it (found in its ``__context__``)."""
    seen = 0
    while exc is not None and seen < 16:
        kept = getattr(exc, "run_result", None)
        if kept is not None:
            return kept
        exc, seen = exc.__context__ or exc.__cause__, seen + 1
    return None


def _exit_now(signum, frame) -> None:
    os.write(2, b"interrupted again: exiting now; finished results are kept\n")
    os._exit(130)


def _worker_init(parent: int) -> None:
    """Pool worker start-up: ignore Ctrl-C, and exit as soon as the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.25)
        os._exit(1)

    threading.Thread(target=watch, name="foldwing-parent-watch", daemon=True).start()


def abandon(pool: Executor, futures: Iterable[Future] = ()) -> None:
    """Stop a run: cancel pending tasks and, for a local pool, terminate its workers (a task
    still running is not a result). The pool cannot be used afterwards."""
    for f in futures:
        f.cancel()
    if isinstance(pool, ProcessPoolExecutor):
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(OSError, ValueError):
                p.terminate()
        for p in procs:
            with contextlib.suppress(OSError, ValueError, AssertionError):
                p.join(timeout=2)


@contextlib.contextmanager
def executor(workers: int = 1, scheduler: str | None = None,
             cases: Iterable = ()) -> Iterator[Executor]:
    """The executor for ``--workers N`` / ``--scheduler ADDRESS``; with runs in parallel, a
    spec error for any of ``cases`` whose backend can serve only one run at a time (its
    ``one_run_at_a_time``: an external solver on a fixed socket port)."""
    if scheduler or workers > 1:
        for c in cases:
            if getattr(c.backend, "one_run_at_a_time", False):
                how = "--scheduler" if scheduler else f"--workers {workers}"
                raise SpecError(f"{c.name}: backend.address: the fixed port of "
                                f"{c.backend.address} serves one run at a time, not runs in "
                                f"parallel ({how}); use port 0 (a free port per run, given to "
                                "the peer as {address}) or --workers 1")
    if scheduler:
        try:
            from dask.distributed import Client
        except ImportError:
            raise SpecError("--scheduler: dask.distributed is not installed; "
                            "pip install 'foldwing-cosim[cluster]'") from None
        try:
            client = Client(scheduler, timeout="10s")
        except OSError as exc:
            raise SpecError(f"--scheduler: cannot reach {scheduler} ({exc})") from None
        log.debug("dask.distributed scheduler %s", scheduler)
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if workers < 1:
        raise SpecError(f"--workers: must be >= 1, got {workers}")
    log.debug("%s", "in-process, one case at a time" if workers == 1 else
              f"local pool of {workers} worker processes")
    if workers == 1:
        yield SerialExecutor()
        return
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                               initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        abandon(pool)
        raise
    else:
        pool.shutdown(wait=True)
