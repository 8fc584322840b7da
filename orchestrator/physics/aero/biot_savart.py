"""Biot-Savart kernel of unit-strength horseshoe vortices (vectorised numpy, any consistent frame).

A horseshoe ``j`` is the filament  infinity -> A_j -> B_j -> infinity, where both semi-infinite
legs are
parallel to the unit vector ``direction`` (the wake direction, pointing downstream). Its velocity at
a field point P per unit circulation (right-hand rule along the filament) is the sum of

- the bound segment A->B:  (r1 x r2) (|r1| + |r2|) / (4 pi |r1||r2| (|r1||r2| + r1.r2)),
- the leg from infinity into A:  (r1 x d) / (4 pi |r1| (|r1| - r1.d)),
- the leg from B out to infinity: (d x r2) / (4 pi |r2| (|r2| - r2.d)),

with r1 = P - A, r2 = P - B, d = ``direction`` (standard Katz & Plotkin 2001, sec. 10.4.5 form).
Each ``1/x`` is regularised as ``x / (x^2 + eps^2)`` so that a point lying on a filament line (the
self-induction of a bound leg at its own midpoint) gets zero instead of 0/0; ``eps`` is ``core``
times
the matching power of ``length_scale``, which changes regular values by ~core^2 relative.
"""

from __future__ import annotations

import numpy as np

_FOUR_PI = 4.0 * np.pi


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (faster than np.cross for large broadcast arrays)."""
    return np.stack(
        (
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ),
        axis=-1,
    )


def horseshoe_velocity(
    points: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    direction: np.ndarray,
    length_scale: float,
    core: float = 1e-10,
) -> np.ndarray:
    """Velocity induced at ``points`` (M,3) by unit horseshoes (A=``a`` (N,3), B=``b`` (N,3)).

    Returns an (M, N, 3) array: entry [i, j] is the velocity at point i per unit circulation of
    horseshoe j. ``direction`` (3,) is the unit wake direction (downstream).
    """
    d = np.asarray(direction, dtype=float)
    eps_leg = (core * length_scale**2) ** 2  # legs: denominators ~ length^2
    eps_bnd = (core * length_scale**4) ** 2  # bound segment: denominator ~ length^4
    r1 = points[:, None, :] - a[None, :, :]
    r2 = points[:, None, :] - b[None, :, :]
    n1 = np.sqrt(np.einsum("ijk,ijk->ij", r1, r1))
    n2 = np.sqrt(np.einsum("ijk,ijk->ij", r2, r2))

    # bound segment A -> B
    den_b = n1 * n2 * (n1 * n2 + np.einsum("ijk,ijk->ij", r1, r2))
    f_b = (n1 + n2) * den_b / (den_b * den_b + eps_bnd)
    v = _cross(r1, r2) * f_b[..., None]
    # leg infinity -> A and leg B -> infinity
    den_a = n1 * (n1 - r1 @ d)
    den_c = n2 * (n2 - r2 @ d)
    f_a = den_a / (den_a * den_a + eps_leg)
    f_c = den_c / (den_c * den_c + eps_leg)
    v += _cross(r1, np.broadcast_to(d, r1.shape)) * f_a[..., None]
    v -= _cross(r2, np.broadcast_to(d, r2.shape)) * f_c[..., None]
    v /= _FOUR_PI
    return v
