"""Horseshoe vortex lattice of a planform, in the wing frame W (see ``planform``), SI units.

Panels are laid out on cosine-spaced nodes, chordwise (LE -> TE) and spanwise (root -> tip), as in
AeroSandbox's ``VortexLatticeMethod`` default mesh (``np.cosspace`` both ways). Panel ``p`` of
spanwise strip ``k`` and chordwise row ``m`` has index ``p = k * n_chord + m``, so per-strip sums
are
``reshape(n_span, n_chord, ...).sum(axis=1)``.

Two lattices are built from the same panels:

- **forward** (flow from the LE, the normal case): bound leg at the panel's 1/4 chord, collocation
  point at its 3/4 chord, trailing legs fixed in the wing frame along ``-x_w`` (the "body-x wake" of
  AVL/AeroSandbox: the wake does not follow the wind, so the factorisation is constant);
- **reverse** (flow from the TE): the mirror construction, bound leg 1/4 panel chord from the
  panel's
  TE side, collocation 3/4 from it, trailing legs along ``+x_w`` (Kutta condition at the geometric
  LE).

The bound leg runs from ``a`` (root side) to ``b`` (tip side); the plate normal is ``+y_w``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .planform import Planform


def cosspace(n_intervals: int) -> np.ndarray:
    """n_intervals + 1 cosine-spaced nodes on [0, 1] (dense at both ends)."""
    return 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n_intervals + 1))


@dataclass(frozen=True)
class Lattice:
    """Geometry of one horseshoe lattice (all arrays in W, metres)."""

    a: np.ndarray  # (N,3) bound-leg start (root side)
    b: np.ndarray  # (N,3) bound-leg end (tip side)
    collocation: np.ndarray  # (N,3)
    midpoint: np.ndarray  # (N,3) bound-leg midpoints (Kutta-Joukowski force points)
    normal: np.ndarray  # (N,3) unit normals (+y_w)
    wake_direction: np.ndarray  # (3,) unit, downstream
    n_chord: int
    n_span: int
    length_scale: float  # mean aerodynamic chord, for the kernel regularisation

    @property
    def n_panels(self) -> int:
        return self.n_chord * self.n_span


@dataclass(frozen=True)
class StripGeometry:
    """Spanwise strips = the lattice's spanwise panel columns."""

    z: np.ndarray  # (ns,) strip mid-span z_w [m]
    dz: np.ndarray  # (ns,) strip width [m]
    chord: np.ndarray  # (ns,) chord at the strip's mid-span [m]
    x_le: float  # LE x_w [m] (unswept)
    y0: float  # plate plane y_w [m]
    x_mid: np.ndarray  # (ns,) x_w of the strips' mid-chord points [m]
    area: np.ndarray  # (ns,) strip areas [m^2]

    @property
    def mean_chord(self) -> float:
        """Area-weighted mean chord of the strips (= mean aerodynamic chord up to quadrature)
        [m]."""
        return float(self.chord @ self.area / self.area.sum())

    @property
    def mid_points(self) -> np.ndarray:
        """(ns,3) strip mid-chord, mid-span points in W [m]."""
        return np.column_stack((self.x_mid, np.full_like(self.z, self.y0), self.z))


def _validate_mesh(n_chord: int, n_span: int) -> None:
    for name, n in (("n_chord", n_chord), ("n_span", n_span)):
        if int(n) != n or n < 1:
            raise ValueError(f"{name} must be a positive integer, got {n!r}")


def strip_geometry(planform: Planform, n_span: int) -> StripGeometry:
    """Strip widths/chords for ``n_span`` cosine-spaced spanwise panels."""
    _validate_mesh(1, n_span)
    zn = planform.root_le[2] + planform.span * cosspace(n_span)
    z = 0.5 * (zn[1:] + zn[:-1])
    dz = np.diff(zn)
    chord = planform.chord_at(z)
    return StripGeometry(
        z=z,
        dz=dz,
        chord=chord,
        x_le=planform.root_le[0],
        y0=planform.root_le[1],
        x_mid=planform.root_le[0] - 0.5 * chord,
        area=chord * dz,
    )


def build_lattice(planform: Planform, n_chord: int, n_span: int, reverse: bool = False) -> Lattice:
    """Horseshoe lattice of ``planform``; ``reverse=True`` builds the flow-from-TE lattice."""
    _validate_mesh(n_chord, n_span)
    x_le, y0, z0 = planform.root_le
    zn = z0 + planform.span * cosspace(n_span)  # spanwise nodes
    xi = cosspace(n_chord)  # chord fractions from the LE
    cn = planform.chord_at(zn)  # chord at the spanwise nodes
    front, back = xi[:-1], xi[1:]
    if reverse:  # the panel's "leading" side is its TE side
        xi_bound = back - 0.25 * (back - front)
        xi_coll = back - 0.75 * (back - front)
        wake = np.array([1.0, 0.0, 0.0])
    else:
        xi_bound = front + 0.25 * (back - front)
        xi_coll = front + 0.75 * (back - front)
        wake = np.array([-1.0, 0.0, 0.0])

    # (ns, nc) grids; panel index p = k * n_chord + m
    def points(x: np.ndarray, z: np.ndarray) -> np.ndarray:
        return np.stack((x, np.full_like(x, y0), z), axis=-1).reshape(-1, 3)

    zl = np.broadcast_to(zn[:-1, None], (n_span, n_chord))
    zr = np.broadcast_to(zn[1:, None], (n_span, n_chord))
    a = points(x_le - xi_bound[None, :] * cn[:-1, None], zl)
    b = points(x_le - xi_bound[None, :] * cn[1:, None], zr)
    # collocation: mean of the 3/4-chord points of the panel's two spanwise edges (AeroSandbox)
    xc = x_le - xi_coll[None, :] * 0.5 * (cn[:-1, None] + cn[1:, None])
    colloc = points(xc, 0.5 * (zl + zr))
    normal = np.zeros_like(a)
    normal[:, 1] = 1.0
    return Lattice(
        a=a,
        b=b,
        collocation=colloc,
        midpoint=0.5 * (a + b),
        normal=normal,
        wake_direction=wake,
        n_chord=int(n_chord),
        n_span=int(n_span),
        length_scale=planform.mean_aero_chord,
    )
