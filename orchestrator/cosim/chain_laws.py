"""The chain step's pure laws and constants, written once for the scalar and the batched runs.

The compiled step (:mod:`orchestrator.cosim.lane_kernels`) is built from these functions; the
event log (:mod:`orchestrator.cosim.integrator`) computes an impact's energy loss with
:func:`rate_energy`. The C UDF (``udf_templates/motion.c.j2``) is their twin, held equal by the
harness tests. Angles [rad], rates [rad/s], moments [N*m], impulses [N*m*s], energies [J].
"""

from __future__ import annotations

#: an event's angle is located to this [rad]
EVENT_TOL = 1e-13
#: Newton iterations at most when locating an event inside a step
NEWTON_ITERATIONS = 30
#: a step is over when less than this remains of it [s]
STEP_REST = 1e-15
#: an angle [rad] or rate [rad/s] not below this (or not finite): the run has diverged
DIVERGED = 1e6
#: contacts in one step beyond which a run fails (an axis chatters on a stop) instead of going on
MAX_CONTACTS_PER_STEP = 1000
#: contact kinds by code (an event's ``kind``)
CONTACT_KINDS = ("latch", "stop_high", "stop_low")
CONTACT_LATCH, CONTACT_STOP_HIGH, CONTACT_STOP_LOW = range(3)
#: a crossing that is no contact: a stage's travel angle (the next stage's axes are released)
TRAVEL_CROSSING = 3
#: outcomes of one chain's step: done; stopped at the first contact (asked to); more than
#: MAX_CONTACTS_PER_STEP contacts (the axis chatters); the event log had no room (run it again
#: with more)
STEP_DONE, STEP_AT_CONTACT, STEP_CHATTERS, STEP_LOG_FULL = range(4)


def joint_accelerations(M11: float, M12: float, M22: float, f1: float, f2: float,
                        free1: bool, free2: bool) -> tuple[float, float, float, float]:
    """(a1 [rad/s^2], a2, R1 [N*m], R2) of ``M a = f + R`` with the axes that are not free held:
    a free axis has R = 0, a held one a = 0 and the reaction R its lock supplies. ``f`` [N*m]
    is drive + joint loss + aero - b per axis."""
    a1 = a2 = R1 = R2 = 0.0
    if free1 and free2:
        det = M11 * M22 - M12 * M12
        a1 = (M22 * f1 - M12 * f2) / det
        a2 = (M11 * f2 - M12 * f1) / det
    elif free1:
        a1 = f1 / M11
        R2 = M12 * a1 - f2
    elif free2:
        a2 = f2 / M22
        R1 = M12 * a2 - f1
    else:
        R1, R2 = -f1, -f2
    return a1, a2, R1, R2


def impulse_update(j1: float, j2: float, w1: float, w2: float, dw1: float, dw2: float
                   ) -> tuple[float, float, float, float]:
    """The rates after an impulse (j1, j2) [N*m*s] that changes them by (dw1, dw2) [rad/s]
    (:func:`joint_accelerations` with the impulse in place of the forces), and each axis's
    aero work [J] of it: the impulse times the mean rate across the change."""
    n1, n2 = w1 + dw1, w2 + dw2
    return n1, n2, 0.5 * j1 * (w1 + n1), 0.5 * j2 * (w2 + n2)


def rate_energy(M11: float, M12: float, M22: float, w1: float, w2: float) -> float:
    """Kinetic energy 1/2 w^T M w [J] as an impact's energy loss is computed (the event log)."""
    return 0.5 * (M11 * w1 ** 2 + 2 * M12 * w1 * w2 + M22 * w2 ** 2)


def hermite_root(f0: float, d0: float, f1: float, d1: float) -> float:
    """Root s in [0, 1] of the cubic Hermite interpolant with values f0, f1 and slopes d0, d1
    (slopes scaled by the interval); f0 and f1 have opposite signs (or f1 == 0)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        s = 0.5 * (lo + hi)
        h00 = (1 + 2 * s) * (1 - s) ** 2
        h10 = s * (1 - s) ** 2
        h01 = s * s * (3 - 2 * s)
        h11 = s * s * (s - 1)
        f = h00 * f0 + h10 * d0 + h01 * f1 + h11 * d1
        if (f > 0) == (f0 > 0) and f != 0.0:
            lo = s
        else:
            hi = s
    return hi
