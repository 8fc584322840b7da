"""Coupling order through latch impacts on paper cases (panel backend), and the coupling-error
estimate against the true error.

Reference: the same case, implicit, at dt = 1/16 ms (rtol = atol = 1e-12); its own convergence
is checked against dt = 1/8 ms. Measured per halving of dt (2, 1, 0.5 ms): the error of both
angles (the larger) at a step boundary a few ms after the first latch, and of the final latch
time. One case per mode, each stopped just after its final latch (t_end), ~50 s in all.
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
#        final latch in the claim)
CASES = {
    # flip latch of axis 2 at 0.342 s (44 rad/s), axis 1 latches at 0.492 s at 0.53 rad/s
    "synchronous_40": (0.3, 0.348, 0.498, True),
    # axis 2 latches at 0.317 s (9.4 rad/s), then axis 1 at 0.962 s (2.7 rad/s)
    "fixed_first_10": (0.3, 0.338, 0.966, True),
    # axis 1 latches at 0.442 s (9.1 rad/s), then axis 2 flips and latches at 0.475 s (89 rad/s);
    # the final latch is claimed from dt = 1 ms on (see the implicit test)
    "nonfixed_first_20": (0.4, 0.464, 0.480, False),
}


def _contacts(res):
    return [e for e in res.events if e.kind != "release"]


@pytest.fixture(scope="module", params=sorted(CASES))
def study(request):
    name = request.param
    t_before, t_theta, t_end, final = CASES[name]
    setup = setup_of(load_case(PAPER_DIR / f"{name}.yaml"))

    def go(dt, scheme):
        res = run(setup.integrator(), setup.backend, TimeSettings(dt=dt, t_max=1.0, t_end=t_end),
                  CouplingSettings(scheme=scheme, rtol=1e-12, atol=1e-12, max_iterations=100))
        assert res.deployed and res.nonconverged_steps == 0, (name, dt, scheme, res.outcome)
        return res

    runs = {(dt, s): go(dt, s) for dt in DTS for s in ("implicit", "explicit")}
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
def test_reference_converges(study):
    name, _, _, ref, ref_half, _ = study
    assert abs(ref.deploy_time - ref_half.deploy_time) <= 1e-5, name
    for a, b in zip(_contacts(ref), _contacts(ref_half)):
        assert (a.axis, a.kind) == (b.axis, b.kind) and abs(a.time - b.time) <= 1e-5


@pytest.mark.slow
def test_implicit_stays_second_order_after_latches(study):
    """Ratio 4 +- 0.6 on theta before and after the first latch and on the final latch time.

    The non-fixed-first final latch is claimed from dt = 1 ms on. There axis 2 flips through
    90 deg in ~30 ms (89 rad/s at the latch), so a 2 ms step spans ~18 deg of the flip, and the
    flip crosses the edges of the stall blend window, where the smoothstep weight is C1 but its
    second derivative jumps: the O(dt^3) part of the error still depends on where those edges
    fall in the step. Measured on nonfixed_first_20, halvings 2/1, 1/0.5, 0.5/0.25 ms: 5.84,
    4.02, 4.12 (the 2/1 ms ratio is outside 4 +- 0.6). On nonfixed_first_40: 12.8, 2.17, 3.72.
    Before the centre-of-pressure ramp's corner was rounded (a slope discontinuity of the hinge
    moment at ~69 and ~82 deg of the flip) they were 4.14 and 4.74 and did not settle."""
    name, _, final, *_ = study
    ratios, e = _ratios(study, "implicit")
    assert np.all(np.abs(ratios[:, :2] - 4.0) <= 0.6), (name, ratios, e)
    if final:
        assert np.all(np.abs(ratios[:, 2] - 4.0) <= 0.6), (name, ratios, e)
    else:
        fine, e_fine = _ratios(study, "implicit", DTS[1:] + (DTS[-1] / 2,))
        assert np.all(np.abs(fine[:, 2] - 4.0) <= 0.6), (name, fine, e_fine)


@pytest.mark.slow
def test_explicit_stays_first_order_after_latches(study):
    name = study[0]
    ratios, e = _ratios(study, "explicit")
    assert np.all(np.abs(ratios - 2.0) <= 0.3), (name, ratios, e)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["implicit", "explicit"])
def test_error_estimate_within_factor_two_of_true_error(study, scheme):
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
