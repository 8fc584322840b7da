"""The compiled lookup (``surrogate.lane_kernel``) of the batch lanes (``SurrogateLanes.moments``)
against the scalar backend's ``hinge_moments`` (the same lookup on one lane: reasons, clamping,
counts) and the numpy lookup (``Surrogate.moments``, an implementation of its own), lane by
lane: inside the range, outside it (refuse and clamp), at its round-off margin, still air and
U = 0."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from surrogate.backend import OutOfRangeError, SurrogateBackend, SurrogateLanes
from surrogate.grid import Axis, Grid
from surrogate.model import RANGE_TOL, Surrogate

from .conftest import REPO


def _synthetic() -> Surrogate:
    """Random tables on a grid with both warps (theta linear, phi and chi asinh)."""
    rng = np.random.default_rng(11)
    g = Grid((Axis("theta1", 0.0, 1.5, 7), Axis("theta2", -0.2, 1.1, 5),
              Axis("phi", -0.4, 1.5, 9, "asinh", 0.3), Axis("chi", -1.0, 0.3, 6, "asinh", 2.0)))
    table = np.concatenate((rng.normal(size=g.shape + (4,)),
                            rng.uniform(0.2, 1.5, size=g.shape + (1,))), axis=-1)
    return Surrogate(grid=g, table=table, reference_length=0.74, mean_chord=0.25,
                     added_mass_per_density=np.zeros((6, 6)), wing_hash="synthetic",
                     dependencies={}, panel_options={})


@pytest.fixture(params=["synthetic", "small"])
def surrogate(request) -> Surrogate:
    if request.param == "synthetic":
        return _synthetic()
    return request.getfixturevalue("small_surrogate")[0]


def _case(s: Surrogate, out_of_range: str, n_lanes: int = 40, n: int = 600, seed: int = 3):
    """Backends of n_lanes lanes (lane 0 in still air), and n columns (lane indices in random
    order, with repeats) of states around the range: (backends, lanes, Y (10, n))."""
    rng = np.random.default_rng(seed)
    V = rng.uniform(5.0, 50.0, n_lanes)
    V[0] = 0.0
    backends = [SurrogateBackend(s, v, r, m, out_of_range=out_of_range)
                for v, r, m in zip(V, rng.uniform(0.9, 1.3, n_lanes),
                                   rng.uniform(1.5e-5, 2.0e-5, n_lanes))]
    lanes = rng.integers(0, n_lanes, n)
    lo, hi = s.grid.lo, s.grid.hi
    Y = np.zeros((10, n))
    pad = 0.12 * (hi[:2] - lo[:2])
    Y[0:2] = rng.uniform(lo[:2] - pad, hi[:2] + pad, (n, 2)).T
    Y[2:4] = rng.uniform(-30.0, 60.0, (2, n))
    Y[4:] = rng.normal(size=(6, n))   # the work entries: not used
    lanes[:4] = 0                     # still air: U = 0 (no range check, even for theta), rates
    Y[:, 0] = [hi[0] + 1.0, 0.3, 0.0, 0.0, 0, 0, 0, 0, 0, 0]
    Y[2:4, 1:4] = [[0.0, 5.0, -5.0], [3.0, 0.0, 0.0]]
    theta = (lo[0] + hi[0]) / 2
    for c, x0 in ((4, hi[0] + 0.5 * RANGE_TOL), (5, lo[0] - 0.5 * RANGE_TOL),
                  (6, hi[0] + 2 * RANGE_TOL), (7, lo[0] - 2 * RANGE_TOL), (8, hi[0]), (9, lo[0])):
        Y[:4, c] = [x0, theta, 0.1, 0.1]      # the round-off margin and the ends
    return backends, lanes, Y


def _scale(s: Surrogate, backend: SurrogateBackend, y) -> float:
    """rho U^2 times the tables' largest A, B: the size of the terms the lookup sums [N*m]."""
    L = s.reference_length
    U2 = backend.airspeed ** 2 + (L * y[2]) ** 2 + (L * y[3]) ** 2
    return backend.rho * U2 * float(np.abs(s.table[..., :4]).max())


