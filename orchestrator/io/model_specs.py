"""Spec models of the case's mechanics: bodies (inertia, planform, wing, plate), joints, drives,
air, time and coupling settings (SI units, angles in degrees in ``*_deg`` fields)."""

from __future__ import annotations

import functools
import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from .spec_base import (
    Dir3,
    InertiaEntry,
    Length,
    Mass,
    Moment,
    Row3,
    Seconds,
    Vec3,
    _Strict,
)

PAPER_R0 = ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0))
MAX_INERTIA_SI = 1e4                 # kg*m^2: a UAV wing or plate
MAX_TORQUE = 1e4                     # N*m: the bound of a constant drive torque


class Inertia(_Strict):
    """Centroidal inertia tensor of a body in its own axes. ``xy, xz, yz`` are the off-diagonal
    tensor entries (J_xy = -integral of x y dm), or give the whole symmetric ``matrix``."""

    unit: Literal["kg*m^2", "kg*mm^2"] = "kg*m^2"
    frame: Literal["wing", "plate"] | None = None   # None: the owning body's own axes
    xx: InertiaEntry | None = None
    yy: InertiaEntry | None = None
    zz: InertiaEntry | None = None
    xy: InertiaEntry = 0.0
    xz: InertiaEntry = 0.0
    yz: InertiaEntry = 0.0
    matrix: tuple[tuple[InertiaEntry, InertiaEntry, InertiaEntry],
                  tuple[InertiaEntry, InertiaEntry, InertiaEntry],
                  tuple[InertiaEntry, InertiaEntry, InertiaEntry]] | None = None

    @model_validator(mode="after")
    def _physical(self) -> Inertia:
        if self.matrix is not None:
            if any(v is not None for v in (self.xx, self.yy, self.zz)):
                raise ValueError("give either matrix or xx/yy/zz components, not both")
            J = np.array(self.matrix)
            if not np.allclose(J, J.T, rtol=1e-9, atol=1e-12 * np.abs(J).max()):
                raise ValueError("matrix must be symmetric, got "
                                 f"{J.tolist()}")
        elif any(v is None for v in (self.xx, self.yy, self.zz)):
            raise ValueError("xx, yy and zz are required (or give matrix)")
        per_si = 1e6 if self.unit == "kg*mm^2" else 1.0
        biggest = float(np.abs(self.tensor_in_unit()).max())
        if biggest > MAX_INERTIA_SI * per_si:
            raise ValueError(f"entries must be <= {MAX_INERTIA_SI * per_si:g} {self.unit} in "
                             f"magnitude (a UAV wing or plate), got {biggest:.4g}")
        lam = _principal_moments(tuple(map(tuple, self.tensor_in_unit().tolist())))
        if lam[0] <= 0:
            raise ValueError(f"must be positive definite, got principal moments {lam}")
        if lam[0] + lam[1] < lam[2] * (1 - 1e-9):
            raise ValueError("principal moments violate the triangle inequality "
                             f"(I1 + I2 >= I3), got {lam}")
        return self

    def tensor_in_unit(self) -> np.ndarray:
        if self.matrix is not None:
            return np.array(self.matrix, dtype=float)
        return np.array([[self.xx, self.xy, self.xz], [self.xy, self.yy, self.yz],
                         [self.xz, self.yz, self.zz]], dtype=float)

    def tensor_si(self) -> np.ndarray:
        """The tensor in kg*m^2."""
        scale = 1e-6 if self.unit == "kg*mm^2" else 1.0
        return self.tensor_in_unit() * scale


@functools.lru_cache(maxsize=256)
def _principal_moments(tensor: tuple[tuple[float, ...], ...]) -> list[float]:
    """Eigenvalues, ascending, of a symmetric 3 x 3 tensor (cached: a sweep validates the
    same inertia for every case)."""
    return np.linalg.eigvalsh(np.array(tensor)).tolist()


class Planform(_Strict):
    """Wing planform in wing CAD axes W (x toward the LE, y thickness, z span toward the tip),
    lengths in m. LE unswept at x = root_le.x; ``root_le`` relative to the axis-1 point P1."""

    span: Length
    root_chord: Length
    tip_chord: Length
    thickness: Annotated[float, Field(gt=0, le=10)]
    root_le: Vec3 = (0.0, 0.0, 0.0)


def _rotation_matrix(m) -> tuple:
    R = np.array(m, dtype=float)
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError("must be a proper rotation matrix (orthonormal, det +1), "
                         f"got {R.tolist()}")
    return m


def _check_frame(inertia: Inertia, body: str) -> Inertia:
    if inertia.frame not in (None, body):
        raise ValueError(f"frame must be '{body}' (the {body}'s own axes), got "
                         f"'{inertia.frame}'")
    return inertia


