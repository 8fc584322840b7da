"""Executors for sweeps: in-process, a local process pool, or a dask.distributed cluster.

All three expose the ``concurrent.futures.Executor`` interface; workers only compute and return
picklable results, the parent process is the one writer of the results file.

Ctrl-C: :func:`interruptible` replaces the SIGINT handler by one that only sets a flag, and
:func:`completed` turns the flag into ``KeyboardInterrupt`` between tasks, at a point where no
file is being written (a KeyboardInterrupt raised at an arbitrary bytecode, e.g. inside a
weakref callback of h5py, can be swallowed by the interpreter or leave a write half done).
Local worker processes ignore SIGINT: the parent decides.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait

from ..errors import SpecError

_STOP = threading.Event()


class _Deferred(Future):
    """A task of the :class:`SerialExecutor`: runs when :func:`completed` (or result) asks."""

    def __init__(self, fn, args, kwargs):
        super().__init__()
        self._call = (fn, args, kwargs)

    def run_now(self) -> None:
        if self.done():
            return
        fn, args, kwargs = self._call
        try:
            self.set_result(fn(*args, **kwargs))
        except Exception as exc:  # delivered through the future, as a pool would
            self.set_exception(exc)

    def result(self, timeout=None):
        self.run_now()
        return super().result(timeout)


class SerialExecutor(Executor):
    """Runs each task in the calling process, one at a time, when its result is wanted."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        return _Deferred(fn, args, kwargs)


def completed(futures: Iterable[Future] | dict) -> Iterator[Future]:
    """Futures as they finish (in-process ones run here, in submission order); raises
    KeyboardInterrupt between tasks once Ctrl-C was pressed inside :func:`interruptible`.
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
            done, _ = wait(list(pending), timeout=0.2, return_when=FIRST_COMPLETED)
        if _STOP.is_set():
            raise KeyboardInterrupt
        for f in done:
            pending.pop(f, None)
            yield f


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Ctrl-C sets a flag that :func:`completed` checks (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STOP.clear()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: _STOP.set())
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _STOP.clear()


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def executor(workers: int = 1, scheduler: str | None = None) -> Iterator[Executor]:
    """The executor for ``--workers N`` / ``--scheduler ADDRESS``."""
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
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if workers < 1:
        raise SpecError(f"--workers: must be >= 1, got {workers}")
    if workers == 1:
        yield SerialExecutor()
        return
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)
