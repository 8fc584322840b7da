"""Public API: batch vs single evaluation, hinge_moment, static_polar, Planform, added mass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.physics.aero import (
    PanelModel,
    Planform,
    cached_panel_model,
    hinge_moment,
    static_polar,
)

from .wings import MU, PAPER_WING, RHO


def random_states(n: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3)) * rng.choice([0.0, 1.0, 10.0, 40.0], size=(n, 1))
    w = rng.normal(size=(n, 3)) * rng.choice([0.0, 0.3, 3.0, 30.0], size=(n, 1))
    v[:4] = [[-30, 2, 0], [25, 3, 1], [0, -40, 0], [0, 0, 0]]  # attached, TE flow, face-on, still
    return v, w


def assert_batch_equals_single(model: PanelModel, v: np.ndarray, w: np.ndarray) -> list:
    """``evaluate_batch`` equals ``evaluate`` to round-off on every state; returns the single
    evaluations."""
    fb, mb = model.evaluate_batch(v, w, RHO, MU)
    out = []
    for i in range(len(v)):
        loads = model.evaluate(v[i], w[i], RHO, MU)
        scale = 1e-10 * (1.0 + np.abs(loads.force_w).max() + np.abs(loads.moment_w).max())
        assert np.allclose(fb[i], loads.force_w, rtol=1e-10, atol=scale)
        assert np.allclose(mb[i], loads.moment_w, rtol=1e-10, atol=scale)
        out.append(loads)
    return out


def test_batch_equals_single(paper_model):
    # one state through the single-state path (its own lattice products) and a batch agree
    assert_batch_equals_single(paper_model, *random_states(200))


def test_a_state_in_a_batch_does_not_see_its_neighbours(paper_model):
    """A state's batch loads are bit-identical whatever else is in the batch: alone, in any
    order, next to a not-a-number state or a state with flow from the TE (which once switched
    the whole batch to both lattices' columns), and in batches of every size (BLAS rounds a
    row by the product's shape; the batch path sums each state on its own)."""
    v, w = random_states(37, seed=11)
    v[5] = [np.nan, 0.0, 0.0]
    fb, mb = paper_model.evaluate_batch(v, w, RHO, MU)
    assert np.isnan(fb[5]).all() and np.isfinite(np.delete(fb, 5, axis=0)).all()
    rng = np.random.default_rng(2)
    for size in (1, 2, 3, 5, 8, 17, 36):
        pick = rng.choice(len(v), size=size, replace=False)
        f, m = paper_model.evaluate_batch(v[pick], w[pick], RHO, MU)
        assert np.array_equal(f, fb[pick], equal_nan=True), size
        assert np.array_equal(m, mb[pick], equal_nan=True), size
    le_only = np.flatnonzero((v[:, 0] < -5.0) & (np.abs(w).max(axis=1) < 1.0))
    assert len(le_only) >= 2   # states whose strips all see LE flow, in a batch of their own
    f, m = paper_model.evaluate_batch(v[le_only], w[le_only], RHO, MU)
    assert np.array_equal(f, fb[le_only]) and np.array_equal(m, mb[le_only])


def test_fully_separated_states_need_no_attached_loads(paper_model):
    """A state whose every strip is at or past the separation window (weight 1) is summed
    without its attached loads (``form_kernel``'s ``sep_floor``): its ``att`` row is left as
    it was, here poisoned with NaN, and the blend still gives the loads of the full sums, bit
    for bit, on every state; the other states' rows are written."""
    from orchestrator.physics.aero import form_kernel
    from orchestrator.physics.aero.panel import _COLS, _ROWS

    m, b = paper_model, paper_model._blend
    v, w = random_states(300, seed=8)
    v[10:40] = [0.0, -30.0, 0.0] + np.random.default_rng(1).normal(size=(30, 3))  # face-on
    s = np.ascontiguousarray(np.concatenate((v, w), axis=1))
    n, ns = len(s), m.n_span
    rows = {}
    for floor in (math.inf, b.sep_floor):
        u, att = np.empty((n, ns, 3)), np.full((n, ns, 12), np.nan)
        form_kernel.attached_inputs(s, _ROWS, _COLS, m._umid_t, m._qt, m._qt_fwd, b.chord,
                                    floor, u, att.reshape(n, -1))
        rows[floor] = (att, b(att, u, s[:, 5], RHO, MU, per_strip=False)[1])
    full, skipped = rows[math.inf], rows[b.sep_floor]
    untouched = np.isnan(skipped[0][:, :, :6]).all(axis=(1, 2))
    st = m.evaluate_batch_strips(v, w, RHO, MU)
    assert np.array_equal(untouched, (st.weight == 1.0).all(axis=1))
    assert 30 <= untouched.sum() < n - 30   # both kinds of state are in the test
    assert np.isfinite(full[1]).all() and np.array_equal(skipped[1], full[1])
    assert np.array_equal(skipped[0][~untouched][..., :6], full[0][~untouched][..., :6])


def test_strips_sum_to_total(paper_model):
    v, w = random_states(20, seed=5)
    for i in range(len(v)):
        loads = paper_model.evaluate(v[i], w[i], RHO, MU)
        st = loads.strips
        scale = 1e-10 * (1.0 + np.abs(loads.moment_w).max())
        assert np.allclose(st.force_w.sum(axis=0), loads.force_w, atol=scale)
        assert np.allclose(st.moment_w.sum(axis=0), loads.moment_w, atol=scale)
        assert st.z.shape == st.chord.shape == st.cn.shape == (paper_model.n_span,)
        assert st.force_w.shape == (paper_model.n_span, 3)


def test_strip_incidence_varies_with_rotation(paper_model):
    # Rolling at p b / 2V = 0.2 in a 10 m/s flow: local incidence atan(w z / V) along the span,
    # sign: omega_x > 0 moves the tip toward -y_w (x cross z = -y), so the air meets it from -y
    # (alpha > 0).
    V, w = 10.0, 0.2 * 2 * 10.0 / PAPER_WING.span
    st = paper_model.evaluate([-V, 0, 0], [w, 0, 0], RHO, MU).strips
    assert np.allclose(st.alpha_local, np.arctan2(w * st.z, V))
    assert st.separation_weight[0] == 0.0 and st.separation_weight[-1] > 0.0


def test_hinge_moment_forms(paper_model):
    loads = paper_model.evaluate([-20.0, 8.0, 1.0], [0.5, 0.2, -0.3], RHO, MU)
    p = np.array([0.1, -0.05, 0.7])
    a = np.array([0.0, 2.0, 2.0])
    ref = (a / np.linalg.norm(a)) @ (loads.moment_w - np.cross(p, loads.force_w))
    assert hinge_moment(loads, None, p, a) == pytest.approx(ref, rel=1e-12)
    assert hinge_moment(loads.moment_w, loads.force_w, tuple(p), list(a)) == pytest.approx(ref)
    assert isinstance(hinge_moment(loads, loads.force_w, p, a), float)
    with pytest.raises(ValueError):
        hinge_moment(loads, loads.force_w + 1.0, p, a)
    with pytest.raises(ValueError):
        hinge_moment(loads.moment_w, None, p, a)
    # batch form
    v, w = random_states(7)
    f, m = paper_model.evaluate_batch(v, w, RHO, MU)
    hb = hinge_moment(m, f, p, a)
    assert hb.shape == (7,)
    assert hb[2] == pytest.approx(hinge_moment(m[2], f[2], p, a), rel=1e-12)


def test_static_polar_conventions(paper_model):
    p = static_polar(paper_model, [0.0, 5.0, 90.0], 20.0, RHO, MU)
    # air velocity V (-cos a, +sin a, 0): positive alpha lifts toward +y_w
    assert np.allclose(p["v_air_w"][2], [0.0, 20.0, 0.0], atol=1e-12)
    assert p["CL"][1] > 0.0 and p["CN"][1] > 0.0 and p["CN"][2] > 0.0
    assert p["CD"][0] > 0.0  # friction only, edge-on
    # edge-on drag = two-face skin friction at Re = 2.3e5 (laminar) with Hoerner's thickness form
    # factor: Blasius 1.328/sqrt(Re) (Schlichting) -> 2 * 0.00276 * 1.10 = 0.0061
    re = RHO * 20.0 * PAPER_WING.root_chord / MU
    ff = 1 + 2 * 0.048 + 60 * 0.048**4
    assert p["CD"][0] == pytest.approx(2 * 1.328 / math.sqrt(re) * ff, rel=1e-9)
    # CM about the root quarter-chord line: small while attached (x_cp ~ c/4), nose-down face-on
    assert abs(p["CM"][1]) < 0.02
    assert p["CM"][2] == pytest.approx(-0.25 * p["CN"][2], rel=1e-9)
    # a steady rate changes the polar
    pr = static_polar(paper_model, [5.0], 20.0, RHO, MU, rate_w=[1.0, 0.0, 0.0])
    assert pr["CN"][0] != pytest.approx(p["CN"][1])
    with pytest.raises(ValueError):
        static_polar(paper_model, [5.0], 0.0, RHO, MU)


def test_planform_properties_and_validation():
    pf = Planform(2.0, 0.4, 0.2, 0.02, (0.1, 0.0, 0.05))
    assert pf.area == pytest.approx(0.6)
    assert pf.mean_aero_chord == pytest.approx(2 / 3 * 0.4 * (1 + 0.5 + 0.25) / 1.5)
    assert pf.chord_at(1.05) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        Planform(-1.0, 0.4, 0.2, 0.0, (0, 0, 0))
    with pytest.raises(ValueError):
        Planform(1.0, 0.4, 0.2, 0.0, (0, 0))
    with pytest.raises(ValueError):
        PanelModel(pf, 0, 10)
    assert cached_panel_model(PAPER_WING, 2, 4) is cached_panel_model(PAPER_WING, 2, 4)


def test_added_mass_matrix(paper_model):
    # 2-D flat plate (Newman, Marine Hydrodynamics sec. 4.13): rho pi c^2 / 4 per span normal to the
    # plate, rho pi c^4 / 128 per span in pitch about mid-chord; strip sum over the span.
    ma = paper_model.added_mass_matrix(RHO)
    assert np.allclose(ma, ma.T)
    assert np.linalg.eigvalsh(ma).min() > -1e-12
    m_per_span = RHO * math.pi * PAPER_WING.root_chord**2 / 4.0
    assert ma[1, 1] == pytest.approx(m_per_span * PAPER_WING.span, rel=1e-12)
    z0, z1 = PAPER_WING.root_le[2], PAPER_WING.root_le[2] + PAPER_WING.span
    i_axis1 = m_per_span * (z1**3 - z0**3) / 3.0
    assert ma[3, 3] == pytest.approx(i_axis1, rel=1e-3)  # midpoint quadrature of z^2
    # The decision to keep it on: it is 5.4 % of the wing's own inertia about axis 1 (1.122 kg m^2,
    # paper-model.md 7.1), i.e. not negligible for the drive torques.
    assert 0.04 < i_axis1 / 1.122 < 0.07
    # reaction: -M_a a, only when accelerations are given and the option is on
    loads = paper_model.evaluate([-20, 0, 0], [0, 0, 0], RHO, MU, a_origin_w=[0, 2.0, 0],
                                 omega_dot_w=[1.5, 0, 0])
    base = paper_model.evaluate([-20, 0, 0], [0, 0, 0], RHO, MU)
    fm = -ma @ np.array([0, 2.0, 0, 1.5, 0, 0])
    assert np.allclose(loads.force_w - base.force_w, fm[:3])
    assert np.allclose(loads.moment_w - base.moment_w, fm[3:])
    assert np.allclose(loads.added_mass_force_w, fm[:3])
    assert np.allclose(base.added_mass_force_w, 0.0)
    off = PanelModel(PAPER_WING, 2, 8, added_mass=False)
    lo = off.evaluate([-20, 0, 0], [0, 0, 0], RHO, MU, a_origin_w=[0, 2.0, 0])
    assert np.allclose(lo.added_mass_force_w, 0.0)


@pytest.mark.parametrize("law", ["independence", "planform"])
@pytest.mark.parametrize("options", [{}, {"post_stall": False},
                                     {"skin_friction": False, "rotational_circulation": False}])
def test_compiled_blend_equals_the_numpy_reference(law, options):
    """The compiled strip loop (one state and a batch) equals a second implementation of the
    blend written array-wise in numpy (tests/aero/strip_reference.py), per strip and in total,
    to round-off: states of every yaw and incidence, flow from the TE, pitch rates."""
    from .strip_reference import strip_loads

    model = PanelModel(PAPER_WING, separated=law, **options)
    v, w = random_states(300, seed=11)
    v[4:40, 2] = 0.02 * v[4:40, 0]   # little yaw: the planform law's low-AR branch off
    v[40:80, 0] *= 0.1   # flow along the span: on
    s = np.hstack((v, w))
    ns = model.n_span
    ss = (s[:, :, None] * s[:, None, :]).reshape(len(s), 36)
    att = (ss @ model._q.T).reshape(len(s), ns, 12)   # the full 36-product forms
    u = (s @ model._umid_t).reshape(len(s), ns, 3)
    f_ref, m_ref, w_ref = strip_loads(att, u, w[:, 2], RHO, MU, model.geometry, model.params)
    st = model.evaluate_batch_strips(v, w, RHO, MU)
    scale = np.abs(f_ref).max(axis=(1, 2)) + np.abs(m_ref).max(axis=(1, 2)) + 1e-300
    for got, ref in ((st.force, f_ref), (st.moment, m_ref)):
        assert (np.abs(got - ref).max(axis=(1, 2)) / scale).max() < 1e-12
    assert np.abs(st.weight - w_ref).max() < 1e-14
    on = (np.abs(u[..., 2]) > 2.0 * np.abs(u[..., 0])) & (w_ref > 0.5)
    # the low-AR branch was exercised
    assert law == "independence" or not model.params.post_stall or on.sum() > 100
    for i in range(0, len(v), 3):
        loads = model.evaluate(v[i], w[i], RHO, MU)
        tol = 1e-12 * scale[i] * ns
        assert np.abs(loads.force_w - f_ref[i].sum(axis=0)).max() <= tol
        assert np.abs(loads.moment_w - m_ref[i].sum(axis=0)).max() <= tol
