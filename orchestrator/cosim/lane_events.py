"""Latch and stop contacts inside one step, for the lanes of a batch.

The lanes of a batch whose step contains a crossing (a free axis reaching its deployed latch,
falling back on its stowed stop, or crossing the angle that ends its stage) are finished by
:func:`orchestrator.cosim.lane_kernels.finish_contacts`, the step's event code that a scalar
run takes too (``lane_kernels._finish_step``):

1. the first crossing (which axis, which stop, the cubic Hermite guess) and its time by Newton
   on the RK4 sub-step;
2. the state at the event with the axis exactly on its stop, the plastic impact and the mode
   logic (the mode's stage table releases the next axes), or, at a stage's travel angle, the
   next stage's axes released without impact; the stops released;
3. the rest of the step from the event (another crossing in it starts again at 1).

Here the kernel's event rows become the lanes' :class:`~orchestrator.cosim.integrator.Event`
entries (:func:`~orchestrator.cosim.integrator.append_events`), and a lane that chatters on a
stop gets the scalar run's reason.
"""

from __future__ import annotations

import numpy as np

from . import lane_kernels as lk
from .chain_laws import CONTACT_KINDS, MAX_CONTACTS_PER_STEP, STEP_CHATTERS
from .integrator import append_events, chatter_message
from .lane_layout import EV_WIDTH

#: event rows per lane a step starts with room for (more: the rest of the lanes again, with
#: twice the room)
ROWS_PER_LANE = 8


def finish_contact_steps(integ, cols: np.ndarray, Y: np.ndarray, Y1: np.ndarray,
                         S: np.ndarray, arrival: np.ndarray, events: list, t: float, h: float,
                         Q: np.ndarray) -> dict[int, str]:
    """Redo the step ``[t, t + h]`` [s] of lanes ``cols`` with their crossings, in place.

    ``integ`` is the batch's :class:`~orchestrator.cosim.lanes.LaneIntegrator`; ``Y`` (10, n)
    the states at t, ``Y1`` (10, n) the RK4 step without events (the lanes ``cols`` are
    overwritten with their end-of-step states), ``S`` (2, n) the statuses the step was taken
    with (updated), ``arrival`` (2, n) [s] and ``events[k]`` (lane k's event list) updated by
    the impacts; ``Q`` (2, n) [N*m] the held moments. Returns the lanes that chatter on a stop
    (column -> the reason their run fails with).
    """
    lanes = cols.astype(np.int64)
    outcome = np.empty(len(lanes), dtype=np.int64)
    last = np.empty((len(lanes), 3))
    rows = ROWS_PER_LANE * len(lanes)
    done = 0
    while done < len(lanes):
        ev = np.empty((rows, EV_WIDTH))
        m, n = lk.finish_contacts(*integ.kernel_args(), integ.stages, Y, Y1, S, Q, arrival, t,
                                  h, lanes[done:], MAX_CONTACTS_PER_STEP, ev, outcome[done:],
                                  last[done:])
        append_events(ev[:n], events)
        done += m
        rows *= 2
    chatters = np.flatnonzero(outcome == STEP_CHATTERS)
    return {int(lanes[i]): chatter_message(int(last[i, 1]), CONTACT_KINDS[int(last[i, 2])], t,
                                           float(last[i, 0]))
            for i in chatters}
