"""Tensor-product grids (uniform per axis in a warped coordinate) and multilinear interpolation.

Two implementations of the same interpolant (tensor-product linear in the axis coordinates
s, i.e. what scipy's ``RegularGridInterpolator(method="linear")`` computes on the s nodes):

* :func:`interpolate` - numpy, many points of an N-D grid at once (sampling, validation,
  calibration; checked against scipy), and :func:`resample`, its values at every node of
  another tensor grid, axis by axis;
* the co-simulation's lookup of the 4-D surrogate grid, compiled
  (:func:`surrogate.lane_kernel.lane_moments`, one lane or many; checked against
  :func:`interpolate`), from :func:`corner_factors` and the constants of :func:`pack_axes`.

:func:`interpolate` expects points inside the grid: range handling (refuse or clamp) is the
caller's job.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Axis:
    """Nodes uniform in the axis coordinate ``s = W(x)`` between ``W(lo)`` and ``W(hi)``, and
    interpolation linear in s: ``warp = "linear"``: s = x (uniform nodes); ``warp = "asinh"``:
    s = asinh(x / scale) (nodes densest at x = 0, spacing ~ sqrt(scale^2 + x^2)). A closed-form
    W keeps the one-point lookup to a few float operations."""

    name: str
    lo: float
    hi: float
    n: int
    warp: str = "linear"
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lo) and np.isfinite(self.hi) and self.hi > self.lo):
            raise ValueError(f"axis {self.name}: need finite lo < hi, got {self.lo}, {self.hi}")
        if int(self.n) != self.n or self.n < 2:
            raise ValueError(f"axis {self.name}: need at least 2 points, got {self.n}")
        if self.warp not in ("linear", "asinh"):
            raise ValueError(f"axis {self.name}: warp must be linear or asinh, got {self.warp}")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"axis {self.name}: scale must be > 0, got {self.scale}")

    def to_s(self, x):
        return np.arcsinh(np.asarray(x) / self.scale) if self.warp == "asinh" else np.asarray(x)

    def from_s(self, s):
        return self.scale * np.sinh(s) if self.warp == "asinh" else np.asarray(s)

    @property
    def s_lo(self) -> float:
        return float(self.to_s(self.lo))

    @property
    def s_hi(self) -> float:
        return float(self.to_s(self.hi))

    @property
    def step(self) -> float:
        """Node spacing in s."""
        return (self.s_hi - self.s_lo) / (self.n - 1)

    @property
    def nodes(self) -> np.ndarray:
        x = np.asarray(self.from_s(np.linspace(self.s_lo, self.s_hi, self.n)), dtype=float)
        x[0], x[-1] = self.lo, self.hi
        return x


@dataclass(frozen=True)
class Grid:
    axes: tuple[Axis, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.n for a in self.axes)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    @property
    def lo(self) -> np.ndarray:
        return np.array([a.lo for a in self.axes])

    @property
    def hi(self) -> np.ndarray:
        return np.array([a.hi for a in self.axes])

    def points(self) -> np.ndarray:
        """All nodes (size, ndim), C order (last axis fastest)."""
        mesh = np.meshgrid(*(a.nodes for a in self.axes), indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)

    def sub(self, stride: int) -> Grid:
        """Every ``stride``-th node of each axis (requires (n - 1) % stride == 0)."""
        axes = []
        for a in self.axes:
            if (a.n - 1) % stride:
                raise ValueError(f"axis {a.name}: {a.n} points is not 1 + a multiple of "
                                 f"{stride}")
            axes.append(Axis(a.name, a.lo, a.hi, (a.n - 1) // stride + 1, a.warp, a.scale))
        return Grid(tuple(axes))


def _cells(grid: Grid, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    i = np.empty(X.shape, dtype=np.int64)
    f = np.empty(X.shape)
    for d, a in enumerate(grid.axes):
        u = (a.to_s(X[:, d]) - a.s_lo) / a.step
        k = np.clip(np.floor(u).astype(np.int64), 0, a.n - 2)
        i[:, d] = k
        f[:, d] = u - k
    return i, f


def interpolate(grid: Grid, table: np.ndarray, X) -> np.ndarray:
    """Multilinear interpolation of ``table`` (grid.shape + (k,)) at X (n, ndim) -> (n, k)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    n, k = len(X), table.shape[-1]
    flat = table.reshape(-1, k)
    strides = np.cumprod((grid.shape[1:] + (1,))[::-1])[::-1]
    i, f = _cells(grid, X)
    # the 2^ndim corners of each point's cell, first axis slowest: weights (products of 1 - f
    # and f, axis by axis; built as (corners, n), points fastest) and offsets from the cell's
    # first node
    f = f.T
    w = np.stack((1.0 - f[0], f[0]))
    off = np.array([0, strides[0]])
    for d in range(1, len(grid.axes)):
        w = (w[:, None, :] * np.stack((1.0 - f[d], f[d]))[None, :, :]).reshape(-1, n)
        off = (off[:, None] + np.array([0, strides[d]])).reshape(-1)
    corners = np.take(flat, (i @ strides)[:, None] + off, axis=0)
    return np.einsum("nc,nck->nk", np.ascontiguousarray(w.T), corners)


