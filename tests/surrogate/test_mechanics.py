"""Mechanics of the surrogate: interpolation against scipy, the fast path against the vectorised
path, the similarity scaling against the panel model, the batch panel twin against the panel
backend. Small grids; accuracy is in test_accuracy.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from orchestrator.cosim.panel_backend import PanelBackend
from orchestrator.cosim.panel_batch import BatchHingeMoments
from orchestrator.io.build import chain_of, setup_of
from orchestrator.physics.aero import cached_panel_model
from surrogate.backend import SurrogateBackend
from surrogate.build import curvature_corrected, panel_backends
from surrogate.grid import Axis, Grid, interpolate, resample
from surrogate.similarity import from_similarity, to_similarity

from .conftest import paper, with_backend

RNG = np.random.default_rng(2024)


def random_grid() -> Grid:
    return Grid((Axis("theta1", 0.0, 1.5, 7), Axis("theta2", -0.2, 1.1, 5),
                 Axis("phi", -0.4, 1.5, 9, "asinh", 0.3), Axis("chi", -1.0, 0.3, 6, "asinh", 2.0)))


def test_interpolation_equals_scipy_regular_grid_interpolator():
    """Both hand-written paths = scipy's multilinear interpolant in the axis coordinates s
    (s = x, or asinh(x / scale) for the rate axes) (round-off, 1e-12)."""
    g = random_grid()
    T = RNG.normal(size=g.shape + (5,))
    X = RNG.uniform(g.lo, g.hi, size=(500, 4))
    X[:4] = [g.lo, g.hi, g.lo + 1e-15, g.hi - 1e-15]  # the corners too
    S = np.column_stack([a.to_s(X[:, d]) for d, a in enumerate(g.axes)])
    s_nodes = [np.linspace(a.s_lo, a.s_hi, a.n) for a in g.axes]
    assert np.allclose(g.axes[2].to_s(g.axes[2].nodes), s_nodes[2], rtol=0, atol=1e-12)
    ref = RegularGridInterpolator(s_nodes, T, method="linear")(np.clip(S, [n[0] for n in s_nodes],
                                                                       [n[-1] for n in s_nodes]))
    assert np.abs(interpolate(g, T, X) - ref).max() < 1e-12


def test_resampling_onto_a_finer_grid_equals_interpolation_at_its_nodes():
    """``resample`` (axis by axis) = ``interpolate`` at every node of the target grid: the
    build's stride-2 sub-grid onto its grid (warped axes included), and a target grid that is
    not a refinement (nodes inside cells); values of a multilinear function are reproduced."""
    g = random_grid()
    fine = Grid(tuple(Axis(a.name, a.lo, a.hi, 2 * a.n - 1, a.warp, a.scale) for a in g.axes))
    other = Grid(tuple(Axis(a.name, a.lo, a.hi, a.n + 3, a.warp, a.scale) for a in g.axes))
    T = RNG.normal(size=g.shape + (3,))
    for target in (fine, other):
        ref = interpolate(g, T, target.points()).reshape(target.shape + (3,))
        got = resample(g, T, target)
        assert got.shape == ref.shape and np.abs(got - ref).max() < 1e-13
    # the coarse nodes come back to rounding: a warped axis's node lies a few ulps off its
    # cell end, so a neighbour gets a weight of ~1e-16 (4.4e-15 seen with numpy 2.4)
    assert np.allclose(resample(g, T, fine)[::2, ::2, ::2, ::2], T, rtol=0,
                       atol=8 * np.finfo(float).eps * np.abs(T).max())
    c = np.array([0.5, -2.0, 1.5, 0.25])
    S = np.stack(np.meshgrid(*(a.to_s(a.nodes) for a in g.axes), indexing="ij"), -1)
    S_other = np.stack(np.meshgrid(*(a.to_s(a.nodes) for a in other.axes), indexing="ij"), -1)
    got = resample(g, (1.0 + S @ c)[..., None], other)   # linear in s: reproduced exactly
    assert np.allclose(got[..., 0], 1.0 + S_other @ c, rtol=0, atol=1e-12)


def test_curvature_correction_removes_the_mean_bias_of_linear_interpolation():
    """For f = x^2 the linear interpolant's mean error over a cell is h^2/6 (> 0); with the
    corrected node values it is 0 in the interior cells (exact arithmetic: 1e-12)."""
    ax = Axis("x", 0.0, 1.0, 11)
    h = ax.step
    f = ax.nodes ** 2
    T = np.broadcast_to(f[:, None, None, None, None], (11, 2, 2, 2, 1)).copy()
    g = Grid((ax, Axis("b", 0, 1, 2), Axis("c", 0, 1, 2), Axis("d", 0, 1, 2)))
    Tc = curvature_corrected(T)
    # mean over each interior cell by 2-point Gauss (exact for the quadratic x^2 and the
    # piecewise-linear interpolant)
    for i in range(1, 9):
        xs = ax.lo + h * (i + 0.5 + np.array([-1, 1]) / (2 * math.sqrt(3)))
        X = np.column_stack((xs, np.zeros(2), np.zeros(2), np.zeros(2)))
        plain = interpolate(g, T, X)[:, 0].mean() - (xs ** 2).mean()
        corr = interpolate(g, Tc, X)[:, 0].mean() - (xs ** 2).mean()
        assert plain == pytest.approx(h * h / 6, rel=1e-9)
        assert abs(corr) < 1e-12


def test_exact_planes_keep_the_sampled_values_along_their_axis(small_surrogate):
    """The stops (theta ends) and zero rate (phi = chi = 0 nodes) are not corrected along
    their own axis: a held or latched axis sits exactly there. Checked against the formula
    written out for one node, and the grid really has phi = chi = 0 nodes."""
    from surrogate.build import exact_nodes

    s, _ = small_surrogate
    ex = exact_nodes(s.grid)
    assert ex[0][0] and ex[0][-1] and ex[1][0] and ex[1][-1] and ex[0].sum() == 2
    for d in (2, 3):
        (z,) = np.flatnonzero(ex[d])
        assert s.grid.axes[d].nodes[z] == 0.0
    T = RNG.normal(size=(5, 4, 6, 5, 1))
    mask = [np.array([True, False, False, False, True]), np.zeros(4, bool),
            np.array([False, False, True, False, False, False]), np.zeros(5, bool)]
    C = curvature_corrected(T, mask)
    i = (0, 1, 2, 3)  # exact along axes 0 and 2 here: only the axis-1 and axis-3 terms
    d1 = T[0, 2, 2, 3] - 2 * T[0, 1, 2, 3] + T[0, 0, 2, 3]
    d3 = T[0, 1, 2, 4] - 2 * T[0, 1, 2, 3] + T[0, 1, 2, 2]
    assert C[i] == pytest.approx(T[i] - (d1 + d3) / 12, rel=1e-12)


def test_similarity_coordinates_round_trip_and_cover_still_air():
    L = 0.74
    q = RNG.uniform(0, 1.5, (200, 2))
    qd = RNG.uniform(-30, 90, (200, 2))
    V = RNG.uniform(0, 60, 200)
    V[:50] = 0.0  # still air
    X, U = to_similarity(q, qd, V, L)
    assert np.all(np.abs(X[:, 2:]) <= math.pi / 2 + 1e-15)  # bounded, also at V = 0
    q2, qd2, V2 = from_similarity(X, U, L)
    assert np.allclose(q2, q) and np.allclose(qd2, qd, atol=1e-12) and np.allclose(V2, V,
                                                                                    atol=1e-12)


def test_batch_twin_equals_the_panel_backend_state_by_state():
    spec = paper("synchronous_40")
    b = setup_of(spec).backend
    ev = BatchHingeMoments(b)
    q = RNG.uniform(-0.1, 1.7, (60, 2))
    qd = RNG.uniform(-20, 90, (60, 2))
    ref = np.array([b.hinge_moments(0.0, tuple(q[i]), tuple(qd[i]), (0, 0))[:2]
                    for i in range(60)])
    assert np.abs(ev(q, qd) - ref).max() < 1e-9 * np.abs(ref).max()
    # another airspeed: the backend of that airspeed
    b20 = setup_of(paper("synchronous_20")).backend
    ref20 = np.array([b20.hinge_moments(0.0, tuple(q[i]), tuple(qd[i]), (0, 0))[:2]
                      for i in range(60)])
    assert np.abs(ev(q, qd, 20.0) - ref20).max() < 1e-9 * np.abs(ref20).max()


def test_cp_shift_part_is_chord_times_normal_force_about_the_span_axis():
    """Deployed pose: axis 2 runs along the span (z_w), so moving every strip's normal force
    one chord aft changes Q2 by -+ c N (rectangular wing: c = 0.25 m), N from the kernel's
    per-strip diagnostics (``WingLoads.strips``, another code path)."""
    spec = paper("nonfixed_first_40")
    b = setup_of(spec).backend
    ev = BatchHingeMoments(b)
    q = np.array([[math.pi / 2, math.pi / 3]])
    qd = np.array([[0.0, 10.0]])
    _, cp = ev.moments(q, qd, cp_shift_part=True)
    v_w, w_w, R_W, *_ = ev.wing_flow(q, qd, np.array([spec.airspeed]))
    N = b.model.evaluate(v_w[0], w_w[0], b.rho, b.mu).strips.force_w[:, 1]
    a2_w = R_W[0].T @ chain_of(spec).a2_b
    assert abs(abs(a2_w[2]) - 1.0) < 1e-12
    assert cp[0, 1] == pytest.approx(-0.25 * N.sum() * a2_w[2], rel=1e-9)
    assert abs(cp[0, 0]) < 1e-9 * abs(cp[0, 1])  # axis 1 runs along the chord


def test_loads_scale_exactly_with_the_speed_squared_without_friction():
    """The similarity the surrogate is built on: with skin friction off, the panel model's
    hinge moments at (lambda V, lambda omega) are lambda^2 times those at (V, omega) (to
    round-off, 1e-12 of the range); with friction they are not (it depends on Re)."""
    spec = paper("synchronous_40")
    on, off = panel_backends(spec)
    q = RNG.uniform(0, 1.57, (400, 2))
    qd = RNG.uniform(0, 80, (400, 2))
    for b, exact in ((off, True), (on, False)):
        ev = BatchHingeMoments(b)
        Q = ev(q, qd, 40.0)
        rng = np.ptp(Q, axis=0)
        for lam in (0.1, 3.0):
            dev = (np.abs(ev(q, lam * qd, lam * 40.0) / lam ** 2 - Q) / rng).max()
            if exact:
                assert dev < 1e-12
            else:
                assert dev > 1e-4  # the friction share, which the tables carry via Cf(Re)


def test_tables_reproduce_the_panel_at_other_speeds_and_air_at_sampled_nodes(study):
    """At nodes where nothing is interpolated (every 2nd node, no curvature correction),
    the tables give the panel model's moments at any speed, density and viscosity: the
    friction decomposition rho U^2 (A + Cf(Re) B) is exact (float32 storage: 1e-6 of the
    range)."""
    from surrogate.build import build

    s = build(study[:1], counts=(5, 5, 5, 5), n_validation=100, curvature_correction=False)
    X = s.grid.sub(2).points()
    for U, rho, mu in ((3.0, 1.205, 2.593e-5), (90.0, 0.6, 1.0e-5)):
        q, qd, V = from_similarity(X, U, s.reference_length)
        chain = chain_of(study[0])
        model = PanelBackend.from_spec(study[0], chain).model
        panel = PanelBackend(chain, cached_panel_model(
            model.planform, separated=model.params.law), 1.0, rho, mu)
        P = BatchHingeMoments(panel)(q, qd, V)
        S = s.moments(q, qd, V, rho, mu)
        assert (np.abs(S - P) / np.ptp(P, axis=0)).max() < 1e-6


def test_fast_path_equals_vectorised_path_and_ignores_qdd(small_surrogate):
    s, _ = small_surrogate
    b = SurrogateBackend(s, 30.0, 1.1, 2.0e-5)
    q = RNG.uniform(0, math.pi / 2, (300, 2))
    qd = RNG.uniform(-3, 120, (300, 2))
    ref = s.moments(q, qd, 30.0, 1.1, 2.0e-5)
    fast = np.array([b.hinge_moments(0.0, tuple(q[i]), tuple(qd[i]), (5.0, -7.0))[:2]
                     for i in range(300)])
    assert np.abs(fast - ref).max() < 1e-11 * np.abs(ref).max()
    assert b.hinge_moments(0.0, (0.3, 0.2), (0.0, 0.0), (0, 0))[:2] != (0.0, 0.0)
    still = SurrogateBackend(s, 0.0, 1.2, 2e-5)
    assert still.hinge_moments(0.0, (0.3, 0.2), (0.0, 0.0), (0, 0))[:2] == (0.0, 0.0)


def test_added_inertia_is_the_panel_backends(small_surrogate, tmp_path):
    s, path = small_surrogate
    spec = paper("nonfixed_first_30")
    panel = setup_of(spec).backend
    sur = setup_of(with_backend(spec, {"kind": "surrogate", "file": str(path)})).backend
    assert np.allclose(sur.added_inertia_w, panel.added_inertia_w, rtol=1e-12, atol=0)
    off = setup_of(with_backend(spec, {"kind": "surrogate", "file": str(path),
                                       "added_mass": False})).backend
    assert off.added_inertia_w is None


def test_build_progress_bar_ends_at_its_total(study, monkeypatch):
    """Every state the build evaluates is counted once: the bar closes at 100 %."""
    import tqdm

    from surrogate.build import build

    bars = []

    class Spy(tqdm.tqdm):
        def __init__(self, *a, **k):
            super().__init__(*a, **{**k, "disable": True})
            self.done = 0
            bars.append(self)

        def update(self, n=1):
            self.done += n

    monkeypatch.setattr(tqdm, "tqdm", Spy)
    build(study[:1], counts=(5, 5, 5, 5), n_validation=100, progress=True)
    (bar,) = bars
    assert bar.total > 625 and bar.done == bar.total
