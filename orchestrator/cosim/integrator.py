"""Fixed-step RK4 integration of the chain with joint locks, stops and latch events.

The state is a tuple of ten floats::

    (theta1, theta2, omega1, omega2, W_drive1, W_drive2, W_aero1, W_aero2, W_joint1, W_joint2)

angles [rad], rates [rad/s], and the work done on each axis [J] by the drive, the aero hinge
moment and the joint losses (damper, friction), integrated with the motion so that every run
carries its own energy balance::

    E(t) - E(0) = sum(W_drive + W_aero + W_joint) - (energy absorbed by latch impacts)

The aero hinge moment over a step is the linear function ``Q(t) = Q0 + dQ (t - t0) / dt_c``
supplied by the coupling loop (``dQ = 0`` for explicit coupling: moments held over the step).

Events (an axis reaching its deployed latch or falling back on its stowed stop, or crossing the
angle that ends a stage of its deployment sequence) are located inside the step: a cubic Hermite
guess refined by Newton iterations on RK4 sub-steps, so the event state is the integrator's own
state at the event time (to 1e-13 rad), not a step boundary. A latch is a perfectly plastic
impact: the latching rate drops to zero while the generalized momentum of the other axis is
conserved; the kinetic energy lost is reported. Which axes are driven when, and which event
releases the next one, is the mode's :class:`~orchestrator.cosim.sequences.Sequence`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from .joints import DriveLaw, Joint, JointStatus, Mode
from .sequences import Sequence, sequence_of

State = tuple[float, ...]
Load = tuple[float, float, float, float, float, float]  # (t0, dt_c, Q0_1, Q0_2, dQ_1, dQ_2)

_FREE = JointStatus.FREE
_DRIVEN = (JointStatus.FREE, JointStatus.STOP_LOW, JointStatus.STOP_HIGH)
_EVENT_TOL = 1e-13  # rad
#: contacts in one step beyond which a run fails (:class:`ChatterError`) instead of going on
MAX_CONTACTS_PER_STEP = 1000


class ChatterError(RuntimeError):
    """An axis chatters on a stop: more than :data:`MAX_CONTACTS_PER_STEP` contacts inside one
    step (loads so large that the stop's release test and the acceleration disagree at
    round-off level); the run fails with this reason."""


@dataclass
class Event:
    """A latch or stop contact of one axis."""

    time: float          # s
    axis: int            # 0 = axis 1, 1 = axis 2
    kind: str            # 'latch', 'stop_high', 'stop_low', 'release'
    omega: float         # rate of the axis just before contact [rad/s]
    energy: float        # kinetic energy absorbed by the contact [J]
    theta: tuple[float, float] = (math.nan, math.nan)  # both angles at the event [rad]


class Contact(NamedTuple):
    """Where :meth:`ChainIntegrator.advance` stopped: time [s], axis (0, 1), event kind."""

    time: float
    axis: int
    kind: str


@dataclass
class ChainState:
    """Mutable integration state: the float tuple plus joint statuses and the event log."""

    y: State
    status: list[JointStatus]
    events: list[Event] = field(default_factory=list)
    arrival: list[float] = field(default_factory=lambda: [math.nan, math.nan])


class ChainIntegrator:
    """RK4 stepper of ``M q'' + b = tau_drive + tau_joint + Q_aero`` with locks.

    ``dynamics`` provides ``terms(theta1, theta2, omega1, omega2) -> (M11, M12, M22, b1, b2)``;
    ``mode`` is a :class:`Mode` without parameters or a resolved
    :class:`~orchestrator.cosim.sequences.Sequence` (``sequence_of(mode, spec fields)``).
    """

    def __init__(self, dynamics, joints: tuple[Joint, Joint], drives: tuple[DriveLaw, DriveLaw],
                 mode: Mode | Sequence):
        self.dynamics = dynamics
        self.joints = joints
        self.drives = drives
        self.sequence = mode if isinstance(mode, Sequence) else sequence_of(mode)
        self.mode = Mode(self.sequence.name)
        #: per axis, the angle [rad] whose crossing ends a stage (inf: none)
        seq = self.sequence
        self.travel_angles = tuple(min(
            (seq.trigger_angle(k, joints) for k, s in enumerate(seq.stages)
             if s.until is not None and s.until.axis == i and s.until.fraction != 1.0),
            default=math.inf) for i in (0, 1))
        self._travel = any(math.isfinite(a) for a in self.travel_angles)

    # -- state set-up -------------------------------------------------------------------------
    def initial_state(self) -> ChainState:
        """Both axes at their stowed angles at rest; the mode's first axes are released."""
        j = self.joints
        y = (j[0].stowed, j[1].stowed, 0.0, 0.0) + (0.0,) * 6
        st = ChainState(y=y, status=[JointStatus.HELD, JointStatus.HELD])
        for i in self.sequence.first_axes:
            self._release(st, i, 0.0)
        return st

    # -- right-hand side -----------------------------------------------------------------------
    def loads(self, y: State, status, Q1: float, Q2: float):
        """Accelerations, drive, joint-loss and reaction torques at one state.

        Returns ``(a1, a2, td1, td2, tj1, tj2, R1, R2)``: R is the torque supplied by the lock of a
        locked axis (0 for a free axis) so that its equation of motion holds with zero acceleration.
        """
        th1, th2, w1, w2 = y[0], y[1], y[2], y[3]
        M11, M12, M22, b1, b2 = self.dynamics.terms(th1, th2, w1, w2)
        s1, s2 = status
        td1 = self.drives[0](w1) if s1 in _DRIVEN else 0.0
        td2 = self.drives[1](w2) if s2 in _DRIVEN else 0.0
        tj1 = self.joints[0].loss_torque(w1) if s1 == _FREE else 0.0
        tj2 = self.joints[1].loss_torque(w2) if s2 == _FREE else 0.0
        f1 = td1 + tj1 + Q1 - b1
        f2 = td2 + tj2 + Q2 - b2
        a1, a2, R1, R2 = joint_accelerations(M11, M12, M22, f1, f2, s1 == _FREE, s2 == _FREE)
        return a1, a2, td1, td2, tj1, tj2, R1, R2

    def _rhs(self, y: State, t: float, load: Load, status) -> State:
        """d(state)/dt; the hot path (same algebra as :meth:`loads`, without reactions)."""
        t0, dtc, q1, q2, dq1, dq2 = load
        if dq1 or dq2:
            x = (t - t0) / dtc
            q1 += dq1 * x
            q2 += dq2 * x
        w1, w2 = y[2], y[3]
        M11, M12, M22, b1, b2 = self.dynamics.terms(y[0], y[1], w1, w2)
        s1, s2 = status
        td1 = td2 = tj1 = tj2 = 0.0
        if s1 == _FREE:
            td1 = self.drives[0](w1)
            tj1 = self.joints[0].loss_torque(w1)
        if s2 == _FREE:
            td2 = self.drives[1](w2)
            tj2 = self.joints[1].loss_torque(w2)
        a1, a2, _, _ = joint_accelerations(M11, M12, M22, td1 + tj1 + q1 - b1,
                                           td2 + tj2 + q2 - b2, s1 == _FREE, s2 == _FREE)
        return (w1, w2, a1, a2, td1 * w1, td2 * w2, q1 * w1, q2 * w2, tj1 * w1, tj2 * w2)

    def _rk4(self, y: State, t: float, h: float, load: Load, status) -> State:
        k1 = self._rhs(y, t, load, status)
        hh = 0.5 * h
        k2 = self._rhs([a + hh * b for a, b in zip(y, k1)], t + hh, load, status)
        k3 = self._rhs([a + hh * b for a, b in zip(y, k2)], t + hh, load, status)
        k4 = self._rhs([a + h * b for a, b in zip(y, k3)], t + h, load, status)
        h6 = h / 6.0
        return tuple([a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                      for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)])

    # -- stepping with events ------------------------------------------------------------------
    def advance(self, st: ChainState, t: float, h: float, load: Load,
                until_contact: bool = False) -> Contact | None:
        """Advance ``st`` in place from ``t`` by ``h`` [s], handling every event inside.

        ``until_contact``: stop at the first latch or stop contact instead, leaving ``st`` at the
        pre-impact state there (the axis exactly on its stop, its rate not yet zeroed) and
        returning the :class:`Contact`; :meth:`impact` then applies it. None if no contact.
        Crossing a stage's travel angle (``travel_angles``) is no contact: the next stage's axes
        are released there and the step goes on."""
        t_end = t + h
        self.check_stops(st, t, load)
        t_start, contacts = t, 0
        while t_end - t > 1e-15:
            y1 = self._rk4(st.y, t, t_end - t, load, st.status)
            hit = self._first_crossing(st, y1, t_end - t)
            if hit is None:
                st.y = y1
                return None
            s, axis, target, kind = hit
            tau = self._locate(st, t, t_end - t, load, axis, target, s)
            ye = list(self._rk4(st.y, t, tau, load, st.status))
            ye[axis] = target
            st.y = tuple(ye)
            t += tau
            if kind == "travel":   # a stage ends without impact: not a contact
                self._end_stage(st, t, axis, arrived=False)
                self.check_stops(st, t, load)
                continue
            if until_contact:
                return Contact(t, axis, kind)
            contacts += 1
            if contacts > MAX_CONTACTS_PER_STEP:
                raise ChatterError(
                    f"axis {axis + 1} chatters on its {kind.replace('_', ' ')}: more than "
                    f"{MAX_CONTACTS_PER_STEP} contacts in the step from t={t_start:.6g} s "
                    f"(the last at t={t:.17g} s); the loads press it against the stop beyond "
                    "what the integrator resolves")
            self.impact(st, Contact(t, axis, kind), load)
        return None

    def impact(self, st: ChainState, contact: Contact, load: Load) -> None:
        """Apply ``contact`` to the pre-impact state ``st`` (plastic impact, mode logic), then
        release the axes whose stop would have to pull under ``load``."""
        self._contact(st, contact.time, contact.axis, contact.kind)
        self.check_stops(st, contact.time, load)

    def apply_impulse(self, st: ChainState, j1: float, j2: float) -> None:
        """Apply the generalized impulse (j1, j2) [N*m*s] of the aero hinge moments (positive
        about each joint's axis, as the moments) to the joint rates [rad/s] of ``st`` as it
        stands (angles, statuses): the constrained chain's response, :func:`joint_accelerations`
        with J in place of the forces (a free axis takes it, a locked one's lock absorbs it).
        Axis i's aero work [J] grows by ``j_i`` times its mean rate across the change, so the
        energy balance stays exact (a locked axis is at rest: its lock does no work). The
        angles do not move. ``st.y`` changes in place; no event is logged. Explicit coupling's
        re-drive after a contact (:func:`~orchestrator.cosim.loop.redrive_impulse`) is applied
        with it."""
        if not (j1 or j2):
            return
        y = list(st.y)
        M11, M12, M22, _, _ = self.dynamics.terms(y[0], y[1], 0.0, 0.0)
        dw1, dw2, _, _ = joint_accelerations(M11, M12, M22, j1, j2, st.status[0] == _FREE,
                                             st.status[1] == _FREE)
        y[2], y[3], dW1, dW2 = impulse_update(j1, j2, y[2], y[3], dw1, dw2)
        y[6] += dW1
        y[7] += dW2
        st.y = tuple(y)

    def _first_crossing(self, st: ChainState, y1: State, h: float):
        """Earliest crossing (s, axis, target angle, kind) between st.y and y1; s in [0, 1] is the
        Hermite estimate of the crossing as a fraction of the step."""
        best = None
        travel = self._travel_axis(st) if self._travel else None
        for i in (0, 1):
            if st.status[i] != _FREE:
                continue
            j = self.joints[i]
            if i == travel and st.y[i] < self.travel_angles[i] <= y1[i]:
                cand = (self.travel_angles[i], "travel")
            elif y1[i] >= j.deployed:
                cand = (j.deployed, "latch" if j.latch else "stop_high")
            elif y1[i] < j.stowed:
                cand = (j.stowed, "stop_low")
            else:
                continue
            s = _hermite_root(st.y[i] - cand[0], st.y[2 + i] * h, y1[i] - cand[0], y1[2 + i] * h)
            if best is None or s < best[0]:
                best = (s, i, cand[0], cand[1])
        return best

    def _locate(self, st: ChainState, t: float, h: float, load: Load, axis: int,
                target: float, s: float) -> float:
        """Event time offset tau in [0, h]: Newton on theta(rk4(y, tau)) = target from the
        Hermite guess ``s * h``."""
        y0 = st.y
        tau = min(max(s, 0.0), 1.0) * h
        for _ in range(30):
            ye = self._rk4(y0, t, tau, load, st.status)
            err = ye[axis] - target
            rate = ye[2 + axis]
            if abs(err) < _EVENT_TOL or rate == 0.0:
                break
            tau = min(max(tau - err / rate, 0.0), h)
        return tau

    def _contact(self, st: ChainState, t: float, axis: int, kind: str) -> None:
        """Plastic impact of ``axis`` at time ``t``; mode logic for the other axis."""
        y = list(st.y)
        other = 1 - axis
        w = y[2 + axis]
        M11, M12, M22, _, _ = self.dynamics.terms(y[0], y[1], 0.0, 0.0)
        M = ((M11, M12), (M12, M22))
        ke_before = rate_energy(M11, M12, M22, y[2], y[3])
        y[2 + axis] = 0.0
        if st.status[other] == _FREE:
            # generalized momentum of the free axis is conserved through the impact
            y[2 + other] += M[other][axis] * w / M[other][other]
        ke_after = rate_energy(M11, M12, M22, y[2], y[3])
        st.y = tuple(y)
        st.events.append(Event(time=t, axis=axis, kind=kind, omega=w,
                               energy=ke_before - ke_after, theta=(y[0], y[1])))
        if kind == "stop_low":
            st.status[axis] = JointStatus.STOP_LOW
            return
        st.status[axis] = JointStatus.LATCHED if kind == "latch" else JointStatus.STOP_HIGH
        if math.isnan(st.arrival[axis]):
            st.arrival[axis] = t
        self._end_stage(st, t, axis, arrived=True)

    def _stage(self, st: ChainState) -> int:
        """The current stage of the sequence (from which axes are still held)."""
        return self.sequence.stage_of(tuple(s == JointStatus.HELD for s in st.status))

    def _travel_axis(self, st: ChainState) -> int | None:
        """The axis whose crossing of ``travel_angles`` ends the current stage, if any."""
        until = self.sequence.stages[self._stage(st)].until
        return None if until is None or until.fraction == 1.0 else until.axis

    def _end_stage(self, st: ChainState, t: float, axis: int, arrived: bool) -> None:
        """``axis`` arrived at its deployed angle (``arrived``) or crossed its travel angle at
        ``t``: if that is the current stage's trigger, release the next stage's axes."""
        k = self._stage(st)
        until = self.sequence.stages[k].until
        if until is None or until.axis != axis or (until.fraction == 1.0) != arrived:
            return
        for i in self.sequence.released_after(k):
            self._release(st, i, t)

    def _release(self, st: ChainState, axis: int, t: float) -> None:
        """Start driving ``axis`` (mode logic); it rests on its stowed stop until pushed off."""
        st.status[axis] = JointStatus.STOP_LOW
        st.events.append(Event(time=t, axis=axis, kind="release", omega=0.0, energy=0.0,
                               theta=(st.y[0], st.y[1])))

    def check_stops(self, st: ChainState, t: float, load: Load) -> None:
        """Free axes resting on a unilateral stop whose reaction would have to pull."""
        for i in (0, 1):
            s = st.status[i]
            if s not in (JointStatus.STOP_LOW, JointStatus.STOP_HIGH):
                continue
            t0, dtc, q1, q2, dq1, dq2 = load
            x = (t - t0) / dtc
            R = self.loads(st.y, st.status, q1 + dq1 * x, q2 + dq2 * x)[6 + i]
            if (s == JointStatus.STOP_LOW and R < 0.0) or (s == JointStatus.STOP_HIGH and R > 0.0):
                st.status[i] = _FREE


def joint_accelerations(M11: float, M12: float, M22: float, f1: float, f2: float,
                        free1: bool, free2: bool) -> tuple[float, float, float, float]:
    """(a1 [rad/s^2], a2, R1 [N*m], R2) of ``M a = f + R`` with the axes that are not free held:
    a free axis has R = 0, a held one a = 0 and the reaction R its lock supplies. ``f`` [N*m]
    is drive + joint loss + aero - b per axis. (The lanes of a batch run this compiled.)"""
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
    aero work [J] of it: the impulse times the mean rate across the change. (The batch lanes
    apply impulses with this function too.)"""
    n1, n2 = w1 + dw1, w2 + dw2
    return n1, n2, 0.5 * j1 * (w1 + n1), 0.5 * j2 * (w2 + n2)


def rate_energy(M11: float, M12: float, M22: float, w1: float, w2: float) -> float:
    """Kinetic energy 1/2 w^T M w [J] as an impact's energy loss is computed (the event log;
    the batch lanes log theirs with this function too, so the numbers are the same)."""
    return 0.5 * (M11 * w1 ** 2 + 2 * M12 * w1 * w2 + M22 * w2 ** 2)


def _hermite_root(f0: float, d0: float, f1: float, d1: float) -> float:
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
