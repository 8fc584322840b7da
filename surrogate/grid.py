"""Uniform tensor-product grids and multilinear interpolation on them.

Two implementations of the same interpolant (tensor-product linear, i.e. what scipy's
``RegularGridInterpolator(method="linear")`` computes; the tests check both against it):

* :func:`interpolate` - numpy, many points at once (sampling, validation, calibration);
* :func:`scalar_interpolator` - one point per call with a handful of Python/numpy operations,
  for the co-simulation's one-state-per-step calls (~3 us; scipy's interpolator costs ~100 us
  per single-point call, more than the panel model itself).

Both expect points inside the grid: range handling (refuse or clamp) is the caller's job.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Axis:
    name: str
    lo: float
    hi: float
    n: int

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lo) and np.isfinite(self.hi) and self.hi > self.lo):
            raise ValueError(f"axis {self.name}: need finite lo < hi, got {self.lo}, {self.hi}")
        if int(self.n) != self.n or self.n < 2:
            raise ValueError(f"axis {self.name}: need at least 2 points, got {self.n}")

    @property
    def nodes(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, self.n)

    @property
    def step(self) -> float:
        return (self.hi - self.lo) / (self.n - 1)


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
            axes.append(Axis(a.name, a.lo, a.hi, (a.n - 1) // stride + 1))
        return Grid(tuple(axes))


def _cells(grid: Grid, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, step = grid.lo, np.array([a.step for a in grid.axes])
    u = (X - lo) / step
    i = np.clip(np.floor(u).astype(np.int64), 0, np.array(grid.shape) - 2)
    return i, u - i


def interpolate(grid: Grid, table: np.ndarray, X) -> np.ndarray:
    """Multilinear interpolation of ``table`` (grid.shape + (k,)) at X (n, ndim) -> (n, k)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    nd = len(grid.axes)
    k = table.shape[-1]
    flat = table.reshape(-1, k)
    strides = np.cumprod((grid.shape[1:] + (1,))[::-1])[::-1]
    i, f = _cells(grid, X)
    base = i @ strides
    out = np.zeros((len(X), k))
    for corner in range(1 << nd):
        bits = [(corner >> (nd - 1 - d)) & 1 for d in range(nd)]
        w = np.ones(len(X))
        off = 0
        for d, bit in enumerate(bits):
            w *= f[:, d] if bit else 1.0 - f[:, d]
            off += bit * strides[d]
        out += w[:, None] * flat[base + off]
    return out


def scalar_interpolator(grid: Grid, table: np.ndarray):
    """``f(x0, x1, x2, x3) -> list of k floats`` for a 4-D grid; points must lie inside."""
    if len(grid.axes) != 4:
        raise ValueError("the fast path is written for 4-D grids")
    T = np.ascontiguousarray(table, dtype=float)
    k = T.shape[-1]
    (lo0, lo1, lo2, lo3) = (a.lo for a in grid.axes)
    (iv0, iv1, iv2, iv3) = (1.0 / a.step for a in grid.axes)
    (m0, m1, m2, m3) = (a.n - 2 for a in grid.axes)
    array = np.array

    def f(x0: float, x1: float, x2: float, x3: float) -> list[float]:
        u = (x0 - lo0) * iv0
        i0 = int(u)
        if i0 > m0:
            i0 = m0
        f0 = u - i0
        u = (x1 - lo1) * iv1
        i1 = int(u)
        if i1 > m1:
            i1 = m1
        f1 = u - i1
        u = (x2 - lo2) * iv2
        i2 = int(u)
        if i2 > m2:
            i2 = m2
        f2 = u - i2
        u = (x3 - lo3) * iv3
        i3 = int(u)
        if i3 > m3:
            i3 = m3
        f3 = u - i3
        blk = T[i0:i0 + 2, i1:i1 + 2, i2:i2 + 2, i3:i3 + 2].reshape(16, k)
        g0 = 1.0 - f0
        g2 = 1.0 - f2
        g3 = 1.0 - f3
        a = g0 * (1.0 - f1)
        b = g0 * f1
        c = f0 * (1.0 - f1)
        d = f0 * f1
        e = g2 * g3
        g = g2 * f3
        h = f2 * g3
        j = f2 * f3
        w = array((a * e, a * g, a * h, a * j, b * e, b * g, b * h, b * j,
                   c * e, c * g, c * h, c * j, d * e, d * g, d * h, d * j))
        return (w @ blk).tolist()

    return f
