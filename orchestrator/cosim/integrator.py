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

The step itself is the compiled step of the batch lanes (:mod:`orchestrator.cosim.lane_kernels`)
run on one lane: a scalar run and a batch lane take the same code, so their numbers are the
same. :class:`ChainIntegrator` holds the chain as that one lane's arrays
(:mod:`orchestrator.cosim.lane_layout`) and keeps the state as Python values between steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import lane_layout as layout
from .chain_laws import (
    CONTACT_KINDS,
    MAX_CONTACTS_PER_STEP,
    STEP_AT_CONTACT,
    STEP_DONE,
    STEP_LOG_FULL,
    rate_energy,
)
from .joints import DriveLaw, Joint, JointStatus, Mode
from .sequences import Sequence, sequence_of

State = tuple[float, ...]
Load = tuple[float, float, float, float, float, float]  # (t0, dt_c, Q0_1, Q0_2, dQ_1, dQ_2)

_STATUS = {int(s): s for s in JointStatus}
#: event kinds by the code of an event row (the contact codes, then a release)
_EVENT_KINDS = (*CONTACT_KINDS, "release")
#: event rows a step starts with room for (a step with more runs again with twice the room)
_LOG_ROWS = 16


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

    ``dynamics`` is a :class:`~orchestrator.physics.dynamics.FullDynamics` or
    :class:`~orchestrator.physics.dynamics.PaperDynamics` (the compiled step evaluates its
    terms from the coefficients); ``mode`` is a :class:`Mode` without parameters or a resolved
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
        self._arrays = None   # (model code, C, P, G), on first use (_lane)

    # -- state set-up -------------------------------------------------------------------------
    def initial_state(self) -> ChainState:
        """Both axes at their stowed angles at rest; the mode's first axes are released."""
        j = self.joints
        y = (j[0].stowed, j[1].stowed, 0.0, 0.0) + (0.0,) * 6
        st = ChainState(y=y, status=[JointStatus.HELD, JointStatus.HELD])
        for i in self.sequence.first_axes:
            self._release(st, i, 0.0)
        return st

    def _lane(self) -> tuple:
        """(model code, C, P, G): this chain as the one lane of the compiled step."""
        if self._arrays is None:
            self._arrays = layout.lane_arrays([self])
        return self._arrays

    def loads(self, y: State, status, Q1: float, Q2: float):
        """Accelerations, drive, joint-loss and reaction torques at one state.

        Returns ``(a1, a2, td1, td2, tj1, tj2, R1, R2)``: R is the torque supplied by the lock of a
        locked axis (0 for a free axis) so that its equation of motion holds with zero acceleration.
        """
        model, C, P, _ = self._lane()
        return _kernels().loads_lane(model, C, P, 0, np.array(y, dtype=float), int(status[0]),
                                     int(status[1]), float(Q1), float(Q2))

    # -- stepping with events ------------------------------------------------------------------
    def advance(self, st: ChainState, t: float, h: float, load: Load,
                until_contact: bool = False) -> Contact | None:
        """Advance ``st`` in place from ``t`` by ``h`` [s], handling every event inside.

        ``until_contact``: stop at the first latch or stop contact instead, leaving ``st`` at the
        pre-impact state there (the axis exactly on its stop, its rate not yet zeroed) and
        returning the :class:`Contact`; :meth:`impact` then applies it. None if no contact.
        Crossing a stage's travel angle (``travel_angles``) is no contact: the next stage's axes
        are released there and the step goes on. More than :data:`MAX_CONTACTS_PER_STEP`
        contacts in the step raise :class:`ChatterError` (``st`` holds the events so far)."""
        model, C, P, G = self._lane()
        L = np.array(load, dtype=float)
        log, last = np.empty((_LOG_ROWS, layout.EV_WIDTH)), np.empty(3)
        while True:
            y, s, arr = _arrays_of(st)
            code, n = _kernels().advance_lane(model, C, P, G, 0, y, s, arr, float(t),
                                              float(h), L, until_contact,
                                              MAX_CONTACTS_PER_STEP, log, 0, last)
            if code != STEP_LOG_FULL:
                break
            log = np.empty((2 * len(log), layout.EV_WIDTH))   # the step again, with room for more
        append_events(log[:n], [st.events])
        _store(st, y, s, arr)
        if code == STEP_DONE:
            return None
        when, axis, kind = float(last[0]), int(last[1]), int(last[2])
        if code == STEP_AT_CONTACT:
            return Contact(when, axis, CONTACT_KINDS[kind])
        raise ChatterError(chatter_message(axis, CONTACT_KINDS[kind], t, when))

    def impact(self, st: ChainState, contact: Contact, load: Load) -> None:
        """Apply ``contact`` to the pre-impact state ``st`` (plastic impact, mode logic), then
        release the axes whose stop would have to pull under ``load``."""
        model, C, P, G = self._lane()
        y, s, arr = _arrays_of(st)
        log = np.empty((3, layout.EV_WIDTH))
        n = _kernels().impact_lane(model, C, P, G, 0, y, s, arr, float(contact.time),
                                   int(contact.axis), CONTACT_KINDS.index(contact.kind),
                                   np.array(load, dtype=float), log, 0)
        append_events(log[:n], [st.events])
        _store(st, y, s, arr)

    def apply_impulse(self, st: ChainState, j1: float, j2: float) -> None:
        """Apply the generalized impulse (j1, j2) [N*m*s] of the aero hinge moments (positive
        about each joint's axis, as the moments) to the joint rates [rad/s] of ``st`` as it
        stands (angles, statuses): the constrained chain's response (a free axis takes it, a
        locked one's lock absorbs it). Axis i's aero work [J] grows by ``j_i`` times its mean
        rate across the change, so the energy balance stays exact (a locked axis is at rest:
        its lock does no work). The angles do not move. ``st.y`` changes in place; no event is
        logged. Explicit coupling's re-drive after a contact
        (:func:`~orchestrator.cosim.loop.redrive_impulse`) is applied with it."""
        if not (j1 or j2):
            return
        model, C, _, _ = self._lane()
        y, s, _ = _arrays_of(st)
        _kernels().apply_impulses(model, C, y.reshape(10, 1), s.reshape(2, 1),
                                  np.zeros(1, np.int64), np.array([[j1], [j2]], dtype=float))
        st.y = tuple(y.tolist())

    def check_stops(self, st: ChainState, t: float, load: Load) -> None:
        """Free axes resting on a unilateral stop whose reaction would have to pull."""
        model, C, P, _ = self._lane()
        y, s, _ = _arrays_of(st)
        _kernels().check_stops_lane(model, C, P, 0, y, s, np.array(load, dtype=float),
                                    float(t))
        st.status = [_STATUS[int(v)] for v in s]

    def _release(self, st: ChainState, axis: int, t: float) -> None:
        """Start driving ``axis`` (mode logic); it rests on its stowed stop until pushed off."""
        st.status[axis] = JointStatus.STOP_LOW
        st.events.append(Event(time=t, axis=axis, kind="release", omega=0.0, energy=0.0,
                               theta=(st.y[0], st.y[1])))


