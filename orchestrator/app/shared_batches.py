"""Several feasibility searches of one wing, their rounds of runs merged into shared batches.

A search (:func:`orchestrator.app.mintorque.search`) asks for its runs in rounds: the coarse
grid, then refinement, bisection and probing rounds, some of only a few torque pairs, each
waiting for the one before. Run alone, a round of a few pairs is a batch too small to pay (or
the scalar loop); a search takes ~20-35 such rounds. :func:`search_together` runs several
searches at once, one thread each, and :class:`SharedBatches` holds each round until every
search still running has asked for its next one, then co-simulates all the requests as one
batch (:func:`orchestrator.cosim.batch.lane_outcomes`) and hands each search its own outcomes.

The searches' results are those of the searches run one by one: every lane of a batch gives the
numbers it gives alone (``orchestrator.cosim.lane_backends``: a lane's moments do not depend on
its neighbours), and each search sees only its own requests, in its own order. (A round small
enough to take the scalar loop when run alone, fewer lanes than
``orchestrator.cosim.batch.min_lanes`` of its backend: a one-lane surrogate round, differs
from its batched twin by the aero kernels' round-off, ~1e-16 s in a deployment time.)
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import chain

import numpy as np

from ..cosim.batch import Lane, Outcomes, lane_outcomes
from ..io.spec import CaseSpec
from .outcomes import deploy_lanes


@dataclass
class _Request:
    lanes: Iterator[Lane]
    n: int
    result: Outcomes | None = None
    error: BaseException | None = None


def split_outcomes(out: Outcomes, counts: list[int]) -> list[Outcomes]:
    """``out`` cut into consecutive parts of ``counts`` lanes."""
    parts, start = [], 0
    for n in counts:
        s = slice(start, start + n)
        parts.append(Outcomes(outcome=out.outcome[s], deployed=out.deployed[s],
                              deploy_time=out.deploy_time[s], arrival=out.arrival[s],
                              furthest_deg=out.furthest_deg[s]))
        start += n
    return parts


class SharedBatches:
    """Requests of ``clients`` threads, run as one batch once every client still running waits.

    Each client calls :meth:`deploy_outcomes` (the signature of
    :func:`orchestrator.app.outcomes.deploy_outcomes`, blocking until its outcomes are known)
    and :meth:`leave` once when it is done, also when it fails. The batch runs in the thread of
    the last client to arrive; an error in it is raised in every client of that batch. The
    specs must share a batch key (:func:`orchestrator.app.batch.batch_key`).
    """

    def __init__(self, clients: int):
        self._cond = threading.Condition()
        self._active = clients
        self._pending: list[_Request] = []
        self.batches: list[int] = []       # lanes per batch run

    def deploy_outcomes(self, spec: CaseSpec, torque_pairs, *, t_end: float | None = None
                        ) -> Outcomes:
        pairs = np.asarray(torque_pairs, dtype=float).reshape(-1, 2)
        req = _Request(deploy_lanes(spec, pairs, t_end=t_end), len(pairs))  # checks them
        with self._cond:
            self._pending.append(req)
            self._run_if_all_wait()
            while req.result is None and req.error is None:
                self._cond.wait()
        if req.error is not None:
            raise req.error
        return req.result

    def leave(self) -> None:
        """A client is done: the others no longer wait for it."""
        with self._cond:
            self._active -= 1
            self._run_if_all_wait()

    def _run_if_all_wait(self) -> None:
        if not self._pending or len(self._pending) < self._active:
            return
        batch, self._pending = self._pending, []
        try:
            out = lane_outcomes(chain.from_iterable(r.lanes for r in batch))
            for r, part in zip(batch, split_outcomes(out, [r.n for r in batch])):
                r.result = part
            self.batches.append(len(out))
        except BaseException as exc:  # every waiting client learns of it
            for r in batch:
                r.error = exc
        finally:
            self._cond.notify_all()


def search_together(specs: list[CaseSpec], cap: float = 100.0, tol: float = 0.1,
                    grid: int = 11, topology: float = 5.0) -> list:
    """:func:`orchestrator.app.mintorque.search` of every spec (all of one batch key), the
    searches' rounds merged into shared batches; results in the order of ``specs``. An error
    of one search is raised (after the others finished), and so is an interruption; either
    carries the searches finished by then as ``finished_searches``, [(spec, result)]."""
    from .mintorque import search

    try:
        return [_detached(r) for r in together(
            lambda spec, outcomes: search(spec, cap, tol, grid, topology, outcomes=outcomes),
            specs)]
    except BaseException as exc:
        exc.finished_searches = [(sp, _detached(r))  # type: ignore[attr-defined]
                                 for sp, r in getattr(exc, "finished", ())]
        raise


def together(work, specs: list[CaseSpec]) -> list:
    """``work(spec, outcomes)`` of every spec (all of one batch key), one thread each, with
    ``outcomes`` the :meth:`SharedBatches.deploy_outcomes` of them all (the signature of
    :func:`orchestrator.app.outcomes.deploy_outcomes`): their rounds of runs merged into
    shared batches; results in the order of ``specs``. An error of one is raised (after the
    others finished), and so is an interruption; either carries what finished by then as
    ``finished``, [(spec, result)]."""
    from ..io.build import setup_of

    if not specs:
        return []
    setup_of(specs[0])  # build the shared panel model once, before the threads
    shared = SharedBatches(len(specs))
    results: list = [None] * len(specs)
    errors: list[BaseException] = []

    def one(k: int) -> None:
        try:
            results[k] = work(specs[k], shared.deploy_outcomes)
        except BaseException as exc:
            errors.append(exc)
        finally:
            shared.leave()

    threads = [threading.Thread(target=one, args=(k,), daemon=True, name=f"together-{k}")
               for k in range(len(specs))]
    try:
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        if errors:
            raise errors[0]
    except BaseException as exc:  # e.g. Ctrl-C of an in-process task: keep what is finished
        exc.finished = [(specs[k], r)  # type: ignore[attr-defined]
                        for k, r in enumerate(results) if r is not None]
        raise
    return results


def _detached(res):
    """``res`` with its map detached from the shared evaluator (whose lock does not pickle)."""
    if res.fmap is not None:
        res.fmap.detach()
    return res


def groups_of(n: int, parts: int) -> list[list[int]]:
    """Indices 0..n-1 dealt round-robin into ``min(parts, n)`` groups (neighbouring cases, e.g.
    one mode at rising airspeeds, cost alike, so each group gets a share of each)."""
    parts = max(1, min(parts, n))
    return [list(range(k, n, parts)) for k in range(parts)] if n else []



def search_together_task(spec_jsons: list[str], cap: float, tol: float, grid: int,
                         topology: float) -> list:
    """Worker entry point of :func:`search_together` (picklable arguments)."""
    return search_together([CaseSpec.model_validate_json(j) for j in spec_jsons], cap, tol,
                           grid, topology)
