"""Surrogate lanes of a batch (vectorised lookup) against the scalar loop (scalar lookup)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import orchestrator as fw
from orchestrator.app.surfaces import with_torques
from orchestrator.cosim.batch import Lane, run_lanes
from orchestrator.cosim.integrator import ChainIntegrator
from orchestrator.cosim.loop import run
from orchestrator.io.backend_registry import min_batch_lanes
from orchestrator.io.build import setup_of
from surrogate.plugin import SurrogateBackendSpec

from ..test_batch import assert_same_run, lanes_of
from .conftest import paper, with_backend


@pytest.fixture(autouse=True)
def every_batch_batched(monkeypatch):
    """Small batches take the batch path too (by default they run in the scalar loop)."""
    monkeypatch.setattr("orchestrator.cosim.batch.MIN_LANES", 1)
    monkeypatch.setattr(SurrogateBackendSpec, "MIN_BATCH_LANES", 1)


def _specs(path, out_of_range="refuse"):
    backend = {"kind": "surrogate", "file": str(path), "out_of_range": out_of_range}
    rng = np.random.default_rng(5)
    return [with_torques(with_backend(paper(f"{mode}_{V}"), backend), *rng.uniform(3, 30, 2))
            for mode in ("synchronous", "nonfixed_first", "fixed_first") for V in (10, 30, 50)]


def test_surrogate_lanes_equal_the_scalar_runs(small_surrogate):
    """Bit for bit: a scalar run takes the batch lanes' lookup and chain step on one lane."""
    _, path = small_surrogate
    specs = _specs(path)
    got = fw.run_batch(specs)
    for spec, g in zip(specs, got):
        assert_same_run(fw.run_case(spec), g, exact=True)
    assert {g.meta["backend"] for g in got} == {"surrogate"}
    assert len({g.outcome for g in got}) == 2


def test_surrogate_lanes_have_their_own_floor_for_the_batch_path(small_surrogate, monkeypatch):
    """Surrogate lanes (a cheap scalar step) take the batch path from their spec model's
    MIN_BATCH_LANES lanes, whatever MIN_LANES: below it they are the scalar runs bit for
    bit; sweeps group them by the same floor."""
    from orchestrator.cosim import batch

    _, path = small_surrogate
    specs = _specs(path)[:6]
    batches = []
    monkeypatch.setattr(batch._Batch, "run", lambda self: batches.append(len(self.where)))
    monkeypatch.setattr(batch, "MIN_LANES", 4)
    monkeypatch.setattr(SurrogateBackendSpec, "MIN_BATCH_LANES", 7)
    assert min_batch_lanes("surrogate") == 7 and min_batch_lanes("panel") == 4
    for spec, g in zip(specs, fw.run_batch(specs)):
        assert_same_run(fw.run_case(spec), g, exact=True)
    assert batches == []
    monkeypatch.setattr(SurrogateBackendSpec, "MIN_BATCH_LANES", 6)
    batch._run_chunk(lanes_of(specs), record=True)   # (the stub leaves the results empty)
    assert batches == [6]


def _overreaching(lane: Lane) -> Lane:
    """The lane with axis 1 latching at 120 deg, beyond the surrogate's 90 deg: its state
    leaves the sampled range mid-run (the spec check that refuses this is bypassed)."""
    ig = lane.integrator
    j1, j2 = ig.joints
    far = ChainIntegrator(ig.dynamics, (replace(j1, deployed=math.radians(120.0)), j2),
                          ig.drives, ig.mode)
    return replace(lane, integrator=far)


def test_a_refused_lane_fails_alone_mid_run(small_surrogate):
    _, path = small_surrogate
    lanes = lanes_of(_specs(path)[:4])
    bad = _overreaching(lanes[0])
    with_bad = list(run_lanes([lanes[0], lanes[1], bad, lanes[2], lanes[3]]))
    without = list(run_lanes(lanes))
    failed = with_bad.pop(2)
    ref = run(bad.integrator, bad.backend, bad.time)
    assert ref.outcome.startswith("failed: backend 'surrogate' raised at step ")
    assert "outside the surrogate's sampled range: theta1" in ref.outcome
    assert len(ref.arrays["t"]) > 50   # mid-run
    assert_same_run(ref, failed)
    for a, b in zip(without, with_bad):
        assert_same_run(a, b, exact=True)


def test_clamped_lanes_equal_the_scalar_runs_and_warn(small_surrogate):
    _, path = small_surrogate
    lane = _overreaching(lanes_of(_specs(path, "clamp")[:1])[0])
    with pytest.warns(RuntimeWarning, match="clamped to the range"):
        ref = run(lane.integrator, setup_of(_specs(path, "clamp")[0]).backend, lane.time)
    with pytest.warns(RuntimeWarning, match="clamped to the range"):
        (got,) = run_lanes([lane])
    assert not ref.outcome.startswith("failed")
    assert_same_run(ref, got)


def test_surrogate_lanes_use_the_plugins_own_evaluator(small_surrogate):
    """The batch finds the surrogate's vectorised evaluator through the backend class (the cosim
    layer does not import the surrogate package), not the per-lane fallback; a mix of kinds
    falls back to the scalar calls."""
    from orchestrator.cosim.lane_backends import lane_backend
    from surrogate.backend import SurrogateLanes

    _, path = small_surrogate
    backends = [setup_of(s).backend for s in _specs(path)[:3]]
    assert isinstance(lane_backend(backends), SurrogateLanes)
    panel = setup_of(paper("synchronous_40")).backend
    assert lane_backend([panel, panel]).name == "panel"
    assert lane_backend([backends[0], panel]).name == "mixed"
