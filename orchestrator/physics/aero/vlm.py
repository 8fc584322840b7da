"""Attached-flow vortex-lattice solution of a rigid wing, precomputed once in the wing frame W.

State vector ``s = [v_air_w (3), omega_w (3)]``: the air velocity relative to the W origin and the
wing's angular velocity, both in W axes (SI). The air velocity relative to the wing at a point r (W)
is ``u(r) = v_air_w - omega_w x r = U(r) s`` with ``U(r) = [I, [r]x]`` (``[r]x w = r x w``).

Boundary condition (no flow through the plate at each collocation point) with the full local
velocity, horseshoes with a wake fixed in W (AVL style):
``AIC Gamma = -n . U(r_c) s``, hence ``Gamma = G s`` with the six unit solutions ``G`` (N,6)
obtained by one LU factorisation and six back-substitutions (AVL's GAM_U).

Kutta-Joukowski force on each bound leg with the total local velocity at its midpoint (air velocity
minus rotation plus the velocity induced by the whole lattice, so induced drag is included):
``F_i = rho Gamma_i (V_i x l_i)``. Because ``Gamma`` and ``V`` are both linear in ``s`` (``V_i =
B_i s``
with ``B_i = U(r_m,i) + sum_j W_ij G_j``), every force and moment is a quadratic form in ``s``. The
per-strip forces and moments (about the W origin) are therefore stored as (n_span, 6, 36) tensors
and
each evaluation costs one small matrix-vector product (the whole attached solution, any mesh size).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .biot_savart import horseshoe_velocity
from .lattice import Lattice


def skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrices [r]x (..., 3, 3) with [r]x w = r x w."""
    r = np.asarray(r, dtype=float)
    z = np.zeros(r.shape[:-1])
    return np.stack(
        (
            np.stack((z, -r[..., 2], r[..., 1]), axis=-1),
            np.stack((r[..., 2], z, -r[..., 0]), axis=-1),
            np.stack((-r[..., 1], r[..., 0], z), axis=-1),
        ),
        axis=-2,
    )


def rigid_velocity_map(points: np.ndarray) -> np.ndarray:
    """(M,3,6) maps U(r) with u(r) = U(r) s = v_air - omega x r at each point."""
    pts = np.asarray(points, dtype=float)
    eye = np.broadcast_to(np.eye(3), pts.shape[:-1] + (3, 3))
    return np.concatenate((eye, skew(pts)), axis=-1)


def influence_matrix(lat: Lattice) -> np.ndarray:
    """AIC (N,N): normal velocity at collocation i per unit circulation of horseshoe j."""
    v = horseshoe_velocity(lat.collocation, lat.a, lat.b, lat.wake_direction, lat.length_scale)
    return np.einsum("ijk,ik->ij", v, lat.normal)


def midpoint_velocity_tensor(lat: Lattice) -> np.ndarray:
    """W (N,N,3): velocity at bound-leg midpoint i per unit circulation of horseshoe j."""
    return horseshoe_velocity(lat.midpoint, lat.a, lat.b, lat.wake_direction, lat.length_scale)


def unit_rhs(lat: Lattice) -> np.ndarray:
    """(N,6) right-hand sides: RHS = R s with R_i = -n_i^T U(r_c,i)."""
    return -np.einsum("ik,ikl->il", lat.normal, rigid_velocity_map(lat.collocation))


def _strip_sum(lat: Lattice, per_panel: np.ndarray) -> np.ndarray:
    return per_panel.reshape((lat.n_span, lat.n_chord) + per_panel.shape[1:]).sum(axis=1)


def strip_quadratic_forms(lat: Lattice) -> np.ndarray:
    """Per-strip attached loads as quadratic forms in s, without the density factor.

    Returns Q (n_span, 6, 36): for state s, ``rho * Q @ kron(s, s)`` gives per strip the force
    (first
    three rows, N) and the moment about the W origin (last three rows, N*m) in W axes. The forms are
    symmetrised in the two state indices.
    """
    aic = influence_matrix(lat)
    lu = sla.lu_factor(aic)
    g = sla.lu_solve(lu, unit_rhs(lat))  # (N,6) unit circulations
    w = midpoint_velocity_tensor(lat)  # (N,N,3)
    b = rigid_velocity_map(lat.midpoint) + np.einsum("ijk,jl->ikl", w, g)  # (N,3,6)
    c = -skew(lat.b - lat.a) @ b  # (N,3,6): (B s) x l = C s
    qf = g[:, None, :, None] * c[:, :, None, :]  # (N,3,6,6): F_a = sum_pq G_p C_aq s_p s_q
    qm = np.einsum("nab,nbpq->napq", skew(lat.midpoint), qf)
    q = np.concatenate((qf, qm), axis=1)
    q = 0.5 * (q + np.swapaxes(q, -1, -2))
    return _strip_sum(lat, q).reshape(lat.n_span, 6, 36)


def direct_strip_loads(lat: Lattice, s: np.ndarray, rho: float) -> np.ndarray:
    """Naive reference: rebuild the AIC and midpoint tensor, solve, and sum Kutta-Joukowski loads.

    Returns (n_span, 6) per-strip [force, moment about the W origin] in W for one state ``s`` (6,).
    This is the textbook one-shot VLM (AeroSandbox style) used for verification and benchmarking.
    """
    s = np.asarray(s, dtype=float)
    aic = influence_matrix(lat)
    gamma = np.linalg.solve(aic, unit_rhs(lat) @ s)
    induced = np.einsum("ijk,j->ik", midpoint_velocity_tensor(lat), gamma)
    v = rigid_velocity_map(lat.midpoint) @ s + induced
    f = rho * gamma[:, None] * np.cross(v, lat.b - lat.a)
    m = np.cross(lat.midpoint, f)
    return _strip_sum(lat, np.concatenate((f, m), axis=1))
