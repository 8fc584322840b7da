"""Dynamics of the chain against independent references.

References: finite differences of the kinetic energy from the kinematics alone (mass matrix),
the closed forms of reference/paper-model.md section 4.1 (nominal layout), energy conservation,
the analytic 1-DOF solutions (constant torque; small-angle compound pendulum), and the paper's
printed Eq. (13) typed independently.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.cosim.backends import VacuumBackend
from orchestrator.cosim.integrator import ChainIntegrator, ChainState, Contact
from orchestrator.cosim.joints import DriveLaw, Joint, JointStatus, Mode
from orchestrator.cosim.loop import run
from orchestrator.io.build import chain_of, dynamics_of, integrator_of, time_of
from orchestrator.physics.dynamics import FullDynamics, PaperDynamics
from orchestrator.physics.kinematics import Chain, RigidBody, rotation

from .conftest import paper_spec, vacuum_case


def _random_rotation(rng) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def general_chain(seed: int = 3) -> Chain:
    """A chain with tilted, offset axes, CG offsets and full inertia tensors (products)."""
    rng = np.random.default_rng(seed)

    def unit(v):
        return v / np.linalg.norm(v)

    def tensor(scale):
        A = rng.normal(size=(3, 3))
        return scale * (A @ A.T + 3 * np.eye(3))  # SPD and far from the triangle limit

    return Chain(a2_b=unit(rng.normal(size=3)), P2_b=rng.normal(size=3) * 0.1,
                 a1_p=unit(rng.normal(size=3)), d_p=rng.normal(size=3) * 0.05,
                 R0=_random_rotation(rng),
                 wing=RigidBody(1.3, rng.normal(size=3) * 0.4, tensor(0.02)),
                 plate=RigidBody(0.4, rng.normal(size=3) * 0.05, tensor(1e-3)), g=9.81)


def kinetic_energy_fd(chain: Chain, q: np.ndarray, qd: np.ndarray, eps: float = 1e-5) -> float:
    """1/2 sum m v^2 + omega.I.omega with v and omega from central differences of the poses."""
    pa, pb = chain.pose(q - eps * qd), chain.pose(q + eps * qd)
    p = chain.pose(q)
    T = 0.0
    for R_a, R_b, R, r_a, r_b, body in (
            (pa.R_W, pb.R_W, p.R_W, pa.wing_cg_b, pb.wing_cg_b, chain.wing),
            (pa.R_P, pb.R_P, p.R_P, pa.plate_cg_b, pb.plate_cg_b, chain.plate)):
        v = (r_b - r_a) / (2 * eps)
        W = (R_b - R_a) / (2 * eps) @ R.T  # skew(omega) in body axes
        omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
        I_b = R @ body.inertia @ R.T
        T += 0.5 * body.mass * v @ v + 0.5 * omega @ I_b @ omega
    return T


def mass_matrix_fd(chain: Chain, q: np.ndarray) -> np.ndarray:
    """Hessian of T in qd by polarization (T is exactly quadratic in qd)."""
    e = np.eye(2)
    T1, T2 = (kinetic_energy_fd(chain, q, e[i]) for i in (0, 1))
    T12 = kinetic_energy_fd(chain, q, e[0] + e[1])
    return np.array([[2 * T1, T12 - T1 - T2], [T12 - T1 - T2, 2 * T2]])


@pytest.mark.parametrize("which", ["general", "paper"])
def test_mass_matrix_is_hessian_of_kinetic_energy(which):
    chain = general_chain() if which == "general" else chain_of(paper_spec())
    dyn = FullDynamics.from_chain(chain)
    rng = np.random.default_rng(7)
    for q in rng.uniform(-math.pi, math.pi, size=(50, 2)):
        M_fd = mass_matrix_fd(chain, q)
        M = dyn.mass_matrix(q[0])
        # central differences with eps = 1e-5: truncation ~1e-10, round-off ~1e-11 relative
        assert np.allclose(M, M_fd, rtol=0, atol=1e-8 * np.abs(M_fd).max()), (q, M, M_fd)


def test_added_fluid_inertia_is_hessian_of_fluid_kinetic_energy():
    """With the panel wing's added mass: M = Hessian of T_body + 1/2 V_w^T M_a V_w, V_w the
    wing's [v_P1; omega] in W axes from finite differences of the poses."""
    from dataclasses import replace

    from orchestrator.io.build import setup_of

    spec = paper_spec(airspeed=30.0)
    setup = setup_of(spec)
    Ma = setup.backend.added_inertia_w
    assert Ma is not None and np.trace(Ma) > 0
    rigid = general_chain(11)
    chain = replace(rigid, added_mass_w=Ma)
    dyn = FullDynamics.from_chain(chain)

    def fluid_ke(q, qd, eps=1e-5):
        pa, pb, p = chain.pose(q - eps * qd), chain.pose(q + eps * qd), chain.pose(q)
        v = (pb.P1_b - pa.P1_b) / (2 * eps)
        W = (pb.R_W - pa.R_W) / (2 * eps) @ p.R_W.T
        V = np.concatenate([p.R_W.T @ v, p.R_W.T @ np.array([W[2, 1], W[0, 2], W[1, 0]])])
        return 0.5 * V @ Ma @ V

    rng = np.random.default_rng(9)
    e = np.eye(2)
    for q in rng.uniform(-math.pi, math.pi, size=(20, 2)):
        T = [kinetic_energy_fd(rigid, q, x) + fluid_ke(q, x) for x in (e[0], e[1], e[0] + e[1])]
        M_fd = np.array([[2 * T[0], T[2] - T[0] - T[1]], [T[2] - T[0] - T[1], 2 * T[1]]])
        assert np.allclose(dyn.mass_matrix(q[0]), M_fd, rtol=0, atol=1e-8 * np.abs(M_fd).max())
    # the paper wing: added inertia about axis 1 is a few per cent of the wing's own
    rigid_m11 = dynamics_of(spec).m11
    assert 0.02 < setup.dynamics.m11 / rigid_m11 - 1 < 0.10


