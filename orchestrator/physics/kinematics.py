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

from dataclasses import dataclass

import numpy as np


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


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
