"""Searches run together (their rounds merged into shared batches) against the same searches run
one by one: the second implementation is the reference. Every sample's outcome and every torque
must be identical; deployment times agree to 1e-12 s (a round that is run alone may be small
enough for the scalar loop, whose aero kernel differs from the batch one by round-off)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from orchestrator.app.execution import SerialExecutor
from orchestrator.app.mintorque import search
from orchestrator.app.outcomes import deploy_outcomes
from orchestrator.app.shared_batches import SharedBatches, groups_of, search_together
from orchestrator.app.study import run_study
from orchestrator.io.spec import load_cases

from .conftest import PAPER_DIR

SETTINGS = dict(cap=40.0, tol=0.5, grid=5, topology=10.0)
QUICK = dict(cap=40.0, tol=1.25, grid=5, topology=10.0)   # fewer rounds, for the fast tier


def _cases(backend: str = "vacuum", airspeeds=(40.0,)):
    return [c.with_backend(backend) for c in load_cases(PAPER_DIR / "study.yaml")
            if c.airspeed in airspeeds]


def _same(a, b) -> None:
    assert a.name == b.name and a.status == b.status
    assert a.evaluations == b.evaluations
    for attr in ("T_minmax", "pair", "T_minsum", "pair_sum", "robust_pair", "T1_given_T2",
                 "T2_given_T1"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr), err_msg=attr)
    np.testing.assert_allclose(a.deploy_time, b.deploy_time, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.fmap.state, b.fmap.state)
    np.testing.assert_allclose(a.fmap.time, b.fmap.time, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.frontier, b.frontier)


@pytest.mark.slow
def test_searches_run_together_equal_the_searches_run_alone():
    cases = [c for c in _cases() if c.mode != "fixed-first"]
    alone = [search(c, **QUICK) for c in cases]
    together = search_together(cases, **QUICK)
    for a, b in zip(alone, together):
        _same(a, b)


@pytest.mark.slow
def test_panel_searches_run_together_equal_the_searches_run_alone():
    cases = _cases("panel")
    alone = [search(c, **SETTINGS) for c in cases]
    for a, b in zip(alone, search_together(cases, **SETTINGS)):
        _same(a, b)


def test_shared_batches_merge_the_waiting_requests_and_return_each_its_own():
    """Three clients ask at once: one batch of all their pairs; each gets exactly what
    ``deploy_outcomes`` gives it alone."""
    spec = _cases()[0]
    requests = [np.array([[5.0, 5.0], [40.0, 40.0]]), np.array([[20.0, 1.0]]),
                np.array([[30.0, 30.0], [0.5, 0.5], [12.0, 3.0]])]
    shared = SharedBatches(len(requests))
    got: dict[int, object] = {}

    def client(k: int) -> None:
        try:
            got[k] = shared.deploy_outcomes(spec, requests[k], t_end=1.0)
        finally:
            shared.leave()

    threads = [threading.Thread(target=client, args=(k,)) for k in range(len(requests))]
    for th in threads:
        th.start()
    for th in threads:
        th.join(60)
    assert shared.batches == [6]
    for k, pairs in enumerate(requests):
        ref = deploy_outcomes(spec, pairs, t_end=1.0)
        assert got[k].outcome == ref.outcome
        np.testing.assert_array_equal(got[k].deploy_time, ref.deploy_time)
        np.testing.assert_array_equal(got[k].arrival, ref.arrival)


def test_a_bad_request_fails_its_client_only():
    spec = _cases()[0]
    shared = SharedBatches(2)
    with pytest.raises(ValueError, match="torque_pairs must be finite"):
        shared.deploy_outcomes(spec, [[np.nan, 1.0]])
    shared.leave()   # the other client is alone now: its batch runs at once
    out = shared.deploy_outcomes(spec, [[40.0, 40.0]], t_end=1.0)
    assert out.deployed.tolist() == [True]


@pytest.mark.slow
def test_run_study_in_groups_equals_one_task_per_case():
    cases = _cases(airspeeds=(20.0, 40.0))
    kw = dict(cap=40.0, tol=0.5, map_grid=5, topology=10.0, progress=False)
    one = run_study(cases, SerialExecutor(), **kw)
    grouped = run_study(cases, SerialExecutor(), groups=2, **kw)
    assert list(one) == list(grouped)
    for cid in one:
        _same(one[cid].search, grouped[cid].search)


def test_groups_deal_the_cases_round_robin():
    assert groups_of(5, 2) == [[0, 2, 4], [1, 3]]
    assert groups_of(2, 4) == [[0], [1]]
    assert groups_of(0, 3) == []


def test_an_interrupted_group_hands_over_the_searches_it_finished(monkeypatch):
    """Ctrl-C in one search of an in-process group (here raised by a stand-in search): the
    study's partial results keep the searches of the group that had finished."""
    from orchestrator.app import mintorque

    cases = _cases()
    done = []

    def fake_search(spec, *args, outcomes=None, **kw):
        if spec.mode == "fixed-first":
            while len(done) < len(cases) - 1:   # the others finish first
                threading.Event().wait(0.01)
            raise KeyboardInterrupt
        done.append(spec.case_id)
        return mintorque.MinTorqueResult(name=spec.name, mode=spec.mode,
                                         airspeed=spec.airspeed, status="ok", tol=1.0, cap=1.0)

    monkeypatch.setattr(mintorque, "search", fake_search)
    with pytest.raises(KeyboardInterrupt) as info:
        run_study(cases, SerialExecutor(), progress=False, groups=1)
    partial = info.value.partial
    kept = sorted(cid for cid, st in partial.items() if st.search is not None)
    assert kept == sorted(done) and len(kept) == len(cases) - 1



def test_torque_pairs_beyond_a_spec_s_bound_are_refused_with_the_range():
    """``deploy_outcomes`` takes the torques a spec could hold (|T| <= 1e4 N*m): beyond it a
    ValueError names the range, before any run (a spec's torque field says the same)."""
    import orchestrator as fw
    from orchestrator.errors import SpecError
    from orchestrator.io.model_specs import MAX_TORQUE

    from .conftest import paper_spec

    spec = _cases()[0]
    with pytest.raises(ValueError, match=r"within \[-10000, 10000\] N\*m .* got 1e\+07"):
        fw.deploy_outcomes(spec, [(1e7, 1.0)])
    assert fw.deploy_outcomes(spec, [(MAX_TORQUE, 0.0)], t_end=0.01).outcome
    with pytest.raises(SpecError, match="drive.axis1.torque"):
        paper_spec(drive={"axis1": {"law": "constant", "torque": 1.0001e4}})
    assert {"run_case", "run_batch", "deploy_outcomes"} <= set(dir(fw))
