"""Hinge moments of the panel backend for many chain states at once.

``PanelBackend.hinge_moments`` handles one state per call (~0.1 ms). A batch of lanes and the
sampling of a surrogate need many states per call, so this module hands a chunk of states to
one compiled call (:func:`orchestrator.cosim.panel_kernel.hinge_moments`: the chain's
kinematics, the model's attached forms and strip blend, the projection on the joint axes).
Same model, same numbers: the tests compare it with ``PanelBackend.hinge_moments`` state by
state, and its kinematics with ``Chain.wing_motion``.

    Q1 = M_P1 . a1,   Q2 = (M_P1 + (P1 - P2) x F) . a2      (body axes)

Like ``PanelBackend`` (which passes no accelerations to the model) the moments are
quasi-steady: they depend on (theta1, theta2, omega1, omega2) and the flow (V, rho, mu) only.
"""

from __future__ import annotations

import numpy as np

from . import panel_kernel
from .panel_backend import PanelBackend
from .panel_kernel import chain_constants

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
        self._kin = chain_constants(self.chain)
        self._model_arrays = self.model.form_arrays
        self._blend_arrays = self.model.blend_arrays
        #: what ``panel_kernel.hinge_moments`` takes between the states and ``out``
        self.arguments = (self._kin, *self._model_arrays, float(self.rho), float(self.mu),
                          *self._blend_arrays)

    def wing_flow(self, q: np.ndarray, qd: np.ndarray, airspeed: np.ndarray):
        """(v_air_w, omega_w, R_W, a1_b, r_p1) for (n,2) q, qd and (n,) airspeed (see
        :meth:`~orchestrator.physics.kinematics.Chain.wing_motion`)."""
        q, qd, V = _states(q, qd, airspeed)
        n = len(q)
        s, R_W, a1_b, r_p1 = np.empty((n, 6)), np.empty((n, 3, 3)), np.empty((n, 3)), \
            np.empty((n, 3))
        panel_kernel.wing_states(q, qd, V, self._kin, s, R_W, a1_b, r_p1)
        return s[:, :3], s[:, 3:], R_W, a1_b, r_p1

    def __call__(self, q, qd, airspeed=None) -> np.ndarray:
        """Hinge moments (n,2) [N*m] for states q (n,2) [rad], qd (n,2) [rad/s]."""
        return self.moments(q, qd, airspeed)

    def moments(self, q, qd, airspeed=None, *, cp_shift_part: bool = False):
        """Hinge moments (n,2); with ``cp_shift_part`` also (n,2): the hinge moments of moving
        every strip's normal force (its +y_w component) aft by one chord, i.e. of the extra
        moment ``-sum_k c_k F_y,k e_z`` about P1 (W axes). A centre-of-pressure shift of
        ``d`` chords aft adds ``d`` times that part (``surrogate.calibrate``)."""
        q, qd, V = _states(q, qd, self.airspeed if airspeed is None else airspeed)
        n = len(q)
        out = np.empty((n, 2))
        if not cp_shift_part:
            for s in range(0, n, CHUNK):
                sl = slice(s, min(s + CHUNK, n))
                panel_kernel.hinge_moments(q[sl], qd[sl], V[sl], *self.arguments, out[sl])
            return out
        cp = np.empty((n, 2))
        chord = self.model.geometry.chord
        a2_b = np.ascontiguousarray(self.chain.a2_b, dtype=float)
        for s in range(0, n, CHUNK):
            sl = slice(s, min(s + CHUNK, n))
            v_w, w_w, R_W, a1_b, r_p1 = self.wing_flow(q[sl], qd[sl], V[sl])
            st = self.model.evaluate_batch_strips(v_w, w_w, self.rho, self.mu)
            loads = np.concatenate((st.force.sum(axis=-2), st.moment.sum(axis=-2)), axis=1)
            panel_kernel.project(loads, R_W, a1_b, r_p1, a2_b, out[sl])
            shift = np.zeros_like(loads)
            shift[:, 5] = -np.einsum("nj,j->n", st.force[..., 1], chord)
            panel_kernel.project(shift, R_W, a1_b, r_p1, a2_b, cp[sl])
        return out, cp


#: the positions in ``BatchHingeMoments.arguments`` of the lattice's index arrays, which the
#: wings of one grouped call share
_SHARED = (1, 2)


def stacked_arguments(evaluators) -> tuple:
    """What ``panel_kernel.grouped_hinge_moments`` takes between ``wing`` and ``out`` for the
    wings of ``evaluators`` (one per wing index, on one lattice): each argument of
    :attr:`BatchHingeMoments.arguments` stacked along a leading wing axis, the lattice's
    index arrays once."""
    first = evaluators[0].arguments
    for e in evaluators:
        if not all(np.array_equal(e.arguments[k], first[k]) for k in _SHARED):
            raise ValueError("panel lanes of one batch need one lattice")
    return tuple(first[k] if k in _SHARED else np.ascontiguousarray(
        np.stack([np.asarray(e.arguments[k]) for e in evaluators])) for k in range(len(first)))


def _states(q, qd, airspeed) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, qd as contiguous (n, 2) floats and the airspeed broadcast to (n,)."""
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
    qd = np.ascontiguousarray(np.atleast_2d(np.asarray(qd, dtype=float)))
    V = np.ascontiguousarray(np.broadcast_to(np.asarray(airspeed, dtype=float), (len(q),)))
    return q, qd, V
