"""Latch and stop contacts inside one step, for the lanes of a batch.

The lanes of a batch whose step contains a crossing (a free axis reaching its deployed latch,
falling back on its stowed stop, or crossing the angle that ends its stage) are finished by
:func:`orchestrator.cosim.lane_kernels.finish_contacts`: the loop of
:meth:`~orchestrator.cosim.integrator.ChainIntegrator.advance` compiled, lane by lane:

1. the first crossing (which axis, which stop, the cubic Hermite guess) and its time by Newton
   on the RK4 sub-step (``_first_crossing``, ``_locate``);
2. the state at the event with the axis exactly on its stop, the plastic impact and the mode
   logic (``_contact``: the mode's stage table releases the next axes), the stops released
   (``check_stops``);
   or, at a stage's travel angle, the next stage's axes released without impact;
3. the rest of the step from the event (another crossing in it starts again at 1).

Here the kernel's event rows become the lanes' :class:`~orchestrator.cosim.integrator.Event`
entries, the absorbed energy computed as the scalar log does
(:func:`~orchestrator.cosim.integrator.rate_energy`), so each lane gets the scalar integrator's
event times, states and log bit for bit. A lane with an unusual number of contacts in one step
is handed back for the scalar code.
"""

from __future__ import annotations

import numpy as np

from . import lane_kernels as lk
from .integrator import Event, rate_energy

_KINDS = (*lk.CONTACT_KINDS, "release")
#: contacts one lane may have in one step before its step is left to the scalar code
MAX_CONTACTS = 16


def finish_contact_steps(integ, cols: np.ndarray, Y: np.ndarray, Y1: np.ndarray,
                         S: np.ndarray, arrival: np.ndarray, events: list, t: float, h: float,
                         Q: np.ndarray) -> np.ndarray:
    """Redo the step ``[t, t + h]`` [s] of lanes ``cols`` with their contacts, in place.

    ``integ`` is the batch's :class:`~orchestrator.cosim.lanes.LaneIntegrator`; ``Y`` (10, n)
    the states at t, ``Y1`` (10, n) the RK4 step without events (the lanes ``cols`` are
    overwritten with their end-of-step states), ``S`` (2, n) the statuses the step was taken
    with (updated), ``arrival`` (2, n) [s] and ``events[k]`` (lane k's event list) updated by
    the impacts; ``Q`` (2, n) [N*m] the held moments. Returns the lanes left to the scalar
    code (untouched).
    """
    lanes = cols.astype(np.int64)
    ev = np.empty((len(lanes) * (3 * MAX_CONTACTS + 4), lk.EV_WIDTH))
    fallback = np.zeros(Y.shape[1], dtype=np.bool_)
    n = lk.finish_contacts(*integ.kernel_args(), integ.stages, Y, Y1, S, Q, arrival, t, h,
                          lanes, MAX_CONTACTS, ev, fallback)
    for row in ev[:n].tolist():
        kind = _KINDS[int(row[lk.EV_KIND])]
        energy = 0.0
        if kind != "release":
            M = row[lk.EV_M11], row[lk.EV_M12], row[lk.EV_M22]
            energy = (rate_energy(*M, row[lk.EV_W1_BEFORE], row[lk.EV_W2_BEFORE])
                      - rate_energy(*M, row[lk.EV_W1_AFTER], row[lk.EV_W2_AFTER]))
        events[int(row[lk.EV_LANE])].append(Event(
            time=row[lk.EV_TIME], axis=int(row[lk.EV_AXIS]), kind=kind, omega=row[lk.EV_OMEGA],
            energy=energy, theta=(row[lk.EV_THETA1], row[lk.EV_THETA2])))
    return np.flatnonzero(fallback)
