"""The coupling-error estimate's order check on synthetic runs (x(dt) = x* + C dt^p + ...):
the Richardson numbers where the observed order is the scheme's, a refusal with its reason where
it is not. The estimate against true errors on paper cases is in test_order_latches."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from orchestrator.cosim.error_estimate import ORDER_TOLERANCE, richardson
from orchestrator.cosim.integrator import Event

DT = 0.002


def _run(deploy: float, latch: float, theta1: float):
    """What richardson reads of a run: its deploy time [s] and its events (a release, then an
    axis-2 latch at ``latch`` [s] with theta1 [rad] there and theta2 on its stop, then the
    axis-1 latch at ``deploy``)."""
    return SimpleNamespace(deploy_time=deploy, events=[
        Event(0.0, 1, "release", 0.0, 0.0),
        Event(latch, 1, "latch", 9.0, 1.0, (theta1, math.pi / 2)),
        Event(deploy, 0, "latch", 0.5, 0.1, (math.pi / 2, math.pi / 2))])


def _runs(deploy, latch, theta1):
    """Runs at DT, DT/2, DT/4 from each quantity's law of dt [s]."""
    return [_run(deploy(h), latch(h), theta1(h)) for h in (DT, DT / 2, DT / 4)]


def test_first_order_sequences_give_richardson_and_pass_the_check():
    runs = _runs(lambda h: 0.9 + 2.0 * h, lambda h: 0.3 - 0.5 * h, lambda h: 1.0 + 3.0 * h)
    est = richardson(*runs[:2], DT, "explicit", runs[2])
    assert est.asymptotic is True and not est.refused
    assert est.deploy_time == pytest.approx(2.0 * DT, rel=1e-9)
    assert est.contact_times[0] == pytest.approx(-0.5 * DT, rel=1e-9)
    assert est.contact_theta[0][0] == pytest.approx(3.0 * DT, rel=1e-9)
    # theta2 sits on its stop at both contacts and the locked axis at the last: not checked
    assert {c.what for c in est.checks} == {"deploy time", "axis2 latch time",
                                            "theta1 at axis2 latch", "axis1 latch time"}
    assert all(abs(c.observed - 1.0) < 1e-6 for c in est.checks)
    assert "asymptotic at this dt (observed orders 1.00-1.00, expected 1)" in est.text()
    assert "+4 ms" in est.text()


def test_off_order_quantities_are_refused_with_their_observed_and_expected_order():
    # the deploy time's differences shrink 1.26x per halving (observed order 0.33, as the
    # explicit final latch of synchronous_10 did before the contact re-drive); theta1 at the
    # first latch changes sign between the halvings; the latch time is first order
    deploy = {DT: 0.9 + 2e-3, DT / 2: 0.9 + 1e-3, DT / 4: 0.9 + 1e-3 - 1e-3 / 1.26}
    theta1 = {DT: 1.0 + 4e-5, DT / 2: 1.0, DT / 4: 1.0 + 2e-5}
    runs = _runs(deploy.__getitem__, lambda h: 0.3 - 0.5 * h, theta1.__getitem__)
    est = richardson(*runs[:2], DT, "explicit", runs[2])
    assert est.asymptotic is False
    refused = {c.what: c for c in est.refused}
    assert set(refused) == {"deploy time", "theta1 at axis2 latch", "axis1 latch time"}
    assert refused["deploy time"].observed == pytest.approx(math.log2(1.26), rel=1e-9)
    assert abs(refused["deploy time"].observed - 1.0) > ORDER_TOLERANCE
    assert math.isnan(refused["theta1 at axis2 latch"].observed)
    assert refused["theta1 at axis2 latch"].ratio == pytest.approx(-2.0, rel=1e-9)
    # no number where refused; the first-order latch time keeps its estimate
    assert math.isnan(est.deploy_time) and math.isnan(est.contact_theta[0][0])
    assert est.contact_times[0] == pytest.approx(-0.5 * DT, rel=1e-9)
    text = est.text()
    assert "deploy time not asymptotic" in text
    assert "not asymptotic at this dt: deploy time: observed order 0.33, expected 1" in text
    assert ("theta1 at axis2 latch: its differences at dt/2 and dt/4 have opposite signs "
            "(ratio -2), expected order 1") in text


def test_implicit_expects_order_two():
    second = [_run(0.9 + 50.0 * h * h, 0.3 + 10.0 * h * h, 1.0 - 7.0 * h * h)
              for h in (DT, DT / 2, DT / 4)]
    est = richardson(*second[:2], DT, "implicit", second[2])
    assert est.asymptotic is True
    assert est.deploy_time == pytest.approx(50.0 * DT * DT, rel=1e-9)
    first = [_run(0.9 + 2.0 * h, 0.3, 1.0) for h in (DT, DT / 2, DT / 4)]
    est = richardson(*first[:2], DT, "implicit", first[2])
    assert [c.reason() for c in est.refused] == [
        "deploy time: observed order 1.00, expected 2", "axis1 latch time: observed order "
        "1.00, expected 2"]


def test_without_the_dt4_run_nothing_is_checked():
    runs = _runs(lambda h: 0.9 + 2.0 * h, lambda h: 0.3, lambda h: 1.0 + h * h)
    est = richardson(*runs[:2], DT, "explicit")
    assert est.checks == () and est.asymptotic is None and est.verdict() == ""
    assert "order checked" not in est.text()
    assert est.deploy_time == pytest.approx(2.0 * DT, rel=1e-9)


def test_contacts_that_differ_at_dt4_are_not_order_checked():
    runs = _runs(lambda h: 0.9 + 2.0 * h, lambda h: 0.3 - 0.5 * h, lambda h: 1.0 + 3.0 * h)
    runs[2].events = runs[2].events[:2]
    est = richardson(*runs[:2], DT, "explicit", runs[2])
    assert [c.what for c in est.checks] == ["deploy time"]
    assert est.contact_times[0] == pytest.approx(-0.5 * DT, rel=1e-9)
    assert "contacts not order-checked" in est.text()


def test_fluent_lag_lines_from_batched_runs_equal_the_scalar_estimates():
    """``foldwing generate``'s lag lines run every case at dt, dt/2 and dt/4 through the batch
    engine; each line carries the estimate the scalar runs give (``run_case`` with
    ``error_estimate``, explicit coupling): the same text, since the two engines agree to
    round-off."""
    from orchestrator.app.runner import run_case
    from orchestrator.app.summary import fluent_lag_lines
    from orchestrator.io.spec import load_cases

    from .conftest import PAPER_DIR

    cases = [c for c in load_cases(PAPER_DIR / "study.yaml") if c.airspeed == 20.0]
    lines = fluent_lag_lines(cases)
    assert len(lines) == len(cases) + 1
    for spec, line in zip(cases, lines):
        scalar = run_case(spec.replace(**{"coupling.scheme": "explicit"}), error_estimate=True)
        est = scalar.meta["error_estimate"]
        assert line.startswith(f"{spec.name} (explicit coupling as in the UDF, panel backend): "
                               f"{est.text()[:-1]}"), (line, est.text())
