"""Many chains advanced together: the lanes of a batch, their states as numpy arrays.

A lane is one :class:`~orchestrator.cosim.integrator.ChainIntegrator` (its drives, joints, mode
and dynamics). The lanes' states are the scalar state tuples as the columns of an array::

    Y (10, n): theta1, theta2 [rad], omega1, omega2 [rad/s], W_drive1, W_drive2, W_aero1,
               W_aero2, W_joint1, W_joint2 [J]        (row i = element i of the tuple)
    S (2, n):  JointStatus codes of axis 1 and axis 2 (int8)
    Q (2, n):  aero hinge moments held over the step [N*m] (explicit coupling)

:class:`LaneIntegrator` holds the lanes' parameters as arrays and advances them with the
compiled kernels of :mod:`~orchestrator.cosim.lane_kernels`: the scalar integrator's operations
lane by lane (the same dynamics, drive and loss functions compiled), so a step without an event
gives each lane the scalar integrator's numbers. A step inside which a free axis reaches its
latch or a stop, or crosses the angle that ends its stage, is finished, from the state at its
start, by the scalar event location (the compiled ``_first_crossing`` and Newton ``_locate``),
plastic impacts and mode transitions (:mod:`~orchestrator.cosim.lane_events`). Stop releases
(a unilateral stop whose reaction would have to pull) are decided with the scalar reaction
algebra.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from . import lane_events, lane_kernels
from .integrator import ChainIntegrator, ChainState, ChatterError
from .joints import JointStatus
from .sequences import Sequence as Sequence_

_STATUS = tuple(JointStatus)
#: False: every step with a contact is finished by the lane's own ``ChainIntegrator.advance``
#: (the same numbers, slower; the tests run both)
ARRAY_EVENTS = True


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


def stage_table(sequence: Sequence_) -> np.ndarray:
    """The stage table of one lane (``lane_kernels``' G[:, :, lane], int8 (3, 4)): for each
    held pattern p = held(axis 1) + 2 held(axis 2), the stage's trigger axis (-1: none), whether
    the trigger is that axis's arrival, and the axes its end releases (bit i: axis i)."""
    out = np.zeros((3, 4), dtype=np.int8)
    for p in range(4):
        k = sequence.stage_of((bool(p & 1), bool(p & 2)))
        until = sequence.stages[k].until
        if until is None:
            out[lane_kernels.UNTIL_AXIS, p] = -1
            continue
        out[lane_kernels.UNTIL_AXIS, p] = until.axis
        out[lane_kernels.UNTIL_ARRIVES, p] = until.fraction == 1.0
        out[lane_kernels.RELEASES, p] = sum(1 << i for i in sequence.released_after(k))
    return out


class LaneIntegrator:
    """The vectorised twin of n ``ChainIntegrator`` objects (see the module docstring)."""

    def __init__(self, integrators: Sequence[ChainIntegrator]):
        self.integrators = object_array(integrators)
        # one row of coefficients shared by the lanes, or one row per lane
        self.model, self._coef = lane_kernels.coefficients(
            stack_dynamics([ig.dynamics for ig in self.integrators]))

        def per_axis(get):
            return [[get(ig, i) for ig in self.integrators] for i in (0, 1)]

        # (parameter, axis, lane): the rows of lane_kernels (one array, so that taking lanes is
        # one call)
        self._params = np.ascontiguousarray(np.array([
            per_axis(lambda ig, i: ig.joints[i].stowed),
            per_axis(lambda ig, i: ig.joints[i].deployed),
            per_axis(lambda ig, i: ig.joints[i].damping),
            per_axis(lambda ig, i: ig.joints[i].friction),
            per_axis(lambda ig, i: ig.joints[i].friction_speed),
            per_axis(lambda ig, i: ig.drives[i].torque),
            per_axis(lambda ig, i: ig.drives[i].stall_torque),
            per_axis(lambda ig, i: ig.drives[i].free_speed),
            per_axis(lambda ig, i: ig.travel_angles[i]),
            per_axis(lambda ig, i: ig.joints[i].latch),
            per_axis(lambda ig, i: ig.drives[i].kind != "constant")],
            dtype=float).reshape(lane_kernels.N_PARAMS, 2, -1))
        tables: dict[int, np.ndarray] = {}   # lanes share their sequence objects: one table each
        for ig in self.integrators:
            if id(ig.sequence) not in tables:
                tables[id(ig.sequence)] = stage_table(ig.sequence)
        self._stages = np.ascontiguousarray(np.stack(
            [tables[id(ig.sequence)] for ig in self.integrators], axis=-1))
        self._flags()

    def _flags(self) -> None:
        self.failed: dict[int, str] = {}
        self.crossed: list[tuple[int, int]] = []

    def take(self, keep: np.ndarray) -> LaneIntegrator:
        """The lanes ``keep`` (indices into the current lanes), in that order."""
        out = object.__new__(LaneIntegrator)
        out.integrators = self.integrators[keep]
        out.model = self.model
        out._coef = np.ascontiguousarray(self._coef[keep]) if len(self._coef) > 1 else self._coef
        out._params = np.ascontiguousarray(self._params[:, :, keep])
        out._stages = np.ascontiguousarray(self._stages[:, :, keep])
        out._flags()
        return out

    def __len__(self) -> int:
        return len(self.integrators)

    def _scalar_steps(self, cols, Y, Y1, S0, S, arrival, events, t, h, load, Q) -> None:
        """The step of lanes ``cols`` by their own ``ChainIntegrator.advance`` from Y and the
        statuses S0 at its start; a lane whose step raises ``ChatterError`` goes into
        ``self.failed`` (column -> reason)."""
        for k in cols:
            st = ChainState(y=tuple(Y[:, k].tolist()),
                            status=[_STATUS[S0[0, k]], _STATUS[S0[1, k]]],
                            events=events[k], arrival=arrival[:, k].tolist())
            try:
                self.integrators[k].advance(st, t, h, (load[0], load[1], float(Q[0, k]),
                                                       float(Q[1, k]), 0.0, 0.0))
            except ChatterError as exc:   # the lane fails (batch.py), as its scalar run does
                self.failed[int(k)] = str(exc)
                arrival[:, k] = st.arrival
                continue
            Y1[:, k] = st.y
            S[:, k] = [int(s) for s in st.status]
            arrival[:, k] = st.arrival

    def kernel_args(self) -> tuple:
        """(model code, C, P): the lanes as the kernels of :mod:`.lane_kernels` take them."""
        return self.model, self._coef, self._params

    @property
    def stages(self) -> np.ndarray:
        """The lanes' stage tables G (3, 4, n) (:func:`stage_table`)."""
        return self._stages

    # -- loads and stepping ---------------------------------------------------------------------
    def loads(self, Y: np.ndarray, S: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """``ChainIntegrator.loads`` per lane: rows (a1, a2, td1, td2, tj1, tj2, R1, R2), (8, n)."""
        out = np.empty((8, Y.shape[1]))
        lane_kernels.loads(*self.kernel_args(), Y, S, Q, out)
        return out

    def check_stops(self, Y: np.ndarray, S: np.ndarray, Q: np.ndarray) -> None:
        """``ChainIntegrator.check_stops`` per lane, in place on S (axis 1 first, as there)."""
        lane_kernels.check_stops(*self.kernel_args(), Y, S, Q)

    def advance(self, Y: np.ndarray, S: np.ndarray, arrival: np.ndarray, events: list,
                t: float, h: float, load: tuple, Q: np.ndarray) -> np.ndarray:
        """Advance every lane from ``t`` by ``h`` [s]; returns the new Y, updates S in place.

        ``load`` is the scalar load tuple without its moments, ``(t0, dt_c)``; ``Q`` (2, n) the
        held moments. Lanes whose step contains a crossing are finished with the scalar event
        code (:mod:`.lane_events`; ``events[k]``: lane k's event list, ``arrival`` (2, n)
        updated in place). ``self.crossed``: (column, length of its event list before the step)
        of the lanes whose step had a crossing (a contact or a stage-ending angle).
        """
        S0 = S.copy()
        Y1 = np.empty_like(Y)
        contact = np.empty(Y.shape[1], dtype=np.bool_)
        # the scalar step is t_end - t, rounded
        lane_kernels.advance(*self.kernel_args(), Y, S, Q, (t + h) - t, Y1, contact)
        cols = np.flatnonzero(contact)
        self.crossed = [(int(k), len(events[k])) for k in cols]
        if not len(cols):
            return Y1
        if not ARRAY_EVENTS:
            self._scalar_steps(cols, Y, Y1, S0, S, arrival, events, t, h, load, Q)
            return Y1
        fallback = lane_events.finish_contact_steps(self, cols, Y, Y1, S, arrival, events, t, h, Q)
        self._scalar_steps(fallback, Y, Y1, S0, S, arrival, events, t, h, load, Q)
        return Y1
