"""Coupling order through latch impacts on paper cases (panel backend), and the coupling-error
estimate against the true error.

Reference: the same case, implicit, at dt = 1/16 ms (rtol = atol = 1e-12); its own convergence
is checked against dt = 1/8 ms. Measured per halving of dt (2, 1, 0.5 ms): the error of both
angles (the larger) at a step boundary a few ms after the first latch, and of the final latch
time. Each claim on at least one case per mode (``CASES`` says which case carries which), each run
stopped just after its final latch (t_end), ~60 s in all.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.cosim.error_estimate import richardson
from orchestrator.cosim.loop import CouplingSettings, TimeSettings, run
from orchestrator.io.build import setup_of
from orchestrator.io.spec import load_case

from .conftest import PAPER_DIR

DTS = (0.002, 0.001, 0.0005)
REF_DT = 0.002 / 32

# case: (t_before, t_theta [s]: step boundaries before and after the first latch, t_end [s],
#        implicit final latch claimed from dt = 2 ms (else from 1 ms), explicit claims made)
CASES = {
    # flip latch of axis 2 at 0.342 s (44 rad/s), axis 1 latches at 0.492 s at 0.53 rad/s
    "synchronous_40": (0.3, 0.348, 0.498, True, True),
    # axis 2 latches at 0.317 s (9.4 rad/s), then axis 1 at 0.962 s (2.7 rad/s)
    "fixed_first_10": (0.3, 0.338, 0.966, True, True),
    # axis 1 latches at 0.378 s, then axis 2 flips and latches at 0.414 s. Explicit is not yet
    # in its asymptotic range after the latch at these dt: the theta error 6.5 ms after it is
    # -5.7e-4, -4.7e-4, -4.2e-4, -1.9e-4, -7.6e-5 rad at dt = 2 ms ... 0.125 ms (ratios 1.2,
    # 1.1, 2.2, 2.6), so only the implicit claims are made here
    "nonfixed_first_10": (0.3, 0.384, 0.418, True, False),
    # axis 1 latches at 0.442 s (9.1 rad/s), then axis 2 flips and latches at 0.475 s (89 rad/s);
    # its final latch is claimed from dt = 1 ms on (see the implicit test)
    "nonfixed_first_20": (0.4, 0.464, 0.480, False, True),
}


def _contacts(res):
    return [e for e in res.events if e.kind != "release"]


ALL = pytest.mark.parametrize("study", sorted(CASES), indirect=True)
EXPLICIT = pytest.mark.parametrize("study", sorted(n for n, c in CASES.items() if c[4]),
                                   indirect=True)


@pytest.fixture(scope="module")
def study(request):
    name = request.param
    t_before, t_theta, t_end, final, explicit = CASES[name]
    setup = setup_of(load_case(PAPER_DIR / f"{name}.yaml"))

    def go(dt, scheme):
        res = run(setup.integrator(), setup.backend, TimeSettings(dt=dt, t_max=1.0, t_end=t_end),
                  CouplingSettings(scheme=scheme, rtol=1e-12, atol=1e-12, max_iterations=100))
        assert res.deployed and res.nonconverged_steps == 0, (name, dt, scheme, res.outcome)
        return res

    schemes = ("implicit", "explicit") if explicit else ("implicit",)
    runs = {(dt, s): go(dt, s) for dt in DTS for s in schemes}
    if not final:
        runs[DTS[-1] / 2, "implicit"] = go(DTS[-1] / 2, "implicit")
    return (name, (t_before, t_theta), final, go(REF_DT, "implicit"), go(2 * REF_DT, "implicit"),
            runs)


def _errors(res, ref, dt, times):
    """max |theta - theta_ref| [rad] at each of ``times`` (step boundaries), then |final latch
    time - reference| [s]."""
    assert len(_contacts(res)) == 2
    out = []
    for t in times:
        i, i_ref = int(round(t / dt)), int(round(t / REF_DT))
        assert math.isclose(res.arrays["t"][i], t) and math.isclose(ref.arrays["t"][i_ref], t)
        out.append(float(np.abs(res.arrays["theta"][i] - ref.arrays["theta"][i_ref]).max()))
    return out + [abs(res.deploy_time - ref.deploy_time)]


def _ratios(study, scheme, dts=DTS):
    """Error ratios per halving of dt, rows (2/1 ms, 1/0.5 ms, ...), columns (theta before the
    first latch, theta after it, final latch time); and the errors, rows per dt."""
    name, times, _, ref, _, runs = study
    e = np.array([_errors(runs[dt, scheme], ref, dt, times) for dt in dts])
    assert e.min() > 1e-9  # far above the reference's own error (next test)
    return e[:-1] / e[1:], e


@pytest.mark.slow
@ALL
def test_reference_converges(study):
    name, _, _, ref, ref_half, _ = study
    assert abs(ref.deploy_time - ref_half.deploy_time) <= 1e-5, name
    for a, b in zip(_contacts(ref), _contacts(ref_half)):
        assert (a.axis, a.kind) == (b.axis, b.kind) and abs(a.time - b.time) <= 1e-5


@pytest.mark.slow
@ALL
def test_implicit_stays_second_order_after_latches(study):
    """Ratio 4 +- 0.6 on theta before and after the first latch and on the final latch time.

    The final latch of the faster non-fixed-first cases is not in the asymptotic range at 2 ms:
    axis 2 flips the whole span about the body y axis at 70-90 rad/s, so all strips cross the
    stall blend window together (weight incidence 17 -> 7 deg in ~2.4 ms at 40 m/s, inside one
    2 ms step), and the smoothstep weight's second derivative jumps at the window's edges
    (measured on the 40 m/s reference: d^2 Q/dt^2 jumps by ~1e7 N*m/s^2 on axis 2 and ~6e7 on
    axis 1 at the upper edge).
    Final-latch ratios at the halvings 2/1, 1/0.5, 0.5/0.25 ms: nonfixed_first_10 3.91, 4.24,
    4.09 (claimed from 2 ms); _20 5.84, 4.02, 4.12 (claimed from 1 ms); _30 15.2, 2.14, 5.12;
    _40 12.8, 2.17, 3.72; _50 0.42, 2.95, 4.91 (not claimed). A C2 weight (smootherstep) was
    tried and did not settle them (_30: 30.5, 1.49, 4.66)."""
    name, _, final, *_ = study
    ratios, e = _ratios(study, "implicit")
    assert np.all(np.abs(ratios[:, :2] - 4.0) <= 0.6), (name, ratios, e)
    if final:
        assert np.all(np.abs(ratios[:, 2] - 4.0) <= 0.6), (name, ratios, e)
    else:
        fine, e_fine = _ratios(study, "implicit", DTS[1:] + (DTS[-1] / 2,))
        assert np.all(np.abs(fine[:, 2] - 4.0) <= 0.6), (name, fine, e_fine)


@pytest.mark.slow
@EXPLICIT
def test_explicit_stays_first_order_after_latches(study):
    name = study[0]
    ratios, e = _ratios(study, "explicit")
    assert np.all(np.abs(ratios - 2.0) <= 0.3), (name, ratios, e)


@pytest.mark.slow
@ALL
def test_implicit_error_estimate_within_factor_two_of_true_error(study):
    _check_estimate(study, "implicit")


@pytest.mark.slow
@EXPLICIT
def test_explicit_error_estimate_within_factor_two_of_true_error(study):
    _check_estimate(study, "explicit")


def _check_estimate(study, scheme):
    """Richardson from dt/2 at dt = 2 and 1 ms: the deploy time, every contact time and the
    free axis's angle at a contact (where it is not locked) against the fine reference; same
    sign, magnitude within a factor 2."""
    name, _, _, ref, _, runs = study
    checked = 0
    for dt in DTS[:2]:
        coarse = runs[dt, scheme]
        est = richardson(coarse, runs[dt / 2, scheme], dt, scheme)
        pairs = [(est.deploy_time, coarse.deploy_time - ref.deploy_time)]
        for k, (c, r) in enumerate(zip(_contacts(coarse), _contacts(ref))):
            pairs.append((est.contact_times[k], c.time - r.time))
            pairs += [(est.contact_theta[k][i], c.theta[i] - r.theta[i]) for i in (0, 1)
                      if abs(c.theta[i] - r.theta[i]) > 1e-10]
        for estimate, true in pairs:
            assert 0.5 <= estimate / true <= 2.0, (name, scheme, dt, estimate, true)
            checked += 1
    assert checked >= 6
