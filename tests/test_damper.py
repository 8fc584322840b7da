"""Damper sizing against the damped 1-DOF swing under a constant torque (vacuum, no gravity).

In nonfixed-first mode axis 1 swings alone (the plate held): I theta'' = T - c theta', from
rest, until the latch at Theta = 90 deg. Along the motion dtheta = I w dw / (T - c w), so the
latch is reached at the rate w_L with

    Theta = (I / c) [ -w_L - (T / c) ln(1 - c w_L / T) ],

and the latch absorbs E = I w_L^2 / 2. For the energy limit E_lim, w_L = sqrt(2 E_lim / I) and
the equation above, solved for c (its right side falls monotonically with c), is the smallest
damper meeting the limit.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from orchestrator.app.damper import size_damper

from .conftest import vacuum_case

T1, T2 = 5.0, 12.0


def inertia_about_axis1(spec) -> float:
    """Wing inertia about axis 1 from the spec's numbers: axis 1 (joint-1 z) is the wing's
    CAD x axis (the paper's stowed attitude maps W x to joint z), so I = J_xx + m d^2 with d
    the CG's distance from the axis."""
    w = spec.wing
    assert tuple(w.stowed_attitude[2]) == (1.0, 0.0, 0.0) and spec.joints.axis1.axis == (0, 0, 1)
    J = w.inertia.tensor_si()
    return J[0, 0] + w.mass * (w.cg[0] ** 2 + w.cg[1] ** 2)


def analytic_damping(I: float, T: float, theta: float, energy: float) -> float:
    wL = math.sqrt(2 * energy / I)

    def excess(c):   # angle reached at w_L, minus the latch angle
        return I / c * (-wL - T / c * math.log1p(-c * wL / T)) - theta

    return brentq(excess, 1e-9, T / wL * (1 - 1e-12), xtol=1e-14)


def test_undamped_impact_energy_is_the_work_of_the_torque():
    spec = vacuum_case("nonfixed-first", T1, T2, gravity=0.0, time={"t_end": 8.0})
    res = size_damper(spec, 1, 1e6, c_max=1.0, lanes=2)
    assert res.status == "no damper needed"
    assert res.samples[0][1] == pytest.approx(T1 * math.pi / 2, rel=1e-9)


@pytest.mark.parametrize("limit", [3.0, pytest.param(6.0, marks=pytest.mark.slow)])
def test_smallest_damper_matches_the_damped_swing(limit):
    spec = vacuum_case("nonfixed-first", T1, T2, gravity=0.0, time={"t_max": 2.5})
    I = inertia_about_axis1(spec)
    exact = analytic_damping(I, T1, math.pi / 2, limit)
    tol = 1e-3
    res = size_damper(spec, 1, limit, c_max=4.0, tol=tol)
    assert res.status == "ok", res.status
    assert res.energy <= limit and res.deploys
    assert res.bracket[1] - res.bracket[0] <= tol
    # the sizing meets the analytic value within its bracket, plus the co-simulation's own
    # error (RK4 at dt = 2 ms, latch located inside the step: 2e-7 and 1.5e-6 relative
    # measured at 3 J and 6 J with tol = 1e-6)
    # measured: 4e-9 relative with tol = 1e-7
    assert exact * (1 - 2e-6) <= res.damping <= exact * (1 + 2e-6) + tol, (res.damping, exact)
    # and the energy at the answer is the analytic E(c) = I w_L(c)^2 / 2 there
    assert res.energy == pytest.approx(limit, abs=limit * 1e-3)


@pytest.mark.slow
def test_too_slow_damper_is_reported():
    spec = vacuum_case("nonfixed-first", T1, T2, gravity=0.0, time={"t_max": 1.0, "t_end": 4.0})
    res = size_damper(spec, 1, 0.5, c_max=40.0, tol=1e-2)
    I = inertia_about_axis1(spec)
    c = analytic_damping(I, T1, math.pi / 2, 0.5)
    assert res.damping == pytest.approx(c, abs=1e-2 + 1e-5)
    # the swing at that c takes longer than the 1 s limit: t from theta(t) = Theta
    tau = I / c
    t_latch = brentq(lambda t: T1 / c * (t - tau * (1 - np.exp(-t / tau))) - math.pi / 2,
                     1e-6, 100)
    assert t_latch > 1.0
    assert res.status.startswith("too slow") and not res.deploys


def friction_reference(I: float, T: float, theta: float, energy: float, w_f: float) -> float:
    """The brake torque F whose swing I theta'' = T - F w / sqrt(w^2 + w_f^2) (the joint's
    regularised Coulomb law) reaches theta with kinetic energy ``energy``: the ODE solved by
    scipy to 1e-12, then F by root finding (an implementation independent of the tool's)."""
    from scipy.integrate import solve_ivp

    def impact_energy(F):
        def rhs(t, y):
            return [y[1], (T - F * y[1] / math.sqrt(y[1] ** 2 + w_f ** 2)) / I]

        def reach(t, y):
            return y[0] - theta
        reach.terminal = True
        sol = solve_ivp(rhs, (0, 100), [0.0, 0.0], events=reach, rtol=1e-12, atol=1e-14)
        return 0.5 * I * sol.y_events[0][0][1] ** 2

    return brentq(lambda F: impact_energy(F) - energy, 0.0, T * 0.999, xtol=1e-12)


@pytest.mark.slow
def test_smallest_friction_brake_matches_the_braked_swing():
    spec = vacuum_case("nonfixed-first", T1, T2, gravity=0.0, time={"t_max": 2.5})
    I = inertia_about_axis1(spec)
    limit, tol = 3.0, 1e-4
    exact = friction_reference(I, T1, math.pi / 2, limit, spec.joints.axis1.friction_speed)
    # nearly the work balance (T - F) Theta = E: the regularisation costs ~1e-2 N*m here
    assert exact == pytest.approx(T1 - limit / (math.pi / 2), abs=0.05)
    res = size_damper(spec, 1, limit, c_max=T1, tol=tol, device="friction")
    assert res.status == "ok", res.status
    assert res.energy <= limit and res.deploys
    # measured: 4e-9 relative with tol = 1e-7
    assert exact * (1 - 2e-6) <= res.damping <= exact * (1 + 2e-6) + tol, (res.damping, exact)
