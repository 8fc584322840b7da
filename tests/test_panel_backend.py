"""The panel backend's frames and signs: the generalized hinge moments by virtual work."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.io.build import backend_of, chain_of

from .conftest import paper_spec


def test_broadside_wing_is_pushed_open_about_axis_1():
    """NF-F step 1 end (theta1 = 90 deg, theta2 = 0): the wing is broadside to the flow and the
    drag assists deployment (Q1 > 0, section 2.1.1 of the paper), about q S C_D90 times the
    distance from axis 1 to mid-span (docs/paper-model.md 7.3: ~305 N*m at 40 m/s)."""
    spec = paper_spec(airspeed=40.0)
    b = backend_of(spec)
    Q1, Q2, _ = b.hinge_moments(0.0, (math.pi / 2, 0.0), (0.0, 0.0), (0.0, 0.0))
    q, S, lever = 0.5 * 1.205 * 40.0 ** 2, 1.423 * 0.25, 0.03 + 1.423 / 2
    assert Q1 > 0
    assert Q1 == pytest.approx(q * S * 1.2 * lever, rel=0.15)


def test_hinge_moments_equal_virtual_work_of_the_loads():
    """Q_i = F . dr/dtheta_i + M . domega/dtheta_i-rate, computed here from finite differences
    of the wing pose (independent of the backend's projection)."""
    spec = paper_spec(airspeed=30.0)
    chain = chain_of(spec)
    b = backend_of(spec, chain)
    q, qd = np.array([0.6, 0.4]), np.array([1.0, -0.5])
    Q1, Q2, det = b.hinge_moments(0.0, q, qd, (0.0, 0.0))
    F_b, M_p1 = det["force_b"], det["moment_p1_b"]
    eps = 1e-6
    for i, Q in ((0, Q1), (1, Q2)):
        dq = np.zeros(2)
        dq[i] = eps
        pa, pb = chain.pose(q - dq), chain.pose(q + dq)
        dr = (pb.P1_b - pa.P1_b) / (2 * eps)        # virtual displacement of P1
        W = (pb.R_W - pa.R_W) / (2 * eps) @ chain.pose(q).R_W.T
        dphi = np.array([W[2, 1], W[0, 2], W[1, 0]])  # virtual rotation of the wing
        assert Q == pytest.approx(F_b @ dr + M_p1 @ dphi, rel=1e-7, abs=1e-7)


def test_still_air_rotation_is_damped():
    spec = paper_spec(airspeed=1e-9)
    b = backend_of(spec)
    Q1, _, _ = b.hinge_moments(0.0, (0.5, 0.0), (3.0, 0.0), (0.0, 0.0))
    assert Q1 < 0
