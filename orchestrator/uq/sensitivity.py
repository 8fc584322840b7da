"""Variance-based (Sobol) sensitivity indices from a Saltelli design.

The design: two independent ``(n, d)`` matrices ``A`` and ``B`` of points in the unit
hypercube (the first and last ``d`` columns of one scrambled Sobol sequence in ``2 d``
dimensions, :func:`saltelli_design`) and the ``d`` matrices ``AB_i`` (``A`` with its column
``i`` taken from ``B``): ``n (d + 2)`` model runs in all. From the outputs ``f(A)``, ``f(B)``,
``f(AB_i)`` (Saltelli et al. 2010, Comput. Phys. Commun. 181, 259, table 2):

* first-order index ``S_i = mean(f(B) (f(AB_i) - f(A))) / V`` (Saltelli 2010, eq. (b));
* total index ``ST_i = mean((f(A) - f(AB_i))^2) / (2 V)`` (Jansen 1999, eq. (f));

with ``V`` the variance of the pooled ``f(A)``, ``f(B)``, and every output first centred on
their mean (which leaves the indices unchanged and keeps the first-order estimate's variance
from growing with the output's mean, as in SALib). Both estimators are unbiased for the
numerators and converge as ``n^-1/2`` (faster with quasi-random points). The stated error of
every index is a bootstrap confidence interval: the ``n`` rows of the design are resampled
with replacement ``n_boot`` times and the index recomputed; ``conf`` is the half-width of the
central ``level`` interval of those replicates (percentile method).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def saltelli_design(d: int, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The base matrices ``A``, ``B`` ((n, d) each, points in the open unit hypercube).

    Parameters
    ----------
    d : number of inputs (>= 1).
    n : base sample count (a power of two keeps the Sobol sequence balanced).
    seed : seed of the scrambling (``scipy.stats.qmc.Sobol``); the same seed gives the same
        points bit for bit.
    """
    from scipy.stats import qmc

    if d < 1 or n < 2:
        raise ValueError(f"need d >= 1 and n >= 2, got d={d}, n={n}")
    pts = qmc.Sobol(d=2 * d, scramble=True, seed=seed).random(n)
    return pts[:, :d], pts[:, d:]


def saltelli_matrix(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """All points to run, ``(n (d + 2), d)``: ``A``, then ``B``, then ``AB_1`` ... ``AB_d``."""
    n, d = A.shape
    blocks = [A, B]
    for i in range(d):
        AB = A.copy()
        AB[:, i] = B[:, i]
        blocks.append(AB)
    return np.vstack(blocks)


def split_outputs(y: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``f(A)`` (n,), ``f(B)`` (n,), ``f(AB)`` (d, n) from outputs in :func:`saltelli_matrix`
    order."""
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or len(y) % (d + 2):
        raise ValueError(f"need n (d + 2) outputs for d = {d}, got shape {y.shape}")
    n = len(y) // (d + 2)
    return y[:n], y[n:2 * n], y[2 * n:].reshape(d, n)


@dataclass(frozen=True)
class SobolIndices:
    """First-order ``S1`` and total ``ST`` indices (d,), their bootstrap half-widths
    ``S1_conf``, ``ST_conf`` (d,) at ``level``, the output variance ``variance`` and the base
    sample count ``n``. Indices are nan when the output does not vary (V = 0) or is not finite
    in every run."""

    S1: np.ndarray
    ST: np.ndarray
    S1_conf: np.ndarray
    ST_conf: np.ndarray
    variance: float
    n: int
    level: float


def _indices(yA, yB, yAB):
    V = np.var(np.concatenate([yA, yB], axis=-1), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        S1 = np.mean(yB[..., None, :] * (yAB - yA[..., None, :]), axis=-1) / V[..., None]
        ST = 0.5 * np.mean((yA[..., None, :] - yAB) ** 2, axis=-1) / V[..., None]
    return S1, ST


def sobol_indices(y: np.ndarray, d: int, *, n_boot: int = 500, level: float = 0.95,
                  seed: int = 0) -> SobolIndices:
    """Sobol indices of one output from its values on a Saltelli design.

    Parameters
    ----------
    y : (n (d + 2),) outputs in :func:`saltelli_matrix` order.
    d : number of inputs.
    n_boot : bootstrap replicates for the confidence half-widths.
    level : confidence level of the half-widths (0 < level < 1).
    seed : seed of the bootstrap resampling.
    """
    yA, yB, yAB = split_outputs(y, d)
    # centred (the indices do not change; the first-order estimate's variance does: without
    # it a large mean against a small spread swamps the estimate)
    shift = np.mean(np.concatenate([yA, yB])) if np.isfinite(y).all() else 0.0
    yA, yB, yAB = yA - shift, yB - shift, yAB - shift
    n = len(yA)
    nan = np.full(d, np.nan)
    if not (np.isfinite(y).all() and np.var(np.concatenate([yA, yB])) > 0):
        return SobolIndices(nan, nan, nan.copy(), nan.copy(), float("nan"), n, level)
    S1, ST = _indices(yA, yB, yAB)
    rows = np.random.default_rng(seed).integers(0, n, size=(n_boot, n))
    bS1, bST = _indices(yA[rows], yB[rows], yAB[:, rows].transpose(1, 0, 2))
    lo, hi = 50 * (1 - level), 50 * (1 + level)

    def half(b):
        b = np.where(np.isfinite(b), b, np.nan)  # a replicate with V = 0 has no index
        q = np.nanpercentile(b, [lo, hi], axis=0)
        return 0.5 * (q[1] - q[0])

    V = float(np.var(np.concatenate([yA, yB])))
    return SobolIndices(S1, ST, half(bS1), half(bST), V, n, level)
