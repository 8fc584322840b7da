"""Hinge moments of the panel backend for many chain states at once.

``PanelBackend.hinge_moments`` handles one state per call (~0.1 ms). Sampling a surrogate needs
10^5-10^6 states, so this module takes a batch through the backend's kinematics (the chain's
``wing_motion``: chain state -> air velocity relative to P1 and wing rate, W axes), calls
``PanelModel.evaluate_batch`` once per chunk and projects the loads on the joint axes
(``kinematics.joint_moments``, the backend's projection). Same model, same numbers: the tests
compare it with ``PanelBackend.hinge_moments`` state by state.

    Q1 = M_P1 . a1,   Q2 = (M_P1 + (P1 - P2) x F) . a2      (body axes)

Like ``PanelBackend`` (which passes no accelerations to the model) the moments are
quasi-steady: they depend on (theta1, theta2, omega1, omega2) and the flow (V, rho, mu) only.
"""

from __future__ import annotations

import numpy as np

from ..physics.kinematics import joint_moments
from .panel_backend import PanelBackend

CHUNK = 4096


class BatchHingeMoments:
    """Vectorised twin of a :class:`PanelBackend` (same chain, model and air).

    ``airspeed`` may vary per state (the backend's own is the default), so one evaluator serves
    every airspeed of a sweep.
    """

    def __init__(self, backend: PanelBackend):
        self.backend = backend
        self.chain = backend.chain
        self.model = backend.model
        self.rho = backend.rho
        self.mu = backend.mu
        self.airspeed = float(-backend.v_air_b[0])

    def wing_flow(self, q: np.ndarray, qd: np.ndarray, airspeed: np.ndarray):
        """(v_air_w, omega_w, R_W, a1_b, r_p1) for (n,2) q, qd and (n,) airspeed (see
        :meth:`~orchestrator.physics.kinematics.Chain.wing_motion`)."""
        v_air_b = np.zeros((len(q), 3))
        v_air_b[:, 0] = -airspeed
        R_W, a1_b, r_p1, v_rel_b, omega_b = self.chain.wing_motion(q, qd, v_air_b)
        RT = np.transpose(R_W, (0, 2, 1))
        v_w = np.einsum("nij,nj->ni", RT, v_rel_b)
        w_w = np.einsum("nij,nj->ni", RT, omega_b)
        return v_w, w_w, R_W, a1_b, r_p1

    def __call__(self, q, qd, airspeed=None) -> np.ndarray:
        """Hinge moments (n,2) [N*m] for states q (n,2) [rad], qd (n,2) [rad/s]."""
        return self.moments(q, qd, airspeed)

    def moments(self, q, qd, airspeed=None, *, cp_shift_part: bool = False):
        """Hinge moments (n,2); with ``cp_shift_part`` also (n,2): the hinge moments of moving
        every strip's normal force (its +y_w component) aft by one chord, i.e. of the extra
        moment ``-sum_k c_k F_y,k e_z`` about P1 (W axes). A centre-of-pressure shift of
        ``d`` chords aft adds ``d`` times that part (``surrogate.calibrate``)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        qd = np.atleast_2d(np.asarray(qd, dtype=float))
        n = len(q)
        V = np.broadcast_to(np.asarray(self.airspeed if airspeed is None else airspeed,
                                       dtype=float), (n,))
        out = np.empty((n, 2))
        cp = np.empty((n, 2)) if cp_shift_part else None
        chord = self.model.geometry.chord
        for s in range(0, n, CHUNK):
            sl = slice(s, min(s + CHUNK, n))
            v_w, w_w, R_W, a1_b, r_p1 = self.wing_flow(q[sl], qd[sl], V[sl])
            if cp_shift_part:
                st = self.model.evaluate_batch_strips(v_w, w_w, self.rho, self.mu)
                F_w, M_w = st.force.sum(axis=-2), st.moment.sum(axis=-2)
                M_cp = np.zeros_like(M_w)
                M_cp[:, 2] = -np.einsum("nj,j->n", st.force[..., 1], chord)
                cp[sl] = self._project(np.zeros_like(F_w), M_cp, R_W, a1_b, r_p1)
            else:
                F_w, M_w = self.model.evaluate_batch(v_w, w_w, self.rho, self.mu)
            out[sl] = self._project(F_w, M_w, R_W, a1_b, r_p1)
        return (out, cp) if cp_shift_part else out

    def _project(self, F_w, M_w, R_W, a1_b, r_p1) -> np.ndarray:
        F_b = np.einsum("nij,nj->ni", R_W, F_w)
        M_b = np.einsum("nij,nj->ni", R_W, M_w)
        return np.column_stack(joint_moments(F_b, M_b, a1_b, r_p1, self.chain.a2_b))