def test_mass_matrix_spd_on_grid():
    for chain in (general_chain(), chain_of(paper_spec())):
        dyn = FullDynamics.from_chain(chain)
        for t1 in np.linspace(-math.pi, math.pi, 19):
            for t2 in np.linspace(-math.pi, math.pi, 19):
                M = dyn.terms(t1, t2, 0.0, 0.0)
                Mq = np.array([[M[0], M[1]], [M[1], M[2]]])
                assert np.array_equal(Mq, Mq.T)
                assert np.all(np.linalg.eigvalsh(Mq) > 0)


def test_paper_layout_matches_closed_form():
    """reference/paper-model.md section 4.1 (axes intersect, rho_y = 0, CG H2w below axis 2)."""
    spec = paper_spec()
    dyn = dynamics_of(spec)
    m, H1, H2w = 1.56, 0.742, 0.04
    Jxx, Jyy, Jzz = 0.26362, 0.26824, 0.005051
    M2, H2p, Pyy = 0.3, 0.03, 5e-4
    k = m * H1 ** 2 + Jyy - Jzz
    I_B = Pyy + M2 * H2p ** 2 + Jzz + m * H2w ** 2
    g = spec.gravity
    rng = np.random.default_rng(1)
    for t1, t2, w1, w2 in rng.uniform(-3, 3, size=(20, 4)):
        M11, M12, M22, b1, b2 = dyn.terms(t1, t2, w1, w2)
        s1, c1, s2, c2 = math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2)
        assert M11 == pytest.approx(Jxx + m * H1 ** 2, rel=1e-12)
        assert M12 == pytest.approx(m * H1 * H2w * s1, abs=1e-12)
        assert M22 == pytest.approx(I_B + k * c1 ** 2, rel=1e-12)
        h1 = 0.5 * k * math.sin(2 * t1) * w2 ** 2
        h2 = m * H1 * H2w * c1 * w1 ** 2 - k * math.sin(2 * t1) * w1 * w2
        G1 = m * g * H1 * s1 * s2
        G2 = -m * g * H1 * c1 * c2 + (m * H2w + M2 * H2p) * g * s2
        assert b1 == pytest.approx(h1 + G1, abs=1e-10)
        assert b2 == pytest.approx(h2 + G2, abs=1e-10)