def _kernels():
    """The compiled step (numba is loaded on a chain's first step, not when this is imported)."""
    global _COMPILED
    if _COMPILED is None:
        from . import lane_kernels

        _COMPILED = lane_kernels
    return _COMPILED


_COMPILED = None


def _arrays_of(st: ChainState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y (10,), statuses (2,) int8, arrivals (2,)): ``st`` as the compiled step takes it."""
    return (np.array(st.y, dtype=float),
            np.array([int(st.status[0]), int(st.status[1])], dtype=np.int8),
            np.array(st.arrival, dtype=float))


def _store(st: ChainState, y: np.ndarray, s: np.ndarray, arr: np.ndarray) -> None:
    st.y = tuple(y.tolist())
    st.status = [_STATUS[int(s[0])], _STATUS[int(s[1])]]
    st.arrival = arr.tolist()


def chatter_message(axis: int, kind: str, t_start: float, t: float) -> str:
    """The reason of a run whose ``axis`` (0, 1) chatters on its stop ``kind`` in the step from
    ``t_start`` [s], the last contact at ``t`` [s]."""
    return (f"axis {axis + 1} chatters on its {kind.replace('_', ' ')}: more than "
            f"{MAX_CONTACTS_PER_STEP} contacts in the step from t={t_start:.6g} s (the last at "
            f"t={t:.17g} s); the loads press it against the stop beyond what the integrator "
            "resolves")


def append_events(rows: np.ndarray, events: list) -> None:
    """The event rows of the compiled step (:data:`~orchestrator.cosim.lane_layout.EV_WIDTH`
    columns) appended as :class:`Event` entries to ``events[lane]`` (lane: the row's
    ``EV_LANE``), in order; an impact's energy loss from the rates before and after it."""
    for row in rows.tolist():
        kind = _EVENT_KINDS[int(row[layout.EV_KIND])]
        energy = 0.0
        if kind != "release":
            M = row[layout.EV_M11], row[layout.EV_M12], row[layout.EV_M22]
            energy = (rate_energy(*M, row[layout.EV_W1_BEFORE], row[layout.EV_W2_BEFORE])
                      - rate_energy(*M, row[layout.EV_W1_AFTER], row[layout.EV_W2_AFTER]))
        events[int(row[layout.EV_LANE])].append(Event(
            time=row[layout.EV_TIME], axis=int(row[layout.EV_AXIS]), kind=kind,
            omega=row[layout.EV_OMEGA], energy=energy,
            theta=(row[layout.EV_THETA1], row[layout.EV_THETA2])))
