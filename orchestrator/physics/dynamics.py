r"""Equations of motion of the two-joint folding-wing chain.

Both models give the terms of

.. math::  M(q)\,\ddot q + b(q, \dot q) = \tau_{drive} + Q_{aero} + \tau_{joint}

with ``b = h + G`` (velocity terms plus gravity), q = (theta1, theta2) [rad], torques [N*m].
``Q_aero`` is positive when the air *assists* positive motion (the paper's Tw = -Q_aero).

Full model (:class:`FullDynamics`), derivation
----------------------------------------------
Kinetic energy ``T = 1/2 qd^T M(q) qd`` with ``M = sum_bodies m Jv^T Jv + Jw^T I Jw``
(:meth:`Chain.mass_matrix`). Rotating the whole chain about the fixed axis 2 changes nothing, so
M depends on theta1 only, and because positions and body-frame inertias are rotated by
``Rot(a1, theta1)`` (entries in {1, cos, sin}) at most twice, M is an exact trigonometric
polynomial::

    M11 = m11                                               (rotation about a1 keeps it)
    M12 = a0 + a1 cos(t1) + a2 sin(t1)
    M22 = b0 + b1 cos(t1) + b2 sin(t1) + b3 cos(2 t1) + b4 sin(2 t1)

The Euler-Lagrange equations of T with dM/dtheta2 = 0 give (' = d/dtheta1)::

    h1 = -1/2 M22' w2^2
    h2 = M12' w1^2 + M22' w1 w2

The potential ``V = g (m_w z_wing_cg + m_p z_plate_cg)`` is bilinear in {1, cos t2, sin t2} x
{1, cos t1, sin t1} (nine coefficients ``v[i, j]``), and ``G = dV/dq``. All coefficients are fitted
*exactly* (a square linear solve on sample angles) from the general Jacobian formulas of
:class:`~orchestrator.physics.kinematics.Chain`, so any axis layout, CG offset or full inertia
tensor (products included) is covered, and the per-step cost is a few scalar operations. For the
paper's nominal layout the coefficients reduce to the closed forms of reference/paper-model.md
section 4.1 (M11 = Jxx + m H1^2, M12 = m H1 H2w sin t1, M22 = I_B + k cos^2 t1, ...).

Paper model (:class:`PaperDynamics`)
-----------------------------------
The printed Eqs. (10) (synchronous mode) and (13) (stepwise modes), offered for reproduction only.
They are not the Lagrange equations of any consistent energy; the differences from the full
model are listed in the class docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .kinematics import Chain

# Sample angles for the exact fits (any set giving a regular system works).
_FIT_ANGLES = np.deg2rad([0.0, 72.0, 144.0, 216.0, 288.0])


def _basis1(t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones_like(t), np.cos(t), np.sin(t)])


def _basis2(t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones_like(t), np.cos(t), np.sin(t), np.cos(2 * t), np.sin(2 * t)])


# The terms as pure functions of the coefficients and of cos/sin of the angles: floats, numpy
# arrays (one lane per element) and the compiled lane kernels (``numba.njit`` of these very
# functions, orchestrator.cosim.lane_kernels) all run this one source.

def full_terms(m11, m12, m22, v, c1, s1, c2, s2, omega1, omega2):
    """:meth:`FullDynamics.terms` from the coefficients (``m12``, ``m22``, ``v`` as the fields)
    and c_i = cos(theta_i), s_i = sin(theta_i)."""
    cc, ss = c1 * c1 - s1 * s1, 2.0 * s1 * c1
    a0, a1, a2 = m12
    b0, b1, b2, b3, b4 = m22
    M12 = a0 + a1 * c1 + a2 * s1
    M22 = b0 + b1 * c1 + b2 * s1 + b3 * cc + b4 * ss
    dM12 = a2 * c1 - a1 * s1
    dM22 = b2 * c1 - b1 * s1 + 2.0 * (b4 * cc - b3 * ss)
    (v00, v01, v02), (v10, v11, v12), (v20, v21, v22) = v
    G1 = (v02 + v12 * c2 + v22 * s2) * c1 - (v01 + v11 * c2 + v21 * s2) * s1
    G2 = (v20 + v21 * c1 + v22 * s1) * c2 - (v10 + v11 * c1 + v12 * s1) * s2
    b_1 = -0.5 * dM22 * omega2 * omega2 + G1
    b_2 = dM12 * omega1 * omega1 + dM22 * omega1 * omega2 + G2
    return m11, M12, M22, b_1, b_2


def full_potential(v, c1, s1, c2, s2):
    """:meth:`FullDynamics.potential` [J] from ``v`` and c_i = cos(theta_i), s_i = sin(theta_i)."""
    (v00, v01, v02), (v10, v11, v12), (v20, v21, v22) = v
    return ((v00 + v01 * c1 + v02 * s1) + (v10 + v11 * c1 + v12 * s1) * c2
            + (v20 + v21 * c1 + v22 * s1) * s2)


def kinetic_energy(M11, M12, M22, omega1, omega2):
    """1/2 qd^T M qd [J] of the mass matrix entries (either model)."""
    return 0.5 * (M11 * omega1 * omega1 + 2 * M12 * omega1 * omega2 + M22 * omega2 * omega2)


def paper_terms(M1, H1, I1, M2, H2, g, synchronous, c1, s1, c2, s2, omega1, omega2):
    """:meth:`PaperDynamics.terms` from the parameters and c_i = cos(theta_i),
    s_i = sin(theta_i)."""
    k1 = M1 * (H1 * H1)
    k2 = M2 * (H2 * H2)
    I2 = k2 * c1 * c1
    M11 = k1 + I1
    if synchronous:
        M22 = k2 + I2 + k1 * c1
        b1 = k1 * c1 * s1 * (omega2 * omega2) + M1 * g * H1 * s1 * s2
        b2 = (-2.0 * k1 * c1 * s1 * omega2 * omega1 + M2 * g * H2 * s2
              - M1 * g * H1 * c1 * c2)
    else:
        M22 = k2 + I2
        b1 = 0.0
        b2 = M2 * g * H2 * s2
    return M11, 0.0, M22, b1, b2


@dataclass(frozen=True)
class FullDynamics:
    """Full rigid-body Lagrangian of the chain as exact trigonometric coefficients.

    Attributes (SI): ``m11`` [kg*m^2]; ``m12`` (a0, a1, a2); ``m22`` (b0..b4); ``v`` (3x3 array,
    [J], rows {1, cos t2, sin t2}, columns {1, cos t1, sin t1}).
    """

    m11: float
    m12: tuple[float, float, float]
    m22: tuple[float, float, float, float, float]
    v: tuple[tuple[float, float, float], ...]

    name = "full"

    @classmethod
    def from_chain(cls, chain: Chain) -> FullDynamics:
        """Fit the coefficients exactly from the general kinematics of ``chain``."""
        t = _FIT_ANGLES
        Ms = np.array([chain.mass_matrix(np.array([ti, 0.0])) for ti in t])
        m12 = np.linalg.solve(_basis1(t[:3]), Ms[:3, 0, 1])
        m22 = np.linalg.solve(_basis2(t), Ms[:, 1, 1])
        tt = t[:3]
        B = _basis1(tt)
        V = np.array([[chain.potential_energy(np.array([t1, t2])) for t1 in tt] for t2 in tt])
        # V[k, l] = sum_ij v_ij f_i(t2_k) g_j(t1_l)  =>  V = B v B^T
        v = np.linalg.solve(B, np.linalg.solve(B, V.T).T)
        return cls(m11=float(np.mean(Ms[:, 0, 0])), m12=tuple(map(float, m12)),
                   m22=tuple(map(float, m22)), v=tuple(tuple(map(float, r)) for r in v))

    def terms(self, theta1: float, theta2: float, omega1: float, omega2: float
              ) -> tuple[float, float, float, float, float]:
        """(M11, M12, M22, b1, b2) at one state; b = h + G [N*m] (:func:`full_terms`, which the
        lanes of a batch run compiled; squares are products: a float's ``x ** 2`` is libm's pow,
        an ulp away from a product at times)."""
        c1, s1 = math.cos(theta1), math.sin(theta1)
        c2, s2 = math.cos(theta2), math.sin(theta2)
        return full_terms(self.m11, self.m12, self.m22, self.v, c1, s1, c2, s2, omega1, omega2)

    def gravity(self, theta1: float, theta2: float) -> tuple[float, float]:
        """Generalized gravity torques G = dV/dq [N*m] (positive resists positive motion)."""
        _, _, _, G1, G2 = self.terms(theta1, theta2, 0.0, 0.0)
        return G1, G2

    def mass_matrix(self, theta1: float) -> np.ndarray:
        m11, m12, m22, _, _ = self.terms(theta1, 0.0, 0.0, 0.0)
        return np.array([[m11, m12], [m12, m22]])

    def potential(self, theta1: float, theta2: float) -> float:
        """V(q) [J]."""
        return full_potential(self.v, math.cos(theta1), math.sin(theta1), math.cos(theta2),
                              math.sin(theta2))

    def energy(self, theta1: float, theta2: float, omega1: float, omega2: float) -> float:
        """Mechanical energy T + V [J]."""
        return self.energy_and_gravity(theta1, theta2, omega1, omega2)[0]

    def energy_and_gravity(self, theta1: float, theta2: float, omega1: float, omega2: float
                           ) -> tuple[float, float, float]:
        """(T + V [J], G1, G2 [N*m]) in one evaluation (what a recorded step needs)."""
        m11, m12, m22, G1, G2 = self.terms(theta1, theta2, 0.0, 0.0)
        return (kinetic_energy(m11, m12, m22, omega1, omega2) + self.potential(theta1, theta2),
                G1, G2)


@dataclass(frozen=True)
class PaperDynamics:
    """The paper's printed Eqs. (10) and (13) with Eq. (7), for reproduction only.

    With ``a = M1 H1^2 + I1`` and ``I2 = M2 H2^2 cos^2(theta1)`` (Eq. 7):

    * synchronous, Eq. (10)::

        T1 = a th1'' + M1 H1^2 cos t1 sin t1 w2^2 + M1 g H1 sin t1 sin t2 + Tw1
        T2 = (M2 H2^2 + I2 + M1 H1^2 cos t1) th2'' - 2 M1 H1^2 cos t1 sin t1 w2 w1
             + M2 g H2 sin t2 - M1 g H1 cos t1 cos t2 + Tw2

    * stepwise, Eq. (13)::

        T1 = a th1'' + Tw1
        T2 = (M2 H2^2 + I2) th2'' + M2 g H2 sin t2 + Tw2

    with Tw_i = -Q_aero_i. Parameter mapping (the paper never states it): M1 = wing mass,
    H1 = distance of the wing CG from axis 1, I1 = centroidal wing inertia about the axis through
    the CG parallel to axis 1 (Table 1's Ixx), M2 = plate mass, H2 = distance of the plate CG from
    axis 2 (the paper pairs M2 with H2 although it defines H2 for the wing).

    Where this differs from :class:`FullDynamics` (reference/paper-model.md section 2):
    no inertial coupling M12; velocity-term coefficient M1 H1^2 instead of M1 H1^2 + Jyy - Jzz;
    ``M1 H1^2 cos t1`` in T2 where the Lagrangian gives ``cos^2``; Eq. (7) I2 is built from the
    plate mass and vanishes at theta1 = 90 deg, so the wing's own inertia about axis 2 and its
    weight moment are missing from Eq. (13); Eq. (13) has no gravity on axis 1 although it is used
    here for the fixed-first mode too, where the wing is lifted against gravity; the mass matrix
    is not the Hessian of any kinetic energy, so energy is not conserved.
    """

    M1: float
    H1: float
    I1: float
    M2: float
    H2: float
    g: float
    synchronous: bool

    name = "paper"

    @classmethod
    def from_chain(cls, chain: Chain, synchronous: bool) -> PaperDynamics:
        a1_w = chain.R0.T @ chain.a1_p
        rho = chain.wing.cg
        H1 = float(np.linalg.norm(rho - (rho @ chain.a1_p) * chain.a1_p))
        cp = chain.plate.cg
        a2_p = chain.a2_b  # the plate rotates about a2, so a2 has the same components in P
        H2 = float(np.linalg.norm(cp - (cp @ a2_p) * a2_p))
        return cls(M1=chain.wing.mass, H1=H1, I1=float(a1_w @ chain.wing.inertia @ a1_w),
                   M2=chain.plate.mass, H2=H2, g=chain.g, synchronous=synchronous)

    def terms(self, theta1: float, theta2: float, omega1: float, omega2: float
              ) -> tuple[float, float, float, float, float]:
        """(M11, M12, M22, b1, b2) of the printed equations (:func:`paper_terms`)."""
        c1, s1 = math.cos(theta1), math.sin(theta1)
        c2, s2 = math.cos(theta2), math.sin(theta2)
        return paper_terms(self.M1, self.H1, self.I1, self.M2, self.H2, self.g, self.synchronous,
                           c1, s1, c2, s2, omega1, omega2)

    def gravity(self, theta1: float, theta2: float) -> tuple[float, float]:
        """The gravity terms of the printed equations [N*m]."""
        _, _, _, b1, b2 = self.terms(theta1, theta2, 0.0, 0.0)
        return b1, b2

    def energy(self, theta1: float, theta2: float, omega1: float, omega2: float) -> float:
        """Not conserved by this model; reported as 1/2 qd^T M qd (no potential) for reference."""
        return self.energy_and_gravity(theta1, theta2, omega1, omega2)[0]

    def energy_and_gravity(self, theta1: float, theta2: float, omega1: float, omega2: float
                           ) -> tuple[float, float, float]:
        M11, M12, M22, G1, G2 = self.terms(theta1, theta2, 0.0, 0.0)   # M12 = 0
        return kinetic_energy(M11, M12, M22, omega1, omega2), G1, G2
