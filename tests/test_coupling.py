"""Coupling schemes against a tight monolithic reference integration.

Reference: scipy's DOP853 at rtol = atol = 1e-12 on the same equations of motion with the
analytic spring-damper hinge moments evaluated continuously (no coupling at all).
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orchestrator.cosim.backends import AnalyticBackend, HingeLoads
from orchestrator.cosim.integrator import ChainIntegrator, ChainState
from orchestrator.cosim.joints import DriveLaw, Joint, JointStatus, Mode
from orchestrator.cosim.loop import CouplingSettings, TimeSettings, run
from orchestrator.cosim.outcome import Verdict
from orchestrator.io.build import chain_of
from orchestrator.io.hdf5 import write_run
from orchestrator.physics.dynamics import FullDynamics

from .conftest import paper_spec

Q0 = (0.2, 0.1)
WIDE = Joint(stowed=-3.0, deployed=3.0)   # stops out of reach
NO_DRIVE = (DriveLaw("constant"), DriveLaw("constant"))


def _dynamics(gravity: float) -> FullDynamics:
    return FullDynamics.from_chain(chain_of(paper_spec(gravity=gravity)))


def _integrator(dyn, joints=(WIDE, WIDE)) -> ChainIntegrator:
    return ChainIntegrator(dyn, joints, NO_DRIVE, Mode.SYNCHRONOUS)


def _start(q0=Q0) -> ChainState:
    return ChainState(y=(q0[0], q0[1], 0.0, 0.0) + (0.0,) * 6,
                      status=[JointStatus.FREE, JointStatus.FREE])


def reference(dyn, backend: AnalyticBackend, t_eval: np.ndarray, q0=Q0) -> np.ndarray:
    def f(t, y):
        M11, M12, M22, b1, b2 = dyn.terms(*y)
        Q = backend.hinge_moments(t, y[:2], y[2:], (0, 0))
        M = np.array([[M11, M12], [M12, M22]])
        a = np.linalg.solve(M, [Q[0] - b1, Q[1] - b2])
        return [y[2], y[3], a[0], a[1]]

    sol = solve_ivp(f, (0, t_eval[-1]), [q0[0], q0[1], 0, 0], method="DOP853", rtol=1e-12,
                    atol=1e-12, t_eval=t_eval)
    return sol.y[:2].T


SPRING = AnalyticBackend(stiffness=(20.0, 2.0), damping=(0.3, 0.02), neutral=(0.9, 0.6))


def _error(dt: float, scheme: str, dyn, ref_t, ref_theta) -> float:
    res = run(_integrator(dyn), SPRING, TimeSettings(dt=dt, t_max=1.0, t_end=1.0),
              CouplingSettings(scheme=scheme, rtol=1e-12, atol=1e-10, max_iterations=100),
              initial=_start())
    a = res.arrays
    stride = int(round(0.004 / dt))
    assert np.allclose(a["t"][::stride], ref_t)
    return float(np.abs(a["theta"][::stride] - ref_theta).max())


@pytest.fixture(scope="module")
def ref():
    dyn = _dynamics(gravity=0.0)
    t = np.arange(0, 251) * 0.004
    return dyn, t, reference(dyn, SPRING, t)


def test_explicit_coupling_is_first_order(ref):
    dyn, t, theta = ref
    e1, e2 = _error(0.002, "explicit", dyn, t, theta), _error(0.001, "explicit", dyn, t, theta)
    assert e1 > 1e-5  # a real lag error, well above the integrator's own
    # one-step lag of the held moments: error ~ dt (halving dt halves it: ratio 1.8-2.2)
    assert 1.8 <= e1 / e2 <= 2.2, (e1, e2)


def test_implicit_coupling_converged_is_second_order(ref):
    """Converged iterations integrate the load by the trapezoidal rule (linear waveform over the
    step), so the coupled scheme is second order; RK4 alone is fourth (next test)."""
    dyn, t, theta = ref
    e1, e2 = _error(0.004, "implicit", dyn, t, theta), _error(0.002, "implicit", dyn, t, theta)
    e_explicit = _error(0.002, "explicit", dyn, t, theta)
    assert e2 < e_explicit / 50
    assert 3.6 <= e1 / e2 <= 4.4, (e1, e2)


def test_dynamics_integrator_alone_is_fourth_order():
    """Vacuum free swing under gravity (no coupling): RK4 error ratio 16 when dt halves."""
    dyn = _dynamics(gravity=9.81)
    t = np.arange(0, 51) * 0.02
    theta_ref = reference(dyn, AnalyticBackend(), t)

    def err(dt):
        res = run(_integrator(dyn), AnalyticBackend(), TimeSettings(dt=dt, t_end=1.0),
                  initial=_start())
        stride = int(round(0.02 / dt))
        return np.abs(res.arrays["theta"][::stride] - theta_ref).max()

    e1, e2 = err(0.02), err(0.01)
    assert 14.0 <= e1 / e2 <= 18.0, (e1, e2)


def test_aitken_needs_fewer_iterations_than_constant_relaxation():
    """Stiff coupling: a strong damper on axis 2 where its inertia is smallest (theta1 = 90 deg),
    c dt / M22 ~ 2.4 > 1, so plain fixed-point iteration would diverge."""
    dyn = _dynamics(gravity=0.0)
    stiff = AnalyticBackend(stiffness=(0.0, 5.0), damping=(0.0, 10.0), neutral=(1.5, 0.5))
    counts = {}
    for relax in ("constant", "aitken"):
        res = run(_integrator(dyn), stiff, TimeSettings(dt=0.002, t_end=0.2),
                  CouplingSettings(scheme="implicit", relaxation=relax, omega=0.3, rtol=1e-10,
                                   atol=1e-12, max_iterations=200),
                  initial=_start((1.5, 0.0)))
        assert res.nonconverged_steps == 0, relax
        counts[relax] = int(res.arrays["coupling_iterations"][1:].sum())
    assert counts["aitken"] < 0.5 * counts["constant"], counts


def test_energy_audit_damper_dissipation_equals_energy_loss():
    """Dampers only, gravity on: -(work of the hinge moments) = E(0) - E(end) to 1e-6."""
    dyn = _dynamics(gravity=9.81)
    damper = AnalyticBackend(damping=(0.4, 0.05))
    for scheme in ("explicit", "implicit"):
        res = run(_integrator(dyn), damper, TimeSettings(dt=0.002, t_end=1.0),
                  CouplingSettings(scheme=scheme), initial=_start((0.5, 0.8)))
        a = res.arrays
        dissipated = -a["work_aero"][-1].sum()
        lost = a["energy"][0] - a["energy"][-1]
        assert dissipated > 0.1
        assert abs(dissipated - lost) / lost < 1e-6, (scheme, dissipated, lost)


def test_nonconverged_steps_are_flagged():
    dyn = _dynamics(gravity=0.0)
    stiff = AnalyticBackend(stiffness=(0.0, 5.0), damping=(0.0, 10.0), neutral=(1.5, 0.5))
    res = run(_integrator(dyn), stiff, TimeSettings(dt=0.002, t_end=0.05),
              CouplingSettings(scheme="implicit", relaxation="constant", omega=0.3, rtol=1e-12,
                               atol=0.0, max_iterations=3), initial=_start((1.5, 0.0)))
    assert res.nonconverged_steps > 0
    assert f"coupling not converged in {res.nonconverged_steps} steps" in res.outcome
    assert np.all(res.arrays["coupling_iterations"][1:] == 3)
    assert np.all(res.arrays["coupling_residual"][1:] > 0)


class _Failing:
    name = "flaky"

    def __init__(self, step_fail: int, how: str):
        self.n, self.step_fail, self.how = 0, step_fail, how

    def hinge_moments(self, t, q, qd, qdd):
        self.n += 1
        if self.n > self.step_fail:
            if self.how == "raise":
                raise RuntimeError("solver diverged")
            return HingeLoads(1e300 if self.how == "huge" else float("nan"), 0.0)
        return HingeLoads(0.0, 0.0)


@pytest.mark.parametrize("how,text", [
    ("raise", "raised at step 10"),
    ("nan", "non-finite hinge moments (nan, 0.0) at step 10"),
    # finite but absurd: would overflow the impact's energy arithmetic (1e300 squared)
    ("huge", "implausible (beyond 1e+09 N*m) hinge moments (1e+300, 0.0) at step 10")])
def test_backend_failure_keeps_partial_history(tmp_path, how, text):
    spec = paper_spec(gravity=9.81, backend={"kind": "vacuum"})
    integ = ChainIntegrator(_dynamics(9.81), (Joint(0, math.pi / 2), Joint(0, math.pi / 2)),
                            (DriveLaw("constant", 13.0), DriveLaw("constant", 8.0)),
                            Mode.SYNCHRONOUS)
    res = run(integ, _Failing(10, how), TimeSettings())
    assert res.outcome.startswith("failed: ") and text in res.outcome
    assert res.outcome.verdict is Verdict.FAILED and text in res.outcome.reason
    assert res.outcome == "failed: " + res.outcome.reason
    assert "theta=" in res.outcome and "t=0.02 s" in res.outcome
    assert len(res.arrays["t"]) == 10 and np.all(np.isfinite(res.arrays["theta"]))
    out = tmp_path / "failed.h5"
    write_run(out, spec, res)
    with h5py.File(out) as f:
        (g,) = f["cases"].values()
        assert g.attrs["status"] == "complete" and g.attrs["outcome"].startswith("failed")
        assert g["t"].shape == (10,)


LATCH1, LATCH2 = 0.7, 0.62  # rad: axis 1 latches first (at ~0.31 s), then axis 2 (~0.94 s)


@pytest.fixture(scope="module")
def latch_ref():
    """Monolithic DOP853 reference through both latches (rtol = atol = 1e-12): both axes free
    until theta1 = LATCH1; plastic impact (omega1 -> 0, generalized momentum of axis 2 kept:
    omega2 += M21 omega1 / M22); axis 2 alone until theta2 = LATCH2. Returns the dynamics,
    the latch times [s] and theta2 at t = 0.5 s [rad] (between the latches)."""
    dyn = _dynamics(gravity=0.0)

    def f(t, y, locked):
        M11, M12, M22, b1, b2 = dyn.terms(*y)
        Q = SPRING.hinge_moments(t, y[:2], y[2:], (0, 0))
        if locked:
            return [0.0, y[3], 0.0, (Q[1] - b2) / M22]
        a = np.linalg.solve([[M11, M12], [M12, M22]], [Q[0] - b1, Q[1] - b2])
        return [y[2], y[3], a[0], a[1]]

    def hit(axis, angle):
        ev = lambda t, y, locked: y[axis] - angle  # noqa: E731
        ev.terminal, ev.direction = True, 1
        return ev

    kw = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
    free = solve_ivp(f, (0, 1), [Q0[0], Q0[1], 0, 0], args=(False,), events=hit(0, LATCH1), **kw)
    t1, y = free.t_events[0][0], free.y_events[0][0].copy()
    M11, M12, M22, _, _ = dyn.terms(*y)
    y[3] += M12 * y[2] / M22
    y[2] = 0.0
    locked = solve_ivp(f, (t1, 1), y, args=(True,), events=hit(1, LATCH2), dense_output=True,
                       **kw)
    return dyn, (t1, locked.t_events[0][0]), float(locked.sol(0.5)[1])


def _latch_run(dyn, dt, scheme):
    integ = ChainIntegrator(dyn, (Joint(-3.0, LATCH1), Joint(-3.0, LATCH2)), NO_DRIVE,
                            Mode.SYNCHRONOUS)
    return run(integ, SPRING, TimeSettings(dt=dt, t_end=1.0),
               CouplingSettings(scheme=scheme, rtol=1e-12, atol=1e-12, max_iterations=100),
               initial=_start())


@pytest.mark.parametrize("scheme,ratio,tol", [("implicit", 4.0, 0.2), ("explicit", 2.0, 0.1)])
def test_coupling_order_holds_through_latch_impacts(latch_ref, scheme, ratio, tol):
    """Error ratios per halving of dt (4, 2, 1 ms) on theta2 between the latches and on both
    latch times: second order implicit, first order explicit, after the impacts as before.
    The implicit window before a contact ends at the contact located with its own waveform and
    the backend is asked again after the impact; ending it at the full-step attempt's contact
    time instead left the load ramp across the jump (ratios ~1 after the first latch)."""
    dyn, latches, theta2 = latch_ref
    errs = []
    for dt in (0.004, 0.002, 0.001):
        res = _latch_run(dyn, dt, scheme)
        times = [e.time for e in res.events if e.kind == "latch"]
        assert len(times) == 2 and res.deployed
        errs.append([abs(res.arrays["theta"][int(round(0.5 / dt)), 1] - theta2),
                     abs(times[0] - latches[0]), abs(times[1] - latches[1])])
    errs = np.array(errs)
    assert errs.min() > 1e-9  # well above the reference's and the integrator's own error
    ratios = errs[:-1] / errs[1:]
    assert np.all(np.abs(ratios - ratio) <= tol), ratios


def test_coupling_settings_refuse_an_unknown_scheme_or_relaxation():
    with pytest.raises(ValueError, match="explicit, implicit, got 'semi'"):
        CouplingSettings(scheme="semi")
    with pytest.raises(ValueError, match="aitken, constant, got 'fast'"):
        CouplingSettings(relaxation="fast")
    assert CouplingSettings(scheme="implicit").implicit and not CouplingSettings().implicit
