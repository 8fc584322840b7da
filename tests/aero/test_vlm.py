"""Attached branch: the vortex lattice against independent references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.physics.aero import PanelModel, Planform, static_polar
from orchestrator.physics.aero.biot_savart import horseshoe_velocity
from orchestrator.physics.aero.lattice import build_lattice
from orchestrator.physics.aero.vlm import direct_strip_loads, strip_quadratic_forms

from .wings import MU, PAPER_WING, RHO, rectangular


def lift_slope(model: PanelModel) -> float:
    """dC_L/dalpha [1/rad] by a central difference at +-0.5 deg."""
    p = static_polar(model, [-0.5, 0.5], 1.0, 1.0, 1e-5)
    return float((p["CL"][1] - p["CL"][0]) / math.radians(1.0))


def helmbold(ar: float) -> float:
    """Helmbold/DATCOM lift slope 2 pi AR / (2 + sqrt(AR^2 + 4)) (aero.md section 3.1)."""
    return 2.0 * math.pi * ar / (2.0 + math.sqrt(ar * ar + 4.0))


def test_aerosandbox_flat_plate_regression():
    # AeroSandbox test_vortex_lattice_method.py::test_flat_plate (geometries/flat_plate.py): AR 10
    # plate, chord 1, span 10, no mirror, 10x10 cosine mesh, alpha = 10 deg, wake along body x,
    # pinned CL == 0.870116 with rel 1e-3 (aero.md section 1 and 3.1).
    model = PanelModel(rectangular(10.0), 10, 10, post_stall=False, skin_friction=False)
    cl = static_polar(model, [10.0], 1.0, 1.0, 1e-5)["CL"][0]
    assert cl == pytest.approx(0.870116, rel=1e-3)


# Converged VLM lift slopes of isolated rectangular flat plates: aero.md section 3.1, "VLM
# extrapolated N -> infinity" column (an independent numpy reference VLM); the target is 3 %
# against those and 10 % against Helmbold.
CONVERGED_VLM = {4.0: 3.61, 6.0: 4.21, 8.0: 4.59}


@pytest.mark.parametrize("ar", sorted(CONVERGED_VLM))
def test_lift_slope_default_mesh(ar):
    a = lift_slope(PanelModel(rectangular(ar), post_stall=False, skin_friction=False))
    assert a == pytest.approx(CONVERGED_VLM[ar], rel=0.03)
    assert a == pytest.approx(helmbold(ar), rel=0.10)


@pytest.mark.slow
@pytest.mark.parametrize("ar", sorted(CONVERGED_VLM))
def test_lift_slope_richardson_matches_reference(ar):
    # Our own N -> infinity limit (first-order convergence in the spanwise count, aero.md 3.1)
    # must reproduce the reference extrapolation to its quoted 2 significant decimals (0.5 %).
    a80 = lift_slope(PanelModel(rectangular(ar), 6, 80, post_stall=False, skin_friction=False))
    a160 = lift_slope(PanelModel(rectangular(ar), 6, 160, post_stall=False, skin_friction=False))
    assert 2.0 * a160 - a80 == pytest.approx(CONVERGED_VLM[ar], rel=0.005)


def test_horseshoe_kernel_matches_infinite_vortex_limit():
    # A very wide horseshoe seen from the middle of its bound leg at distance h is a 2-D vortex
    # pair-free line: |v| -> Gamma / (2 pi h) (Biot-Savart, Katz & Plotkin eq. 2.72); the trailing
    # legs 1e4 away add ~1e-8 relative.
    a = np.array([[0.0, 0.0, -1e4]])
    b = np.array([[0.0, 0.0, 1e4]])
    h = 0.37
    v = horseshoe_velocity(np.array([[0.0, h, 0.0]]), a, b, np.array([-1.0, 0.0, 0.0]), 1.0)[0, 0]
    assert np.linalg.norm(v) == pytest.approx(1.0 / (2.0 * math.pi * h), rel=1e-6)
    # and it is finite (zero) on the bound leg itself
    v0 = horseshoe_velocity(np.array([[0.0, 0.0, 0.3]]), a, b, np.array([-1.0, 0.0, 0.0]), 1.0)
    assert np.all(np.isfinite(v0))


def test_precomputed_quadratic_forms_equal_direct_solve():
    # The AVL-style unit solutions must reproduce the one-shot solve for any state (round-off).
    rng = np.random.default_rng(1)
    for reverse in (False, True):
        lat = build_lattice(PAPER_WING, 4, 12, reverse=reverse)
        q = strip_quadratic_forms(lat)
        for _ in range(5):
            s = rng.normal(size=6) * np.array([20, 20, 20, 3, 3, 3])
            ref = direct_strip_loads(lat, s, RHO)
            got = RHO * (q @ np.kron(s, s))
            assert np.allclose(got, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())


def test_evaluate_equals_rebuild_and_solve(paper_model):
    # Fast path (precomputed, totals only) == naive rebuild-and-solve with the general strip code.
    states = [
        ([-30.0, 5.0, 1.0], [0.2, -0.5, 1.0]),  # attached-ish with rotation
        ([-3.0, -25.0, 2.0], [3.0, 0.1, -0.4]),  # separated
        ([20.0, 4.0, 0.0], [0.0, 0.0, 0.0]),  # flow from the TE: reverse lattice
        # mixed: the in-plane rotation reverses the chordwise flow at the root only
        ([3.0, 1.0, -8.0], [0.0, 6.0, 0.0]),
    ]
    for v, w in states:
        fast = paper_model.evaluate(v, w, RHO, MU)
        slow = paper_model.evaluate_direct(v, w, RHO, MU)
        scale = np.abs(slow.moment_w).max() + np.abs(slow.force_w).max()
        assert np.allclose(fast.force_w, slow.force_w, atol=1e-10 * scale)
        assert np.allclose(fast.moment_w, slow.moment_w, atol=1e-10 * scale)


def test_reverse_lattice_is_the_mirror_of_the_forward_one():
    # A rectangular plate is symmetric fore-aft: flow from the TE at 180 - alpha must give the same
    # normal force as flow from the LE at alpha, with the centre of pressure mirrored about c/2.
    model = PanelModel(rectangular(5.0, 0.3), post_stall=False, skin_friction=False)
    alpha = np.array([2.0, 5.0, 8.0])
    fwd = static_polar(model, alpha, 10.0, RHO, MU)
    rev = static_polar(model, 180.0 - alpha, 10.0, RHO, MU)
    assert np.allclose(rev["CN"], fwd["CN"], rtol=1e-9)
    assert np.allclose(rev["x_cp_over_c"], 1.0 - fwd["x_cp_over_c"], atol=1e-9)


def test_tapered_planform_builds_and_lifts():
    # Taper 0.5 moves the lift slope of an AR-6 wing by only ~1-2 % (Glauert's lifting-line tau
    # factor for taper 0.5 is ~0.01-0.02 [from memory]); 3 % tolerance. Checks the tapered mesh.
    pt = Planform(span=1.5, root_chord=0.333333, tip_chord=0.166667, thickness=0.0,
                  root_le=(0.0, 0.0, 0.0))
    pr = rectangular(pt.aspect_ratio, pt.area / pt.span)
    at = lift_slope(PanelModel(pt, post_stall=False, skin_friction=False))
    ar = lift_slope(PanelModel(pr, post_stall=False, skin_friction=False))
    assert at == pytest.approx(ar, rel=0.03)
