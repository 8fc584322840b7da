"""The feasible-region search: oracles with known answers (no physics), then the synchronous
paper cases against a brute-force scan made with the project's own runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.app.feasibility import FeasibilityMap, MapSettings, find_minima

S2 = math.sqrt(2.0)

# name: (deploys(T1, T2), true min max(T1, T2), true min T1 + T2, more-torque-fails?, regions,
#        holes)
ORACLES = {
    # monotone: T1 T2 >= 400; both minima at (20, 20)
    "monotone": (lambda a, b: a * b >= 400.0, 20.0, 40.0, False, 1, 0),
    # a band where more T2 fails: T1 >= 12.34 deploys only up to T2 = 3, or far to the right
    "band": (lambda a, b: a >= 12.34 and (b <= 3.0 or a >= 20.0 + 0.3 * b), 12.34, 12.34,
             True, 1, 0),
    # an island (disk of radius 6 at (20, 20)) well below the main region T1 >= 60
    "island": (lambda a, b: a >= 60.0 or (a - 20) ** 2 + (b - 20) ** 2 <= 36.0,
               20.0 - 6.0 / S2, 40.0 - 12.0 / S2, True, 2, 0),
    # a region touching T2 = 0 (the minimum sits on the axis)
    "touches-zero": (lambda a, b: a >= 7.3, 7.3, 7.3, False, 1, 0),
    # everything deploys: the answer is (0, 0)
    "all": (lambda a, b: True, 0.0, 0.0, False, 1, 0),
    # a hole: T1 + T2 >= 20 except a disk of radius 8 at (50, 50)
    "hole": (lambda a, b: a + b >= 20.0 and (a - 50) ** 2 + (b - 50) ** 2 > 64.0, 10.0, 20.0,
             True, 1, 1),
}


def _oracle(f):
    calls = []

    def evaluate(pairs):
        calls.append(len(pairs))
        ok = np.array([f(a, b) for a, b in pairs], dtype=bool)
        return ok, np.where(ok, 0.5, np.nan)
    return evaluate, calls


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ORACLES))
def test_oracle_minima_certificates_and_hazards(name):
    f, minmax, minsum, hazard, regions, holes = ORACLES[name]
    evaluate, calls = _oracle(f)
    fmap = FeasibilityMap(evaluate, MapSettings()).build()
    mins = find_minima(fmap)
    u = fmap.unit
    assert u <= 0.1
    # every answer is a sampled pair that deploys, within the resolution of the truth (a sum of
    # two lattice coordinates: two units)
    i, j = mins.minmax
    assert fmap.state[i, j] == 1 and f(i * u, j * u)
    assert minmax - 1e-9 <= max(i, j) * u <= minmax + u + 1e-9
    i, j = mins.minsum
    assert f(i * u, j * u) and minsum - 1e-9 <= (i + j) * u <= minsum + 2 * u + 1e-9
    # the certificate, checked on the samples independently of the code that made it
    T1, T2, ok, _ = fmap.samples()
    level = mins.certificate.level
    assert not np.any(ok & (np.maximum(T1, T2) < level - 1e-9))
    assert mins.certificate.samples_below == int(np.sum(np.maximum(T1, T2) < level - 1e-9))
    assert mins.certificate.spacing <= max(u, level / 4 + 1e-9)
    # the pair one unit lower on its binding axis (or both, on the diagonal) was run and fails
    i, j = mins.minmax
    lower = (i - 1, j) if i > j else (i, j - 1) if j > i else (i - 1, j - 1)
    if min(lower) >= 0:
        assert fmap.state[lower] == 0
    # hazards: reported exactly where more torque fails, with sampled evidence that holds
    evidence = fmap.hazard_evidence()
    assert (evidence is not None) == hazard
    assert (fmap.hazard().sum() > 0) == hazard
    if evidence:
        (a, b), (c, d) = evidence
        assert f(a, b) and not f(c, d) and a <= c and b <= d
    assert fmap.topology() == {"regions": regions, "holes": holes}
    # the most robust pair is a sampled pair that deploys, no higher than 10 % above the minimum
    assert fmap.state[mins.robust] == 1 and f(mins.robust[0] * u, mins.robust[1] * u)
    assert max(mins.robust) <= 1.1 * max(mins.minmax) + 1e-9
    assert sum(calls) == fmap.evaluations      # no pair evaluated twice


def test_nothing_deploys_is_reported_not_guessed():
    evaluate, _ = _oracle(lambda a, b: False)
    fmap = FeasibilityMap(evaluate, MapSettings(cap=50.0)).build()
    mins = find_minima(fmap)
    assert mins.minmax is None and mins.certificate is None
    assert fmap.evaluations == 11 * 11


def test_settings_refuse_bad_values():
    for kwargs, field in (({"cap": -1.0}, "cap"), ({"grid": 2}, "grid"),
                          ({"resolution": 20.0}, "resolution"),
                          ({"topology": 0.01}, "topology")):
        with pytest.raises(ValueError, match=field):
            MapSettings(**kwargs)


def test_margins_on_the_band_by_line_searches():
    """At the band's minimum (12.34, 0) T2 may rise to 3 only: the line searches measure it."""
    from orchestrator.app.mintorque import _margin_lines, _margins, search_lines

    f = ORACLES["band"][0]
    s = MapSettings()
    evaluate, _ = _oracle(f)
    pair = (12.421875, 0.0)
    lines = _margin_lines(pair, s.cap)
    m = _margins(lines, search_lines(evaluate, lines, 10.0, s.unit))
    assert m.T2_up == pytest.approx(3.0, abs=s.unit) and not m.to_cap[1]
    assert m.T2_down == 0.0 and m.to_zero[1]
    assert m.T1_up == pytest.approx(100 - 12.421875) and m.to_cap[0]
    assert m.T1_down == pytest.approx(12.421875 - 12.34, abs=s.unit)
    with pytest.raises(ValueError, match="does not deploy"):
        lines = _margin_lines((5.0, 5.0), s.cap)
        _margins(lines, search_lines(evaluate, lines, 10.0, s.unit))


