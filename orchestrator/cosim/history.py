"""The recorded histories of a run: its channels (name, shape, units, meaning) and their rows.

A channel is one recorded quantity per coupling step boundary: ``(n,)`` or, per joint axis,
``(n, 2)`` (column 0: axis 1, the non-fixed joint; column 1: axis 2, the fixed joint). The
results schema (:mod:`orchestrator.io.schema`) stores them as the datasets of a case group and
takes their units and descriptions from here; this module sits in the cosim layer so that the
loop and the batched lanes record by name without importing ``io``.

Signs: angles, rates and accelerations are positive towards deployment; a moment or torque is
positive when it drives its joint towards deployment; a work integral is the work done on the
wing about that axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Channel:
    """One recorded channel.

    ``columns`` 1: shape (n,); 2: shape (n, 2), one column per joint axis. ``dtype`` is the
    stored numpy dtype (rows are recorded as floats and cast once at the end)."""

    name: str
    columns: int
    units: str
    description: str
    dtype: str = "f8"

    @property
    def shape(self) -> str:
        return "(n,)" if self.columns == 1 else f"(n, {self.columns})"


TIME = Channel("t", 1, "s", "time of the step boundary (row n: t_n = n dt)")

CHANNEL_LIST: tuple[Channel, ...] = (
    Channel("theta", 2, "rad", "joint angles (0 stowed)"),
    Channel("omega", 2, "rad/s", "joint rates"),
    Channel("alpha", 2, "rad/s^2", "joint accelerations under the moments of the row"),
    Channel("hinge_moment_aero", 2, "N*m",
            "aerodynamic hinge moments used from t_n on (the backend's answer at the state)"),
    Channel("torque_drive", 2, "N*m", "drive torques of the drive laws"),
    Channel("torque_joint", 2, "N*m",
            "joint loss torques (damping, friction) of a free joint (0 otherwise)"),
    Channel("reaction_torque", 2, "N*m",
            "torque the lock or stop supplies to a joint that is not free (0 when free)"),
    Channel("joint_status", 2, "1",
            "joint state: 0 held, 1 free, 2 latched, 3 on the stowed stop, 4 on a "
            "non-latching deployed stop", "i1"),
    Channel("work_drive", 2, "J", "work of the drive torques since t = 0"),
    Channel("work_aero", 2, "J", "work of the aerodynamic hinge moments since t = 0"),
    Channel("work_joint", 2, "J", "work of the joint torques since t = 0"),
    Channel("work_gravity", 2, "J",
            "work of gravity since t = 0 (trapezoidal in time of -G_i omega_i)"),
    Channel("energy", 1, "J", "kinetic plus potential energy of the chain"),
    Channel("coupling_iterations", 1, "1",
            "backend queries of the coupling step ending at the row (1: explicit)", "i4"),
    Channel("coupling_residual", 1, "N*m",
            "last fixed-point residual |Q~ - Q^k| of the step (0: explicit)"),
)

# name -> (columns, units), in recording order (the historical public view)
CHANNELS: dict[str, tuple[int, str]] = {c.name: (c.columns, c.units) for c in CHANNEL_LIST}
BY_NAME: dict[str, Channel] = {c.name: c for c in (TIME, *CHANNEL_LIST)}


# One recorded row, by name: t, the chain state y (angles, rates, then the drive, aero and joint
# work per axis), the joint states, the hinge moments, the integrator's loads (accelerations,
# drive, joint and reaction torques), energy and gravity moments, the coupling statistics; the
# order of :func:`history_row`'s arguments. :func:`history_arrays` makes the channels by name.
ROW: tuple[str, ...] = (
    "t", "theta_1", "theta_2", "omega_1", "omega_2", "work_drive_1", "work_drive_2",
    "work_aero_1", "work_aero_2", "work_joint_1", "work_joint_2", "joint_status_1",
    "joint_status_2", "hinge_moment_aero_1", "hinge_moment_aero_2", "alpha_1", "alpha_2",
    "torque_drive_1", "torque_drive_2", "torque_joint_1", "torque_joint_2",
    "reaction_torque_1", "reaction_torque_2", "energy", "gravity_1", "gravity_2",
    "coupling_iterations", "coupling_residual")
ROW_INDEX: dict[str, int] = {name: k for k, name in enumerate(ROW)}
ROW_WIDTH = len(ROW)
_STATE = 10   # entries of the chain state y


def history_row(t, y, status, Q, loads, energy_and_gravity, iters, resid) -> tuple:
    """The recorded values at one step boundary, in :data:`ROW` order.

    ``y`` is the chain state (theta1, theta2 [rad], omega1, omega2 [rad/s], then the drive,
    aero and joint work [J] per axis), ``status`` the joint states, ``Q`` the hinge moments
    [N*m], ``loads`` :meth:`~orchestrator.cosim.integrator.ChainIntegrator.loads` at
    (y, status, Q) (a1, a2, td1, td2, tj1, tj2, R1, R2) and ``energy_and_gravity`` the
    dynamics' (E [J], G1, G2 [N*m]) at y (the lanes of a batch write the same row in a
    compiled kernel, ``lane_kernels.record``, channel by channel:
    :mod:`~orchestrator.cosim.lane_history`).
    """
    return (t, *y[:_STATE], *status, *Q, *loads, *energy_and_gravity, iters, resid)


#: per channel (``t``, then :data:`CHANNEL_LIST`): name, dtype and its columns of :data:`ROW`
#: (one per axis; None for work_gravity, which is computed), and whether it is (n,)
_PLAN: tuple[tuple[str, str, tuple[int, ...] | None, bool], ...] = tuple(
    (ch.name, ch.dtype, None if ch.name == "work_gravity" else
     (ROW_INDEX[ch.name],) if ch.columns == 1 else
     tuple(ROW_INDEX[f"{ch.name}_{i}"] for i in range(1, ch.columns + 1)), ch.columns == 1)
    for ch in (TIME, *CHANNEL_LIST))
_GRAVITY_POWER = tuple((ROW_INDEX[f"gravity_{i}"], ROW_INDEX[f"omega_{i}"]) for i in (1, 2))


def work_integral(power: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Work [J] since t[0] of ``power`` [W] sampled at the times ``t`` (n,) [s], (n,) or
    (n, k): the trapezoidal rule over the steps, accumulated in row order from 0 (the batch's
    ``lane_kernels.channels`` sums the same terms in the same order)."""
    power = np.asarray(power, dtype=float)
    out = np.zeros_like(power)
    if len(power) > 1:
        dt = np.diff(t).reshape((-1,) + (1,) * (power.ndim - 1))
        out[1:] = np.cumsum(0.5 * (power[1:] + power[:-1]) * dt, axis=0)
    return out


def history_arrays(table: np.ndarray) -> dict[str, np.ndarray]:
    """``RunResult.arrays`` (``t`` and every channel of :data:`CHANNEL_LIST`, in its dtype;
    each a C-contiguous array of its own) from the (n, ROW_WIDTH) table of :func:`history_row`
    rows. ``work_gravity`` [J] is the trapezoidal integral over the steps of the gravity power
    -G_i omega_i.

    The table is not copied first: every channel is filled column by column (one-dimensional
    copies: numpy copies or sums a two-column slice of the wide table row by row, ~5x
    slower)."""
    table = np.asarray(table, dtype=float).reshape(-1, ROW_WIDTH)
    n = len(table)
    out = {}
    for name, dtype, cols, single in _PLAN:
        if single:
            out[name] = table[:, cols[0]].astype(dtype)
            continue
        if cols is None:
            arr = np.zeros((n, 2))
            for k, (g, w) in enumerate(_GRAVITY_POWER):
                arr[:, k] = work_integral(-table[:, g] * table[:, w], out["t"])
        else:
            arr = np.empty((n, len(cols)), dtype)
            for k, c in enumerate(cols):
                arr[:, k] = table[:, c]
        out[name] = arr
    return out
