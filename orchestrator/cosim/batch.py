"""Batched co-simulation: many deployments of one wing advanced together, one numpy array each.

A batch is a sequence of :class:`Lane` (what :func:`orchestrator.cosim.loop.run` takes for one
case). Lanes share the coupling step dt, the dynamics sub-steps and the backend kind (and, for
the panel backend, the lattice; for the surrogate, the wing and its table); they may differ in
anything else, the panel's wing planform included: drive laws and torques, joint stops,
damping and friction, mode, airspeed, air, gravity, mass properties, t_end, the initial state.

Every coupling step, with explicit coupling (the hinge moments of t_n held over the step):

1. the lanes' chains advance together (:class:`~orchestrator.cosim.lanes.LaneIntegrator`: the
   compiled chain step a scalar run takes on one lane, :mod:`~orchestrator.cosim.lane_kernels`;
   the lanes whose step contains a crossing finish it with its event location, impacts and
   mode logic, :mod:`~orchestrator.cosim.lane_events`);
2. the backend evaluates all lanes at once (:mod:`orchestrator.cosim.lane_backends`); a lane
   whose step had a latch or stop contact is re-driven from its last contact on (the scalar
   loop's ``redrive_impulse``, in two stages, lane by lane: few lanes a step);
3. each lane's row is recorded, and lanes that deployed, failed (the backend raised or returned
   a non-finite moment, or the state diverged) or reached t_end leave the batch, their histories
   frozen (one compiled pass, ``lane_kernels.settle`` and ``record``). A failing lane fails
   alone, with the scalar run's reason.

The results are the scalar loop's: one :class:`~orchestrator.cosim.loop.RunResult` per lane with
the same :data:`~orchestrator.cosim.loop.CHANNELS`, events, arrival and outcome (to round-off
of the batch aero kernels, ~1e-15 relative; the tests hold every lane to the scalar run within
1e-12 rad and 1e-12 s). Lanes with implicit coupling are run one by one by the scalar loop
(their fixed-point iterations are per lane anyway).

Memory: lanes are taken from the input in chunks of :func:`lanes_per_chunk` lanes, sized so that
a chunk's working memory (state arrays, the aero kernel's temporaries, the recorded histories)
stays below ``memory_limit`` bytes whatever the number of lanes; only the results are kept.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from itertools import islice

import numpy as np

from . import lane_kernels
from .backends import Backend
from .integrator import ChainIntegrator, ChainState
from .lane_backends import bytes_per_lane, lane_backend
from .lane_history import ROW_BYTES, LaneHistory
from .lanes import LaneIntegrator, object_array
from .lifecycle import is_stateless
from .loop import (
    MAX_HINGE_MOMENT,
    CouplingSettings,
    RunResult,
    TimeSettings,
    diverged_message,
    last_contact,
    nonfinite_message,
    plausible,
    raised_message,
    redrive_impulse,
    run,
)
from .outcome import Outcome

#: default working-memory bound of one chunk [bytes]
MEMORY_LIMIT = 256 * 2 ** 20
#: largest chunk [lanes]: beyond this a step's fixed cost is already amortised
MAX_CHUNK = 4096
#: fewer explicit lanes than this in a chunk run one by one in the scalar loop, unless the
#: backend names its own floor (``min_batch_lanes``). Since the panel's batch moments are one
#: compiled call, a batch of one already pays (CPU time of one deployment of synchronous_40:
#: 1 lane 47 ms against 82 ms in the scalar loop, 4 lanes 45 against 283 ms), so every panel
#: chunk is a batch
MIN_LANES = 1
#: per-lane bytes besides the aero kernel and the history: integrator objects, event log,
#: state and RK4 arrays (checked by the tests with tracemalloc)
LANE_BYTES = 12_000


@dataclass(frozen=True)
class Lane:
    """One deployment of a batch: an integrator (drives, joints, mode, dynamics), its backend
    (flow conditions), time settings, coupling and an optional initial state (default: stowed,
    at rest, the mode's first axes released)."""

    integrator: ChainIntegrator
    backend: Backend
    time: TimeSettings
    coupling: CouplingSettings = CouplingSettings()
    initial: ChainState | None = None


@dataclass(frozen=True)
class Outcomes:
    """Outcome of each lane of a batch without histories (arrays in lane order).

    ``outcome`` the scalar run's text ('deployed', 'not deployed by t_end', 'failed: reason');
    ``deployed`` (n,) bool: both axes arrived at their deployed angles within the run (the
    outcome starts with 'deployed'); ``arrival`` (n, 2) [s]: time each axis first reached its
    deployed angle (nan if not); ``deploy_time`` (n,) [s]: the later arrival (nan unless both
    arrived); ``furthest_deg`` (n, 2) [deg]: the largest angle of each axis over the recorded
    step boundaries (nan if the run failed before its first row).
    """

    outcome: tuple[str, ...]
    deployed: np.ndarray
    deploy_time: np.ndarray
    arrival: np.ndarray
    furthest_deg: np.ndarray

    def __len__(self) -> int:
        return len(self.outcome)

    @property
    def failed(self) -> np.ndarray:
        """(n,) bool: the run failed (see ``outcome`` for the reason)."""
        return np.array([Outcome.parse(o).failed for o in self.outcome], dtype=bool)


def min_lanes(backend) -> int:
    """Fewest explicit lanes on backends like ``backend`` that a chunk runs as one batch; fewer
    run one by one in the scalar loop. The backend's ``min_batch_lanes`` where it has one,
    else :data:`MIN_LANES`."""
    return int(getattr(backend, "min_batch_lanes", MIN_LANES))


def lanes_per_chunk(lane: Lane, memory_limit: int = MEMORY_LIMIT, record: bool = True) -> int:
    """Lanes per chunk for lanes like ``lane`` so that one chunk's working memory stays below
    ``memory_limit`` [bytes] (at least one lane, at most :data:`MAX_CHUNK`)."""
    per_lane = LANE_BYTES + bytes_per_lane(lane.backend)
    if record:
        per_lane += (lane.time.n_steps + 1) * ROW_BYTES
    return int(max(1, min(MAX_CHUNK, memory_limit // per_lane)))


def run_lanes(lanes: Iterable[Lane], *, memory_limit: int = MEMORY_LIMIT
              ) -> Iterator[RunResult]:
    """Co-simulate every lane; yields one :class:`RunResult` per lane, in order (lanes are
    consumed chunk by chunk, so a generator of lanes is never held whole)."""
    for chunk in _chunks(lanes, memory_limit, record=True):
        yield from _run_chunk(chunk, record=True).results()


def lane_outcomes(lanes: Iterable[Lane], *, memory_limit: int = MEMORY_LIMIT) -> Outcomes:
    """Outcomes of every lane without recording histories (see :class:`Outcomes`)."""
    outcome: list[str] = []
    arrival, furthest = [np.zeros((2, 0))], [np.zeros((2, 0))]
    for chunk in _chunks(lanes, memory_limit, record=False):
        part = _run_chunk(chunk, record=False)   # only its arrays are kept
        outcome += part.outcome
        arrival.append(part.arrival)
        furthest.append(part.furthest)
    arr = np.concatenate(arrival, axis=1).T
    both = ~np.isnan(arr).any(axis=1)
    return Outcomes(outcome=tuple(outcome),
                    deployed=np.array([Outcome.parse(o).deployed for o in outcome], dtype=bool),
                    deploy_time=np.where(both, arr.max(axis=1, initial=-math.inf), math.nan),
                    arrival=arr, furthest_deg=np.degrees(np.concatenate(furthest, axis=1).T))


def _chunks(lanes: Iterable[Lane], memory_limit: int, record: bool) -> Iterator[list[Lane]]:
    it = iter(lanes)
    while True:
        first = next(it, None)
        if first is None:
            return
        yield [first, *islice(it, lanes_per_chunk(first, memory_limit, record) - 1)]


@dataclass
class _Chunk:
    """What a chunk produced, per lane (chunk order)."""

    lanes: list[Lane]
    outcome: list[str]
    arrival: np.ndarray                 # (2, n) s
    furthest: np.ndarray                # (2, n) rad
    events: list[list]
    history: LaneHistory | None = None
    scalar: dict[int, RunResult] = field(default_factory=dict)

    def results(self) -> Iterator[RunResult]:
        for k in range(len(self.lanes)):
            if k in self.scalar:
                yield self.scalar[k]
                continue
            yield RunResult(arrays=self.history.arrays(k),
                            events=list(self.events[k]), outcome=self.outcome[k],
                            arrival=(float(self.arrival[0, k]), float(self.arrival[1, k])),
                            meta={"backend": self.lanes[k].backend.name})   # as loop.run


def _run_chunk(lanes: list[Lane], record: bool) -> _Chunk:
    """Explicit lanes as one batch (or, fewer than :func:`min_lanes`, one by one); implicit
    lanes (per-lane fixed-point iterations) and lanes whose backend has a lifecycle (a flow
    state of its own, e.g. an external solver) one by one in the scalar loop. BLAS runs on
    one thread meanwhile (restored after): the lanes' small products run several times slower
    when OpenBLAS spreads them over cores, and a script that imported numpy before this
    package has its thread count set already (the package's OPENBLAS_NUM_THREADS default
    comes too late for it)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _run_chunk_here(lanes, record)


def _run_chunk_here(lanes: list[Lane], record: bool) -> _Chunk:
    n = len(lanes)
    out = _Chunk(lanes=lanes, outcome=[""] * n, arrival=np.full((2, n), math.nan),
                 furthest=np.full((2, n), math.nan), events=[[] for _ in range(n)])
    batched = [k for k, lane in enumerate(lanes)
               if not lane.coupling.implicit and is_stateless(lane.backend)]
    if batched and len(batched) < min_lanes(lanes[batched[0]].backend):
        batched = []
    for k in sorted(set(range(n)) - set(batched)):
        lane = lanes[k]
        r = run(lane.integrator, lane.backend, lane.time, lane.coupling,
                initial=_copy(lane.initial))
        out.scalar[k] = r
        out.outcome[k] = r.outcome
        out.arrival[:, k] = r.arrival
        if len(r.arrays["t"]):
            out.furthest[:, k] = np.nanmax(r.arrays["theta"], axis=0)
    if batched:
        _Batch([lanes[k] for k in batched], record, out, np.array(batched)).run()
    return out


def _copy(st: ChainState | None) -> ChainState | None:
    if st is None:
        return None
    return ChainState(y=st.y, status=list(st.status), events=list(st.events),
                      arrival=list(st.arrival))


class _Batch:
    """The explicit coupling loop of :func:`orchestrator.cosim.loop.run` over array lanes."""

    def __init__(self, lanes: list[Lane], record: bool, out: _Chunk, where: np.ndarray):
        """The batch of ``lanes`` at their initial states; :meth:`run` writes the results into
        ``out`` at chunk columns ``where`` (histories too if ``record``)."""
        t0 = lanes[0].time
        if any(la.time.dt != t0.dt or la.time.substeps != t0.substeps for la in lanes):
            raise ValueError("lanes of one batch need the same dt and substeps")
        self.lanes = lanes
        self.dt, self.substeps = t0.dt, t0.substeps
        self.n_steps = np.array([la.time.n_steps for la in lanes])
        self.record = record
        self.integ = LaneIntegrator([la.integrator for la in lanes])
        self.backend = lane_backend([la.backend for la in lanes])
        n = len(lanes)
        states = [_copy(la.initial) or la.integrator.initial_state() for la in lanes]
        # the columns: the active lanes' state y, joint states S and arrival times
        self.Y = np.array([st.y for st in states], dtype=float).T.copy()
        self.S = np.array([[int(s) for s in st.status] for st in states], dtype=np.int8).T.copy()
        self.arr = np.array([st.arrival for st in states], dtype=float).T.copy()
        self.Q = np.full((2, n), math.nan)   # their hinge moments (_query)
        self.errors: dict[int, str] = {}     # column -> why its evaluation raised (_query)
        self.events = object_array([st.events for st in states])   # of the batch lanes
        self.active_events = self.events         # of the columns
        self.ids = np.arange(n)              # batch lane of each column
        self.column = np.arange(n)           # column of each batch lane (-1: it left)
        self.out, self.where = out, where
        for k, e in zip(where, self.events):
            out.events[k] = e
        if self.record:
            out.history = LaneHistory.empty(len(out.lanes), int(self.n_steps.max()) + 1,
                                            self.integ.kernel_args(), where)
        self.furthest = np.full((2, n), -math.inf)
        self.rows = np.zeros(n, dtype=np.int64)
        self.pending: dict[int, tuple] = {}   # batch lane -> its re-drive's second stage

    def run(self) -> None:
        """Run the lanes to their outcomes (``loop.run``'s order of queries and checks)."""
        self._query(0, 0.0, None)
        self.integ.check_stops(self.Y, self.S, self.Q)
        self._settle(0, 0.0, check_divergence=False)
        dt, m = self.dt, self.substeps
        h = dt / m
        n_step = 0
        while len(self.ids):
            t = n_step * dt
            crossed: dict[int, int] = {}   # batch lane -> its event count at the step's start
            for k in range(m):
                self.Y = self.integ.advance(self.Y, self.S, self.arr, self.active_events,
                                            t + k * h, h, self.Q)
                for c, n_ev in self.integ.crossed:
                    crossed.setdefault(int(self.ids[c]), n_ev)
                if self.integ.failed:   # the loop's reason: the integrator's own words
                    self._finish({c: "failed: " + why for c, why in self.integ.failed.items()})
                    if not len(self.ids):
                        return
            t1 = (n_step + 1) * dt
            acc = None
            if self.backend.needs_acceleration:
                acc = self.integ.loads(self.Y, self.S, self.Q)[:2]
            Q_held = self.Q
            n_step += 1
            self._query(n_step, t1, acc)
            self._redrive(crossed, Q_held, t1)
            self._settle(n_step, t1, check_divergence=True)

    # -- pieces of the loop -------------------------------------------------------------------
    def _query(self, n_step: int, t: float, acc) -> None:
        """Hinge moments ``self.Q`` of the active lanes at step ``n_step``; a lane whose
        evaluation raised gets nan moments and its reason in ``self.errors``."""
        Q, errors = self.backend.moments(self.ids, t, self.Y, acc)
        Q = np.array(Q, dtype=float)
        for c in errors:
            Q[:, c] = math.nan
        self.Q, self.errors = Q, errors

    def _redrive(self, crossed: dict[int, int], Q_held: np.ndarray, t1: float) -> None:
        """The loop's re-drive after a contact (:func:`~orchestrator.cosim.loop.redrive_impulse`),
        lane by lane: the lanes of ``crossed`` (batch lane -> its event count at the step's
        start) and those with a pending second stage, whose moments ``self.Q`` at the step's
        end t1 [s] are plausible (``Q_held`` (2, n) [N*m]: the moments held over the step)."""
        lanes = set(crossed) | set(self.pending)
        if not lanes:
            return
        cols, J = [], []
        for lane in lanes:
            pending = self.pending.pop(lane, None)
            c = int(self.column[lane])
            if c < 0:
                continue
            q_end = (float(self.Q[0, c]), float(self.Q[1, c]))
            if c in self.errors or not plausible(*q_end):
                continue
            t_c = last_contact(self.active_events[c], crossed[lane]) if lane in crossed else None
            j, pending = redrive_impulse(t1, t_c, (float(Q_held[0, c]), float(Q_held[1, c])),
                                         q_end, pending, self.dt)
            if pending is not None:
                self.pending[lane] = pending
            if j[0] or j[1]:
                cols.append(c)
                J.append(j)
        if cols:   # ChainIntegrator.apply_impulse, compiled over the columns
            lane_kernels.apply_impulses(*self.integ.kernel_args()[:2], self.Y, self.S,
                                        np.array(cols), np.array(J, dtype=float).T.copy())

    def _settle(self, n_step: int, t: float, check_divergence: bool) -> None:
        """Record the row of step ``n_step`` (time ``t`` [s]) of every active lane and let the
        lanes leave whose moments failed (``loop._query``'s reasons), whose state diverged,
        that deployed or that reached their last step (``loop.run``'s order)."""
        Y, ids, Q = self.Y, self.ids, self.Q
        if self.record:
            H = self.out.history
            lane_kernels.record(Y, self.S, Q, t, H.raw, H.t, self.where, ids, self.rows)
        code = np.empty(len(ids), dtype=np.int8)
        lane_kernels.settle(Y, Q, self.arr, ids, self.n_steps, n_step, check_divergence,
                            MAX_HINGE_MOMENT, self.furthest, self.rows, code)
        leave = np.flatnonzero(code)
        if len(leave):
            self._finish({int(c): self._reason(int(code[c]), c, n_step, t) for c in leave})

    def _reason(self, code: int, c: int, n_step: int, t: float) -> str:
        """The outcome of column c leaving with :func:`lane_kernels.settle` code ``code``."""
        y = self.Y[:4, c].tolist()
        if code == lane_kernels.LANE_BAD_MOMENT:
            if c in self.errors:
                return "failed: " + raised_message(self._name(c), n_step, t, y, self.errors[c])
            return "failed: " + nonfinite_message(self._name(c), n_step, t, y,
                                                  float(self.Q[0, c]), float(self.Q[1, c]))
        if code == lane_kernels.LANE_DIVERGED:
            return "failed: " + diverged_message(n_step, t, tuple(y))
        return "deployed" if code == lane_kernels.LANE_DEPLOYED else "not deployed by t_end"

    def _name(self, c: int) -> str:
        return self.lanes[self.ids[c]].backend.name

    def _finish(self, reasons: dict[int, str]) -> None:
        """Columns ``reasons`` leave the batch with that outcome; the arrays are compacted."""
        if not reasons:
            return
        out = self.out
        for c, why in reasons.items():
            lane = self.ids[c]
            k = self.where[lane]
            out.outcome[k] = why
            out.arrival[:, k] = self.arr[:, c]
            rows = self.rows[lane]
            out.furthest[:, k] = self.furthest[:, lane] if rows else math.nan
            if self.record:
                out.history.rows[k] = rows
        leave = np.zeros(len(self.ids), dtype=bool)
        leave[np.fromiter(reasons, dtype=np.int64)] = True
        keep = np.flatnonzero(~leave)
        self.column[self.ids[leave]] = -1
        self.ids = self.ids[keep]
        self.column[self.ids] = np.arange(len(self.ids))
        # take(axis=1) keeps them C-ordered (a[:, keep] is F-ordered, and the kernels would
        # compile a second time for that layout)
        self.Y, self.S, self.arr = (a.take(keep, axis=1) for a in (self.Y, self.S, self.arr))
        self.Q = self.Q.take(keep, axis=1)
        self.integ = self.integ.take(keep)
        self.active_events = self.events[self.ids]
