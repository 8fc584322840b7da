"""Latch and stop contacts inside one step, located for many lanes at once.

The lanes of a batch whose step contains a contact (a free axis reaching its deployed latch or
falling back on its stowed stop) are finished here as arrays: the loop of
:meth:`~orchestrator.cosim.integrator.ChainIntegrator.advance`, lane by lane the same
operations, with the lanes of the step in lockstep:

1. the first crossing of each lane (:meth:`ChainIntegrator._first_crossing`, the scalar code:
   which axis, which stop, the cubic Hermite guess ``s``);
2. Newton on ``theta_axis(rk4(y, tau)) = target`` from ``tau = s * h`` as masked arrays: a lane
   leaves the iteration where the scalar loop breaks (``|err| < 1e-13 rad`` or a zero rate),
   the others go on, at most 30 iterations (:meth:`ChainIntegrator._locate`);
3. the state at the event, the axis put exactly on its stop, and the impact by the lane's own
   :meth:`ChainIntegrator.impact` (plastic impact, mode logic, stop releases, event log);
4. the rest of the step from the event (another contact in it starts again at 1).

Every RK4 here is :meth:`LaneIntegrator._rk4 <orchestrator.cosim.lanes.LaneIntegrator._rk4>`
with one step length per lane, which is the scalar RK4 operation for operation, so each lane
gets the scalar integrator's event times and states bit for bit. Lanes not iterating any more
are carried along in the arrays (their numbers are recomputed unchanged): on a few lanes a
numpy call costs the same whatever their number.
"""

from __future__ import annotations

import numpy as np

from .integrator import _EVENT_TOL, ChainState, Contact
from .joints import JointStatus

#: fewer contact lanes than this in a step are redone one by one by their ``ChainIntegrator``
#: (the same numbers): a numpy RK4 on a few lanes costs ~15 scalar ones, so the arrays pay from
#: about 20 lanes (measured: ~0.57 ms a step + 66 us a lane, against 96 us a lane)
MIN_LANES = 20
#: Newton iterations at most (``ChainIntegrator._locate``)
NEWTON_ITERATIONS = 30
#: a step is over when less than this remains of it [s] (``ChainIntegrator.advance``)
STEP_REST = 1e-15

_STATUS = tuple(JointStatus)


def finish_contact_steps(integ, cols: np.ndarray, Y: np.ndarray, Y1: np.ndarray,
                         S: np.ndarray, arrival: np.ndarray, events: list, t: float, h: float,
                         load: tuple, Q: np.ndarray) -> None:
    """Redo the step ``[t, t + h]`` [s] of lanes ``cols`` with their contacts, in place.

    ``integ`` is the batch's :class:`~orchestrator.cosim.lanes.LaneIntegrator`; ``Y`` (10, n)
    the states at t, ``Y1`` (10, n) the RK4 step without events (the lanes ``cols`` are
    overwritten with their end-of-step states), ``S`` (2, n) the statuses the step was taken
    with (updated), ``arrival`` (2, n) [s] and ``events[k]`` (lane k's event list) updated by
    the impacts; ``load = (t0, dt_c)`` and ``Q`` (2, n) [N*m] the held moments.
    """
    sub = integ.take(cols)
    y, y1, s, q = Y[:, cols], Y1[:, cols], S[:, cols], Q[:, cols]
    t_end = t + h
    tl = np.full(len(cols), t)               # each lane's time in its step
    todo = np.arange(len(cols))              # lanes whose step is not over
    while True:
        hits = _crossings(sub, todo, y, y1, s, t_end - tl)
        over = np.setdiff1d(todo, hits[0])
        y[:, over] = y1[:, over]
        if not len(hits[0]):
            break
        J, frac, axis, target, kinds = hits
        span = t_end - tl[J]
        tau = np.zeros(len(cols))
        tau[J] = np.minimum(np.maximum(frac, 0.0), 1.0) * span
        m = sub.masks(s)
        ye = _newton(sub, m, y, q, tau, J, axis, target, span)
        ye[axis, J] = target
        y[:, J] = ye[:, J]
        tl[J] = tl[J] + tau[J]
        for j, ax, kind in zip(J.tolist(), axis.tolist(), kinds):
            _impact(sub.integrators[j], j, int(cols[j]), ax, kind, float(tl[j]), y, s,
                    arrival, events, (load[0], load[1], float(q[0, j]), float(q[1, j]),
                                      0.0, 0.0))
        todo = J[t_end - tl[J] > STEP_REST]
        if not len(todo):
            break
        with np.errstate(all="ignore"):
            y1 = sub._rk4(y, t_end - tl, sub.masks(s), q)
    Y1[:, cols] = y
    S[:, cols] = s


def _crossings(sub, todo: np.ndarray, y: np.ndarray, y1: np.ndarray, s: np.ndarray,
               span: np.ndarray):
    """The first crossing of each lane ``todo`` between y and y1 (the scalar
    ``_first_crossing``): (lanes, Hermite fractions, axes, target angles, kinds)."""
    lanes, frac, axis, target, kinds = [], [], [], [], []
    for j in todo.tolist():
        st = ChainState(y=tuple(y[:, j].tolist()), status=[_STATUS[s[0, j]], _STATUS[s[1, j]]])
        hit = sub.integrators[j]._first_crossing(st, tuple(y1[:, j].tolist()),
                                                 float(span[j]))
        if hit is not None:
            lanes.append(j)
            frac.append(hit[0])
            axis.append(hit[1])
            target.append(hit[2])
            kinds.append(hit[3])
    return (np.array(lanes, dtype=np.int64), np.array(frac), np.array(axis, dtype=np.int64),
            np.array(target), kinds)


def _newton(sub, m, y, q, tau, J, axis, target, span) -> np.ndarray:
    """Newton on the event times ``tau[J]`` (in place); returns ``rk4(y, tau)``."""
    it = np.arange(len(J))                   # positions in J still iterating
    with np.errstate(all="ignore"):
        for _ in range(NEWTON_ITERATIONS):
            ye = sub._rk4(y, tau, m, q)
            lanes, ax = J[it], axis[it]
            err = ye[ax, lanes] - target[it]
            rate = ye[2 + ax, lanes]
            go = ~((np.abs(err) < _EVENT_TOL) | (rate == 0.0))
            it, lanes = it[go], lanes[go]
            tau[lanes] = np.minimum(np.maximum(tau[lanes] - err[go] / rate[go], 0.0),
                                    span[it])
            if not len(it):
                return ye                    # every lane stopped at the tau of this ye
        return sub._rk4(y, tau, m, q)


def _impact(integrator, j: int, k: int, axis: int, kind: str, t: float, y: np.ndarray,
            s: np.ndarray, arrival: np.ndarray, events: list, load: tuple) -> None:
    """Lane j (batch column k) at its contact: the lane's own ``ChainIntegrator.impact``."""
    st = ChainState(y=tuple(y[:, j].tolist()), status=[_STATUS[s[0, j]], _STATUS[s[1, j]]],
                    events=events[k], arrival=arrival[:, k].tolist())
    integrator.impact(st, Contact(t, axis, kind), load)
    y[:, j] = st.y
    s[:, j] = [int(v) for v in st.status]
    arrival[:, k] = st.arrival
