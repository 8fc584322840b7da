"""The surrogate's hinge moments for one lane or many: one compiled (numba) loop over lanes.

Per lane: the similarity coordinates (``surrogate.similarity``; two atan2, two sqrt), the range
check (``RANGE_TOL``), the cell location (s = asinh(x / scale) or s = x), the 16-corner
multilinear weights, the sum over the five table columns in corner order, ``Cf(Re)``
(``friction_coefficient_scalar``, compiled from its source) and ``Q_i = rho U^2 (A_i + Cf B_i)``.
The scalar backend (``SurrogateBackend.hinge_moments``) calls it on one lane, the batch lanes
(``SurrogateLanes``) on all of theirs: the same numbers.

Imported on first use by :class:`surrogate.backend.SurrogateLanes`, so that importing the
backend (the command line's start-up) does not import numba. The compiled code is cached next to
this file (``cache=True``); numba checks only this file's time stamp, so
:func:`orchestrator.compiled.refresh_cache` flushes the cache when the source of
``friction_coefficient_scalar`` or of ``surrogate.model`` changed too.
"""

from __future__ import annotations

import math

import numpy as np

from orchestrator.compiled import cached_njit, refresh_cache
from orchestrator.physics.aero import separated
from orchestrator.physics.aero.separated import friction_coefficient_scalar

from . import grid, model
from .grid import ASINH, HI, INV_SCALE, INV_STEP, LAST, LO, S_LO, TOL_HI, TOL_LO

_friction = cached_njit()(friction_coefficient_scalar)
_corner_factors = cached_njit()(grid.corner_factors)


@cached_njit(inline="always")
def _outside(x, axes):
    """A coordinate of x (4,) is outside the sampled range beyond its round-off margin."""
    out = False
    for d in range(4):
        if not (axes[TOL_LO, d] <= x[d] <= axes[TOL_HI, d]):
            out = True
    return out


@cached_njit(inline="always")
def _clamp(x, axes):
    """x (4,) := the nearest point of the sampled range (min(max(x, lo), hi) per coordinate)."""
    for d in range(4):
        if axes[LO, d] > x[d]:
            x[d] = axes[LO, d]
        if axes[HI, d] < x[d]:
            x[d] = axes[HI, d]


@cached_njit(inline="always")
def _cell(x, axes, cells, cell, frac):
    """The cell (``cell`` (4,)) of the coordinates x (4,) and the fractions (``frac`` (4,)) in
    it, in the axis coordinates s; False if a coordinate is nan."""
    for d in range(4):
        s = math.asinh(x[d] * axes[INV_SCALE, d]) if cells[ASINH, d] else x[d]
        u = (s - axes[S_LO, d]) * axes[INV_STEP, d]
        if u != u:
            return False
        i = int(u)
        i = cells[LAST, d] if i > cells[LAST, d] else (0 if i < 0 else i)
        cell[d] = i
        frac[d] = u - i
    return True


@cached_njit(inline="always")
def _corner_sum(table, cell, frac):
    """The five columns (A1, A2, B1, B2, G) at the point: the 16 corners of its cell in C
    order (axis 0 slowest), weight wa[axes 0, 1] * wb[axes 2, 3], summed in that order."""
    wa, wb = _corner_factors(frac[0], frac[1], frac[2], frac[3])
    A1 = A2 = B1 = B2 = G = 0.0
    i0, i1, i2, i3 = cell[0], cell[1], cell[2], cell[3]
    for d0 in range(2):
        for d1 in range(2):
            for d2 in range(2):
                for d3 in range(2):
                    wk = wa[2 * d0 + d1] * wb[2 * d2 + d3]
                    j0, j1, j2, j3 = i0 + d0, i1 + d1, i2 + d2, i3 + d3
                    A1 += wk * table[j0, j1, j2, j3, 0]
                    A2 += wk * table[j0, j1, j2, j3, 1]
                    B1 += wk * table[j0, j1, j2, j3, 2]
                    B2 += wk * table[j0, j1, j2, j3, 3]
                    G += wk * table[j0, j1, j2, j3, 4]
    return A1, A2, B1, B2, G


@cached_njit()
def lane_moments(lanes, Y, airspeed, rho, k_re, table, axes, cells, L, clamp):
    """Hinge moments of the lanes ``lanes`` (n,) (indices into the per-lane constants).

    Parameters
    ----------
    lanes : (n,) int array
        Per column of ``Y``, the index into ``airspeed``, ``rho`` and ``k_re``.
    Y : (>= 4, n) float array
        The lanes' states: rows theta1, theta2 [rad], omega1, omega2 [rad/s] (positive towards
        deployment).
    airspeed, rho, k_re : float arrays
        Per lane: airspeed V [m/s], air density [kg/m^3], and ``rho mean_chord / mu`` [s/m^2]
        (the Reynolds number per unit U G).
    table : (n1, n2, n3, n4, 5) float64 array
        The surrogate's columns A1, A2, B1, B2, G at the grid nodes (C-contiguous).
    axes : (7, 4) float64 array
        Per coordinate: lo - RANGE_TOL, hi + RANGE_TOL, lo, hi [rad], s of the first node,
        1 / node spacing in s, 1 / scale (rows ``TOL_LO`` ... ``INV_SCALE``).
    cells : (2, 4) int64 array
        Per coordinate: the last cell index (nodes - 2), 1 for an asinh axis.
    L : float
        The surrogate's reference length [m].
    clamp : bool
        ``out_of_range: clamp``: a lane outside the range is evaluated at the nearest point of
        the range; otherwise (``refuse``) its moments are nan.

    Returns
    -------
    Q : (2, n) float64
        Hinge moments [N*m] (axis 1, axis 2; positive towards deployment); nan for a refused
        lane, and for a clamped lane whose coordinates are nan.
    outside : (n,) bool
        The lane's coordinates are outside the sampled range (beyond ``RANGE_TOL``).
    X : (n, 4) float64
        The lanes' similarity coordinates (theta1, theta2, phi, chi) [rad], before clamping
        (phi = chi = 0 for a lane at U = 0, where Q = 0 and there is no range check).
    """
    n = lanes.shape[0]
    Q = np.empty((2, n))
    outside = np.zeros(n, dtype=np.bool_)
    X = np.empty((n, 4))
    x = np.empty(4)
    cell = np.empty(4, dtype=np.int64)
    frac = np.empty(4)
    for c in range(n):
        lane = lanes[c]
        V = airspeed[lane]
        a = L * Y[2, c]
        b = L * Y[3, c]
        hh = V * V + a * a
        U2 = hh + b * b
        x[0] = Y[0, c]
        x[1] = Y[1, c]
        if U2 == 0.0:
            x[2] = 0.0
            x[3] = 0.0
            X[c] = x
            Q[0, c] = 0.0
            Q[1, c] = 0.0
            continue
        x[2] = math.atan2(a, V)
        x[3] = math.atan2(b, math.sqrt(hh))
        X[c] = x
        outside[c] = _outside(x, axes)
        if outside[c] and clamp:
            _clamp(x, axes)
        if (outside[c] and not clamp) or not _cell(x, axes, cells, cell, frac):
            Q[0, c] = math.nan
            Q[1, c] = math.nan
            continue
        A1, A2, B1, B2, G = _corner_sum(table, cell, frac)
        U = math.sqrt(U2)
        cf = _friction(k_re[lane] * U * G)
        s = rho[lane] * U2
        Q[0, c] = s * (A1 + cf * B1)
        Q[1, c] = s * (A2 + cf * B2)
    return Q, outside, X


refresh_cache(__name__, (separated, model, grid))