def test_energy_conserved_free_swing_under_gravity():
    """Both joints free, no drive, no damping, no aero, from a non-equilibrium pose at rest."""
    dyn = FullDynamics.from_chain(general_chain())
    wide = Joint(stowed=-100.0, deployed=100.0)  # stops out of reach
    integ = ChainIntegrator(dyn, (wide, wide), (DriveLaw("constant"), DriveLaw("constant")),
                            Mode.SYNCHRONOUS)
    st = ChainState(y=(0.7, -0.4, 0.0, 0.0) + (0.0,) * 6,
                    status=[JointStatus.FREE, JointStatus.FREE])
    E0 = dyn.energy(*st.y[:4])
    dt, E, T_peak = 0.002, [], 0.0
    for n in range(500):
        integ.advance(st, n * dt, dt, (n * dt, dt, 0.0, 0.0, 0.0, 0.0))
        E.append(dyn.energy(*st.y[:4]))
        T_peak = max(T_peak, E[-1] - dyn.potential(st.y[0], st.y[1]))
    assert T_peak > 0.5  # it really swings (J)
    # The zero of V is arbitrary, so the drift is measured against the peak kinetic energy
    # (the energy exchanged), the strict form of the issue's |E - E0| / E0 < 1e-6.
    assert max(abs(e - E0) for e in E) / T_peak < 1e-6


def test_constant_torque_one_axis_locked_latch_time_exact():
    """NF-F step 1 in vacuum without gravity: theta1 = T t^2 / (2 I), latch at sqrt(2 I th / T)."""
    spec = vacuum_case("nonfixed-first", T1=6.0, T2=0.0, gravity=0.0,
                       time={"dt": 0.002, "t_max": 1.0, "t_end": 0.8})
    integ = integrator_of(spec)
    I_axis = chain_of(spec).mass_matrix(np.zeros(2))[0, 0]
    res = run(integ, VacuumBackend(), time_of(spec))
    a = res.arrays
    t_latch = math.sqrt(2 * I_axis * (math.pi / 2) / 6.0)
    latch = [e for e in res.events if e.kind == "latch" and e.axis == 0][0]
    assert latch.time == pytest.approx(t_latch, abs=1e-9)
    assert latch.omega == pytest.approx(6.0 * t_latch / I_axis, rel=1e-9)
    before = a["t"] < t_latch
    assert np.allclose(a["theta"][before, 0], 6.0 * a["t"][before] ** 2 / (2 * I_axis),
                       rtol=0, atol=1e-12)
    assert np.all(a["theta"][:, 1][a["t"] <= t_latch] == 0.0)   # held axis does not move


def test_hanging_wing_pendulum_period():
    """Fixed-first after the flip: the wing hangs from axis 1 (now horizontal along body x)."""
    spec = vacuum_case("fixed-first", 0.0, 0.0)
    chain = chain_of(spec)
    dyn = dynamics_of(spec, chain)
    # independent compound-pendulum data: inertia about axis 1 (parallel axes), CG distance
    a1_w = chain.R0.T @ chain.a1_p
    rho = chain.wing.cg
    r_perp = rho - (rho @ chain.a1_p) * chain.a1_p
    I_axis = a1_w @ chain.wing.inertia @ a1_w + chain.wing.mass * r_perp @ r_perp
    T_exact = 2 * math.pi * math.sqrt(I_axis / (chain.wing.mass * chain.g * np.linalg.norm(r_perp)))
    wide = Joint(stowed=-1.0, deployed=1.0)
    integ = ChainIntegrator(dyn, (wide, Joint(0.0, math.pi / 2)),
                            (DriveLaw("constant"), DriveLaw("constant")), Mode.FIXED_FIRST)
    st = ChainState(y=(0.02, math.pi / 2, 0.0, 0.0) + (0.0,) * 6,
                    status=[JointStatus.FREE, JointStatus.LATCHED])
    dt, ts, th = 0.002, [0.0], [0.02]
    for n in range(2000):
        integ.advance(st, n * dt, dt, (n * dt, dt, 0.0, 0.0, 0.0, 0.0))
        ts.append((n + 1) * dt)
        th.append(st.y[0])
    th, ts = np.array(th), np.array(ts)
    k = np.where((th[:-1] > 0) & (th[1:] <= 0))[0]
    crossings = ts[k] + (ts[k + 1] - ts[k]) * th[k] / (th[k] - th[k + 1])
    period = np.mean(np.diff(crossings))
    assert period == pytest.approx(T_exact, rel=0.005)


@pytest.mark.parametrize("mode,first,second", [("nonfixed-first", 0, 1), ("fixed-first", 1, 0)])
def test_stepwise_second_axis_starts_at_first_latch(mode, first, second):
    spec = vacuum_case(mode, 15.0, 15.0, time={"t_end": 1.5})
    res = run(integrator_of(spec), VacuumBackend(), time_of(spec))
    latch = [e for e in res.events if e.kind == "latch" and e.axis == first][0]
    release = [e for e in res.events if e.kind == "release" and e.axis == second][0]
    assert release.time == latch.time
    a = res.arrays
    held = a["t"] <= latch.time
    assert np.all(a["theta"][held, second] == 0.0)
    assert np.all(a["joint_status"][held, second] == JointStatus.HELD)
    assert res.deployed


