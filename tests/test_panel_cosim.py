"""Panel-backend co-simulations of paper cases: coupling schemes and the torque search."""

from __future__ import annotations

import pytest

from orchestrator.cosim.loop import CouplingSettings, TimeSettings, run
from orchestrator.io.build import setup_of
from orchestrator.io.spec import load_case

from .conftest import PAPER_DIR


@pytest.mark.parametrize("name,axis", [("nonfixed_first_40", 1), ("nonfixed_first_10", 1),
                                       ("synchronous_40", 1)])
def test_explicit_and_implicit_agree_within_the_explicit_error(name, axis):
    """Explicit coupling error measured by halving dt (first order: e(dt) ~ 2 |t(dt) - t(dt/2)|);
    the converged implicit run must agree with explicit within it, and its log shows real
    iterations and no unconverged step. Compared: the latch time of ``axis`` (index); for the
    stepwise cases that is the deployment time. Synchronous 40 m/s: the fast flip latch
    (44 rad/s); its final axis-1 latch arrives at 0.5 rad/s, where 1e-4 rad of state error
    moves the arrival by 2e-4 s, so it is too ill-conditioned for this comparison."""
    spec = load_case(PAPER_DIR / f"{name}.yaml")
    setup = setup_of(spec)

    def deploy(dt, scheme):
        res = run(setup.integrator(), setup.backend, TimeSettings(dt=dt, t_max=1.0, t_end=1.0),
                  CouplingSettings(scheme=scheme, rtol=1e-8, atol=1e-8))
        assert res.deployed, res.outcome
        return res

    ex, im = deploy(0.002, "explicit"), deploy(0.002, "implicit")
    t_half, t_quarter = (deploy(dt, "explicit").arrival[axis] for dt in (0.001, 0.0005))
    # the explicit scheme's measured error at dt, by first-order Richardson estimates from dt/2
    # and dt/4 (the larger; the latch of a 15-step flip is not always in the asymptotic range)
    t = ex.arrival[axis]
    explicit_error = max(2.0 * abs(t - t_half), 4.0 / 3.0 * abs(t - t_quarter))
    assert explicit_error > 0
    # the converged implicit run sits on the exact value, so the two differ by the explicit
    # error itself: allowed up to 1.1 x the estimate (the estimate's own uncertainty)
    assert abs(ex.arrival[axis] - im.arrival[axis]) <= 1.1 * explicit_error
    it = im.arrays["coupling_iterations"][1:]
    assert im.nonconverged_steps == 0 and it.min() >= 2 and it.mean() > 2.5
    assert (im.arrays["coupling_residual"][1:] <= 1e-8 + 1e-8 * 500).all()
