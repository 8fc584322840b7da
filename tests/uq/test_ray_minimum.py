"""The ray search of the minimum torque against the two-stage swing in vacuum (no gravity).

Nonfixed-first: axis 1 swings the wing alone (inertia I1 about axis 1), latches at 90 deg, then
axis 2 flips plate and deployed wing together (I2 about axis 2). From rest under constant
torques each stage takes sqrt(2 Theta I / T), so on the ray (T1, T2) = T (d1, d2) the smallest
T deploying by t_max is T = 2 Theta (sqrt(I1 / d1) + sqrt(I2 / d2))^2 / t_max^2, and a ray with
a zero component never deploys.
"""

import math

import numpy as np
import pytest

from orchestrator.app.ray_minimum import RAYS, ray_minimum

from ..conftest import vacuum_case


def inertias(spec) -> tuple[float, float]:
    """I1, I2 [kg*m^2] by hand from the spec's numbers (paper attitude: wing CAD x is axis 1;
    with axis 1 at 90 deg the wing's CAD z lies along axis 2 (body y))."""
    w, p = spec.wing, spec.plate
    J = w.inertia.tensor_si()
    x, _, z = w.cg
    I1 = J[0, 0] + w.mass * x ** 2
    I2 = J[2, 2] + w.mass * z ** 2 + p.inertia.tensor_si()[1, 1] + p.mass * (
        p.cg[0] ** 2 + p.cg[2] ** 2)
    return I1, I2


def test_ray_minima_match_the_two_stage_swing():
    spec = vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0)
    assert spec.wing.cg[1] == 0 and spec.plate.cg[1] == 0
    I1, I2 = inertias(spec)
    theta, tmax = math.pi / 2, spec.time.t_max
    tol = 0.05
    res = ray_minimum(spec, cap=20.0, tol=tol)
    for (d1, d2), got in zip(RAYS, res.per_ray):
        if d1 == 0 or d2 == 0:
            assert math.isnan(got)
            continue
        exact = 2 * theta * (math.sqrt(I1 / d1) + math.sqrt(I2 / d2)) ** 2 / tmax ** 2
        # the ray's answer is the upper end of a bracket of width <= tol around the crossing
        # (measured with tol = 1e-4: within 1.2e-5 N*m of the formula)
        assert exact - 1e-4 <= got <= exact + tol + 1e-4, (d1, d2, got, exact)
    best = int(np.nanargmin(res.per_ray))
    assert res.T == res.per_ray[best] and res.pair == (res.T * RAYS[best][0],
                                                       res.T * RAYS[best][1])
    assert RAYS[best] == (1.0, 1.0)   # of these rays, T1 = T2 needs the least max torque


def test_nothing_deploys_under_the_cap():
    spec = vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0)
    res = ray_minimum(spec, cap=2.0, tol=0.1)
    assert math.isnan(res.T) and np.isnan(res.per_ray).all()
    assert res.runs == len(RAYS) * 17       # the coarse grid only


@pytest.mark.parametrize("cap", [20.0])
def test_runs_counted(cap):
    spec = vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0)
    res = ray_minimum(spec, cap=cap, tol=cap / 16 / 17 * 1.01)  # one refinement round
    open_rays = int(np.isfinite(res.per_ray).sum())
    assert res.runs == len(RAYS) * 17 + open_rays * 16


def test_a_bracket_is_closed_in_the_fewest_rounds_with_the_fewest_runs():
    """From the grid step 100 / 16 = 6.25 N*m to 0.2 N*m: 16 points a round would take two
    rounds (17^2 >= 31.25); two rounds of 5 points (6^2 = 36 >= 31.25) do it with 10 runs a
    ray instead of 32, and 4 points (25) would not. The answer stays within tol of the
    two-stage formula."""
    spec = vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0)
    I1, I2 = inertias(spec)
    res = ray_minimum(spec, cap=100.0, tol=0.2)
    open_rays = int(np.isfinite(res.per_ray).sum())
    assert open_rays == 3 and res.runs == len(RAYS) * 17 + open_rays * 2 * 5
    for (d1, d2), got in zip(RAYS, res.per_ray):
        if d1 and d2:
            exact = 2 * math.pi / 2 * (math.sqrt(I1 / d1) + math.sqrt(I2 / d2)) ** 2 \
                / spec.time.t_max ** 2
            assert exact - 1e-4 <= got <= exact + 0.2 + 1e-4


def test_samples_searched_together_equal_the_samples_one_by_one(monkeypatch):
    """``mintorque_group_task`` (the samples' ray rounds in shared batches, the runs at their
    minima in one batch) against ``mintorque_task`` per sample: the same minima, pairs, run
    counts and stored runs, bit for bit; the group ran as many batches as its longest search
    has rounds, not their sum. The samples differ in the plate's mass (one batch key)."""
    from orchestrator.app import shared_batches
    from orchestrator.app.uncertainty import mintorque_group_task, mintorque_task

    specs = [vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0,
                         plate={"mass": m}) for m in (0.3, 1.5, 4.0)]
    jsons = [s.canonical_json() for s in specs]
    calls = []
    real = shared_batches.lane_outcomes
    monkeypatch.setattr(shared_batches, "lane_outcomes",
                        lambda lanes: calls.append(1) or real(lanes))
    group = mintorque_group_task(jsons, "rays", cap=20.0, tol=0.02)
    shared_calls = len(calls)
    alone = [mintorque_task(j, "rays", cap=20.0, tol=0.02) for j in jsons]
    rounds = [len(calls) - shared_calls]
    assert shared_calls < rounds[0] and shared_calls >= rounds[0] / len(specs)
    mins = set()
    for (cid_g, res_g, be_g), (cid_a, res_a, be_a) in zip(group, alone):
        assert cid_g == cid_a and be_g == be_a
        assert res_g.meta["run_spec"] == res_a.meta["run_spec"]
        for k in ("min_torque", "metric_runs"):
            assert res_g.meta["case_attrs"][k] == res_a.meta["case_attrs"][k]
        assert np.array_equal(res_g.meta["case_attrs"]["min_pair"],
                              res_a.meta["case_attrs"]["min_pair"])
        assert res_g.arrays.keys() == res_a.arrays.keys()
        for name in res_g.arrays:
            assert np.array_equal(res_g.arrays[name], res_a.arrays[name]), name
        mins.add(res_g.meta["case_attrs"]["min_torque"])
    assert len(mins) == 3   # the plate's mass moves the minimum
