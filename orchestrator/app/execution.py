"""Executors for sweeps: in-process, a local process pool, or a dask.distributed cluster.

All three expose the ``concurrent.futures.Executor`` interface; workers only compute and return
picklable results, the parent process is the one writer of the results file.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor

from ..errors import SpecError


class SerialExecutor(Executor):
    """Runs each task in the calling process at submit time (deterministic, debuggable)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future
            if isinstance(exc, KeyboardInterrupt):
                raise
            fut.set_exception(exc)
        return fut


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
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)
