"""The recorded histories of a batch's lanes: raw rows while the lanes step, channels at the end.

The scalar loop collects full rows (:func:`~orchestrator.cosim.history.history_row`) and splits
them into channels at the end (:func:`~orchestrator.cosim.history.history_arrays`). A batch
records less while its lanes step together: per row only what the loop knows at that moment and
nothing else determines (the chain state, the joint states, the hinge moments: :data:`RAW`).
The rest of a row (the integrator's loads, the energy, the gravity moments) is a function of
those and of the lane's parameters, so it is computed when the lane's results are taken, lane
by lane over contiguous rows, straight into the result arrays (``lane_kernels.channels``): the
same functions as the scalar row, the same numbers.

Measured (``bench/batch.py``'s surrogate lanes): recording full rows while stepping cost
~0.3 us per lane-step (the stores into a thousand lanes' rows miss the cache) plus ~0.1 us to
split them; raw rows cost ~0.04 us and the channels ~0.11 us.

Blocks of a chunk (``lanes`` lanes, ``rows`` step boundaries at most)::

    raw  (lanes, rows, 14) f8   per row: y (10: theta, omega, the works), status (2), Q (2)
    t    (rows,) f8             time of row n [s] (shared: the lanes of a batch step together)
    rows (lanes,)               rows recorded per lane

Rows a lane never reaches are never touched (``np.empty``: their pages are not even allocated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import lane_kernels
from .history import BY_NAME, CHANNEL_LIST, ROW

#: one raw row: the chain state y, the joint states, the hinge moments (``lane_kernels.record``)
RAW: tuple[str, ...] = ROW[1:ROW.index("hinge_moment_aero_2") + 1]
#: the two-axis float channels in the order ``lane_kernels.channels`` writes them (its slots
#: are fixed there, and numba checks no bounds): the pairs of the chain state y (theta, omega,
#: work_drive, work_aero, work_joint), the hinge moments, the loads' pairs (alpha,
#: torque_drive, torque_joint, reaction_torque), all as in :data:`ROW`; then work_gravity,
#: which it integrates
PAIRS: tuple[str, ...] = ("theta", "omega", "work_drive", "work_aero", "work_joint",
                          "hinge_moment_aero", "alpha", "torque_drive", "torque_joint",
                          "reaction_torque", "work_gravity")
_IN_ROW = tuple(name[:-2] for name in ROW if name.endswith("_1") and name[:-2] in BY_NAME
                and BY_NAME[name[:-2]].columns == 2 and BY_NAME[name[:-2]].dtype == "f8")
if PAIRS != (*_IN_ROW, "work_gravity") or len(RAW) != 14:   # a changed ROW: change the kernels
    raise RuntimeError(f"lane_kernels.record/channels write {PAIRS} from 14 raw values; the "
                       f"row has {_IN_ROW} + work_gravity from {len(RAW)}")
SLOT: dict[str, int] = {name: k for k, name in enumerate(PAIRS)}
#: channels that are constant in an explicit batch (one backend query per step, no residual)
_EXPLICIT = {"coupling_iterations": 1, "coupling_residual": 0}
#: bytes one recorded row costs a lane (the memory bound of a chunk)
ROW_BYTES = len(RAW) * 8


@dataclass
class LaneHistory:
    """The raw rows of a chunk's lanes and what turns them into channels.

    ``kernel`` is the batch's (model code, C, P) as its lanes started
    (``LaneIntegrator.kernel_args``) and ``column[k]`` chunk lane k's column in them (-1: not
    a lane of the batch)."""

    raw: np.ndarray
    t: np.ndarray
    rows: np.ndarray
    kernel: tuple
    column: np.ndarray

    @classmethod
    def empty(cls, lanes: int, rows: int, kernel: tuple, where: np.ndarray) -> LaneHistory:
        """Blocks for ``lanes`` chunk lanes of ``rows`` rows at most; batch lane j is chunk
        lane ``where[j]``."""
        column = np.full(lanes, -1, dtype=np.int64)
        column[where] = np.arange(len(where))
        return cls(raw=np.empty((lanes, rows, len(RAW))), t=np.empty(rows),
                   rows=np.zeros(lanes, dtype=np.int64), kernel=kernel, column=column)

    def arrays(self, k: int) -> dict[str, np.ndarray]:
        """Chunk lane k's ``RunResult.arrays``: those of :func:`history_arrays` (``t`` and every
        channel of :data:`CHANNEL_LIST`, in its dtype, each C-contiguous). The two-axis float
        channels are views of one (len(PAIRS), n, 2) block of the lane's own (keeping one of
        them keeps that block, not the chunk's)."""
        n = int(self.rows[k])
        pairs = np.empty((len(PAIRS), n, 2))
        blocks = {"energy": np.empty(n), "joint_status": np.empty((n, 2), np.int8)}
        lane_kernels.channels(*self.kernel, int(self.column[k]), self.raw[k, :n], self.t[:n],
                              pairs, blocks["energy"], blocks["joint_status"])
        out = {"t": self.t[:n].copy()}   # history.TIME
        for ch in CHANNEL_LIST:
            if ch.name in SLOT:
                out[ch.name] = pairs[SLOT[ch.name]]
            elif ch.name in _EXPLICIT:
                out[ch.name] = np.full(n, _EXPLICIT[ch.name], dtype=ch.dtype)
            else:
                out[ch.name] = blocks[ch.name]
        return out
