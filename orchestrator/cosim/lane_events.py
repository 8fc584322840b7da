"""Latch and stop contacts inside one step, located for the lanes of a batch.

The lanes of a batch whose step contains a contact (a free axis reaching its deployed latch or
falling back on its stowed stop) are finished here: the loop of
:meth:`~orchestrator.cosim.integrator.ChainIntegrator.advance` with the lanes of the step in
lockstep:

1. the first crossing of each lane and its event time: the compiled ``_first_crossing`` (which
   axis, which stop, the cubic Hermite guess) and Newton ``_locate``
   (:func:`orchestrator.cosim.lane_kernels.locate`);
2. the state at the event with the axis exactly on its stop, and the impact by the lane's own
   :meth:`ChainIntegrator.impact` (plastic impact, mode logic, stop releases, event log);
3. the rest of the step from the event (another contact in it starts again at 1).

Each lane gets the scalar integrator's event times and states bit for bit.
"""

from __future__ import annotations

import numpy as np

from . import lane_kernels
from .integrator import ChainState, Contact
from .joints import JointStatus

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
    args = integ.kernel_args()
    n = Y.shape[1]
    t_end = t + h
    y = Y.copy()                             # each lane's state at its time tl in the step
    tl = np.full(n, t)
    span = np.full(n, t_end - t)
    tau, axis, kind = np.zeros(n), np.full(n, -1, dtype=np.int64), np.zeros(n, dtype=np.int64)
    ye = np.empty_like(Y)
    todo = cols.astype(np.int64)
    while True:
        lane_kernels.locate(*args, y, Y1, S, Q, span, todo, tau, axis, kind, ye)
        hit = todo[axis[todo] >= 0]
        over = todo[axis[todo] < 0]
        y[:, over] = Y1[:, over]
        if not len(hit):
            break
        y[:, hit] = ye[:, hit]
        tl[hit] = tl[hit] + tau[hit]
        for k in hit.tolist():
            _impact(integ.integrators[k], k, int(axis[k]), lane_kernels.CONTACT_KINDS[kind[k]],
                    float(tl[k]), y, S, arrival, events,
                    (load[0], load[1], float(Q[0, k]), float(Q[1, k]), 0.0, 0.0))
        span[hit] = t_end - tl[hit]
        todo = hit[span[hit] > STEP_REST]
        if not len(todo):
            break
        lane_kernels.rk4(*args, y, S, Q, span, todo, Y1)
    Y1[:, cols] = y[:, cols]


def _impact(integrator, k: int, axis: int, kind: str, t: float, y: np.ndarray, s: np.ndarray,
            arrival: np.ndarray, events: list, load: tuple) -> None:
    """Lane k at its contact: the lane's own ``ChainIntegrator.impact``."""
    st = ChainState(y=tuple(y[:, k].tolist()), status=[_STATUS[s[0, k]], _STATUS[s[1, k]]],
                    events=events[k], arrival=arrival[:, k].tolist())
    integrator.impact(st, Contact(t, axis, kind), load)
    y[:, k] = st.y
    s[:, k] = [int(v) for v in st.status]
    arrival[:, k] = st.arrival