class Wing(_Strict):
    """The wing: ``cg`` [m] relative to P1 in the joint-1 frame (plate axes at theta1 = 0);
    ``stowed_attitude`` maps wing CAD axes to the joint-1 frame (default: the paper's)."""

    mass: Mass
    inertia: Inertia
    cg: Vec3
    planform: Planform
    stowed_attitude: tuple[Row3, Row3, Row3] = PAPER_R0

    @field_validator("stowed_attitude")
    @classmethod
    def _proper_rotation(cls, v):
        return _rotation_matrix(v)

    @field_validator("inertia")
    @classmethod
    def _wing_axes(cls, v: Inertia) -> Inertia:
        return _check_frame(v, "wing")


class Plate(_Strict):
    """The wing fixed plate: ``cg`` [m] relative to P2 in plate axes; inertia in plate axes."""

    mass: Mass
    inertia: Inertia
    cg: Vec3 = (0.0, 0.0, 0.0)

    @field_validator("inertia")
    @classmethod
    def _plate_axes(cls, v: Inertia) -> Inertia:
        return _check_frame(v, "plate")


class Joint(_Strict):
    """One revolute joint. ``axis``: unit direction (normalised on load); axis 2 in body axes,
    axis 1 in plate axes. ``point``: P2 in body axes (axis 2), or P1 - P2 in plate axes (axis 1)."""

    axis: Dir3
    point: Vec3 = (0.0, 0.0, 0.0)
    stowed_deg: Annotated[float, Field(ge=-360, le=360)] = 0.0
    deployed_deg: Annotated[float, Field(ge=-360, le=360)] = 90.0
    latch: bool = True
    damping: Moment = 0.0
    friction: Moment = 0.0
    friction_speed: Annotated[float, Field(gt=0, le=1e3)] = 0.1

    @field_validator("axis")
    @classmethod
    def _unit(cls, v: Dir3) -> Dir3:
        n = math.hypot(*v)
        if n < 1e-9:
            raise ValueError(f"must be a non-zero direction, got {list(v)}")
        return tuple(x / n for x in v)

    @model_validator(mode="after")
    def _range(self) -> Joint:
        if self.deployed_deg <= self.stowed_deg:
            raise ValueError(f"deployed_deg must be > stowed_deg, got {self.deployed_deg} <= "
                             f"{self.stowed_deg}")
        return self


class Joints(_Strict):
    axis1: Joint = Joint(axis=(0.0, 0.0, 1.0))   # non-fixed axis, plate z
    axis2: Joint = Joint(axis=(0.0, 1.0, 0.0))   # fixed axis, body y


class ConstantDrive(_Strict):
    """Constant torque [N*m] while the axis is driven (the paper's drive)."""

    law: Literal["constant"] = "constant"
    torque: Annotated[float, Field(ge=-MAX_TORQUE, le=MAX_TORQUE)]


class DcMotorDrive(_Strict):
    """DC motor line tau = stall_torque (1 - omega / free_speed): [N*m], [rad/s]."""

    law: Literal["dc_motor"]
    stall_torque: Annotated[float, Field(gt=0, le=1e4)]
    free_speed: Annotated[float, Field(gt=0, le=1e4)]


Drive = Annotated[ConstantDrive | DcMotorDrive, Field(discriminator="law")]


class Drives(_Strict):
    axis1: Drive
    axis2: Drive


class Air(_Strict):
    """Density [kg/m^3] and dynamic viscosity [Pa*s]; defaults: the paper's Table 2."""

    density: Annotated[float, Field(gt=0, le=100)] = 1.205
    viscosity: Annotated[float, Field(gt=0, le=1)] = 2.593e-5


class TimeSpec(_Strict):
    """Coupling step ``dt`` [s], deployment time limit ``t_max`` [s], end of the run ``t_end``
    [s] (default t_max), dynamics sub-steps per coupling step."""

    dt: Annotated[float, Field(gt=0, le=10)] = 0.002
    t_max: Seconds = 1.0
    t_end: Seconds | None = None
    substeps: Annotated[int, Field(ge=1, le=1000)] = 1

    @model_validator(mode="after")
    def _consistent(self) -> TimeSpec:
        if self.dt > self.t_max:
            raise ValueError(f"dt must be <= t_max ({self.t_max}), got {self.dt}")
        if self.end < self.dt:
            raise ValueError(f"t_end must be >= dt ({self.dt}), got {self.end}")
        if self.end / self.dt > 2_000_000:
            raise ValueError(f"t_end / dt must be <= 2e6 steps, got {self.end / self.dt:.3g}")
        if self.end / self.dt * self.substeps > 20_000_000:
            raise ValueError(f"t_end / dt * substeps must be <= 2e7 dynamics steps, got "
                             f"{self.end / self.dt * self.substeps:.3g}")
        return self

    @property
    def end(self) -> float:
        return self.t_max if self.t_end is None else self.t_end


class CouplingSpec(_Strict):
    scheme: Literal["explicit", "implicit"] = "explicit"
    relaxation: Literal["aitken", "constant"] = "aitken"
    omega: Annotated[float, Field(gt=0, le=1)] = 0.5
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-8
    atol: Annotated[float, Field(ge=0, le=1e4)] = 1e-10
    max_iterations: Annotated[int, Field(ge=1, le=1000)] = 50
