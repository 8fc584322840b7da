"""The backend lifecycle the coupling loop drives (preCICE / CoCoNuT style)::

    initialize(setup)                      once, before the first load is asked for
    advance(t, dt, state) -> HingeLoads    move the flow from t - dt to t, where the chain is in
                                           ``state``; return the hinge moments at t
    write_checkpoint()                     save the flow state at the start of an implicit window
    read_checkpoint()                      go back to it (the next advance starts there again)
    finalize()                             once, on every exit path (see :func:`session`)

``state = LoadState(q, qd, qdd)``: joint angles [rad], rates [rad/s] and accelerations
[rad/s^2]. Moments [N*m] are positive when they assist positive joint motion (virtual work, as
in :mod:`orchestrator.cosim.backends`). ``dt`` may be 0: the first call (at t = 0) and the call
right after a latch or stop impact ask for the loads at the same time, at a new state.

Explicit coupling calls ``advance`` once per step. Implicit coupling calls ``write_checkpoint``
at the start of every window and ``read_checkpoint`` before every re-iteration (never twice in
a row, never before the window's first ``advance``). A stateless backend (a pure function
``hinge_moments(t, q, qd, qdd)``) is wrapped by :class:`StatelessBackend`, whose checkpoints
are no-ops.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

from .backends import Backend, HingeLoads


class LoadState(NamedTuple):
    """The chain state a backend sees: q [rad], qd [rad/s], qdd [rad/s^2] (axis 1, axis 2)."""

    q: tuple[float, float]
    qd: tuple[float, float]
    qdd: tuple[float, float]


@dataclass(frozen=True)
class BackendSetup:
    """What a backend learns at ``initialize``: the coupling step dt [s], the end time t_end
    [s], the coupling scheme ('explicit' | 'implicit') and the initial angles q0 [rad]."""

    dt: float
    t_end: float
    scheme: str
    q0: tuple[float, float]


@runtime_checkable
class CoupledBackend(Protocol):
    """A backend with a lifecycle (see the module docstring)."""

    name: str

    def initialize(self, setup: BackendSetup) -> None: ...

    def advance(self, t: float, dt: float, state: LoadState) -> HingeLoads: ...

    def write_checkpoint(self) -> None: ...

    def read_checkpoint(self) -> None: ...

    def finalize(self) -> None: ...


class StatelessBackend:
    """The lifecycle of a pure-function backend: ``advance`` is ``hinge_moments`` at t, the
    other calls do nothing (a pure function has no flow state to save or close)."""

    def __init__(self, inner: Backend):
        self.inner = inner
        self.name = inner.name
        self._hinge_moments = inner.hinge_moments

    def initialize(self, setup: BackendSetup) -> None:
        pass

    def advance(self, t: float, dt: float, state: LoadState) -> HingeLoads:
        return self._hinge_moments(t, state[0], state[1], state[2])

    def write_checkpoint(self) -> None:
        pass

    def read_checkpoint(self) -> None:
        pass

    def finalize(self) -> None:
        pass


def is_stateless(backend) -> bool:
    """True for a pure-function backend (``hinge_moments``, no lifecycle)."""
    return not hasattr(backend, "advance") and hasattr(backend, "hinge_moments")


def coupled(backend) -> CoupledBackend:
    """``backend`` itself if it has the lifecycle, else wrapped in :class:`StatelessBackend`."""
    if hasattr(backend, "advance"):
        return backend
    return StatelessBackend(backend)


@contextmanager
def session(backend: CoupledBackend, setup: BackendSetup) -> Iterator[CoupledBackend]:
    """``initialize`` on entry, ``finalize`` exactly once on every exit path (a normal end, an
    exception, a failed ``initialize``, KeyboardInterrupt)."""
    try:
        backend.initialize(setup)
        yield backend
    finally:
        backend.finalize()
