"""Tensor-product grids (uniform per axis in a warped coordinate) and multilinear interpolation.

Two implementations of the same interpolant (tensor-product linear in the axis coordinates
s, i.e. what scipy's ``RegularGridInterpolator(method="linear")`` computes on the s nodes; the
tests check both against it):

* :func:`interpolate` - numpy, many points at once (sampling, validation, calibration), and
  :func:`resample`, its values at every node of another tensor grid, axis by axis;
* :func:`scalar_interpolator` - one point per call with a handful of Python/numpy operations,
  for the co-simulation's one-state-per-step calls (~3 us; scipy's interpolator costs ~100 us
  per single-point call, more than the panel model itself).

Both expect points inside the grid: range handling (refuse or clamp) is the caller's job.
"""

from __future__ import annotations

import math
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


def locator(a: Axis):
    """``loc(x) -> (i, f)``: the cell of x on the axis and the fraction (in s) in it."""
    lo, iv, m = a.s_lo, 1.0 / a.step, a.n - 2
    if a.warp == "asinh":
        asinh, inv_scale = math.asinh, 1.0 / a.scale

        def loc(x: float) -> tuple[int, float]:
            u = (asinh(x * inv_scale) - lo) * iv
            i = int(u)
            i = m if i > m else (0 if i < 0 else i)
            return i, u - i

        return loc

    def loc(x: float) -> tuple[int, float]:
        u = (x - lo) * iv
        i = int(u)
        i = m if i > m else (0 if i < 0 else i)
        return i, u - i

    return loc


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


def scalar_interpolator(grid: Grid, table: np.ndarray):
    """``f(x0, x1, x2, x3) -> list of k floats`` for a 4-D grid; points must lie inside."""
    if len(grid.axes) != 4:
        raise ValueError("the fast path is written for 4-D grids")
    T = np.ascontiguousarray(table, dtype=float)
    k = T.shape[-1]
    l0, l1, l2, l3 = (locator(a) for a in grid.axes)
    array = np.array

    def f(x0: float, x1: float, x2: float, x3: float) -> list[float]:
        i0, f0 = l0(x0)
        i1, f1 = l1(x1)
        i2, f2 = l2(x2)
        i3, f3 = l3(x3)
        blk = T[i0:i0 + 2, i1:i1 + 2, i2:i2 + 2, i3:i3 + 2].reshape(16, k)
        (a, b, c, d), (e, g, h, j) = corner_factors(f0, f1, f2, f3)
        w = array((a * e, a * g, a * h, a * j, b * e, b * g, b * h, b * j,
                   c * e, c * g, c * h, c * j, d * e, d * g, d * h, d * j))
        return (w @ blk).tolist()

    return f