def test_synchronous_both_start_at_zero():
    spec = vacuum_case("synchronous", 13.0, 8.0)
    res = run(integrator_of(spec), VacuumBackend(), time_of(spec))
    releases = sorted((e.axis, e.time) for e in res.events if e.kind == "release")
    assert releases == [(0, 0.0), (1, 0.0)]
    assert np.all(res.arrays["theta"][1:6] > 0)


def test_held_axis_reaction_torque_nonfixed_first():
    """reference/paper-model.md section 5: the axis-2 hold during NF-F step 1 carries
    M1 H1 [H2w (sin t1 t1'' + cos t1 t1'^2) - g cos t1] (no aero)."""
    spec = vacuum_case("nonfixed-first", 8.0, 0.0)
    res = run(integrator_of(spec), VacuumBackend(), time_of(spec))
    a = res.arrays
    m, H1, H2w, g = 1.56, 0.742, 0.04, spec.gravity
    step1 = a["joint_status"][:, 1] == JointStatus.HELD
    t1, w1, al1 = a["theta"][step1, 0], a["omega"][step1, 0], a["alpha"][step1, 0]
    expected = m * H1 * (H2w * (np.sin(t1) * al1 + np.cos(t1) * w1 ** 2) - g * np.cos(t1))
    assert step1.sum() > 100
    assert np.allclose(a["reaction_torque"][step1, 1], expected, rtol=1e-9, atol=1e-9)
    assert np.all(a["alpha"][step1, 1] == 0.0)


def test_energy_balance_of_a_latching_run():
    """Drive work = change of mechanical energy + latch losses, to the integrator accuracy."""
    spec = vacuum_case("synchronous", 13.0, 8.0)
    res = run(integrator_of(spec), VacuumBackend(), time_of(spec))
    a = res.arrays
    lost = sum(e.energy for e in res.events)
    work = a["work_drive"][-1].sum()
    assert lost > 1.0
    assert a["energy"][-1] - a["energy"][0] - work + lost == pytest.approx(0.0, abs=1e-6 * work)


def test_gravity_work_per_axis_sums_to_minus_delta_v():
    """Fixed-first in vacuum: the flip is driven by gravity (axis 2), then axis 1 lifts the wing."""
    spec = vacuum_case("fixed-first", 14.0, 0.0)
    res = run(integrator_of(spec), VacuumBackend(), time_of(spec))
    dyn = integrator_of(spec).dynamics
    a = res.arrays
    th0, th1 = a["theta"][0], a["theta"][-1]
    dV = dyn.potential(*th1) - dyn.potential(*th0)
    Wg = a["work_gravity"][-1]
    assert Wg[1] > 5.0 and Wg[0] < -1.0   # gravity helps the flip, resists the lift
    # trapezoidal in time over 0.002-s steps: O(dt^2) relative error
    assert Wg.sum() == pytest.approx(-dV, rel=1e-3)


def test_paper_dynamics_eq13_as_printed():
    """Eq. (13) and Eq. (7) of the paper typed independently of the implementation."""
    p = PaperDynamics(M1=1.56, H1=0.742, I1=0.26362, M2=0.3, H2=0.03, g=9.81, synchronous=False)
    rng = np.random.default_rng(5)
    for a1, a2, da1, da2, dda1, dda2, Tw1, Tw2 in rng.uniform(-2, 2, size=(25, 8)):
        I2 = 0.3 * 0.03 ** 2 * math.cos(a1) ** 2                                  # Eq. (7)
        T1 = (1.56 * 0.742 ** 2 + 0.26362) * dda1 + Tw1                          # Eq. (13)
        T2 = (0.3 * 0.03 ** 2 + I2) * dda2 + 0.3 * 9.81 * 0.03 * math.sin(a2) + Tw2
        M11, M12, M22, b1, b2 = p.terms(a1, a2, da1, da2)
        # our form: M qdd + b = T + Q with Q = -Tw
        assert M11 * dda1 + M12 * dda2 + b1 == pytest.approx(T1 - Tw1, abs=1e-12)
        assert M12 * dda1 + M22 * dda2 + b2 == pytest.approx(T2 - Tw2, abs=1e-12)


