"""The one chain-to-wing-flow transform and the one Rodrigues rotation of the physics layer,
against finite differences of the chain's pose and against the panel backend and its batched
twin (which both use them)."""

from __future__ import annotations

import numpy as np

from orchestrator.cosim.panel_backend import PanelBackend
from orchestrator.cosim.panel_batch import BatchHingeMoments
from orchestrator.io.build import chain_of
from orchestrator.physics.kinematics import AxisRotation, cross

from .conftest import paper_spec


def test_axis_rotation_is_a_rotation_about_its_axis_for_one_angle_and_many():
    axis = np.array([0.6, 0.0, 0.8])
    rot = AxisRotation(axis)
    angles = np.array([-2.0, 0.0, 0.3, 1.2, 3.0])
    many = rot(angles)
    for k, a in enumerate(angles):
        R = rot(float(a))
        assert np.array_equal(R, many[k])          # one formula for both
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-15) and np.isclose(np.linalg.det(R), 1)
        assert np.allclose(R @ axis, axis, atol=1e-15)
        v = np.array([0.8, 0.0, -0.6])             # unit, normal to the axis
        assert np.isclose(v @ R @ v, np.cos(a)) and np.allclose(cross(v, R @ v),
                                                                np.sin(a) * axis)


def test_wing_motion_matches_finite_differences_of_the_pose():
    chain = chain_of(paper_spec())
    q, qd = np.array([0.4, 0.9]), np.array([1.3, -0.7])
    v_air = np.array([-40.0, 0.0, 0.0])
    R_W, a1_b, r_p1, v_rel, omega = chain.wing_motion(q, qd, v_air)
    h = 1e-6
    plus, minus = chain.pose(q + h * qd), chain.pose(q - h * qd)
    dR = (plus.R_W - minus.R_W) / (2 * h) @ R_W.T      # = [omega]x
    assert np.allclose([dR[2, 1], dR[0, 2], dR[1, 0]], omega, atol=1e-8)
    v_p1 = (plus.P1_b - minus.P1_b) / (2 * h)
    assert np.allclose(v_rel, v_air - v_p1, atol=1e-8)
    p = chain.pose(q)
    assert np.allclose(R_W, p.R_W, atol=1e-15) and np.allclose(a1_b, p.a1_b, atol=1e-15)
    assert np.allclose(r_p1, p.P1_b - chain.P2_b, atol=1e-15)


def test_backend_and_batched_twin_share_the_transform():
    spec = paper_spec()
    chain = chain_of(spec)
    backend = PanelBackend.from_spec(spec, chain)
    rng = np.random.default_rng(5)
    q, qd = rng.uniform(0, 1.5, (7, 2)), rng.uniform(-2, 2, (7, 2))
    many = chain.wing_motion(q, qd, np.broadcast_to(backend.v_air_b, (7, 3)))
    batch = BatchHingeMoments(backend).wing_flow(q, qd, np.full(7, spec.airspeed))
    for k in range(7):
        one = chain.wing_motion(tuple(q[k]), tuple(qd[k]), backend.v_air_b)
        for a, b in zip(one, many):
            assert np.array_equal(a, b[k])           # bit for bit, one state or many
        v_w, w_w, R_W, a1_b, r_p1 = backend.wing_flow(tuple(q[k]), tuple(qd[k]))
        assert np.array_equal(R_W, one[0]) and np.array_equal(v_w, one[0].T @ one[3])
        assert np.allclose(batch[0][k], v_w, rtol=0, atol=1e-12)
        assert np.allclose(batch[1][k], w_w, rtol=0, atol=1e-12)


