"""Many chains advanced together: the lanes of a batch, their states as numpy arrays.

A lane is one :class:`~orchestrator.cosim.integrator.ChainIntegrator` (its drives, joints, mode
and dynamics). The lanes' states are the scalar state tuples as the columns of an array::

    Y (10, n): theta1, theta2 [rad], omega1, omega2 [rad/s], W_drive1, W_drive2, W_aero1,
               W_aero2, W_joint1, W_joint2 [J]        (row i = element i of the tuple)
    S (2, n):  JointStatus codes of axis 1 and axis 2 (int8)
    Q (2, n):  aero hinge moments held over the step [N*m] (explicit coupling)

:class:`LaneIntegrator` holds the lanes' parameters as arrays
(:func:`~orchestrator.cosim.lane_layout.lane_arrays`) and advances them with the compiled step
of :mod:`~orchestrator.cosim.lane_kernels`, the step a scalar run takes on its one lane: the
stop check and the RK4 step of every lane in one call, then, for the lanes whose step holds a
crossing (a latch or stop contact, or the angle that ends a stage), the event location,
impacts and mode logic in another (:mod:`~orchestrator.cosim.lane_events`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import lane_events, lane_kernels
from .integrator import ChainIntegrator
from .lane_layout import lane_arrays


def object_array(items: Sequence) -> np.ndarray:
    """(n,) array of the objects ``items`` (taking lanes from it is one numpy call)."""
    out = np.empty(len(items), dtype=object)
    for k, item in enumerate(items):
        out[k] = item
    return out


class LaneIntegrator:
    """The vectorised twin of n ``ChainIntegrator`` objects (see the module docstring)."""

    def __init__(self, integrators: Sequence[ChainIntegrator]):
        self.integrators = object_array(integrators)
        # one row of coefficients shared by the lanes, or one row per lane; the parameters as
        # one array, so that taking lanes is one call
        self.model, self._coef, self._params, self._stages = lane_arrays(self.integrators)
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

    def kernel_args(self) -> tuple:
        """(model code, C, P): the lanes as the kernels of :mod:`.lane_kernels` take them."""
        return self.model, self._coef, self._params

    @property
    def stages(self) -> np.ndarray:
        """The lanes' stage tables G (3, 4, n) (:func:`~.lane_layout.stage_table`)."""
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
                t: float, h: float, Q: np.ndarray) -> np.ndarray:
        """Advance every lane from ``t`` by ``h`` [s], the moments ``Q`` (2, n) held; returns the
        new Y, updates S in place.

        Lanes whose step contains a crossing are finished by :mod:`.lane_events`
        (``events[k]``: lane k's event list, ``arrival`` (2, n) updated in place; a lane that
        chatters on a stop goes into ``self.failed``, column -> reason). ``self.crossed``:
        (column, length of its event list before the step) of the lanes whose step had a
        crossing.
        """
        Y1 = np.empty_like(Y)
        contact = np.empty(Y.shape[1], dtype=np.bool_)
        # the scalar step is t_end - t, rounded
        lane_kernels.advance(*self.kernel_args(), Y, S, Q, (t + h) - t, Y1, contact)
        cols = np.flatnonzero(contact)
        self.crossed = [(int(k), len(events[k])) for k in cols]
        if len(cols):
            self.failed.update(lane_events.finish_contact_steps(self, cols, Y, Y1, S, arrival,
                                                                events, t, h, Q))
        return Y1