def test_paper_dynamics_eq10_as_printed():
    p = PaperDynamics(M1=1.56, H1=0.742, I1=0.26362, M2=0.3, H2=0.03, g=9.81, synchronous=True)
    M1, H1, I1, M2, H2, g = 1.56, 0.742, 0.26362, 0.3, 0.03, 9.81
    rng = np.random.default_rng(6)
    for a1, a2, da1, da2, dda1, dda2 in rng.uniform(-2, 2, size=(25, 6)):
        c1, s1, c2, s2 = math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2)
        I2 = M2 * H2 ** 2 * c1 ** 2
        T1 = (M1 * H1 ** 2 + I1) * dda1 + M1 * H1 ** 2 * c1 * s1 * da2 ** 2 + M1 * g * H1 * s1 * s2
        T2 = ((M2 * H2 ** 2 + I2 + M1 * H1 ** 2 * c1) * dda2
              - 2 * M1 * H1 ** 2 * c1 * s1 * da2 * da1
              + M2 * g * H2 * s2 - M1 * g * H1 * c1 * c2)
        M11, M12, M22, b1, b2 = p.terms(a1, a2, da1, da2)
        assert M11 * dda1 + b1 == pytest.approx(T1, abs=1e-12)
        assert M22 * dda2 + b2 == pytest.approx(T2, abs=1e-12)


def test_paper_parameters_from_spec():
    p = dynamics_of(paper_spec(dynamics="paper", mode="fixed-first"))
    assert (p.M1, p.M2, p.synchronous) == (1.56, 0.3, False)
    assert p.H1 == pytest.approx(math.hypot(0.742, 0.0))
    assert p.H2 == pytest.approx(0.03)
    assert p.I1 == pytest.approx(0.26362)


def test_rotation_is_rodrigues():
    ax = np.array([0.0, 0.0, 1.0])
    assert np.allclose(rotation(ax, 0.3), [[math.cos(0.3), -math.sin(0.3), 0],
                                           [math.sin(0.3), math.cos(0.3), 0], [0, 0, 1]])


def test_plastic_latch_conserves_other_axis_momentum():
    """Latching axis 2 while axis 1 moves: p1 = M11 w1 + M12 w2 is conserved and the energy lost
    is the plastic-impact value 1/2 w2^2 (M22 - M12^2 / M11)."""
    spec = vacuum_case("synchronous", 0.0, 0.0)
    integ = integrator_of(spec)
    dyn = integ.dynamics
    t1, w1, w2 = 1.1, 0.8, -2.5
    st = ChainState(y=(t1, math.pi / 2, w1, w2) + (0.0,) * 6,
                    status=[JointStatus.FREE, JointStatus.FREE])
    M11, M12, M22, _, _ = dyn.terms(t1, math.pi / 2, 0.0, 0.0)
    assert abs(M12) > 0.01  # a real coupling
    integ.impact(st, Contact(0.3, 1, "latch"), (0.3, 1.0, 0.0, 0.0, 0.0, 0.0))
    assert st.y[3] == 0.0
    assert M11 * st.y[2] == pytest.approx(M11 * w1 + M12 * w2, rel=1e-14)
    assert st.events[-1].energy == pytest.approx(0.5 * w2 ** 2 * (M22 - M12 ** 2 / M11), rel=1e-12)
    assert st.status == [JointStatus.FREE, JointStatus.LATCHED]


def test_fitted_models_are_reused_only_for_equal_chains():
    """``dynamics_of`` keeps each fitted model by its chain: the same chain gives the same
    object (equal to a fresh fit), any change of the chain (a mass, the added fluid inertia,
    gravity) or of the model (paper, synchronous or stepwise) a model of its own."""
    from dataclasses import replace

    from .conftest import paper_spec

    spec = paper_spec()
    chain = chain_of(spec)
    first = dynamics_of(spec, chain)
    assert dynamics_of(spec, chain_of(spec)) is first
    assert first == FullDynamics.from_chain(chain)
    heavier = chain_of(paper_spec(plate={"mass": 0.31}))
    wet = replace(chain, added_mass_w=np.eye(6) * 1e-3)
    for other in (heavier, wet, replace(chain, g=9.0)):
        got = dynamics_of(spec, other)
        assert got is not first and got == FullDynamics.from_chain(other) and got != first
    paper = [dynamics_of(paper_spec(dynamics="paper", mode=m), chain)
             for m in ("synchronous", "nonfixed-first")]
    assert paper[0] != paper[1] and all(isinstance(p, PaperDynamics) for p in paper)
    assert paper[1] == PaperDynamics.from_chain(chain, synchronous=False)
