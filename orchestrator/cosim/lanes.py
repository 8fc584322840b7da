"""Many chains advanced together: the lanes of a batch, RK4 as numpy arrays.

A lane is one :class:`~orchestrator.cosim.integrator.ChainIntegrator` (its drives, joints, mode
and dynamics). The lanes' states are the scalar state tuples as the columns of an array::

    Y (10, n): theta1, theta2 [rad], omega1, omega2 [rad/s], W_drive1, W_drive2, W_aero1,
               W_aero2, W_joint1, W_joint2 [J]        (row i = element i of the tuple)
    S (2, n):  JointStatus codes of axis 1 and axis 2 (int8)
    Q (2, n):  aero hinge moments held over the step [N*m] (explicit coupling)

:class:`LaneIntegrator` repeats the scalar arithmetic operation for operation (the dynamics
``terms`` with ``xp=numpy``, :func:`~orchestrator.cosim.joints.loss_torque`,
:func:`~orchestrator.cosim.joints.motor_torque`, the same RK4 stages), so a step without an event
gives each lane the scalar integrator's numbers. A step inside which a free axis reaches its
latch or a stop, or crosses the angle that ends a stage of its deployment sequence, is finished,
from the state at its start, by the scalar event location, plastic impacts and mode transitions:
for a few such lanes in the step (or any lane with a stage-ending angle) each lane's own
``ChainIntegrator.advance``, for many (:data:`~orchestrator.cosim.lane_events.MIN_LANES`) the
same operations on the lanes as arrays (:mod:`~orchestrator.cosim.lane_events`). Stop releases
(a unilateral stop whose reaction would have to pull) are decided here with the scalar reaction
algebra.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from . import lane_events
from .integrator import ChainIntegrator, ChainState
from .joints import JointStatus, loss_torque, motor_torque

FREE = int(JointStatus.FREE)
STOP_LOW = int(JointStatus.STOP_LOW)
STOP_HIGH = int(JointStatus.STOP_HIGH)
_STATUS = tuple(JointStatus)


def object_array(items: Sequence) -> np.ndarray:
    """(n,) array of the objects ``items`` (taking lanes from it is one numpy call)."""
    out = np.empty(len(items), dtype=object)
    for k, item in enumerate(items):
        out[k] = item
    return out


def stack_dynamics(models: Sequence):
    """One dynamics object for all lanes: the shared one if every lane has the same model, else
    the same class with each coefficient an (n,) array (lane k: element k)."""
    first = models[0]
    if all(m is first or m == first for m in models):
        return first
    kinds = {(type(m), getattr(m, "synchronous", None)) for m in models}
    if len(kinds) > 1:
        raise ValueError("lanes of one batch need the same dynamics model")

    def stack(values):
        if isinstance(values[0], tuple):
            return tuple(stack([v[i] for v in values]) for i in range(len(values[0])))
        if isinstance(values[0], bool):
            return values[0]
        return np.array(values, dtype=float)

    return dataclasses.replace(first, **{f.name: stack([getattr(m, f.name) for m in models])
                                         for f in dataclasses.fields(first)})


def _take_dynamics(model, keep: np.ndarray):
    """The lanes ``keep`` of a stacked dynamics (:func:`stack_dynamics`)."""
    def take(v):
        if isinstance(v, tuple):
            return tuple(take(x) for x in v)
        return v[keep] if isinstance(v, np.ndarray) else v

    return dataclasses.replace(model, **{f.name: take(getattr(model, f.name))
                                         for f in dataclasses.fields(model)})


@dataclasses.dataclass(frozen=True)
class _Masks:
    """Which lanes drive, lose and accelerate which axis (statuses are fixed over a step).

    ``pattern`` names the one status case all lanes are in ('both', 'only1', 'only2', 'none'),
    or 'mixed': a uniform batch skips the per-lane selections (same numbers, fewer operations).
    """

    free: np.ndarray     # (2, n) bool: FREE
    driven: np.ndarray   # (2, n) bool: FREE or on a unilateral stop (drive pushes on the stop)
    both: np.ndarray     # (n,) both axes free
    only: tuple          # (axis 1 alone free, axis 2 alone free)
    none: np.ndarray     # (n,) neither free
    pattern: str
    cache: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def of(cls, S: np.ndarray) -> _Masks:
        free = S == FREE
        driven = free | (S == STOP_LOW) | (S == STOP_HIGH)
        both, none = free[0] & free[1], ~(free[0] | free[1])
        only = (free[0] & ~free[1], free[1] & ~free[0])
        cases = [name for name, mask in (("both", both), ("only1", only[0]),
                                         ("only2", only[1]), ("none", none)) if mask.any()]
        return cls(free=free, driven=driven, both=both, only=only, none=none,
                   pattern=cases[0] if len(cases) == 1 else "mixed")


class LaneIntegrator:
    """The vectorised twin of n ``ChainIntegrator`` objects (see the module docstring)."""

    def __init__(self, integrators: Sequence[ChainIntegrator]):
        self.integrators = object_array(integrators)
        self.dynamics = stack_dynamics([ig.dynamics for ig in self.integrators])
        self._stacked = self.dynamics is not self.integrators[0].dynamics

        def per_axis(get):
            return [[get(ig, i) for ig in self.integrators] for i in (0, 1)]

        # (parameter, axis, lane), one array so that taking lanes is one call
        self._params = np.array([
            per_axis(lambda ig, i: ig.joints[i].stowed),
            per_axis(lambda ig, i: ig.joints[i].deployed),
            per_axis(lambda ig, i: ig.joints[i].damping),
            per_axis(lambda ig, i: ig.joints[i].friction),
            per_axis(lambda ig, i: ig.joints[i].friction_speed),
            per_axis(lambda ig, i: ig.drives[i].torque),
            per_axis(lambda ig, i: ig.drives[i].stall_torque),
            per_axis(lambda ig, i: ig.drives[i].free_speed),
            per_axis(lambda ig, i: ig.travel_angles[i])], dtype=float).reshape(9, 2, -1)
        self.motor = np.array(per_axis(lambda ig, i: ig.drives[i].kind != "constant"),
                              dtype=bool).reshape(2, -1)
        self._flags()

    def _flags(self) -> None:
        (self.stowed, self.deployed, self.damping, self.friction, self.friction_speed,
         self.torque, self.stall_torque, self.free_speed, self.travel) = self._params
        self.lossy = (self.damping != 0.0) | (self.friction != 0.0)
        self._any_motor = self.motor.any(axis=1)
        self._any_loss = self.lossy.any(axis=1)
        self._any_travel = bool(np.isfinite(self.travel).any())

    def take(self, keep: np.ndarray) -> LaneIntegrator:
        """The lanes ``keep`` (indices into the current lanes), in that order."""
        out = object.__new__(LaneIntegrator)
        out.integrators = self.integrators[keep]
        out._stacked = self._stacked
        out.dynamics = _take_dynamics(self.dynamics, keep) if self._stacked else self.dynamics
        out._params = self._params[:, :, keep]
        out.motor = self.motor[:, keep]
        out._flags()
        return out

    def __len__(self) -> int:
        return len(self.integrators)

    @staticmethod
    def masks(S: np.ndarray) -> _Masks:
        """The status masks of a step taken with statuses S (2, n)."""
        return _Masks.of(S)

    # -- torques and accelerations ------------------------------------------------------------
    def _drive(self, i: int, omega: np.ndarray, m: _Masks, which: str):
        """Drive torque of axis i [N*m] on the lanes where it acts (``which``: 'free' or
        'driven' axes of the masks), else 0 (``DriveLaw.__call__``)."""
        on = getattr(m, which)[i]
        if not self._any_motor[i]:  # constant torques: once per step
            key = (i, which)
            if key not in m.cache:
                m.cache[key] = np.where(on, self.torque[i], 0.0)
            return m.cache[key]
        tau = np.where(self.motor[i], motor_torque(self.stall_torque[i], self.free_speed[i],
                                                   omega), self.torque[i])
        return np.where(on, tau, 0.0)

    def _loss(self, i: int, omega: np.ndarray, free: np.ndarray):
        """Damper + friction torque of axis i where free (``Joint.loss_torque``)."""
        if not self._any_loss[i]:
            return 0.0
        tau = loss_torque(omega, self.damping[i], self.friction[i], self.friction_speed[i],
                          np.sqrt)
        return np.where(free & self.lossy[i], tau, 0.0)

    def _accelerations(self, y, m: _Masks, Q, driven):
        """(a1, a2, td1, td2, tj1, tj2, f1, f2, M12) with ``ChainIntegrator.loads`` algebra;
        ``driven`` ('free' or 'driven') selects the axes whose drive acts."""
        w1, w2 = y[2], y[3]
        M11, M12, M22, b1, b2 = self.dynamics.terms(y[0], y[1], w1, w2, np)
        td1 = self._drive(0, w1, m, driven)
        td2 = self._drive(1, w2, m, driven)
        tj1 = self._loss(0, w1, m.free[0])
        tj2 = self._loss(1, w2, m.free[1])
        f1 = td1 + tj1 + Q[0] - b1
        f2 = td2 + tj2 + Q[1] - b2
        zero = np.zeros_like(w1)
        if m.pattern == "only1":
            return f1 / M11, zero, td1, td2, tj1, tj2, f1, f2, M12
        if m.pattern == "only2":
            return zero, f2 / M22, td1, td2, tj1, tj2, f1, f2, M12
        if m.pattern == "none":
            return zero, zero, td1, td2, tj1, tj2, f1, f2, M12
        det = M11 * M22 - M12 * M12
        a1 = (M22 * f1 - M12 * f2) / det
        a2 = (M11 * f2 - M12 * f1) / det
        if m.pattern == "mixed":
            a1 = np.where(m.both, a1, np.where(m.only[0], f1 / M11, 0.0))
            a2 = np.where(m.both, a2, np.where(m.only[1], f2 / M22, 0.0))
        return a1, a2, td1, td2, tj1, tj2, f1, f2, M12

    def loads(self, Y: np.ndarray, S: np.ndarray, Q: np.ndarray) -> tuple:
        """``ChainIntegrator.loads`` per lane: (a1, a2, td1, td2, tj1, tj2, R1, R2), (n,) each."""
        m = _Masks.of(S)
        with np.errstate(all="ignore"):
            a1, a2, td1, td2, tj1, tj2, f1, f2, M12 = self._accelerations(Y, m, Q, "driven")
            R1 = np.where(m.only[1], M12 * a2 - f1, np.where(m.none, -f1, 0.0))
            R2 = np.where(m.only[0], M12 * a1 - f2, np.where(m.none, -f2, 0.0))
        n = Y.shape[1]
        return (a1, a2, td1 + np.zeros(n), td2 + np.zeros(n), tj1 + np.zeros(n),
                tj2 + np.zeros(n), R1, R2)

    def _rhs(self, y, m: _Masks, Q) -> np.ndarray:
        """d(state)/dt per lane (``ChainIntegrator._rhs`` with the moments held)."""
        w1, w2 = y[2], y[3]
        a1, a2, td1, td2, tj1, tj2, _, _, _ = self._accelerations(y, m, Q, "free")
        out = np.empty_like(y)
        out[0], out[1], out[2], out[3] = w1, w2, a1, a2
        out[4], out[5] = td1 * w1, td2 * w2
        out[6], out[7] = Q[0] * w1, Q[1] * w2
        out[8], out[9] = tj1 * w1, tj2 * w2
        return out

    def _rk4(self, y, h: float, m: _Masks, Q) -> np.ndarray:
        k1 = self._rhs(y, m, Q)
        hh = 0.5 * h
        k2 = self._rhs(y + hh * k1, m, Q)
        k3 = self._rhs(y + hh * k2, m, Q)
        k4 = self._rhs(y + h * k3, m, Q)
        h6 = h / 6.0
        return y + h6 * (k1 + 2.0 * (k2 + k3) + k4)

    # -- stepping -----------------------------------------------------------------------------
    def check_stops(self, Y: np.ndarray, S: np.ndarray, Q: np.ndarray) -> None:
        """``ChainIntegrator.check_stops`` per lane, in place on S (axis 1 first, as there)."""
        for i in (0, 1):
            low, high = S[i] == STOP_LOW, S[i] == STOP_HIGH
            if not (low.any() or high.any()):
                continue
            R = self.loads(Y, S, Q)[6 + i]
            S[i][(low & (R < 0.0)) | (high & (R > 0.0))] = FREE

    def advance(self, Y: np.ndarray, S: np.ndarray, arrival: np.ndarray, events: list,
                t: float, h: float, load: tuple, Q: np.ndarray) -> np.ndarray:
        """Advance every lane from ``t`` by ``h`` [s]; returns the new Y, updates S in place.

        ``load`` is the scalar load tuple without its moments, ``(t0, dt_c)``; ``Q`` (2, n) the
        held moments. Lanes whose step contains a contact are redone with the scalar event
        code (their own ``ChainIntegrator.advance``, or :mod:`.lane_events` when there are
        many; ``events[k]``: lane k's event list, ``arrival`` (2, n) updated in place).
        """
        S0 = S.copy()
        with np.errstate(all="ignore"):
            self.check_stops(Y, S, Q)
            m = _Masks.of(S)
            Y1 = self._rk4(Y, (t + h) - t, m, Q)   # the scalar step: t_end - t, rounded
        contact = m.free & ((Y1[:2] >= self.deployed) | (Y1[:2] < self.stowed))
        if self._any_travel:   # a stage may end inside the step (the scalar code decides)
            contact |= m.free & (Y[:2] < self.travel) & (Y1[:2] >= self.travel)
        cols = np.flatnonzero(contact[0] | contact[1])
        if len(cols) >= lane_events.MIN_LANES and not self._any_travel:
            lane_events.finish_contact_steps(self, cols, Y, Y1, S, arrival, events, t, h,
                                             load, Q)
            return Y1
        for k in cols:
            st = ChainState(y=tuple(Y[:, k].tolist()),
                            status=[_STATUS[S0[0, k]], _STATUS[S0[1, k]]], events=events[k],
                            arrival=arrival[:, k].tolist())
            self.integrators[k].advance(st, t, h, (load[0], load[1], float(Q[0, k]),
                                                   float(Q[1, k]), 0.0, 0.0))
            Y1[:, k] = st.y
            S[:, k] = [int(s) for s in st.status]
            arrival[:, k] = st.arrival
        return Y1
