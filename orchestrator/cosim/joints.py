"""Joint stops, locks, drive torque laws and the deployment-mode names.

Angles in rad, rates in rad/s, torques in N*m, positive about the joint axis (right-hand rule).
Axis index 0 is the non-fixed axis 1 (theta1), index 1 the fixed axis 2 (theta2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum, IntEnum

from .sequences import SEQUENCES, Sequence


class JointStatus(IntEnum):
    """State of one joint; stored in results as this integer code."""

    HELD = 0        # not driven yet: held at its stowed stop by the mode logic
    FREE = 1        # driven, moving
    LATCHED = 2     # locked for good at the deployed angle
    STOP_LOW = 3    # resting on the stowed stop (unilateral, releases when pushed away)
    STOP_HIGH = 4   # resting on a non-latching deployed stop (unilateral)


class _Mode(str, Enum):
    """Deployment mode: a name of :data:`~orchestrator.cosim.sequences.SEQUENCES`."""

    @property
    def sequence(self) -> Sequence:
        """The mode's stages (parameters unresolved)."""
        return SEQUENCES[self.value]

    def first_axes(self) -> tuple[int, ...]:
        """Axes driven from t = 0."""
        return self.sequence.first_axes


#: the deployment modes of the sequence table, e.g. ``Mode.NONFIXED_FIRST = "nonfixed-first"``
Mode = _Mode("Mode", {name.upper().replace("-", "_"): name for name in SEQUENCES},
             module=__name__)


@dataclass(frozen=True)
class DriveLaw:
    """Drive torque of one axis as a function of its rate.

    ``constant``: tau = torque. ``dc_motor``: tau = stall_torque (1 - omega / free_speed), the
    torque-speed line of a DC motor at fixed voltage, continued beyond free speed (it brakes).
    """

    kind: str
    torque: float = 0.0
    stall_torque: float = 0.0
    free_speed: float = math.inf

    def __call__(self, omega: float) -> float:
        if self.kind == "constant":
            return self.torque
        return motor_torque(self.stall_torque, self.free_speed, omega)


def motor_torque(stall_torque: float, free_speed: float, omega: float) -> float:
    """DC-motor line T_stall (1 - omega / omega_free) [N*m] (also compiled for the lanes of a
    batch, :mod:`orchestrator.cosim.lane_kernels`)."""
    return stall_torque * (1.0 - omega / free_speed)


def loss_torque(omega: float, damping: float, friction: float, friction_speed: float) -> float:
    """Damper + regularised Coulomb torque -c w - F w / sqrt(w^2 + w_f^2) [N*m] (opposes omega;
    also compiled for the lanes of a batch, :mod:`orchestrator.cosim.lane_kernels`)."""
    return (-damping * omega
            - friction * omega / math.sqrt(omega * omega + friction_speed * friction_speed))


@dataclass(frozen=True)
class Joint:
    """Stops and losses of one joint.

    ``stowed`` / ``deployed`` [rad] with deployed > stowed; ``latch``: lock at the deployed angle
    (else a unilateral stop); ``damping`` [N*m*s/rad] of a rotary damper; ``friction`` [N*m]
    Coulomb torque, regularised as F * w / sqrt(w^2 + friction_speed^2) (``friction_speed``
    [rad/s]) so that the step size, not a switching logic, sets the cost.
    """

    stowed: float
    deployed: float
    latch: bool = True
    damping: float = 0.0
    friction: float = 0.0
    friction_speed: float = 0.1

    def loss_torque(self, omega: float) -> float:
        """Damper + friction torque on the joint [N*m] (opposes omega)."""
        if not (self.damping or self.friction):
            return 0.0
        return loss_torque(omega, self.damping, self.friction, self.friction_speed)
