"""Rotating wing: hinge moments, damping signs and bounds, the paper's dimensional check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.physics.aero import PanelModel, Planform, hinge_moment

from .wings import MU, PAPER_WING, RHO

AXIS1_POINT = np.zeros(3)
AXIS1 = np.array([1.0, 0.0, 0.0])  # the W x axis through the origin
Z0 = PAPER_WING.root_le[2]
Z1 = Z0 + PAPER_WING.span
C = PAPER_WING.root_chord


def test_paper_wing_face_on_hinge_moment(paper_model):
    # docs/paper-model.md 7.3: q S C_D90 x (distance from axis 1 to mid-span)
    # ~ 300 N*m at 40 m/s for c = 0.25 m; tolerance 15 %. C_D90 = 1.20 (aero.md 3.2).
    q = 0.5 * RHO * 40.0**2
    lever = Z0 + 0.5 * PAPER_WING.span
    ref = q * PAPER_WING.area * 1.20 * lever
    assert 290.0 < ref < 320.0
    for sign in (1.0, -1.0):  # the air moving along -y_w, then +y_w
        loads = paper_model.evaluate([0.0, -40.0 * sign, 0.0], [0.0, 0.0, 0.0], RHO, MU)
        h = hinge_moment(loads, None, AXIS1_POINT, AXIS1)
        assert h == pytest.approx(sign * ref, rel=0.15)
        # the load pushes the wing downwind (toward the side the air moves to)
        assert np.sign(loads.force_w[1]) == -sign


@pytest.mark.parametrize(
    "v_inf, omega",
    [
        ([-25.0, 3.0, 0.0], [0.4, -0.2, 0.3]),  # attached, with rotation
        ([-10.0, -12.0, -6.0], [2.0, 1.0, -1.5]),  # separated
        ([8.0, 2.0, 1.0], [0.0, 0.5, 0.0]),  # flow from the TE
        ([0.0, 0.0, 0.0], [3.0, -1.0, 2.0]),  # still air
    ],
)
def test_translating_mesh_and_hinge_together_leaves_hinge_moment(v_inf, omega):
    # Rotation must be about the hinge, not the frame origin (the AeroSandbox pitfall, aero.md 1).
    # Wing A: the paper's wing, hinge through the W origin. Wing B: the same wing and hinge both
    # moved by d. The wing rotates with omega about the hinge point h, so the air velocity relative
    # to the W origin O is V_inf - omega x (O - h). Exact invariance -> round-off tolerance.
    d = np.array([0.3, -0.2, 0.5])
    pa = PAPER_WING
    pb = Planform(pa.span, pa.root_chord, pa.tip_chord, pa.thickness,
                  tuple(np.add(pa.root_le, d)))
    ma, mb = PanelModel(pa), PanelModel(pb)
    v_inf, omega = np.asarray(v_inf), np.asarray(omega)
    axis = np.array([0.6, 0.0, 0.8])
    ha = hinge_moment(ma.evaluate(v_inf, omega, RHO, MU), None, np.zeros(3), axis)
    hb = hinge_moment(mb.evaluate(v_inf + np.cross(omega, d), omega, RHO, MU), None, d, axis)
    assert hb == pytest.approx(ha, rel=1e-9, abs=1e-9)
    # the test has teeth: ignoring the origin's velocity (rotating about O) changes the answer
    hb_wrong = hinge_moment(mb.evaluate(v_inf, omega, RHO, MU), None, d, axis)
    assert abs(hb_wrong - ha) > 1e-3 * max(abs(ha), 1.0)


def test_still_air_rotation_about_axis_1_is_damped(paper_model):
    # Rotation in still air: the moment opposes the rotation. Strip-theory bound: every strip at
    # most the 2-D flat-plate C_D90 = 1.98 (Matthews Fig. 5.13, aero.md 3.2):
    # |M| <= 0.5 rho 1.98 w^2 c (z1^4 - z0^4) / 4. With the finite-AR C_D90 the strip integral is
    # matched to its midpoint quadrature on the cosine strips (0.1 %).
    for w in (0.5, 3.0, -3.0):
        h = hinge_moment(paper_model.evaluate([0, 0, 0], [w, 0, 0], RHO, MU), None,
                         AXIS1_POINT, AXIS1)
        quartic = C * (Z1**4 - Z0**4) / 4.0
        assert h * w < 0.0
        assert abs(h) < 0.5 * RHO * 1.98 * w * w * quartic
        assert abs(h) == pytest.approx(0.5 * RHO * paper_model.cd90 * w * w * quartic, rel=1e-3)


@pytest.mark.parametrize("rate_parameter", [0.02, 0.1])
def test_roll_damping_in_flow_below_strip_theory(paper_model, rate_parameter):
    # Axis 1 parallel to the flow (F-NF step 2, paper-model.md 7.3): roll damping opposes the rate
    # and stays below the strip-theory value 0.5 rho V a c w (z1^3 - z0^3) / 3 with the 2-D slope
    # a = 2 pi (aero.md 3.4-3.5); the 3-D lattice gives ~0.6 of it for b/c = 5.7.
    V = 20.0
    w = rate_parameter * 2.0 * V / PAPER_WING.span  # p b / 2V
    h = hinge_moment(paper_model.evaluate([-V, 0, 0], [w, 0, 0], RHO, MU), None,
                     AXIS1_POINT, AXIS1)
    strip = 0.5 * RHO * V * 2.0 * math.pi * C * w * (Z1**3 - Z0**3) / 3.0
    assert -h / strip == pytest.approx(0.6, abs=0.1)


def test_still_air_pitch_about_mid_chord_is_damped(paper_model):
    # Pitching about the mid-chord line in still air: no net force by symmetry, and the quadratic
    # rotational-drag couple -0.5 rho C_D90 w|w| c^4 b / 32 (the exact integral of the face-on
    # pressure 0.5 rho C_D90 u_n |u_n| over the chord).
    xm = PAPER_WING.root_le[0] - 0.5 * C
    p = np.array([xm, 0.0, 0.0])
    for w in (2.0, -5.0):
        om = np.array([0.0, 0.0, w])
        loads = paper_model.evaluate(-np.cross(om, -p), om, RHO, MU)
        h = hinge_moment(loads, None, p, [0, 0, 1])
        assert h * w < 0.0
        ref = 0.5 * RHO * paper_model.cd90 * w * w * C**4 * PAPER_WING.span / 32.0
        assert abs(h) == pytest.approx(ref, rel=1e-9)
        assert np.allclose(loads.force_w, 0.0, atol=1e-12)


def test_flip_about_span_axis_in_flow_is_damped(paper_model):
    # NF-F step 2 (paper-model.md 7.3): the face-on wing flips about a span-parallel axis at c/4.
    # The rate adds a moment that opposes it (compare with the same attitude at zero rate).
    V = 15.0
    p = np.array([PAPER_WING.root_le[0] - 0.25 * C, 0.0, 0.0])
    axis = np.array([0.0, 0.0, 1.0])
    for alpha in (30.0, 60.0, 90.0):
        a = math.radians(alpha)
        v_inf = V * np.array([-math.cos(a), math.sin(a), 0.0])
        h0 = hinge_moment(paper_model.evaluate(v_inf, [0, 0, 0], RHO, MU), None, p, axis)
        for w in (2.0, -2.0):
            om = w * axis
            h = hinge_moment(paper_model.evaluate(v_inf + np.cross(om, p), om, RHO, MU), None,
                             p, axis)
            assert (h - h0) * w < 0.0


def test_still_air_motion_dissipates_energy_without_rotational_circulation():
    # A passive plate moving through still air can only give energy to the air: the aerodynamic
    # power F . v_O + M_O . omega <= 0 for any rigid motion (v_O = velocity of the W origin).
    # Checked over random motions with the rotational-circulation term off; that term (Sane &
    # Dickinson's, on by default) is not dissipation-preserving for rotation-only flows (the
    # insect-flight caveat of aero.md 4); its share is bounded in the next test.
    model = PanelModel(PAPER_WING, rotational_circulation=False)
    rng = np.random.default_rng(0)
    for _ in range(300):
        vo = rng.normal(size=3) * rng.choice([0.1, 1.0, 10.0, 30.0])
        om = rng.normal(size=3) * rng.choice([0.1, 1.0, 5.0])
        loads = model.evaluate(-vo, om, RHO, MU)
        power = loads.force_w @ vo + loads.moment_w @ om
        scale = 0.5 * RHO * (np.linalg.norm(vo) + 1.5 * np.linalg.norm(om)) ** 3 * PAPER_WING.area
        assert power <= 1e-9 * scale


def test_rotational_circulation_limits_and_sign(paper_model):
    off = PanelModel(PAPER_WING, rotational_circulation=False)
    V = 10.0
    a = math.radians(40.0)
    v_inf = V * np.array([-math.cos(a), math.sin(a), 0.0])
    # vanishes without rotation
    assert np.allclose(paper_model.evaluate(v_inf, [0, 0, 0], RHO, MU).force_w,
                       off.evaluate(v_inf, [0, 0, 0], RHO, MU).force_w, rtol=1e-12)
    # pitch about the mid-chord at 40 deg (fully separated): thin-airfoil rotational lift about the
    # mid-chord, pi rho U w c^2 / 4 per span with U the chordwise speed (Sane & Dickinson 2002,
    # C_rot = pi (3/4 - x0), x0 = 1/2): dC_N = (pi / 2) (w c / V) cos(alpha).
    w = 3.0
    p = np.array([PAPER_WING.root_le[0] - 0.5 * C, 0.0, 0.0])
    om = np.array([0.0, 0.0, w])
    v = v_inf + np.cross(om, p)
    dn = paper_model.evaluate(v, om, RHO, MU).force_w[1] - off.evaluate(v, om, RHO, MU).force_w[1]
    qs = 0.5 * RHO * V * V * PAPER_WING.area
    assert dn / qs == pytest.approx(0.5 * math.pi * w * C / V * math.cos(a), rel=1e-9)
    # same sign as the attached lattice's own pitch-rate lift at 3 deg (continuity of the effect)
    a3 = math.radians(3.0)
    v3 = V * np.array([-math.cos(a3), math.sin(a3), 0.0])
    dn3 = (paper_model.evaluate(v3 + np.cross(om, p), om, RHO, MU).force_w[1]
           - paper_model.evaluate(v3, [0, 0, 0], RHO, MU).force_w[1])
    assert dn3 * dn > 0.0
    # its share of the axis-2-like hinge moment (span-parallel axis at c/4) for a fast flip at the
    # lowest speed (10 m/s, 3 rad/s, k = 0.0375) is 7.7 % here (up to ~11 % at 20 deg, README.md):
    # not negligible, hence on by default; pinned between 5 and 10 %.
    p4 = np.array([PAPER_WING.root_le[0] - 0.25 * C, 0.0, 0.0])
    v4 = v_inf + np.cross(om, p4)
    h_on = hinge_moment(paper_model.evaluate(v4, om, RHO, MU), None, p4, [0, 0, 1])
    h_off = hinge_moment(off.evaluate(v4, om, RHO, MU), None, p4, [0, 0, 1])
    assert 0.05 * abs(h_off) < abs(h_on - h_off) < 0.10 * abs(h_off)