def test_compiled_frames_and_projection_equal_the_numpy_chain_to_round_off():
    """The compiled batch kinematics (``kinematics.wing_frame``) and projection
    (``joint_moments_of``) against ``Chain.wing_motion`` and ``joint_moments`` on the same
    states and loads, including a pose past 180 deg and reversed rates."""
    from orchestrator.cosim import panel_kernel
    from orchestrator.physics.kinematics import joint_moments

    spec = paper_spec()
    chain = chain_of(spec)
    rng = np.random.default_rng(11)
    n = 64
    q, qd = rng.uniform(-4.0, 4.0, (n, 2)), rng.uniform(-9.0, 9.0, (n, 2))
    V = rng.uniform(5.0, 60.0, n)
    v_air = np.zeros((n, 3))
    v_air[:, 0] = -V
    R_W, a1_b, r_p1, v_rel, omega = chain.wing_motion(q, qd, v_air)
    s, R, a1, rp = np.empty((n, 6)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
    panel_kernel.wing_states(q, qd, V, panel_kernel.chain_constants(chain), s, R, a1, rp)
    assert np.allclose(R, R_W, rtol=0, atol=1e-15)
    assert np.allclose(a1, a1_b, rtol=0, atol=1e-15) and np.allclose(rp, r_p1, rtol=0, atol=1e-16)
    RT = np.transpose(R_W, (0, 2, 1))
    assert np.allclose(s[:, :3], np.einsum("nij,nj->ni", RT, v_rel), rtol=0, atol=1e-13)
    assert np.allclose(s[:, 3:], np.einsum("nij,nj->ni", RT, omega), rtol=0, atol=1e-14)
    loads = rng.normal(0.0, 50.0, (n, 6))
    out = np.empty((n, 2))
    panel_kernel.project(loads, R, a1, rp, np.ascontiguousarray(chain.a2_b), out)
    F_b = np.einsum("nij,nj->ni", R_W, loads[:, :3])
    M_b = np.einsum("nij,nj->ni", R_W, loads[:, 3:])
    ref = np.column_stack(joint_moments(F_b, M_b, a1_b, r_p1, chain.a2_b))
    assert np.allclose(out, ref, rtol=0, atol=1e-12) and np.abs(ref).max() > 10.0


def test_one_grouped_call_of_several_wings_equals_each_wing_alone_bit_for_bit():
    """``grouped_hinge_moments`` (what a batch of panel lanes calls once per step) on states
    of three wings (other chords, another joint point, another air) interleaved at random:
    each state's moments are bit for bit those of its own wing's evaluator, and the scalar
    backend's to round-off."""
    from orchestrator.cosim import panel_kernel
    from orchestrator.cosim.panel_batch import stacked_arguments

    specs = [paper_spec(), paper_spec(wing={"planform": {"root_chord": 0.2, "tip_chord": 0.2}}),
             paper_spec(air={"density": 0.9}, wing={"planform": {"root_chord": 0.24,
                                                                 "tip_chord": 0.24}})]
    backends = [PanelBackend.from_spec(s, chain_of(s)) for s in specs]
    evaluators = [BatchHingeMoments(b) for b in backends]
    rng = np.random.default_rng(7)
    n = 60
    q = rng.uniform(-0.3, 3.5, (n, 2))
    qd = rng.uniform(-20.0, 20.0, (n, 2))
    V = rng.uniform(5.0, 50.0, n)
    wing = rng.integers(0, len(specs), n)
    got = np.empty((n, 2))
    panel_kernel.grouped_hinge_moments(q, qd, V, wing, *stacked_arguments(evaluators), got)
    for g, (e, b) in enumerate(zip(evaluators, backends)):
        rows = np.flatnonzero(wing == g)
        assert len(rows) > 5
        assert np.array_equal(got[rows], e(q[rows], qd[rows], V[rows]))
        for i in rows[:4]:
            b.v_air_b = np.array([-V[i], 0.0, 0.0])
            ref = b.hinge_moments(0.0, tuple(q[i]), tuple(qd[i]), (0.0, 0.0))
            assert np.allclose(got[i], ref[:2], rtol=1e-12, atol=1e-12)
    assert len({e.arguments[3].tobytes() for e in evaluators}) == 3   # three wings' forms
