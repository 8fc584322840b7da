"""Numba compilation of the lane kernels: one decorator, and a cache that follows its sources.

The kernels are compiled on first use and cached next to their module (numba's ``cache=True``;
a few seconds once, ~0.2 s to load afterwards). Numba keys a cached kernel to the time stamp of
the file that defines it only, not to the files of the functions compiled into it: the lane
kernels compile :func:`~orchestrator.physics.dynamics.full_terms`, the drive and loss laws and
the Hermite root from their modules, so an edit there would leave stale machine code behind.
:func:`refresh_cache` closes that gap: it fingerprints the sources of a kernel module and of
every module it compiles from, and flushes the module's cached kernels when the fingerprint
changed.

The first compilation in a process is announced on stderr (an information line of the
``orchestrator`` logger: shown by the command line unless ``-q``), and its measured duration
once it is over; a run that loads every kernel from the cache says nothing
(:class:`_CompileNotice`, fed by numba's ``numba:compile`` events, which fire on a real
compilation only, not on a cache load).
"""

from __future__ import annotations

import atexit
import hashlib
import logging
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

from numba import njit
from numba.core import event
from numba.core.dispatcher import Dispatcher

log = logging.getLogger(__name__)

#: the Python functions compiled by :func:`cached_njit` (whose compilation is announced)
_KERNELS: set = set()
#: seconds without a compilation after which a compilation is reported as over
QUIET_SECONDS = 1.0


class _CompileNotice(event.Listener):
    """Announces the first real compilation of a kernel of :func:`cached_njit` in this process
    (``compiling the batch kernels ...``) and then its measured wall time: numba compiles a
    kernel at its first call for given argument types, so the kernels of one run are compiled
    in several bursts, whose times are summed and reported by :func:`report_compilation` (the
    command line calls it when its command ends; at exit otherwise) or, in a pool worker, whose
    exit runs no exit handlers, once no compilation has started for :data:`QUIET_SECONDS`.
    Later compilations are logged at debug level only."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.depth = 0              # nesting of our kernels' compilations (callees inside)
        self.started = 0.0
        self.seconds = 0.0          # summed wall time of the finished outermost compilations
        self.state = "idle"         # idle -> compiling -> reported
        self.first = None           # perf_counter() when the first compilation began
        self.timer: threading.Timer | None = None

    def on_start(self, ev) -> None:
        if ev.data["dispatcher"].py_func not in _KERNELS:
            return
        with self.lock:
            self.depth += 1
            if self.depth > 1:
                return
            if self.timer is not None:
                self.timer.cancel()
                self.timer = None
            self.started = time.perf_counter()
            if self.state == "idle":
                self.state = "compiling"
                self.first = self.started
                log.info("compiling the batch kernels with numba (once: they are cached for "
                         "the next runs; `foldwing warmup` does it ahead) ...")

    def on_end(self, ev) -> None:
        if ev.data["dispatcher"].py_func not in _KERNELS:
            return
        with self.lock:
            self.depth -= 1
            if self.depth > 0:
                return
            self.seconds += time.perf_counter() - self.started
            if self.state == "compiling":
                if multiprocessing.parent_process() is not None:   # a pool worker
                    self.timer = threading.Timer(QUIET_SECONDS, self.report)
                    self.timer.daemon = True
                    self.timer.start()
            else:
                log.debug("numba compiled more kernels: %.1f s in all", self.seconds)

    def report(self, since: float | None = None) -> None:
        """Log the duration of the first compilation, once (the timer, or at exit); with
        ``since`` (a ``perf_counter()``) only if that compilation began after it."""
        with self.lock:
            if self.state != "compiling" or self.depth > 0:
                return
            if since is not None and (self.first is None or self.first < since):
                return
            self.state = "reported"
            if self.timer is not None:
                self.timer.cancel()
                self.timer = None
            log.info("compiled the batch kernels in %.1f s", self.seconds)


_NOTICE = _CompileNotice()
event.register("numba:compile", _NOTICE)
atexit.register(_NOTICE.report)


def report_compilation(since: float | None = None) -> None:
    """Log how long the kernels compiled in this process took, if they did and it was not
    said yet (one line); with ``since`` (a ``time.perf_counter()``), only a compilation that
    began after it (what one command compiled, not an earlier caller in the same process)."""
    _NOTICE.report(since)


def cached_njit(**options):
    """``numba.njit(cache=True, **options)``, or the same without the cache where numba finds no
    writable place for one (a read-only install without a writable user cache directory:
    numba raises at decoration time there); the kernels are then compiled on every start."""
    cached, uncached = njit(cache=True, **options), njit(**options)

    def decorate(func):
        _KERNELS.add(func)
        try:
            return cached(func)
        except RuntimeError as exc:   # "cannot cache function ...: no locator available ..."
            if "cannot cache" not in str(exc):
                raise
            return uncached(func)

    return decorate


#: the decorator of the lane kernels: cached, and IEEE results for a zero divisor (inf, nan)
#: rather than an exception, as numpy's arithmetic gives
jit = cached_njit(error_model="numpy")
#: the same for the small functions of a kernel's inner loop (the dynamics terms, the drive and
#: loss laws, the accelerations): inlined where they are called (numba's own inlining, of its
#: typed code). Numba compiles every function on its own and LLVM leaves most calls between
#: them in place; inlining them took the lanes' RK4 step from ~0.35 to ~0.24 us per lane
#: without lengthening the first compilation.
inline = cached_njit(error_model="numpy", inline="always")


def source_fingerprint(modules: Sequence[ModuleType]) -> str:
    """sha256 over the source files of ``modules``, in order."""
    h = hashlib.sha256()
    for m in modules:
        h.update(Path(m.__file__).read_bytes())
    return h.hexdigest()


def refresh_cache(module_name: str, sources: Sequence[ModuleType]) -> bool:
    """Flush the cached kernels of module ``module_name`` (its numba dispatchers defined there)
    if the fingerprint of its own source and of ``sources`` (the modules it compiles functions
    from) differs from the one stored with the cache. Returns True if it flushed.

    Call it at the end of the kernel module, before any kernel runs. A cache that cannot be
    read or written (a read-only install) is left to numba; kernels without a cache
    (:func:`cached_njit` found no place for one) have nothing to flush.
    """
    module = sys.modules[module_name]
    kernels = [v for v in vars(module).values()
               if isinstance(v, Dispatcher) and v.py_func.__module__ == module_name]
    caches = [c for c in (getattr(k, "_cache", None) for k in kernels)
              if hasattr(c, "flush") and getattr(c, "cache_path", None) is not None]
    if not caches:
        return False
    digest = source_fingerprint([module, *sources])
    stamp = Path(caches[0].cache_path) / f"{module_name}.sources"
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for c in caches:
        c.flush()
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:
        pass
    return True
