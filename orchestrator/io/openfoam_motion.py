"""Prescribed motion of an OpenFOAM case: the wing moved as a solid body along theta(t).

The mesh is built in wing axes W and turned to the stowed pose in body axes B once
(``transformPoints``), so at t = 0 the mesh coordinates are body coordinates (x forward,
y left = axis 2, z up = axis 1 at theta2 = 0) and the freestream is (-V, 0, 0). From there
the whole mesh rotates about the origin (P1 = P2, both axes through it: the paper's layout,
which is the only one accepted) by ``R_W(theta(t)) R_W(0)^T = Ry(theta2) Rz(theta1)``.

OpenFOAM v1912's ``tabulated6DoFMotion`` takes a table of (translation, (rx ry rz)) [deg]
and moves the points by ``Rx(rx) Ry(ry) Rz(rz)`` about ``CofG`` (measured here with
``moveDynamicMesh``; checked in the tests), so the table is (0, theta2, theta1) in degrees, one
row per coupling step. Rotating the whole mesh is exact for an isolated wing (no fixed plate,
no fuselage in the flow); with them an overset or AMI zone would be needed.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..cosim.loop import step_count
from ..errors import SpecError
from ..physics.kinematics import joint_moments
from .fluent_format import number
from .spec import CaseSpec, OpenFoamMotion

MAX_ROWS = 200_000


@dataclass(frozen=True)
class Trajectory:
    """theta(t) of a prescribed motion: ``t`` (n,) [s] from 0 at the coupling step,
    ``theta``, ``omega`` (n, 2) [rad], [rad/s]."""

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(theta, omega) linearly interpolated at ``times`` [s] (inside [0, t_end])."""
        times = np.asarray(times, float)
        th = np.column_stack([np.interp(times, self.t, self.theta[:, i]) for i in (0, 1)])
        om = np.column_stack([np.interp(times, self.t, self.omega[:, i]) for i in (0, 1)])
        return th, om


def check_layout(spec: CaseSpec) -> None:
    """The prescribed-motion mesh handles the paper's layout: axis 2 = body y, axis 1 = plate
    z, both through the origin, stowed at 0 deg."""
    j = spec.joints
    ok = (np.allclose(j.axis2.axis, (0, 1, 0)) and np.allclose(j.axis1.axis, (0, 0, 1))
          and np.allclose(j.axis2.point, 0) and np.allclose(j.axis1.point, 0)
          and j.axis1.stowed_deg == 0.0 and j.axis2.stowed_deg == 0.0)
    if not ok:
        raise SpecError("joints: OpenFOAM prescribed motion needs the paper's layout (axis 2 "
                        "along body y and axis 1 along plate z, both through the origin, "
                        "stowed at 0 deg)")


def ramp(m: OpenFoamMotion, dt: float) -> Trajectory:
    """Cosine ramp from 0 to ``m.theta_end_deg`` over ``m.duration``, then held."""
    n = step_count(m.t_end, dt)
    t = np.arange(n + 1) * dt
    end = np.radians(m.theta_end_deg)
    s = np.clip(t / m.duration, 0.0, 1.0)
    shape = 0.5 * (1.0 - np.cos(np.pi * s))
    rate = np.where(t < m.duration, 0.5 * np.pi / m.duration * np.sin(np.pi * s), 0.0)
    return Trajectory(t, np.outer(shape, end), np.outer(rate, end))


def cosim(spec: CaseSpec, t_end: float) -> Trajectory:
    """The case's own built-in co-simulation (its backend and coupling), to ``t_end``."""
    from dataclasses import replace

    from ..cosim.loop import run
    from .build import setup_of

    setup = setup_of(spec)
    res = run(setup.integrator(), setup.backend, replace(setup.time, t_end=t_end),
              setup.coupling)
    a = res.arrays
    return Trajectory(np.asarray(a["t"]), np.asarray(a["theta"]), np.asarray(a["omega"]))


def trajectory_of(spec: CaseSpec) -> Trajectory:
    """The prescribed motion of ``spec.openfoam.motion`` at the spec's coupling step."""
    m = spec.openfoam.motion if spec.openfoam else None
    if m is None:
        raise SpecError("openfoam.motion: not set")
    check_layout(spec)
    traj = ramp(m, spec.time.dt) if m.kind == "ramp" else cosim(spec, m.t_end)
    traj = _held_to(traj, m.t_end + spec.time.dt, spec.time.dt)
    if len(traj.t) > MAX_ROWS:
        raise SpecError(f"openfoam.motion.t_end: at most {MAX_ROWS} steps of time.dt, got "
                        f"{len(traj.t)}")
    if not (np.all(np.isfinite(traj.theta)) and np.abs(traj.theta[0]).max() < 1e-12):
        raise SpecError("openfoam.motion: the trajectory must start at the stowed pose and "
                        "stay finite")
    return traj


