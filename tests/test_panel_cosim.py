"""Panel-backend co-simulations of paper cases: coupling schemes and the torque search."""

from __future__ import annotations

import math

import pytest

from orchestrator.app.mintorque import _bisect, _Evaluator
from orchestrator.cosim.loop import CouplingSettings, TimeSettings, run
from orchestrator.io.build import backend_of, integrator_of
from orchestrator.io.spec import load_case

from .conftest import PAPER_DIR


@pytest.mark.parametrize("name", ["synchronous_40", "nonfixed_first_40"])
def test_explicit_and_implicit_agree_within_the_explicit_error(name):
    """Explicit coupling error measured by halving dt (first order: e(dt) ~ 2 |t(dt) - t(dt/2)|);
    the converged implicit run must agree with explicit within it, and its log shows real
    iterations and no unconverged step."""
    spec = load_case(PAPER_DIR / f"{name}.yaml")
    backend = backend_of(spec)

    def deploy(dt, scheme):
        res = run(integrator_of(spec), backend, TimeSettings(dt=dt, t_max=1.0, t_end=1.0),
                  CouplingSettings(scheme=scheme, rtol=1e-8, atol=1e-8))
        assert res.deployed, res.outcome
        return res

    ex, ex_half, im = deploy(0.002, "explicit"), deploy(0.001, "explicit"), deploy(0.002,
                                                                                  "implicit")
    explicit_error = 2.0 * abs(ex.deploy_time - ex_half.deploy_time)
    assert explicit_error > 0
    assert abs(ex.deploy_time - im.deploy_time) <= explicit_error
    it = im.arrays["coupling_iterations"][1:]
    assert im.nonconverged_steps == 0 and it.min() >= 2 and it.mean() > 2.5
    assert (im.arrays["coupling_residual"][1:] <= 1e-8 + 1e-8 * 500).all()


def test_panel_min_torque_deploys_and_minus_tol_does_not():
    """Synchronous 40 m/s with the paper's T2 = 2 N*m: the smallest T1 found deploys within
    t_max and T1 - tol does not."""
    spec = load_case(PAPER_DIR / "synchronous_40.yaml")
    ev = _Evaluator(spec)
    tol = 0.1
    T1 = _bisect(lambda T: ev.ok(T, 2.0), 60.0, tol)
    assert T1 is not None and T1 > 1.0
    r = ev.run(T1, 2.0)
    assert r.deployed and r.deploy_time <= spec.time.t_max
    below = ev.run(T1 - tol, 2.0)
    assert not (below.deployed and below.deploy_time <= spec.time.t_max)
    assert not math.isnan(r.deploy_time)