# ------------------------------------------------------------------------------ physics
@pytest.fixture(scope="module")
def synchronous_maps():
    from orchestrator.app.mintorque import search
    from orchestrator.io.spec import load_case

    from .conftest import PAPER_DIR

    return {v: search(load_case(PAPER_DIR / f"synchronous_{v}.yaml"), cap=40.0, grid=9)
            for v in (10, 20, 30, 40, 50)}


@pytest.mark.slow
@pytest.mark.parametrize("airspeed", [10, 20, 30, 40, 50])
def test_synchronous_minimum_no_worse_than_brute_force(synchronous_maps, airspeed):
    """The reported min max(T1, T2) against a brute-force scan of the same case on a 2.5 N*m
    grid over [0, 25]^2 (independent scalar runs, no cache shared with the search). The grid
    is scanned shell by shell in increasing max(T1, T2), all pairs of a shell, up to the first
    shell with a pair that deploys: the grid's minimum, without the runs above it."""
    from orchestrator.app.mintorque import _Evaluator
    from orchestrator.io.spec import load_case

    from .conftest import PAPER_DIR

    spec = load_case(PAPER_DIR / f"synchronous_{airspeed}.yaml")
    res = synchronous_maps[airspeed]
    ev = _Evaluator(spec)
    grid = np.arange(0.0, 25.0 + 1e-9, 2.5)
    brute = math.inf
    for level in grid:
        shell = [(a, b) for a in grid for b in grid if max(a, b) == level]
        if any([ev.ok(a, b) for a, b in shell]):   # every pair of the shell is run
            brute = level
            break
    assert res.found and res.T_minmax <= brute + 1e-9, (res.T_minmax, brute)
    again = _Evaluator(spec)
    assert again.ok(*res.pair)
    binding = 0 if res.pair[0] >= res.pair[1] else 1
    lower = list(res.pair)
    lower[binding] -= res.tol
    assert lower[binding] < 0 or not again.ok(*lower)
    assert res.status.startswith(("ok (certified to", "non-monotone:"))
    assert "certified to" in res.status
    assert again.ok(*res.robust_pair) and max(res.robust_pair) <= 1.1 * res.T_minmax + 1e-9


@pytest.mark.slow
def test_synchronous_50_hazard_zone_is_found(synchronous_maps):
    """At 50 m/s a small T1 deploys with T2 = 0 and fails once T2 rises (the flip loads axis 1
    too early): the map must say so, with evidence that re-runs the same way."""
    from orchestrator.app.mintorque import _Evaluator
    from orchestrator.io.spec import load_case

    from .conftest import PAPER_DIR

    res = synchronous_maps[50]
    assert res.status.startswith("non-monotone: more torque fails")
    assert res.hazard_area > 100.0
    (a, b), (c, d) = res.hazard
    ev = _Evaluator(load_case(PAPER_DIR / "synchronous_50.yaml"))
    assert a <= c and b <= d and ev.ok(a, b) and not ev.ok(c, d)
    assert not res.margins.to_cap[1] and res.margins.T2_up < 5.0


def test_an_island_below_the_certificate_spacing_is_missed_and_the_certificate_says_so():
    """A disk of radius 0.9 N*m at (13.3, 17.7), between all samples of the coarse grid: the map
    cannot see it, so the minimum comes from the main region, and the certificate's spacing must
    be too coarse to have caught the island (the claim never exceeds what was sampled)."""
    def f(a, b):
        return a >= 30.0 or (a - 13.3) ** 2 + (b - 17.7) ** 2 <= 0.81
    evaluate, _ = _oracle(f)
    fmap = FeasibilityMap(evaluate, MapSettings()).build()
    mins = find_minima(fmap)
    assert max(mins.minmax) * fmap.unit == pytest.approx(30.0, abs=fmap.unit)
    assert mins.certificate.spacing > 2 * 0.9