def _assert_close(s, backend, y, got, ref) -> None:
    ref = np.array(ref)
    if not np.array_equal(got, ref):
        assert np.abs(got - ref).max() <= 1e-12 * _scale(s, backend, y), (got, ref)


def test_refused_lanes_fail_with_the_scalar_reason_others_equal_the_scalar(surrogate):
    s = surrogate
    backends, lanes, Y = _case(s, "refuse")
    Y[:4, 10] = [math.nan, 0.3, 1.0, 1.0]   # a nan state: refused, as by the scalar backend
    Q, errors = SurrogateLanes(backends).moments(lanes, 0.0, Y, None)
    assert Q.shape == (2, len(lanes)) and Q.dtype == np.float64
    refused = {}
    for c, lane in enumerate(lanes):
        b = backends[lane]
        try:
            ref = b.hinge_moments(0.0, Y[:2, c], Y[2:4, c], None)
        except OutOfRangeError as exc:
            refused[c] = str(exc)
            assert np.isnan(Q[:, c]).all()
            continue
        assert ref.details is None
        _assert_close(s, b, Y[:, c], Q[:, c], ref[:2])
        # and an implementation of its own: the numpy lookup (checked against scipy), at the
        # same coordinates (a state within the round-off margin extrapolates, as here)
        X, U = s.coordinates(Y[:2, c][None], Y[2:4, c][None], b.airspeed)
        _assert_close(s, b, Y[:, c], Q[:, c], s.moments_at(X, U, b.rho, b.mu)[0])
    assert errors == refused
    assert 0.2 * len(lanes) < len(refused) < 0.8 * len(lanes)   # both kinds well represented
    assert {4, 5, 8, 9}.isdisjoint(refused) and {6, 7, 10} <= set(refused)
    assert np.array_equal(Q[:, 0], [0.0, 0.0])   # U = 0, theta outside: no moments, no check


def test_clamped_lanes_equal_the_scalar_clamp_path_counted_and_warned_once(surrogate):
    s = surrogate
    backends, lanes, Y = _case(s, "clamp")
    ev = SurrogateLanes(backends)
    with warnings.catch_warnings(record=True) as got_warnings:
        warnings.simplefilter("always")
        Q, errors = ev.moments(lanes, 0.0, Y, None)
        Q2, _ = ev.moments(lanes, 0.0, Y, None)   # warns only once
    assert errors == {}
    assert np.array_equal(Q, Q2, equal_nan=False)
    clamped = []
    with warnings.catch_warnings(record=True) as ref_warnings:
        warnings.simplefilter("always")
        for c, lane in enumerate(lanes):
            b = backends[lane]
            ref = b.hinge_moments(0.0, Y[:2, c], Y[2:4, c], None)
            if ref.details == {"clamped": True}:
                clamped.append(c)
            else:
                assert ref.details is None
            _assert_close(s, b, Y[:, c], Q[:, c], ref[:2])
    assert 0.2 * len(lanes) < len(clamped) < 0.8 * len(lanes)
    assert ev.clamped_calls == 2 * len(clamped) == 2 * sum(b.clamped_calls for b in backends)
    assert {6, 7} <= set(clamped) and {0, 4, 5, 8, 9}.isdisjoint(clamped)
    assert [str(w.message) for w in got_warnings] == [str(ref_warnings[0].message)]
    assert got_warnings[0].category is RuntimeWarning


def test_a_clamped_nan_state_has_nan_moments_and_the_other_lanes_are_unaffected(surrogate):
    backends, lanes, Y = _case(surrogate, "clamp", n=20)
    ev = SurrogateLanes(backends)
    with pytest.warns(RuntimeWarning, match="clamped to the range"):
        Q, _ = ev.moments(lanes, 0.0, Y, None)
    Y[:4, 12] = [0.3, math.nan, 1.0, 1.0]
    Qn, errors = ev.moments(lanes, 0.0, Y, None)
    assert errors == {} and np.isnan(Qn[:, 12]).all()   # the batch fails it: non-finite moment
    keep = np.arange(20) != 12
    assert np.array_equal(Qn[:, keep], Q[:, keep])


@pytest.mark.slow
def test_importing_the_backend_does_not_import_numba():
    code = "import sys, surrogate.backend; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
