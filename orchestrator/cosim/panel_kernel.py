"""The panel backend's hinge moments of many chain states, compiled: one call per batch.

Per state, in a compiled loop: the wing's attitude and flow
(``kinematics.wing_frame``: body axes -> the state s = (v_rel_w, omega_w) in W axes), the
attached strip loads (``form_kernel.attached_inputs``), the strip blend
(``strip_kernel.blend``) and the projection on the joint axes (``kinematics.joint_moments_of``):

    Q1 = M_P1 . a1,   Q2 = (M_P1 + (P1 - P2) x F) . a2      (body axes) [N*m]

The numpy path it replaces made ~25 array calls per batch (~0.7 ms per step for a batch of
a few lanes, and ~1.1 us per state in the kinematics and projection at 1024); here a batch is
one call. Every state is computed on its own, in a fixed order, so its moments do not depend
on the other states of its batch (``form_kernel``).
"""

from __future__ import annotations

import numpy as np

from ..compiled import jit, refresh_cache
from ..physics import kinematics
from ..physics.aero import form_kernel, separated, strip_kernel, yawed

_frame = jit(kinematics.wing_frame)
_project = jit(kinematics.joint_moments_of)
#: the blend's ``per_strip`` = False as a value, not a literal: numba would compile the blend
#: a second time (~6 s at the first run) for a literal argument
_NO_STRIPS = np.zeros(1, dtype=np.bool_)


@jit
def wing_states(q, qd, airspeed, kin, s, R_W, a1_b, r_p1):
    """Fill ``s`` (n, 6), ``R_W`` (n, 3, 3), ``a1_b``, ``r_p1`` (n, 3) for the states ``q``,
    ``qd`` (n, 2) [rad, rad/s] at ``airspeed`` (n,) [m/s]; ``kin`` (6, 3, 3): the chain's
    constants (:func:`chain_constants`)."""
    K1, K1sq, K2, K2sq, R0 = kin[0], kin[1], kin[2], kin[3], kin[4]
    a1_p, a2_b, d_p = kin[5, 0], kin[5, 1], kin[5, 2]
    for i in range(q.shape[0]):
        _frame(q[i, 0], q[i, 1], qd[i, 0], qd[i, 1], airspeed[i], K1, K1sq, K2, K2sq, R0,
               a1_p, a2_b, d_p, s[i], R_W[i], a1_b[i], r_p1[i])


@jit
def project(totals, R_W, a1_b, r_p1, a2_b, out):
    """out (n, 2) = (Q1, Q2) of the loads ``totals`` (n, 6): [F_w, M_w about P1] (W axes)."""
    for i in range(totals.shape[0]):
        out[i, 0], out[i, 1] = _project(totals[i, :3], totals[i, 3:], R_W[i], a1_b[i],
                                        r_p1[i], a2_b)


@jit
def hinge_moments(q, qd, airspeed, kin, rows, cols, umid_t, qt, qt_fwd, chord, sep_floor, rho,
                  mu, geo, prm, flags, w_nodes, w_values, seen_nodes, lam_nodes, slope_nodes,
                  stall_ar, stall_alpha, out):
    """out (n, 2): the hinge moments [N*m] of the states ``q``, ``qd`` (n, 2) at ``airspeed``
    (n,); the model's arrays as ``form_kernel.attached_inputs`` and ``strip_kernel.blend``
    take them, ``kin`` as :func:`wing_states`."""
    n, ns = q.shape[0], umid_t.shape[1] // 3
    s = np.empty((n, 6))
    R_W = np.empty((n, 3, 3))
    a1_b = np.empty((n, 3))
    r_p1 = np.empty((n, 3))
    wing_states(q, qd, airspeed, kin, s, R_W, a1_b, r_p1)
    u = np.empty((n, ns, 3))
    att = np.empty((n, 12 * ns))
    form_kernel.attached_inputs(s, rows, cols, umid_t, qt, qt_fwd, chord, sep_floor, u,
                                att)
    none2 = np.empty((0, ns))
    none3 = np.empty((0, ns, 3))
    totals = np.empty((n, 6))
    oz = np.empty(n)
    for i in range(n):
        oz[i] = s[i, 5]
    strip_kernel.blend(att.reshape((n, ns, 12)), u, oz, rho, mu, geo, prm, flags, w_nodes,
                       w_values, seen_nodes, lam_nodes, slope_nodes, stall_ar, stall_alpha,
                       _NO_STRIPS[0], none3, none3, none2, none2, none2, totals)
    project(totals, R_W, a1_b, r_p1, kin[5, 1], out)



@jit
def grouped_hinge_moments(q, qd, airspeed, wing, kin, rows, cols, umid_t, qt, qt_fwd, chord,
                          sep_floor, rho, mu, geo, prm, flags, w_nodes, w_values, seen_nodes,
                          lam_nodes, slope_nodes, stall_ar, stall_alpha, out):
    """:func:`hinge_moments` of states on several wings in one call: ``wing`` (n,) the index of
    each state's wing, every argument of :func:`hinge_moments` but ``rows``, ``cols`` stacked
    along a leading wing axis (``kin`` (G, 6, 3, 3), ``rho`` (G,), ...). Each wing's states
    run through :func:`hinge_moments` together, so every state's moments are those of that
    call (each state is computed on its own)."""
    n = q.shape[0]
    for g in range(kin.shape[0]):
        m = 0
        for i in range(n):
            if wing[i] == g:
                m += 1
        if m == 0:
            continue
        idx = np.empty(m, dtype=np.int64)
        m = 0
        for i in range(n):
            if wing[i] == g:
                idx[m] = i
                m += 1
        og = np.empty((m, 2))
        hinge_moments(q[idx], qd[idx], airspeed[idx], kin[g], rows, cols, umid_t[g], qt[g],
                      qt_fwd[g], chord[g], sep_floor[g], rho[g], mu[g], geo[g], prm[g],
                      flags[g], w_nodes[g], w_values[g], seen_nodes[g], lam_nodes[g],
                      slope_nodes[g], stall_ar[g], stall_alpha[g], og)
        for j in range(m):
            out[idx[j], 0] = og[j, 0]
            out[idx[j], 1] = og[j, 1]


def chain_constants(chain: kinematics.Chain) -> np.ndarray:
    """(6, 3, 3): K1, K1^2 (axis 1, plate axes), K2, K2^2 (axis 2, body axes), R0, and the
    rows a1_p, a2_b, d_p: what :func:`wing_states` reads of a :class:`Chain`."""
    rot1, rot2 = chain.joint_rotations
    kin = np.zeros((6, 3, 3))
    kin[0], kin[1], kin[2], kin[3], kin[4] = rot1.K, rot1.K2, rot2.K, rot2.K2, chain.R0
    kin[5] = np.vstack((chain.a1_p, chain.a2_b, chain.d_p))
    return kin


refresh_cache(__name__, [kinematics, form_kernel, strip_kernel, separated, yawed])
