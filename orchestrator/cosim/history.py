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


def _columns() -> dict[str, slice]:
    out, col = {TIME.name: slice(0, 1)}, 1
    for c in CHANNEL_LIST:
        out[c.name] = slice(col, col + c.columns)
        col += c.columns
    return out


COLUMNS: dict[str, slice] = _columns()   # columns of each channel in a recorded row
ROW_WIDTH = COLUMNS[CHANNEL_LIST[-1].name].stop   # t, then the channels in order


def history_row(t, y, status, Q, loads, energy_and_gravity, iters, resid) -> tuple:
    """The recorded values at one step boundary, laid out by :data:`COLUMNS`.

    ``y`` is the chain state (theta1, theta2, omega1, omega2, then the drive, aero and joint
    work per axis), ``status`` the joint states, ``Q`` the hinge moments [N*m], ``loads``
    :meth:`~orchestrator.cosim.integrator.ChainIntegrator.loads` at (y, status, Q) and
    ``energy_and_gravity`` the dynamics' (E, G1, G2) at y. Works on floats (one run) or on
    arrays (lanes of a batch). The ``work_gravity`` columns hold the gravity power
    -G_i omega_i here; :func:`history_arrays` integrates them over the steps (trapezoidal).
    """
    a1, a2, td1, td2, tj1, tj2, R1, R2 = loads
    energy, G1, G2 = energy_and_gravity
    values = {"t": (t,), "theta": (y[0], y[1]), "omega": (y[2], y[3]), "alpha": (a1, a2),
              "hinge_moment_aero": (Q[0], Q[1]), "torque_drive": (td1, td2),
              "torque_joint": (tj1, tj2), "reaction_torque": (R1, R2),
              "joint_status": (status[0], status[1]), "work_drive": (y[4], y[5]),
              "work_aero": (y[6], y[7]), "work_joint": (y[8], y[9]),
              "work_gravity": (-G1 * y[2], -G2 * y[3]), "energy": (energy,),
              "coupling_iterations": (iters,), "coupling_residual": (resid,)}
    return tuple(v for name in COLUMNS for v in values[name])


def history_arrays(table: np.ndarray) -> dict[str, np.ndarray]:
    """``RunResult.arrays`` (``t`` and every channel, in its dtype) from the (n, ROW_WIDTH)
    table of :func:`history_row` rows."""
    table = np.array(table, dtype=float).reshape(-1, ROW_WIDTH)
    t, gravity = table[:, COLUMNS["t"]][:, 0], COLUMNS["work_gravity"]
    power = table[:, gravity]
    work = np.zeros_like(power)
    if len(t) > 1:
        work[1:] = np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t)[:, None], axis=0)
    table[:, gravity] = work
    out = {}
    for name, cols in COLUMNS.items():
        block = table[:, cols]
        ch = BY_NAME[name]
        arr = block.copy() if ch.columns > 1 else block[:, 0].copy()
        out[name] = arr if ch.dtype == "f8" else arr.astype(ch.dtype)
    return out
