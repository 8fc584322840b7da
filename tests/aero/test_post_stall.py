"""Separated branch and stall blend of the paper's wing (b/c = 5.69), 0 to 360 deg."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.physics.aero import PanelModel, static_polar

from .wings import MU, PAPER_WING, RHO

V = 30.0


def polar(model, alpha_deg, **kw):
    return static_polar(model, np.asarray(alpha_deg, dtype=float), V, RHO, MU, **kw)


def test_face_on_normal_force_finite_aspect_ratio(paper_model):
    # C_N(90) = 1.20 +- 0.05 for b/c ~ 6 (aero.md 3.2: Matthews Fig. 5.13, AR 1 -> 1.17 and
    # 2-D -> 1.98; Viterna & Corrigan 1.11 + 0.018 AR; Hoerner/White b/h 5 -> 1.2, 10 -> 1.3).
    p = polar(paper_model, [90.0])
    assert p["CN"][0] == pytest.approx(1.20, abs=0.05)
    assert p["CD"][0] == pytest.approx(p["CN"][0], rel=1e-9)  # face-on: all of it is drag
    # C_L(90) ~ 0: the resultant is normal to the plate (Ortiz, Rival & Wood 2015); friction has no
    # in-plane velocity to act on face-on, so the residual is round-off.
    assert abs(p["CL"][0]) < 1e-9


def test_resultant_normal_to_plate_after_stall(paper_model):
    # 25-90 deg: drag/lift follows the inverse tangent of the incidence (Ortiz et al. 2015);
    # tolerance 3 deg. The only in-plane load left is skin friction.
    alpha = np.arange(25.0, 90.01, 0.5)
    p = polar(paper_model, alpha)
    f = p["force_w"]
    tilt = np.degrees(np.arctan2(np.abs(f[:, 0]), np.abs(f[:, 1])))
    assert tilt.max() < 3.0
    assert np.all(f[:, 1] > 0.0)


def test_normal_force_continuous_and_monotone_0_to_90(paper_model):
    # C_N continuous and monotone through the blend. Fine grid: no step larger than the
    # steepest legitimate slope (attached VLM ~4.3/rad, aero.md 3.1) allows, and no decrease.
    alpha = np.arange(0.0, 90.001, 0.05)
    cn = polar(paper_model, alpha)["CN"]
    d = np.diff(cn)
    assert d.min() >= -1e-12
    assert d.max() <= 5.0 * math.radians(0.05)
    assert cn[-1] == pytest.approx(paper_model.cd90, rel=1e-9)


def test_blend_window_and_attached_limit(paper_model):
    # Below the blend (7 deg) the loads are the lattice's alone; the separated weight reaches 1 by
    # 17 deg (defaults 12 +- 5 deg; thin-plate stall 8-12 deg at Re 1e5, aero.md 3.3 [unverified]).
    att = PanelModel(PAPER_WING, post_stall=False)
    a = [2.0, 5.0, 6.9]
    assert np.allclose(polar(paper_model, a)["CN"], polar(att, a)["CN"], rtol=1e-12)
    v17 = [-V * math.cos(0.3), V * math.sin(0.3), 0.0]
    st = paper_model.evaluate(v17, [0, 0, 0], RHO, MU).strips
    assert np.all(st.separation_weight == 1.0)  # 0.3 rad = 17.2 deg


def test_centre_of_pressure_attached_and_face_on(paper_model):
    # x_cp: 0.25c +- 0.02 attached (VLM 0.24c for AR 4-8, aero.md 3.6), 0.50c +- 0.03 face-on
    # (AirfoilPreppy C_M extrapolation reaches c/2 at 90 deg; Dickinson 0.46c).
    p = polar(paper_model, [2.0, 4.0, 6.0, 90.0])
    assert np.all(np.abs(p["x_cp_over_c"][:3] - 0.25) <= 0.02)
    assert p["x_cp_over_c"][3] == pytest.approx(0.50, abs=0.03)
    # and the centre of pressure moves aft monotonically in between
    xc = polar(paper_model, np.arange(8.0, 90.01, 1.0))["x_cp_over_c"]
    assert np.all(np.diff(xc) > -1e-9)


def test_strip_outputs_face_on(paper_model):
    st = paper_model.evaluate([0.0, -40.0, 0.0], [0.0, 0.0, 0.0], RHO, MU).strips
    assert np.allclose(st.alpha_local, -math.pi / 2)
    assert np.allclose(st.cn, -paper_model.cd90)
    assert np.allclose(st.x_cp_over_c, 0.5)
    assert np.allclose(st.separation_weight, 1.0)
    assert np.allclose(st.force_w.sum(axis=0),
                       paper_model.evaluate([0.0, -40.0, 0.0], [0, 0, 0], RHO, MU).force_w)


def test_flow_from_the_trailing_edge(paper_model):
    # 90-180 deg: the mirror of 0-90 deg for this rectangular plate (geometric symmetry), centre of
    # pressure measured from the windward edge (the TE): 1 - x_cp.
    a = np.arange(1.0, 89.01, 2.0)
    fwd = polar(paper_model, a)
    rev = polar(paper_model, 180.0 - a)
    assert np.allclose(rev["CN"], fwd["CN"], rtol=1e-9)
    assert np.allclose(rev["x_cp_over_c"], 1.0 - fwd["x_cp_over_c"], atol=1e-9)


def test_nothing_blows_up_anywhere(paper_model):
    # 0-360 deg in uniform flow, with steady rotations up to omega b / 2V = 24, and pure rotation in
    # still air: every load finite and bounded by 3 q_max S (|C_N| <= ~2 everywhere; aero.md 3.3
    # shows a plain VLM reaching 237 face-on with a wind-aligned wake).
    alpha = np.arange(0.0, 360.0, 0.5)
    s = PAPER_WING.area
    r_max = math.hypot(PAPER_WING.root_le[2] + PAPER_WING.span, PAPER_WING.root_chord + 0.0625)
    for rate in ([0, 0, 0], [2.0, 0.0, 0.0], [0.0, 0.0, 8.0], [50.0, -30.0, 20.0], [1e3, 0, 0]):
        p = polar(paper_model, alpha, rate_w=rate)
        u_max = V + np.linalg.norm(rate) * r_max
        bound = 3.0 * 0.5 * RHO * u_max**2 * s
        for key in ("CL", "CD", "CN", "CM"):
            assert np.all(np.isfinite(p[key])), (rate, key)
        assert np.abs(p["force_w"]).max() < bound
        assert np.abs(p["moment_w"]).max() < bound * r_max
    for w in ([3.0, 0, 0], [0, 3.0, 0], [0, 0, 3.0], [1e-9, 0, 0], [0, 0, 0]):
        loads = paper_model.evaluate([0.0, 0.0, 0.0], w, RHO, MU)
        assert np.all(np.isfinite(loads.force_w)) and np.all(np.isfinite(loads.moment_w))
    # vanishing and purely spanwise airspeeds
    for v in ([1e-12, -1e-12, 0.0], [0.0, 0.0, -40.0], [0.0, 1e-9, -40.0]):
        loads = paper_model.evaluate(v, [0.0, 0.0, 0.0], RHO, MU)
        assert np.all(np.isfinite(loads.force_w)) and np.all(np.isfinite(loads.moment_w))
        assert abs(loads.force_w[1]) < 1e-6


def test_normal_force_has_no_stall_drop_for_other_aspect_ratios():
    # The post-stall law is anchored on each wing's own attached C_N at the stall angle, so the
    # monotone blend holds beyond the AR range of the deployment wings (b/c 5.6-7, aero.md 0).
    for ar in (4.0, 8.0, 12.0):
        from .wings import rectangular

        model = PanelModel(rectangular(ar, 0.25))
        cn = polar(model, np.arange(0.0, 90.001, 0.1))["CN"]
        assert np.diff(cn).min() >= -1e-12


def test_cp_ramp_has_no_corner():
    """The centre-of-pressure law is C1 at the blend's start (a corner there is a slope
    discontinuity of the hinge moment, which spoils the coupling's order), equals the linear law
    in sin(alpha) away from it, and stays within [0.25, 0.5] of the chord."""
    from orchestrator.physics.aero.separated import CP_RAMP_ROUNDING, cp_from_windward

    a_lo = np.radians(7.0)
    s0 = np.sin(a_lo)
    eps = CP_RAMP_ROUNDING
    a = np.arcsin(np.linspace(0.0, 1.0, 20001))
    cp = np.array([cp_from_windward(x, s0) for x in np.sin(a)])
    linear = 0.25 + 0.25 * np.maximum((np.sin(a) - s0) / (1 - s0), 0.0)
    far = np.abs((np.sin(a) - s0) / (1 - s0)) >= eps
    assert np.array_equal(cp[far], linear[far])
    assert 0.0 < (cp - linear).max() <= 0.25 * eps / 4 + 1e-15
    assert cp.min() == 0.25 and abs(cp.max() - 0.5) < 1e-15
    # one-sided slopes in sin(alpha) agree at both ends of the rounding and at its middle
    for x in (-eps, 0.0, eps):
        s = s0 + x * (1 - s0)
        h = 1e-7
        left = cp_from_windward(s, s0) - cp_from_windward(s - h, s0)
        right = cp_from_windward(s + h, s0) - cp_from_windward(s, s0)
        assert abs(left - right) / h < 1e-4, x


@pytest.mark.parametrize("even, root", [(False, False), (True, False), (False, True)])
def test_table_lookup_is_numpy_interp(even, root):
    """``table_interp`` (every tabulated law's lookup, compiled into the strip kernel) against
    ``np.interp`` on evenly spaced, squared (the separation weight's) and random nodes, at the
    nodes, one ulp either side of them and outside: the guessed interval of an evenly spaced
    table (``even``) or of squared evenly spaced nodes (``root``), and the bisection it falls
    back to on any other table, find np.interp's interval (the value is then the same line
    through it, to round-off)."""
    from orchestrator.physics.aero.separated import root_guess, table_interp

    rng = np.random.default_rng(4)
    tables = [np.linspace(0.1, 2.0, 401), np.linspace(0.2, 0.9, 401) ** 2,
              np.sort(rng.random(7)), np.array([0.5, 0.75, 1.0]), np.array([0.0, 1.0])]
    for nodes in tables:
        values = rng.normal(size=len(nodes))
        xs = np.concatenate((rng.uniform(nodes[0] - 0.1, nodes[-1] + 0.1, 2000), nodes,
                             np.nextafter(nodes, np.inf), np.nextafter(nodes, -np.inf)))
        r0 = math.sqrt(nodes[0])
        scale = (len(nodes) - 1) / (math.sqrt(nodes[-1]) - r0)
        got = np.array([table_interp(x, nodes, values, even,
                                     root_guess(x, r0, scale) if root else -1) for x in xs])
        assert np.allclose(got, np.interp(xs, nodes, values), rtol=0, atol=1e-15 * 4)
        inner = (xs > nodes[0]) & (xs < nodes[-1])
        lo = np.searchsorted(nodes, xs[inner], side="right") - 1
        t = (xs[inner] - nodes[lo]) / (nodes[lo + 1] - nodes[lo])
        assert np.array_equal(got[inner], values[lo] + t * (values[lo + 1] - values[lo]))
        if root and nodes is tables[1]:   # the squared table: the guess is within one interval
            guesses = np.array([root_guess(x, r0, scale) for x in xs[inner]])
            assert np.abs(guesses - lo).max() <= 1
