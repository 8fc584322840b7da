"""The separated-flow laws against published flat-plate data (validation/plates/), and the
``planform`` law's own properties: zero yaw is the ``independence`` law, one law for the scalar
and the batch paths, continuity across every yaw and incidence, the centre of pressure moving
with the flow in both in-plane axes.

Tolerances (also in docs/aero-validation.md): C_N90 face-on +-15 % for every row (AR 0.4-9
and 2-D); the potential-lift slope K_p of low-AR plates (AR 0.5-1) +-15 %; C_N of low-AR
plates past their stall +-15 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.app.separated_laws import (
    PLATES,
    face_on_comparisons,
    low_ar_comparisons,
    low_ar_normal_comparisons,
    read_csv,
)
from orchestrator.physics.aero import PanelModel
from orchestrator.physics.aero.yawed import SEPARATED_LAWS, VORTEX_LIFT

from .test_api import assert_batch_equals_single, random_states
from .wings import MU, PAPER_WING, RHO

#: relative tolerances of the plate-data rows
CN90_TOLERANCE = 0.15
CN_TOLERANCE = 0.15
KP_TOLERANCE = 0.15


@pytest.fixture(scope="module")
def planform_model() -> PanelModel:
    return PanelModel(PAPER_WING, separated="planform")


@pytest.mark.parametrize("law", SEPARATED_LAWS)
def test_face_on_normal_force_against_every_plate_row(law):
    rows = face_on_comparisons(law)
    assert len(rows) == len(read_csv(PLATES / "face_on.csv")) == 10
    for c in rows:
        assert abs(c.error) <= CN90_TOLERANCE, (c.case, c.source, c.reference, c.model)


def test_low_aspect_ratio_lift_slope_against_torres_mueller():
    # K_p of AR 0.5-1 plates (0.83, 1.26, 1.59 /rad): the planform law gives it both with the
    # flow along a plate's span (seen AR = 1/plate AR) and chordwise; the independence law only
    # chordwise (along the span its slope is that of C_D90 sin^2 a, i.e. none).
    new = low_ar_comparisons("planform")
    old = low_ar_comparisons("independence")
    assert len(new) == 2 * len(read_csv(PLATES / "low_ar_lift.csv")) == 6
    for c in new:
        assert abs(c.error) <= KP_TOLERANCE, (c.kind, c.case, c.reference, c.model)
    for c in old:
        if c.kind == "Kp chordwise":
            assert abs(c.error) <= KP_TOLERANCE, (c.case, c.reference, c.model)
        else:
            assert c.model < 0.05 * c.reference, (c.case, c.model)


def test_low_aspect_ratio_plate_past_its_stall_against_mizoguchi():
    # an AR 0.5 plate at 30 and 45 deg (past its angle of most lift, 35 deg): the planform law
    # within the C_N tolerance; the independence law is 43-50 % low there
    new = low_ar_normal_comparisons("planform")
    assert len(new) == len(read_csv(PLATES / "low_ar_normal.csv")) == 2
    for c in new:
        assert abs(c.error) <= CN_TOLERANCE, (c.case, c.source, c.reference, c.model)
    for c in low_ar_normal_comparisons("independence"):
        assert c.error < -0.4, (c.case, c.model)


def test_a_low_aspect_ratio_plate_is_one_at_zero_yaw_too():
    # a plate of AR < 2 is a low-AR plate whatever the yaw: no jump between u_z = 0 and a
    # spanwise velocity of 1e-9 m/s (the law once skipped its low-AR branch at u_z = 0 exactly)
    for ar in (0.5, 1.0, 1.5):
        m = PanelModel(PAPER_WING.__class__(span=0.25 * ar, root_chord=0.25, tip_chord=0.25,
                                            thickness=0.0, root_le=(0.0, 0.0, 0.0)),
                       4, 16, separated="planform")
        for deg in (20.0, 30.0, 45.0, 60.0):
            a = math.radians(deg)
            loads = [m.evaluate(20.0 * np.array([-math.cos(a), math.sin(a), dz]), np.zeros(3),
                                RHO, MU) for dz in (0.0, 1e-9)]
            assert np.allclose(loads[0].force_w, loads[1].force_w, rtol=1e-7, atol=1e-9)
            assert np.allclose(loads[0].moment_w, loads[1].moment_w, rtol=1e-7, atol=1e-9)


def test_zero_yaw_is_the_independence_law(paper_model, planform_model):
    # no spanwise velocity at any strip: u_z = v_z - (omega_x y0 - omega_y x) = 0 for v_z = 0,
    # omega_y = 0 (the plate lies in y_w = 0); every incidence 0-360 deg, pitch and roll rates
    rng = np.random.default_rng(11)
    for a in np.radians(np.arange(0.0, 360.0, 7.5)):
        v = 30.0 * np.array([-math.cos(a), math.sin(a), 0.0])
        w = np.array([rng.normal() * 3.0, 0.0, rng.normal() * 3.0])
        old = paper_model.evaluate(v, w, RHO, MU)
        new = planform_model.evaluate(v, w, RHO, MU)
        scale = 1e-12 * (1.0 + np.abs(old.force_w).max() + np.abs(old.moment_w).max())
        assert np.allclose(new.force_w, old.force_w, rtol=1e-12, atol=scale)
        assert np.allclose(new.moment_w, old.moment_w, rtol=1e-12, atol=scale)


@pytest.mark.slow
def test_scalar_batch_strips_and_direct_paths_agree(planform_model):
    v, w = random_states(200, seed=7)
    v[4:8] = [[0.0, -20.0, -20.0], [-10.0, -8.66, -15.0], [5.0, 10.0, 30.0], [0.0, 1.0, 40.0]]
    singles = assert_batch_equals_single(planform_model, v, w)
    for i, loads in enumerate(singles[:12]):
        scale = 1e-10 * (1.0 + np.abs(loads.force_w).max() + np.abs(loads.moment_w).max())
        st = loads.strips
        assert np.allclose(st.force_w.sum(axis=0), loads.force_w, atol=scale)
        assert np.allclose(st.moment_w.sum(axis=0), loads.moment_w, atol=scale)
        direct = planform_model.evaluate_direct(v[i], w[i], RHO, MU)
        assert np.allclose(direct.force_w, loads.force_w, rtol=1e-9, atol=scale)
        assert np.allclose(direct.moment_w, loads.moment_w, rtol=1e-9, atol=scale)


def _cn_grid(model: PanelModel, yaw_deg: np.ndarray, incidence_deg: np.ndarray) -> np.ndarray:
    y, a = np.meshgrid(np.radians(yaw_deg), np.radians(incidence_deg), indexing="ij")
    v = 20.0 * np.stack((-np.cos(a) * np.cos(y), np.sin(a), -np.cos(a) * np.sin(y)), axis=-1)
    f, m = model.evaluate_batch(v.reshape(-1, 3), np.zeros_like(v.reshape(-1, 3)), RHO, MU)
    return f[:, 1].reshape(y.shape) / (0.5 * RHO * 400.0 * model.planform.area), m


@pytest.mark.slow
def test_continuous_over_every_yaw_and_incidence(planform_model):
    # yaw 0-180 deg (chordwise from the LE, along the span from the tip, chordwise from the TE)
    # and incidence 0-180 deg: halving the grid step halves the largest step of C_N (no jump),
    # whose slope stays below 10 /rad (the wing's attached lift slope is 4.2 /rad); face-on the
    # same value whatever the direction the flow came from
    steps = {}
    for h in (0.5, 0.25):
        grid = np.arange(0.0, 180.0 + h / 2, h)
        cn, _ = _cn_grid(planform_model, grid, grid)
        assert np.isfinite(cn).all()
        steps[h] = [np.abs(np.diff(cn, axis=k)).max() for k in (0, 1)]
        assert max(steps[h]) / math.radians(h) < 10.0
        face_on = cn[:, grid == 90.0]
        assert np.ptp(face_on) < 1e-9 and abs(face_on[0, 0] - planform_model.cd90) < 0.01
    for k in (0, 1):
        assert steps[0.5][k] / steps[0.25][k] > 1.8


def test_flow_along_the_span_behaves_as_the_low_aspect_ratio_plate(planform_model):
    # along the span the plate is a b/c = 0.18 plate: small slope at small incidence (Helmbold
    # 0.28 /rad, where the chordwise wing has ~4.2, plus the side edges' vortex lift K_v sin a),
    # late stall (C_N rising to ~1.1 at 45 deg, above C_D90 sin^2 45 = 0.61 of the independence
    # law), C_D90 face-on
    cn, _ = _cn_grid(planform_model, np.array([90.0]), np.array([2.0, 45.0, 90.0]))
    a = math.radians(2.0)
    slope = cn[0, 0] / a
    assert 0.28 < slope < 0.283 + VORTEX_LIFT * a
    assert 1.0 < cn[0, 1] < 1.2
    assert abs(cn[0, 2] - planform_model.cd90) < 1e-9


def test_centre_of_pressure_moves_toward_the_windward_end(planform_model, paper_model):
    # 45 deg incidence, flow along the span: from the tip the load moves outboard, from the root
    # inboard, by (1/2 - x_w) of the span, x_w = 0.417 the plate's cp law at 45 deg; chordwise
    # at mid-chord. Zero yaw: the independence law's chordwise cp, uniform along the span.
    s = math.sqrt(0.5)
    z_mid = PAPER_WING.root_le[2] + 0.5 * PAPER_WING.span
    x_mid = PAPER_WING.root_le[0] - 0.5 * PAPER_WING.root_chord
    for sign in (-1.0, 1.0):   # -1: air moving toward the root (from the tip)
        loads = planform_model.evaluate(20.0 * np.array([0.0, -s, sign * s]), np.zeros(3),
                                        RHO, MU)
        fy = loads.force_w[1]
        z_cp = -loads.moment_w[0] / fy
        x_cp = loads.moment_w[2] / fy
        shift = (z_cp - z_mid) / PAPER_WING.span
        assert -sign * shift == pytest.approx(0.083, abs=0.01)
        assert x_cp == pytest.approx(x_mid, abs=1e-3 * PAPER_WING.root_chord)
    old = paper_model.evaluate(20.0 * np.array([-s, -s, 0.0]), np.zeros(3), RHO, MU)
    new = planform_model.evaluate(20.0 * np.array([-s, -s, 0.0]), np.zeros(3), RHO, MU)
    assert -new.moment_w[0] / new.force_w[1] == pytest.approx(z_mid, abs=1e-3)
    assert np.allclose(new.moment_w, old.moment_w, rtol=1e-12)