def _held_to(traj: Trajectory, t_last: float, dt: float) -> Trajectory:
    """``traj`` with its last pose held (rates zero) at steps of ``dt`` up to ``t_last``: a
    co-simulation ends at the final latch, and the table must outlast the CFD's end time (one
    step beyond it: the solver's time may exceed the last row by round-off)."""
    n = int(math.ceil((t_last - traj.t[-1]) / dt - 1e-9))
    if n <= 0:
        return traj
    t = traj.t[-1] + dt * np.arange(1, n + 1)
    return Trajectory(np.concatenate([traj.t, t]),
                      np.vstack([traj.theta, np.repeat(traj.theta[-1:], n, axis=0)]),
                      np.vstack([traj.omega, np.zeros((n, 2))]))


def motion_table(traj: Trajectory) -> str:
    """The ``6DoF.dat`` table of ``tabulated6DoFMotion``: (t ((0 0 0) (0 theta2 theta1)))."""
    rows = [f"({number(float(t), 'motion.t')} ((0 0 0) (0 "
            f"{number(math.degrees(th[1]), 'motion.theta2')} "
            f"{number(math.degrees(th[0]), 'motion.theta1')})))"
            for t, th in zip(traj.t, traj.theta)]
    return f"{len(rows)}\n(\n" + "\n".join(rows) + "\n)\n"


_TABLE_ROW = re.compile(r"\(\s*(\S+)\s*\(\s*\(\s*0\s+0\s+0\s*\)\s*\(\s*0\s+(\S+)\s+([^\s)]+)"
                        r"\s*\)\s*\)\s*\)")
MAX_TABLE_BYTES = 80 * (MAX_ROWS + 2)


def read_motion_table(path: Path) -> Trajectory:
    """The motion a case folder's ``constant/6DoF.dat`` prescribes (the inverse of
    :func:`motion_table`): what OpenFOAM ran, read back instead of recomputed, so ingesting a
    tree never runs its spec's backend. The rates are the table's central differences
    (second order, one-sided at the ends). The file may come from someone else: it must be
    a regular file of at most :data:`MAX_ROWS` rows, times strictly increasing from 0,
    angles finite and starting stowed; anything else raises SpecError naming the file."""
    from .untrusted import read_regular_text

    text = read_regular_text(path, MAX_TABLE_BYTES)
    head, _, body = text.partition("(")
    rows = _TABLE_ROW.findall(body)
    try:
        n = int(head.strip())
        a = np.array(rows, dtype=float)
    except ValueError:
        raise SpecError(f"{path}: not a tabulated6DoFMotion table of (t ((0 0 0) (0 theta2 "
                        f"theta1))) rows") from None
    if n != len(rows) or not 2 <= n <= MAX_ROWS + 1:
        raise SpecError(f"{path}: {len(rows)} rows read, the header says {head.strip()[:20]} "
                        f"(2 to {MAX_ROWS + 1} rows)")
    t, theta = a[:, 0], np.radians(a[:, [2, 1]])
    if not (np.all(np.isfinite(a)) and t[0] == 0.0 and np.all(np.diff(t) > 0)
            and np.abs(theta[0]).max() < 1e-12):
        raise SpecError(f"{path}: the times must increase from 0 and the angles be finite, "
                        f"starting stowed")
    omega = np.gradient(theta, t, axis=0, edge_order=2 if n > 2 else 1)
    return Trajectory(t, theta, omega)


def body_hinge_moments(chain, q, F_b, M_b) -> tuple[float, float]:
    """(Q1, Q2) [N*m] of the loads on the moving mesh at the pose ``q`` [rad]: ``F_b`` [N]
    and ``M_b`` [N*m] about the origin P1 in body axes (the mesh coordinates of a
    prescribed-motion or coupled case). ``Q1 = M . a1_b(q)`` about P1, ``Q2 = (M + (P1 - P2)
    x F) . a2_b`` about P2; positive drives theta positive."""
    pose = chain.pose(np.asarray(q, float))
    Q1, Q2 = joint_moments(np.asarray(F_b, float), np.asarray(M_b, float), pose.a1_b,
                           pose.P1_b - chain.P2_b, chain.a2_b)
    return float(Q1), float(Q2)


def rotation_of_table(rx: float, ry: float, rz: float) -> np.ndarray:
    """The rotation ``tabulated6DoFMotion`` applies for table angles [deg]: Rx Ry Rz."""
    a, b, c = np.radians([rx, ry, rz])
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    Rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def stowed_rotation(spec: CaseSpec) -> tuple[np.ndarray, float]:
    """(unit axis, angle [deg]) of R_W(0), W -> body axes at the stowed pose, for
    ``transformPoints -rotate-angle``."""
    R = np.array(spec.wing.stowed_attitude, dtype=float)
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 1.0]), 0.0
    if math.pi - angle < 1e-6:  # 180 deg: the axis from R + I
        M = (R + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(M)))
        axis = M[:, k] / math.sqrt(M[k, k])
    else:
        axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        axis /= 2.0 * math.sin(angle)
    return axis / np.linalg.norm(axis), math.degrees(angle)
