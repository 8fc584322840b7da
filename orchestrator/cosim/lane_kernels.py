"""Compiled lane kernels: the scalar integrator's arithmetic, lane by lane, in one call.

The lanes of a batch (:class:`~orchestrator.cosim.lanes.LaneIntegrator`) are advanced here by
loops compiled with numba. Each lane runs the operations of
:class:`~orchestrator.cosim.integrator.ChainIntegrator` in the same order (``_rhs``, ``loads``,
``_rk4``, ``check_stops``, ``_first_crossing`` and ``_locate``), and the dynamics terms, the drive
and loss laws and the Hermite root are *the same Python functions* compiled
(:func:`~orchestrator.physics.dynamics.full_terms`, :func:`~orchestrator.cosim.joints.loss_torque`,
...), so a lane gives the scalar run's numbers: IEEE arithmetic without contraction into fused
multiply-adds (numba's default), cos/sin from the C library as ``math.cos`` (the tests compare
the lanes with the scalar runs bit for bit). Compiled on first use and cached
(:mod:`~orchestrator.compiled`, which also flushes the cache when any of those sources
changed).

The arrays (:mod:`~orchestrator.cosim.lane_layout`: Y, S, P, G, C over n lanes) carry the
lanes' states and parameters; the moments over a step are ``ld = (t0, dt_c, Q0_1, Q0_2, dQ_1,
dQ_2)`` per lane (``Q(t) = Q0 + dQ (t - t0) / dt_c``; dQ = 0 for explicit coupling). One
lane's step is :func:`_check_stops`, :func:`_rk4` and :func:`_finish_step` (the crossings in
it: contacts, impacts and the mode logic); a scalar run is a batch of one
(:func:`advance_lane`), a batch runs the first two for all lanes at once (:func:`advance`) and
the third for the lanes with a crossing (:func:`finish_contacts`).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import inline as _inline
from ..compiled import jit as _jit
from ..compiled import refresh_cache
from ..physics import dynamics
from ..physics.dynamics import full_potential, full_terms, kinetic_energy, paper_terms
from . import chain_laws, joints, lane_layout
from .chain_laws import (
    CONTACT_LATCH,
    CONTACT_STOP_HIGH,
    CONTACT_STOP_LOW,
    DIVERGED,
    EVENT_TOL,
    NEWTON_ITERATIONS,
    STEP_AT_CONTACT,
    STEP_CHATTERS,
    STEP_DONE,
    STEP_LOG_FULL,
    STEP_REST,
    TRAVEL_CROSSING,
)
from .joints import JointStatus, loss_torque, motor_torque
from .lane_layout import (
    DAMPING,
    DEPLOYED,
    EV_AXIS,
    EV_KIND,
    EV_LANE,
    EV_M11,
    EV_M12,
    EV_M22,
    EV_OMEGA,
    EV_RELEASE,
    EV_THETA1,
    EV_THETA2,
    EV_TIME,
    EV_W1_AFTER,
    EV_W1_BEFORE,
    EV_W2_AFTER,
    EV_W2_BEFORE,
    FREE_SPEED,
    FRICTION,
    FRICTION_SPEED,
    FULL,
    LATCH,
    MOTOR,
    PAPER_SYNCHRONOUS,
    RELEASES,
    STALL_TORQUE,
    STOWED,
    TORQUE,
    TRAVEL,
    UNTIL_ARRIVES,
    UNTIL_AXIS,
)

_HELD = int(JointStatus.HELD)
_FREE = int(JointStatus.FREE)
_LATCHED = int(JointStatus.LATCHED)
_STOP_LOW = int(JointStatus.STOP_LOW)
_STOP_HIGH = int(JointStatus.STOP_HIGH)

_full = _inline(full_terms)
_paper = _inline(paper_terms)
_potential = _inline(full_potential)
_kinetic = _inline(kinetic_energy)
_motor = _inline(motor_torque)
_loss = _inline(loss_torque)
_hermite_root = _jit(chain_laws.hermite_root)
_accelerations = _inline(chain_laws.joint_accelerations)
_impulse_update = _inline(chain_laws.impulse_update)


@_inline
def _full_v(C, r):
    """FullDynamics.v of row r of C."""
    return ((C[r, 9], C[r, 10], C[r, 11]), (C[r, 12], C[r, 13], C[r, 14]),
            (C[r, 15], C[r, 16], C[r, 17]))


@_inline
def _terms(model, C, k, th1, th2, w1, w2):
    return _terms_cs(model, C, k, math.cos(th1), math.sin(th1), math.cos(th2), math.sin(th2),
                     w1, w2)


@_inline
def _terms_cs(model, C, k, c1, s1, c2, s2, w1, w2):
    """The dynamics terms of lane k from c_i = cos(theta_i), s_i = sin(theta_i)."""
    r = k if C.shape[0] > 1 else 0
    if model == FULL:
        return _full(C[r, 0], (C[r, 1], C[r, 2], C[r, 3]),
                     (C[r, 4], C[r, 5], C[r, 6], C[r, 7], C[r, 8]), _full_v(C, r),
                     c1, s1, c2, s2, w1, w2)
    return _paper(C[r, 0], C[r, 1], C[r, 2], C[r, 3], C[r, 4], C[r, 5],
                  model == PAPER_SYNCHRONOUS, c1, s1, c2, s2, w1, w2)


@_inline
def _energy_and_gravity(model, C, k, c1, s1, c2, s2, w1, w2):
    """``energy_and_gravity`` of the lane's dynamics at c_i = cos(theta_i), s_i = sin(theta_i):
    (T + V [J], G1, G2 [N*m])."""
    M11, M12, M22, G1, G2 = _terms_cs(model, C, k, c1, s1, c2, s2, 0.0, 0.0)
    energy = _kinetic(M11, M12, M22, w1, w2)
    if model == FULL:   # the paper's printed equations have no potential
        energy = energy + _potential(_full_v(C, k if C.shape[0] > 1 else 0), c1, s1, c2, s2)
    return energy, G1, G2


@_inline
def _axis_laws(P, i, k):
    """The drive and loss parameters of axis i of lane k, read once for all stages:
    (motor, torque, stall_torque, free_speed, damping, friction, friction_speed)."""
    return (P[MOTOR, i, k], P[TORQUE, i, k], P[STALL_TORQUE, i, k], P[FREE_SPEED, i, k],
            P[DAMPING, i, k], P[FRICTION, i, k], P[FRICTION_SPEED, i, k])


@_inline
def _drive(law, w):
    """``DriveLaw.__call__`` of an axis (``law``: :func:`_axis_laws`)."""
    if law[0] != 0.0:
        return _motor(law[2], law[3], w)
    return law[1]


@_inline
def _joint_loss(law, w):
    """``Joint.loss_torque`` of an axis (``law``: :func:`_axis_laws`)."""
    if law[4] != 0.0 or law[5] != 0.0:
        return _loss(w, law[4], law[5], law[6])
    return 0.0


@_jit
def _rhs(model, C, law1, law2, k, th1, th2, w1, w2, s1, s2, q1, q2):
    """``ChainIntegrator._rhs`` of lane k at (theta, omega) with the moments held: the
    derivative of the state tuple (10 floats)."""
    M11, M12, M22, b1, b2 = _terms(model, C, k, th1, th2, w1, w2)
    td1 = td2 = tj1 = tj2 = 0.0
    if s1 == _FREE:
        td1 = _drive(law1, w1)
        tj1 = _joint_loss(law1, w1)
    if s2 == _FREE:
        td2 = _drive(law2, w2)
        tj2 = _joint_loss(law2, w2)
    a1, a2, _, _ = _accelerations(M11, M12, M22, td1 + tj1 + q1 - b1, td2 + tj2 + q2 - b2,
                                  s1 == _FREE, s2 == _FREE)
    return (w1, w2, a1, a2, td1 * w1, td2 * w2, q1 * w1, q2 * w2, tj1 * w1, tj2 * w2)


@_inline
def _moments(ld, t):
    """The hinge moments [N*m] at t [s] of the load ``ld = (t0, dt_c, Q0_1, Q0_2, dQ_1,
    dQ_2)``: held (dQ = 0) or the linear waveform Q0 + dQ (t - t0) / dt_c."""
    t0, dtc, q1, q2, dq1, dq2 = ld
    if dq1 != 0.0 or dq2 != 0.0:
        x = (t - t0) / dtc
        q1 += dq1 * x
        q2 += dq2 * x
    return q1, q2


@_inline
def _held(Q, k):
    """The load of lane k with its moments Q[:, k] (2, n) [N*m] held over the step."""
    return (0.0, 1.0, Q[0, k], Q[1, k], 0.0, 0.0)


@_inline
def _load_of(L):
    """The load tuple of a load array L (6,) = (t0, dt_c, Q0_1, Q0_2, dQ_1, dQ_2)."""
    return (L[0], L[1], L[2], L[3], L[4], L[5])


@_jit
def _rk4(model, C, P, k, y, t, h, s1, s2, ld, out):
    """One RK4 step of lane k from y (10,) at t [s] over h [s] into out (10,), the moments of
    the load ``ld`` at each stage's time (the stage states' work entries are never read by the
    derivative, so only the angles and rates of each stage state are formed)."""
    law1, law2 = _axis_laws(P, 0, k), _axis_laws(P, 1, k)
    q1, q2 = _moments(ld, t)
    k1 = _rhs(model, C, law1, law2, k, y[0], y[1], y[2], y[3], s1, s2, q1, q2)
    hh = 0.5 * h
    q1, q2 = _moments(ld, t + hh)
    k2 = _rhs(model, C, law1, law2, k, y[0] + hh * k1[0], y[1] + hh * k1[1], y[2] + hh * k1[2],
              y[3] + hh * k1[3], s1, s2, q1, q2)
    k3 = _rhs(model, C, law1, law2, k, y[0] + hh * k2[0], y[1] + hh * k2[1], y[2] + hh * k2[2],
              y[3] + hh * k2[3], s1, s2, q1, q2)
    q1, q2 = _moments(ld, t + h)
    k4 = _rhs(model, C, law1, law2, k, y[0] + h * k3[0], y[1] + h * k3[1], y[2] + h * k3[2],
              y[3] + h * k3[3], s1, s2, q1, q2)
    h6 = h / 6.0
    for r in range(10):
        out[r] = y[r] + h6 * (k1[r] + 2.0 * (k2[r] + k3[r]) + k4[r])


@_jit
def _driven(s):
    """The drive acts: free, or on a unilateral stop (it pushes on the stop)."""
    return s != _HELD and s != _LATCHED


@_jit
def _loads(model, C, P, k, y, s1, s2, q1, q2):
    """Accelerations, drive, joint-loss and reaction torques of lane k at state y with the
    moments q: (a1, a2, td1, td2, tj1, tj2, R1, R2); R is the torque the lock of a locked
    axis supplies so that its equation of motion holds with zero acceleration (0 if free)."""
    return _loads_cs(model, C, P, k, y, math.cos(y[0]), math.sin(y[0]), math.cos(y[1]),
                     math.sin(y[1]), s1, s2, q1, q2)


@_jit
def _loads_cs(model, C, P, k, y, cos1, sin1, cos2, sin2, s1, s2, q1, q2):
    """:func:`_loads` from cos_i = cos(theta_i), sin_i = sin(theta_i)."""
    w1, w2 = y[2], y[3]
    M11, M12, M22, b1, b2 = _terms_cs(model, C, k, cos1, sin1, cos2, sin2, w1, w2)
    law1, law2 = _axis_laws(P, 0, k), _axis_laws(P, 1, k)
    td1 = _drive(law1, w1) if _driven(s1) else 0.0
    td2 = _drive(law2, w2) if _driven(s2) else 0.0
    tj1 = _joint_loss(law1, w1) if s1 == _FREE else 0.0
    tj2 = _joint_loss(law2, w2) if s2 == _FREE else 0.0
    a1, a2, R1, R2 = _accelerations(M11, M12, M22, td1 + tj1 + q1 - b1, td2 + tj2 + q2 - b2,
                                    s1 == _FREE, s2 == _FREE)
    return a1, a2, td1, td2, tj1, tj2, R1, R2


@_jit
def _check_stops(model, C, P, k, y, st, ld, t):
    """Free the axes of lane k resting on a unilateral stop whose reaction would have to pull,
    at state y (10,) and time t [s] under the load ``ld``, in place on its statuses st (2,)
    (axis 1 first)."""
    t0, dtc, q1, q2, dq1, dq2 = ld
    for i in range(2):
        s = st[i]
        if s != _STOP_LOW and s != _STOP_HIGH:
            continue
        x = (t - t0) / dtc
        R = _loads(model, C, P, k, y, st[0], st[1], q1 + dq1 * x, q2 + dq2 * x)[6 + i]
        if (s == _STOP_LOW and R < 0.0) or (s == _STOP_HIGH and R > 0.0):
            st[i] = _FREE


@_jit
def check_stops(model, C, P, Y, S, Q):
    """:func:`_check_stops` on every lane, the moments Q (2, n) held."""
    y = np.empty(10)
    st = np.empty(2, dtype=S.dtype)
    for k in range(Y.shape[1]):
        _get(Y, k, y)
        st[0], st[1] = S[0, k], S[1, k]
        _check_stops(model, C, P, k, y, st, _held(Q, k), 0.0)
        S[0, k], S[1, k] = st[0], st[1]


@_jit
def apply_impulses(model, C, Y, S, cols, J):
    """The generalized impulses ``J`` (2, m) [N*m*s] of the aero hinge moments applied to the
    rates of the columns ``cols`` (m,), in place on Y (their rates and aero works): the
    constrained chain's response (:func:`~orchestrator.cosim.chain_laws.joint_accelerations`
    with J in place of the forces; a locked axis's lock absorbs it), each axis's aero work
    grown by its impulse times its mean rate across the change. The angles do not move."""
    for m in range(cols.shape[0]):
        k = cols[m]
        j1, j2 = J[0, m], J[1, m]
        if j1 == 0.0 and j2 == 0.0:
            continue
        th1, th2 = Y[0, k], Y[1, k]
        M11, M12, M22, b1, b2 = _terms_cs(model, C, k, math.cos(th1), math.sin(th1),
                                          math.cos(th2), math.sin(th2), 0.0, 0.0)
        dw1, dw2, R1, R2 = _accelerations(M11, M12, M22, j1, j2, S[0, k] == _FREE,
                                          S[1, k] == _FREE)
        Y[2, k], Y[3, k], dW1, dW2 = _impulse_update(j1, j2, Y[2, k], Y[3, k], dw1, dw2)
        Y[6, k] += dW1
        Y[7, k] += dW2


@_jit
def loads(model, C, P, Y, S, Q, out):
    """:func:`_loads` of every lane into out (8, n)."""
    y = np.empty(10)
    for k in range(Y.shape[1]):
        _get(Y, k, y)
        r = _loads(model, C, P, k, y, S[0, k], S[1, k], Q[0, k], Q[1, k])
        for j in range(8):
            out[j, k] = r[j]


@_jit
def _get(Y, k, y):
    for r in range(10):
        y[r] = Y[r, k]


@_jit
def _put(y, Y, k):
    for r in range(10):
        Y[r, k] = y[r]


@_jit
def advance(model, C, P, Y, S, Q, h, Y1, contact):
    """The start of one step h [s] of every lane, the moments Q (2, n) held: the stops
    released (S in place), the RK4 into Y1, and ``contact[k]`` set where a free axis ended the
    step on or beyond its deployed angle, below its stowed one, or across its travel angle
    (:func:`finish_contacts` finishes those lanes' steps)."""
    y, y1 = np.empty(10), np.empty(10)
    st = np.empty(2, dtype=S.dtype)
    for k in range(Y.shape[1]):
        _get(Y, k, y)
        ld = _held(Q, k)
        st[0], st[1] = S[0, k], S[1, k]
        _check_stops(model, C, P, k, y, st, ld, 0.0)
        s1, s2 = st[0], st[1]
        S[0, k], S[1, k] = s1, s2
        _rk4(model, C, P, k, y, 0.0, h, s1, s2, ld, y1)
        _put(y1, Y1, k)
        hit = False
        for i in range(2):
            if S[i, k] != _FREE:
                continue
            x = y1[i]
            if x >= P[DEPLOYED, i, k] or x < P[STOWED, i, k]:
                hit = True
            travel = P[TRAVEL, i, k]
            if y[i] < travel and x >= travel:
                hit = True
        contact[k] = hit


@_jit
def _pymax(a, b):
    return b if b > a else a     # Python's max(a, b), NaN included


@_jit
def _pymin(a, b):
    return b if b < a else a     # Python's min(a, b)


@_jit
def _held_pattern(st):
    """The held pattern p = held(axis 1) + 2 held(axis 2) of the statuses st (2,): the column
    of the stage table G that holds the current stage."""
    return (1 if st[0] == _HELD else 0) + (2 if st[1] == _HELD else 0)


@_jit
def _travel_axis(G, k, st):
    """The axis whose travel angle ends lane k's current stage (-1: none, the stage ends on
    an arrival or is the last)."""
    held = _held_pattern(st)
    if G[UNTIL_ARRIVES, held, k] != 0:
        return -1
    return G[UNTIL_AXIS, held, k]


@_jit
def _first_crossing(P, k, y, y1, s1, s2, h, travel):
    """The earliest crossing of lane k between y and y1 over h [s], ``travel`` its current
    stage's travel axis (-1: none): (s, axis (-1: none), target angle, crossing kind: a
    contact code or :data:`~orchestrator.cosim.chain_laws.TRAVEL_CROSSING`), s in [0, 1] the
    cubic Hermite estimate of the crossing as a fraction of the step."""
    best_s, best_i, target, code = 0.0, -1, 0.0, 0
    for i in range(2):
        if (s1 if i == 0 else s2) != _FREE:
            continue
        if i == travel and y[i] < P[TRAVEL, i, k] and P[TRAVEL, i, k] <= y1[i]:
            cand, c = P[TRAVEL, i, k], TRAVEL_CROSSING
        elif y1[i] >= P[DEPLOYED, i, k]:
            cand, c = P[DEPLOYED, i, k], (CONTACT_LATCH if P[LATCH, i, k] != 0.0
                                          else CONTACT_STOP_HIGH)
        elif y1[i] < P[STOWED, i, k]:
            cand, c = P[STOWED, i, k], CONTACT_STOP_LOW
        else:
            continue
        s = _hermite_root(y[i] - cand, y[2 + i] * h, y1[i] - cand, y1[2 + i] * h)
        if best_i < 0 or s < best_s:
            best_s, best_i, target, code = s, i, cand, c
    return best_s, best_i, target, code


@_jit
def _locate(model, C, P, k, y, t, h, s1, s2, ld, axis, target, s, ye):
    """The event offset tau in [0, h] [s] by Newton on theta_axis(rk4(y, t, tau)) = target
    from the Hermite guess s * h; ye := rk4(y, t, tau) with the axis put exactly on target."""
    tau = _pymin(_pymax(s, 0.0), 1.0) * h
    for _ in range(NEWTON_ITERATIONS):
        _rk4(model, C, P, k, y, t, tau, s1, s2, ld, ye)
        err = ye[axis] - target
        rate = ye[2 + axis]
        if abs(err) < EVENT_TOL or rate == 0.0:
            break
        tau = _pymin(_pymax(tau - err / rate, 0.0), h)
    _rk4(model, C, P, k, y, t, tau, s1, s2, ld, ye)
    ye[axis] = target
    return tau


@_jit
def _log(ev, n, lane, t, axis, kind, omega, M, before, y):
    """Event row n of ev: the contact (or release) of ``axis`` at t [s]; M the mass matrix
    entries and ``before`` the rates before an impact (the energy is computed in Python by the
    event log); y the state after it."""
    ev[n, EV_LANE], ev[n, EV_TIME], ev[n, EV_AXIS], ev[n, EV_KIND] = lane, t, axis, kind
    ev[n, EV_OMEGA] = omega
    ev[n, EV_M11], ev[n, EV_M12], ev[n, EV_M22] = M[0], M[1], M[2]
    ev[n, EV_W1_BEFORE], ev[n, EV_W2_BEFORE] = before[0], before[1]
    ev[n, EV_W1_AFTER], ev[n, EV_W2_AFTER] = y[2], y[3]
    ev[n, EV_THETA1], ev[n, EV_THETA2] = y[0], y[1]
    return n + 1


@_jit
def _impact(model, C, G, k, y, st, arr, t, axis, kind, ev, n):
    """The plastic impact of ``axis`` of lane k at t [s] (its rate to zero, the generalized
    momentum of a free other axis conserved), its status, arrival and the stage's releases,
    on y (10,), st (2,) statuses and arr (2,) arrivals; events logged from row n of ev (3 rows
    at most); returns the next free row."""
    other = 1 - axis
    w = y[2 + axis]
    M11, M12, M22, _, _ = _terms(model, C, k, y[0], y[1], 0.0, 0.0)
    before = (y[2], y[3])
    y[2 + axis] = 0.0
    if st[other] == _FREE:   # the free axis keeps its generalized momentum
        y[2 + other] += M12 * w / (M22 if other == 1 else M11)
    n = _log(ev, n, k, t, axis, float(kind), w, (M11, M12, M22), before, y)
    if kind == CONTACT_STOP_LOW:
        st[axis] = _STOP_LOW
        return n
    st[axis] = _LATCHED if kind == CONTACT_LATCH else _STOP_HIGH
    if arr[axis] != arr[axis]:
        arr[axis] = t
    return _end_stage(G, k, y, st, t, axis, kind != CONTACT_STOP_LOW, ev, n)   # True


@_jit
def _end_stage(G, k, y, st, t, axis, arrived, ev, n):
    """``axis`` of lane k arrived (``arrived``) or crossed its travel angle at t [s]: if that
    ends the current stage, the next stage's axes are released (statuses st, release rows
    logged from row n of ev, 2 at most). Returns the next free row."""
    held = _held_pattern(st)
    if G[UNTIL_AXIS, held, k] == axis and (G[UNTIL_ARRIVES, held, k] != 0) == arrived:
        for i in range(2):
            if G[RELEASES, held, k] & (1 << i):
                st[i] = _STOP_LOW
                n = _log(ev, n, k, t, i, float(EV_RELEASE), 0.0, (0.0, 0.0, 0.0), (0.0, 0.0),
                         y)
    return n


@_jit
def _finish_step(model, C, P, G, k, y, y1, ye, st, arr, t, t_end, ld, until_contact,
                 max_contacts, ev, n, info):
    """The rest of lane k's step from t to t_end [s]: y (10,) the state at t, st (2,) its
    statuses after the stop check, y1 (10,) the RK4 step from it without events, arr (2,) the
    arrival times [s]; ye (10,) scratch. At each crossing inside (the earliest first): its
    time by Newton, the state there with the axis exactly on its stop or angle; a contact's
    plastic impact and the mode logic, or a stage's end at its travel angle; the stops
    released; the rest of the step again. y, st and arr end at the step's end.

    Events go to the rows of ev from row n. Returns (outcome, next free row):
    ``STEP_DONE``; ``STEP_AT_CONTACT`` (``until_contact``: stopped at the first contact, y
    the pre-impact state there); ``STEP_CHATTERS`` (more than ``max_contacts`` contacts in
    the step, y at the last one located); ``STEP_LOG_FULL`` (ev has no room for the next
    event; y, st and arr are then part-way: start again from copies with a larger ev).
    ``info`` (3,) := (time [s], axis, kind) of the last contact located."""
    tl = t
    contacts = 0
    while True:
        span = t_end - tl
        s, axis, target, kind = _first_crossing(P, k, y, y1, st[0], st[1], span,
                                                _travel_axis(G, k, st))
        if axis < 0:
            for r in range(10):
                y[r] = y1[r]
            return STEP_DONE, n
        tau = _locate(model, C, P, k, y, tl, span, st[0], st[1], ld, axis, target, s, ye)
        for r in range(10):
            y[r] = ye[r]
        tl = tl + tau
        if kind == TRAVEL_CROSSING:   # a stage ends without impact: not a contact
            if n + 2 > ev.shape[0]:
                return STEP_LOG_FULL, n
            n = _end_stage(G, k, y, st, tl, axis, kind != TRAVEL_CROSSING, ev, n)  # False
        else:
            info[0], info[1], info[2] = tl, axis, kind
            if until_contact:
                return STEP_AT_CONTACT, n
            contacts += 1
            if contacts > max_contacts:
                return STEP_CHATTERS, n
            if n + 3 > ev.shape[0]:
                return STEP_LOG_FULL, n
            n = _impact(model, C, G, k, y, st, arr, tl, axis, kind, ev, n)
        _check_stops(model, C, P, k, y, st, ld, tl)
        if not (t_end - tl > STEP_REST):
            return STEP_DONE, n
        _rk4(model, C, P, k, y, tl, t_end - tl, st[0], st[1], ld, y1)


@_jit
def finish_contacts(model, C, P, G, Y, Y1, S, Q, arrival, t, h, lanes, max_contacts, ev,
                    outcome, info):
    """Finish the step [t, t + h] [s] of the lanes ``lanes`` (m,) that contain crossings
    (:func:`_finish_step`, the moments Q (2, n) held) from Y[:, k] with the statuses S[:, k]
    its step was taken with and Y1[:, k] the RK4 step without events: Y1[:, k], S[:, k] and
    arrival[:, k] := the lane's end of step (only arrival for a lane that chatters).
    ``outcome`` (m,) and ``info`` (m, 3) get each lane's outcome and last contact. Events go
    to the rows of ev in order. Returns (lanes done, event rows): fewer than m lanes when ev
    ran out of room (the next lane untouched, its outcome ``STEP_LOG_FULL``)."""
    y, y1, ye = np.empty(10), np.empty(10), np.empty(10)
    st = np.empty(2, dtype=S.dtype)
    arr = np.empty(2)
    t_end = t + h
    n = lanes.shape[0] * 0   # (0, and never below, as runtime values: see advance_lane)
    never = n > 0
    for m in range(lanes.shape[0]):
        k = lanes[m]
        _get(Y, k, y)
        _get(Y1, k, y1)
        st[0], st[1] = S[0, k], S[1, k]
        arr[0], arr[1] = arrival[0, k], arrival[1, k]
        start = n
        code, n = _finish_step(model, C, P, G, k, y, y1, ye, st, arr, t, t_end,
                               _held(Q, k), never, max_contacts,
                               ev, n, info[m])
        outcome[m] = code
        if code == STEP_LOG_FULL:
            return m, start
        if code == STEP_DONE:
            _put(y, Y1, k)
            S[0, k], S[1, k] = st[0], st[1]
        arrival[0, k], arrival[1, k] = arr[0], arr[1]
    return lanes.shape[0], n


# -- one chain (ChainIntegrator): a batch of one lane -------------------------------------------
# The lane index k and the first log row n are arguments (0 from the caller), not constants
# here: numba compiles a function once per argument types, and a constant 0 is typed as the
# literal 0, which would compile the whole step a second time for the scalar run.
@_jit
def advance_lane(model, C, P, G, k, y, st, arr, t, h, L, until_contact, max_contacts, ev, n,
                 info):
    """One step of lane k (of one-lane arrays) from t by h [s] under the load L (6,) =
    (t0, dt_c, Q0_1, Q0_2, dQ_1, dQ_2), in place on y (10,), st (2,) and arr (2,): the stops
    released, the RK4 step and :func:`_finish_step` (its outcome and next free event row of
    ev, from row n, are returned)."""
    ld = _load_of(L)
    _check_stops(model, C, P, k, y, st, ld, t)
    t_end = t + h
    if not (t_end - t > STEP_REST):
        return STEP_DONE, n
    y1, ye = np.empty(10), np.empty(10)
    _rk4(model, C, P, k, y, t, t_end - t, st[0], st[1], ld, y1)
    return _finish_step(model, C, P, G, k, y, y1, ye, st, arr, t, t_end, ld, until_contact,
                        max_contacts, ev, n, info)


@_jit
def impact_lane(model, C, P, G, k, y, st, arr, t, axis, kind, L, ev, n):
    """The contact (``axis``, ``kind``) at t [s] applied to lane k's pre-impact state
    (:func:`_impact`), then the stops released under the load L (6,); returns the next free
    row of ev (3 rows at most logged from row n)."""
    n = _impact(model, C, G, k, y, st, arr, t, axis, kind, ev, n)
    _check_stops(model, C, P, k, y, st, _load_of(L), t)
    return n


@_jit
def check_stops_lane(model, C, P, k, y, st, L, t):
    """:func:`_check_stops` of lane k at t [s] under the load L (6,)."""
    _check_stops(model, C, P, k, y, st, _load_of(L), t)


@_jit
def loads_lane(model, C, P, k, y, s1, s2, q1, q2):
    """:func:`_loads` of lane k (statuses s1, s2 as int8)."""
    return _loads(model, C, P, k, y, np.int8(s1), np.int8(s2), q1, q2)


# -- the coupling loop's bookkeeping (orchestrator.cosim.batch) --------------------------------
#: :func:`settle` codes: the lane goes on, or leaves the batch and why
LANE_GOES_ON, LANE_BAD_MOMENT, LANE_DIVERGED, LANE_DEPLOYED, LANE_ENDED = range(5)


@_jit
def settle(Y, Q, arrival, ids, n_steps, n_step, check_divergence, max_moment, furthest, rows,
           code):
    """End of coupling step ``n_step`` for every column c (batch lane ``ids[c]``).

    A lane whose hinge moments are not both within ``max_moment`` [N*m] (``loop.plausible``;
    nan included) gets ``LANE_BAD_MOMENT`` and no row; the others get their row counted
    (``rows[lane] += 1``) and their furthest angles updated (``furthest`` (2, lanes) [rad]),
    then ``LANE_DIVERGED`` (an angle or rate not below ``DIVERGED``, ``loop.diverged``; if
    ``check_divergence``), ``LANE_DEPLOYED`` (both axes have an arrival time), ``LANE_ENDED``
    (the lane's last step, ``n_steps[lane] <= n_step``) or ``LANE_GOES_ON``.
    ``check_divergence`` is False only for the row of step 0, before any step: there, as in
    ``loop.run``, a lane that starts deployed (an initial state with both arrivals) still takes
    its first step, unless it has none.
    """
    for c in range(Y.shape[1]):
        lane = ids[c]
        if not (abs(Q[0, c]) <= max_moment and abs(Q[1, c]) <= max_moment):
            code[c] = LANE_BAD_MOMENT
            continue
        rows[lane] += 1
        for i in range(2):   # numpy.fmax: a nan angle does not replace the furthest one
            x = Y[i, c]
            if x > furthest[i, lane] or furthest[i, lane] != furthest[i, lane]:
                furthest[i, lane] = x
        deployed = arrival[0, c] == arrival[0, c] and arrival[1, c] == arrival[1, c]
        if check_divergence and not (abs(Y[0, c]) < DIVERGED and abs(Y[1, c]) < DIVERGED
                                     and abs(Y[2, c]) < DIVERGED and abs(Y[3, c]) < DIVERGED):
            code[c] = LANE_DIVERGED
        elif deployed and (check_divergence or n_steps[lane] <= n_step):
            code[c] = LANE_DEPLOYED
        elif n_steps[lane] <= n_step:
            code[c] = LANE_ENDED
        else:
            code[c] = LANE_GOES_ON


@_jit
def record(Y, S, Q, t, raw, times, where, ids, rows):
    """The raw row of time ``t`` [s] of every column c (batch lane ``ids[c]``): the state y
    (10 floats), the joint states and the hinge moments into ``raw[where[lane], rows[lane]]``
    (:data:`~orchestrator.cosim.lane_history.RAW`), and ``times[rows[lane]] = t``. What follows
    from them (the loads, the energy, work_gravity) is computed once the lane is over, by
    :func:`channels`: a row is then 14 stores, cheap while the lanes step together, and the
    arithmetic runs lane by lane over contiguous rows."""
    for c in range(Y.shape[1]):
        lane = ids[c]
        w, n = where[lane], rows[lane]
        times[n] = t
        for r in range(10):
            raw[w, n, r] = Y[r, c]
        raw[w, n, 10], raw[w, n, 11] = S[0, c], S[1, c]
        raw[w, n, 12], raw[w, n, 13] = Q[0, c], Q[1, c]


@_jit
def channels(model, C, P, k, raw, times, pairs, energy, status):
    """The recorded channels of batch lane k from its raw rows ``raw`` (n, 14) at ``times``
    (n,) [s]: the values of ``loop.history_row`` at each row (the state, the hinge moments,
    the joint states, ``ChainIntegrator.loads`` and the dynamics' ``energy_and_gravity``) into
    ``pairs`` (len(PAIRS), n, 2) (:data:`~orchestrator.cosim.lane_history.PAIRS` order),
    ``energy`` (n,) and ``status`` (n, 2), and work_gravity integrated as ``history_arrays``
    does it (trapezoids of -G_i omega_i, summed in row order: the same numbers)."""
    y = np.empty(10)
    p1 = p2 = 0.0
    for n in range(raw.shape[0]):
        for r in range(10):
            y[r] = raw[n, r]
        s1, s2 = np.int8(raw[n, 10]), np.int8(raw[n, 11])
        q1, q2 = raw[n, 12], raw[n, 13]
        for j in range(5):   # theta, omega and the works: the pairs of y
            pairs[j, n, 0], pairs[j, n, 1] = y[2 * j], y[2 * j + 1]
        pairs[5, n, 0], pairs[5, n, 1] = q1, q2
        cos1, sin1, cos2, sin2 = math.cos(y[0]), math.sin(y[0]), math.cos(y[1]), math.sin(y[1])
        L = _loads_cs(model, C, P, k, y, cos1, sin1, cos2, sin2, s1, s2, q1, q2)
        for j in range(4):
            pairs[6 + j, n, 0], pairs[6 + j, n, 1] = L[2 * j], L[2 * j + 1]
        E, G1, G2 = _energy_and_gravity(model, C, k, cos1, sin1, cos2, sin2, y[2], y[3])
        energy[n] = E
        status[n, 0], status[n, 1] = s1, s2
        last1, last2 = p1, p2
        p1, p2 = -G1 * y[2], -G2 * y[3]
        if n == 0:
            pairs[10, n, 0], pairs[10, n, 1] = 0.0, 0.0
            continue
        dt = times[n] - times[n - 1]
        d1, d2 = 0.5 * (p1 + last1) * dt, 0.5 * (p2 + last2) * dt
        if n > 1:   # numpy's cumsum starts from the first term, not from 0 + it
            d1, d2 = pairs[10, n - 1, 0] + d1, pairs[10, n - 1, 1] + d2
        pairs[10, n, 0], pairs[10, n, 1] = d1, d2


refresh_cache(__name__, (dynamics, joints, chain_laws, lane_layout))
