"""Kinematics of the orthogonal biaxial folding-wing chain (conventions: README, "Conventions").

Frames (all right-handed):

* **B**, body: x forward (flight direction), y left, z up; gravity along -z.
* **P**, plate: ``R_P = Rot(a2_b, theta2)`` about the fixed axis 2 (unit ``a2_b`` in B) through
  the point ``P2_b``.
* **J**, joint-1 frame = P rotated about the non-fixed axis 1 (unit ``a1_p`` in P) through
  ``P1 = P2 + R_P d_p`` by theta1.
* **W**, wing CAD frame (x toward the leading edge, y thickness, z span toward the tip):
  ``R_W = R_P Rot(a1_p, theta1) R0``, origin at P1; ``R0`` maps W axes to the stowed pose.

Generalized coordinates ``q = (theta1, theta2)`` [rad], positive by the right-hand rule about
``a1`` and ``a2``. Vectors carry a frame suffix: ``_b`` body, ``_p`` plate, ``_w`` wing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

_EYE = np.eye(3)


def cross_matrix(axis) -> np.ndarray:
    """K with K v = axis x v (3x3)."""
    x, y, z = axis
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of 3-vectors or of (..., 3) arrays, broadcast (``np.cross`` costs ~20 us per call
    on small arrays)."""
    if a.ndim == b.ndim == 1:
        return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                         a[0] * b[1] - a[1] * b[0]])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def dot3(a: np.ndarray, b: np.ndarray):
    """a . b of 3-vectors or of (..., 3) arrays, broadcast: a float, or an array of the
    leading shape. Summed term by term in one order, not by BLAS (which rounds a row of a
    batch by the batch's size, so that a state's last bits would depend on its neighbours)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def joint_moments(force_b: np.ndarray, moment_p1_b: np.ndarray, a1_b: np.ndarray,
                  r_p1: np.ndarray, a2_b: np.ndarray):
    """(Q1, Q2) [N*m] of the wing's loads: ``force_b`` [N] and ``moment_p1_b`` [N*m] about P1,
    body axes, (3,) or (n, 3). ``Q1 = M . a1_b`` about axis 1 (through P1), ``Q2 = (M + r_p1
    x F) . a2_b`` about axis 2 (through P2; ``r_p1 = P1 - P2``); positive drives theta_i
    positive. Floats for one state, (n,) arrays for n."""
    return (dot3(moment_p1_b, a1_b),
            dot3(moment_p1_b + cross(r_p1, force_b), a2_b))


def wing_frame(th1: float, th2: float, w1: float, w2: float, airspeed: float, K1, K1sq, K2,
               K2sq, R0, a1_p, a2_b, d_p, s, R_W, a1_b, r_p1) -> None:
    """One state's wing attitude and flow, filled in place: the law of
    :meth:`Chain.wing_motion` written out element by element for the compiled batch kernels
    (``orchestrator.cosim.panel_kernel``; plain Python it runs too, slowly).

    In: the joint angles [rad] and rates [rad/s]; the airspeed [m/s] (free stream along -x_b);
    the cross-product matrices of axis 1 (plate axes) and axis 2 (body axes) and their squares
    (``AxisRotation.K``, ``K2``), ``R0``, ``a1_p``, ``a2_b``, ``d_p`` of the :class:`Chain`.
    Out: ``s`` (6,) = (v_rel_w, omega_w), the air velocity relative to the moving P1 and the
    wing's angular velocity in W axes (what a wing-frame aero model takes); ``R_W`` (3, 3)
    wing axes -> body axes; ``a1_b``, ``r_p1`` (3,) the axis-1 direction and P1 - P2 in body
    axes."""
    s2, c2 = math.sin(th2), 1.0 - math.cos(th2)
    s1, c1 = math.sin(th1), 1.0 - math.cos(th1)
    for i in range(3):   # R_W = R_P R1 R0 (R_P and R1 by Rodrigues), row by row
        rp0 = (1.0 if i == 0 else 0.0) + s2 * K2[i, 0] + c2 * K2sq[i, 0]
        rp1 = (1.0 if i == 1 else 0.0) + s2 * K2[i, 1] + c2 * K2sq[i, 1]
        rp2 = (1.0 if i == 2 else 0.0) + s2 * K2[i, 2] + c2 * K2sq[i, 2]
        a1_b[i] = rp0 * a1_p[0] + rp1 * a1_p[1] + rp2 * a1_p[2]
        r_p1[i] = rp0 * d_p[0] + rp1 * d_p[1] + rp2 * d_p[2]
        a0 = rp0 * (1.0 + s1 * K1[0, 0] + c1 * K1sq[0, 0]) + rp1 * (
            s1 * K1[1, 0] + c1 * K1sq[1, 0]) + rp2 * (s1 * K1[2, 0] + c1 * K1sq[2, 0])
        a1 = rp0 * (s1 * K1[0, 1] + c1 * K1sq[0, 1]) + rp1 * (
            1.0 + s1 * K1[1, 1] + c1 * K1sq[1, 1]) + rp2 * (s1 * K1[2, 1] + c1 * K1sq[2, 1])
        a2 = rp0 * (s1 * K1[0, 2] + c1 * K1sq[0, 2]) + rp1 * (
            s1 * K1[1, 2] + c1 * K1sq[1, 2]) + rp2 * (1.0 + s1 * K1[2, 2] + c1 * K1sq[2, 2])
        for j in range(3):
            R_W[i, j] = a0 * R0[0, j] + a1 * R0[1, j] + a2 * R0[2, j]
    # v_rel = v_air - w2 a2 x r_p1, omega = w1 a1 + w2 a2 (body axes)
    vx = -airspeed - w2 * (a2_b[1] * r_p1[2] - a2_b[2] * r_p1[1])
    vy = -w2 * (a2_b[2] * r_p1[0] - a2_b[0] * r_p1[2])
    vz = -w2 * (a2_b[0] * r_p1[1] - a2_b[1] * r_p1[0])
    ox = w1 * a1_b[0] + w2 * a2_b[0]
    oy = w1 * a1_b[1] + w2 * a2_b[1]
    oz = w1 * a1_b[2] + w2 * a2_b[2]
    for j in range(3):   # R_W^T: body -> wing axes
        s[j] = R_W[0, j] * vx + R_W[1, j] * vy + R_W[2, j] * vz
        s[3 + j] = R_W[0, j] * ox + R_W[1, j] * oy + R_W[2, j] * oz


def joint_moments_of(F_w, M_w, R_W, a1_b, r_p1, a2_b) -> tuple[float, float]:
    """:func:`joint_moments` of one state's loads in W axes (``F_w`` [N], ``M_w`` [N*m] about
    P1, (3,) each), element by element for the compiled kernels: (Q1, Q2) [N*m]."""
    fx = R_W[0, 0] * F_w[0] + R_W[0, 1] * F_w[1] + R_W[0, 2] * F_w[2]
    fy = R_W[1, 0] * F_w[0] + R_W[1, 1] * F_w[1] + R_W[1, 2] * F_w[2]
    fz = R_W[2, 0] * F_w[0] + R_W[2, 1] * F_w[1] + R_W[2, 2] * F_w[2]
    mx = R_W[0, 0] * M_w[0] + R_W[0, 1] * M_w[1] + R_W[0, 2] * M_w[2]
    my = R_W[1, 0] * M_w[0] + R_W[1, 1] * M_w[1] + R_W[1, 2] * M_w[2]
    mz = R_W[2, 0] * M_w[0] + R_W[2, 1] * M_w[1] + R_W[2, 2] * M_w[2]
    q1 = mx * a1_b[0] + my * a1_b[1] + mz * a1_b[2]
    q2 = ((mx + (r_p1[1] * fz - r_p1[2] * fy)) * a2_b[0]
          + (my + (r_p1[2] * fx - r_p1[0] * fz)) * a2_b[1]
          + (mz + (r_p1[0] * fy - r_p1[1] * fx)) * a2_b[2])
    return q1, q2


class AxisRotation:
    """Rotations about one fixed unit ``axis`` (Rodrigues, R(t) = I + sin t K + (1 - cos t) K^2
    with K the cross-product matrix of the axis, computed once)."""

    def __init__(self, axis):
        self.K = cross_matrix(axis)
        self.K2 = self.K @ self.K

    def __call__(self, angle):
        """R (3x3) for one angle [rad], or (..., 3, 3) for an array of angles."""
        if isinstance(angle, float) or np.ndim(angle) == 0:
            return _EYE + math.sin(angle) * self.K + (1.0 - math.cos(angle)) * self.K2
        a = np.asarray(angle, dtype=float)[..., None, None]
        return _EYE + np.sin(a) * self.K + (1.0 - np.cos(a)) * self.K2


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    return AxisRotation(axis)(angle)


@dataclass(frozen=True)
class RigidBody:
    """Mass [kg], centre of mass [m] and centroidal inertia tensor [kg*m^2] of one body.

    ``cg`` and ``inertia`` are expressed in the body's own frame (plate: P, relative to P2;
    wing: ``cg`` in the joint-1 frame J relative to P1, ``inertia`` in W axes).
    """

    mass: float
    cg: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class Chain:
    """Geometry and mass properties of the two-joint serial chain body -> plate -> wing.

    Attributes
    ----------
    a2_b, P2_b : fixed axis 2 direction (unit) and point, body frame.
    a1_p, d_p : non-fixed axis 1 direction (unit) in P and ``P1 - P2`` in P [m].
    R0 : wing CAD axes -> joint-1 frame at theta1 = 0 (the stowed attitude).
    wing, plate : :class:`RigidBody`.
    g : gravitational acceleration [m/s^2] along -z_b.
    added_mass_w : optional 6x6 added (fluid) inertia of the wing about P1 in W axes, acting on
        the wing's [v_P1_w; omega_w]: fluid kinetic energy 1/2 V^T M_a V of the wing moving in
        still air, added to M(q) (the quasi-steady aero then carries the relative-flow loads).
    """

    a2_b: np.ndarray
    P2_b: np.ndarray
    a1_p: np.ndarray
    d_p: np.ndarray
    R0: np.ndarray
    wing: RigidBody
    plate: RigidBody
    g: float = 9.80665
    added_mass_w: np.ndarray | None = None

    @cached_property
    def joint_rotations(self) -> tuple[AxisRotation, AxisRotation]:
        """Rotations about axis 1 (``a1_p``, plate axes) and axis 2 (``a2_b``, body axes)."""
        return AxisRotation(self.a1_p), AxisRotation(self.a2_b)

    def wing_motion(self, q, qd, v_air_b) -> tuple[np.ndarray, ...]:
        """The wing's attitude and motion at (q, qd), in body axes.

        ``q`` [rad] and ``qd`` [rad/s] are (theta1, theta2) and their rates, shape (2,) or
        (n, 2) for n states; ``v_air_b`` [m/s] the free-stream air velocity in B (3,) or
        (n, 3). Returns ``(R_W, a1_b, r_p1_b, v_rel_b, omega_b)``: wing axes -> body axes, the
        current axis-1 direction, P1 - P2, the air velocity relative to the moving P1 and the
        wing's angular velocity (all body axes; (..., 3, 3) and (..., 3)). In W axes:
        ``R_W^T v_rel_b`` and ``R_W^T omega_b``, what a wing-frame aero model takes.
        """
        rot1, rot2 = self.joint_rotations
        if getattr(qd, "ndim", 1) == 1:   # one state (a tuple or a (2,) array)
            (th1, th2), (w1, w2) = q, qd
        else:
            q, qd = np.asarray(q), np.asarray(qd)
            th1, th2, w1, w2 = q[..., 0], q[..., 1], qd[..., :1], qd[..., 1:2]
        R_P = rot2(th2)
        R_W = R_P @ rot1(th1) @ self.R0
        a1_b = R_P @ self.a1_p
        r_p1 = R_P @ self.d_p
        omega_b = w1 * a1_b + w2 * self.a2_b
        v_p1_b = w2 * cross(self.a2_b, r_p1)
        return R_W, a1_b, r_p1, v_air_b - v_p1_b, omega_b

    def plate_rotation(self, theta2: float) -> np.ndarray:
        """R_P: plate axes -> body axes."""
        return rotation(self.a2_b, theta2)

    def wing_rotation(self, q: np.ndarray) -> np.ndarray:
        """R_W: wing CAD axes -> body axes."""
        return self.plate_rotation(q[1]) @ rotation(self.a1_p, q[0]) @ self.R0

    def pose(self, q: np.ndarray) -> Pose:
        """Positions and orientations at ``q`` (body frame)."""
        R_P = self.plate_rotation(q[1])
        R_J = R_P @ rotation(self.a1_p, q[0])
        P1_b = self.P2_b + R_P @ self.d_p
        return Pose(
            R_P=R_P,
            R_W=R_J @ self.R0,
            P1_b=P1_b,
            a1_b=R_P @ self.a1_p,
            wing_cg_b=P1_b + R_J @ self.wing.cg,
            plate_cg_b=self.P2_b + R_P @ self.plate.cg,
        )

    def jacobians(self, q: np.ndarray) -> tuple[np.ndarray, ...]:
        """Velocity Jacobians (3x2 each, body frame): wing CG, wing omega, plate CG, plate omega.

        Column i is the velocity (angular velocity) produced by a unit rate of ``q[i]``.
        """
        p = self.pose(q)
        zero = np.zeros(3)
        Jv_w = np.column_stack([np.cross(p.a1_b, p.wing_cg_b - p.P1_b),
                                np.cross(self.a2_b, p.wing_cg_b - self.P2_b)])
        Jw_w = np.column_stack([p.a1_b, self.a2_b])
        Jv_p = np.column_stack([zero, np.cross(self.a2_b, p.plate_cg_b - self.P2_b)])
        Jw_p = np.column_stack([zero, self.a2_b])
        return Jv_w, Jw_w, Jv_p, Jw_p

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Generalized mass matrix M(q) [kg*m^2] from the Jacobians (T = 1/2 qd^T M qd)."""
        Jv_w, Jw_w, Jv_p, Jw_p = self.jacobians(q)
        p = self.pose(q)
        I_w = p.R_W @ self.wing.inertia @ p.R_W.T
        I_p = p.R_P @ self.plate.inertia @ p.R_P.T
        M = (self.wing.mass * Jv_w.T @ Jv_w + Jw_w.T @ I_w @ Jw_w
             + self.plate.mass * Jv_p.T @ Jv_p + Jw_p.T @ I_p @ Jw_p)
        if self.added_mass_w is not None:
            # wing 6-velocity [v_P1; omega] in W axes per unit rate of q
            Jv_p1 = np.column_stack([np.zeros(3), np.cross(self.a2_b, p.P1_b - self.P2_b)])
            J6 = np.vstack([p.R_W.T @ Jv_p1, p.R_W.T @ Jw_w])
            M = M + J6.T @ self.added_mass_w @ J6
        return M

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy V(q) [J], zero at z_b = 0."""
        p = self.pose(q)
        return self.g * (self.wing.mass * p.wing_cg_b[2] + self.plate.mass * p.plate_cg_b[2])


@dataclass(frozen=True)
class Pose:
    """Chain pose at one q, all in body axes."""

    R_P: np.ndarray
    R_W: np.ndarray
    P1_b: np.ndarray
    a1_b: np.ndarray
    wing_cg_b: np.ndarray
    plate_cg_b: np.ndarray
