"""The hinge-moment backend protocol and the built-in verification backends.

A backend is the CFD side of the co-simulation. Every coupling step it receives the time and
the chain state and returns the generalized aero moments about the two joint axes::

    hinge_moments(t, q, qd, qdd) -> HingeLoads(moment1, moment2, details)

``q = (theta1, theta2)`` [rad], ``qd`` [rad/s], ``qdd`` [rad/s^2]; moments [N*m], positive when
they assist positive joint motion (virtual work: Q_i = sum over the loads of (r x F) . a_i about
joint i). Flow conditions are fixed when the backend is built. ``details`` is optional (a dict
of arrays for plots) and is never needed by the loop.

These are pure functions of the state; the loop drives them through the lifecycle of
:mod:`orchestrator.cosim.lifecycle` (``StatelessBackend``), which a backend with a flow state
of its own (an external solver) implements itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable


class HingeLoads(NamedTuple):
    moment1: float
    moment2: float
    details: dict | None = None


@runtime_checkable
class Backend(Protocol):
    """Anything that turns a chain state into two hinge moments."""

    name: str

    def hinge_moments(self, t: float, q: tuple[float, float], qd: tuple[float, float],
                      qdd: tuple[float, float]) -> HingeLoads: ...


class VacuumBackend:
    """No air: both hinge moments are zero."""

    name = "vacuum"

    def hinge_moments(self, t, q, qd, qdd) -> HingeLoads:
        return HingeLoads(0.0, 0.0)


@dataclass(frozen=True)
class AnalyticBackend:
    """Linear torsional spring and damper on each hinge, for verification::

        Q_i = -stiffness_i (theta_i - neutral_i) - damping_i omega_i

    stiffness [N*m/rad], damping [N*m*s/rad], neutral [rad].
    """

    stiffness: tuple[float, float] = (0.0, 0.0)
    damping: tuple[float, float] = (0.0, 0.0)
    neutral: tuple[float, float] = (0.0, 0.0)

    name = "analytic"

    def hinge_moments(self, t, q, qd, qdd) -> HingeLoads:
        k, c, n = self.stiffness, self.damping, self.neutral
        return HingeLoads(spring_damper(k[0], c[0], n[0], q[0], qd[0]),
                          spring_damper(k[1], c[1], n[1], q[1], qd[1]))


def spring_damper(stiffness, damping, neutral, theta, omega):
    """-k (theta - neutral) - c omega [N*m]: one axis of :class:`AnalyticBackend`; floats or
    arrays (a batch)."""
    return -stiffness * (theta - neutral) - damping * omega