def resample(grid: Grid, table: np.ndarray, target: Grid) -> np.ndarray:
    """``interpolate(grid, table, target.points())`` as an array of ``target.shape + (k,)``:
    the multilinear interpolant of ``table`` (``grid.shape + (k,)``) at every node of the
    tensor grid ``target``, computed axis by axis (on a tensor grid of points the multilinear
    interpolant is the product of one-dimensional ones: the same values to round-off, in
    ndim small matrix products instead of 2^ndim corner arrays of every point)."""
    out = np.asarray(table, dtype=float)
    for d, (a, b) in enumerate(zip(grid.axes, target.axes)):
        i, f = _cells(Grid((a,)), b.nodes[:, None])
        rows = np.arange(b.n)
        W = np.zeros((b.n, a.n))
        W[rows, i[:, 0]] += 1.0 - f[:, 0]
        W[rows, i[:, 0] + 1] += f[:, 0]
        out = np.moveaxis(np.tensordot(W, out, axes=([1], [d])), 0, d)
    return np.ascontiguousarray(out)


def corner_factors(f0: float, f1: float, f2: float, f3: float) -> tuple[tuple, tuple]:
    """The multilinear weights of a 4-D cell from the fractions f_d in [0, 1] of a point along
    each axis: corner (d0, d1, d2, d3) (0: the cell's first node, 1: its last) weighs
    ``wa[2 d0 + d1] * wb[2 d2 + d3]``; returns (wa, wb). (The surrogate's scalar backend, this
    module's fast path and the batch kernel, compiled, all use this one function.)"""
    g0 = 1.0 - f0
    g2 = 1.0 - f2
    g3 = 1.0 - f3
    wa = (g0 * (1.0 - f1), g0 * f1, f0 * (1.0 - f1), f0 * f1)
    wb = (g2 * g3, g2 * f3, f2 * g3, f2 * f3)
    return wa, wb


# rows of the ``axes`` (7, 4) array: per coordinate (theta1, theta2, phi, chi)
TOL_LO, TOL_HI, LO, HI, S_LO, INV_STEP, INV_SCALE = range(7)
# rows of the ``cells`` (2, 4) array: the last cell index (n - 2), 1 if s = asinh(x / scale)
LAST, ASINH = range(2)


def pack_axes(ax: dict[str, list], range_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """The ``axes`` (7, 4) and ``cells`` (2, 4) arguments of
    :func:`surrogate.lane_kernel.lane_moments` from the per-coordinate constants of
    ``surrogate.backend._axis_constants`` and the range's tolerance [rad]."""
    axes = np.empty((7, 4))
    axes[LO], axes[HI] = ax["lo"], ax["hi"]
    axes[TOL_LO], axes[TOL_HI] = axes[LO] - range_tol, axes[HI] + range_tol
    axes[S_LO], axes[INV_STEP], axes[INV_SCALE] = ax["s_lo"], ax["inv_step"], ax["inv_scale"]
    cells = np.empty((2, 4), dtype=np.int64)
    cells[LAST], cells[ASINH] = ax["last"], ax["asinh"]
    return axes, cells
