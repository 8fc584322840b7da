"""Similarity coordinates of the quasi-steady hinge moments.

At a fixed pose (theta1, theta2) every velocity the panel model sees is linear in the three
speeds ``(V, a, b) = (airspeed, L omega1, L omega2)`` (``L`` a reference length, so ``a`` and
``b`` are the rate-induced speeds at that distance from the axes). Its pressure loads are
homogeneous of degree 2 in those speeds and its skin friction is ``Cf(Re)`` times a degree-2
term, with one Reynolds number per evaluation. So, exactly for the panel model::

    U   = sqrt(V^2 + a^2 + b^2)                      reference speed [m/s]
    phi = atan2(a, V)                 in [-pi/2, pi/2] for V >= 0 (axis-1 rate direction)
    chi = atan2(b, sqrt(V^2 + a^2))   in [-pi/2, pi/2]            (axis-2 rate direction)

    Q_i = rho U^2 [A_i(x) + Cf(Re) B_i(x)],   Re = rho U c G(x) / mu,   x = (theta1, theta2,
    phi, chi)

with ``Cf`` the kernel's flat-plate law and ``c`` the strips' mean chord (``G`` = area-weighted
mean in-plane speed at the strips' mid-chord points over U). The speed, the density and the
viscosity drop out of the tables: one surrogate serves every airspeed, and (phi, chi) are
bounded, so still air (V = 0: phi = +-pi/2 or the pole chi = +-pi/2) and fast rates never leave
the coordinate box. Inverse: V = U cos(chi) cos(phi), a = U cos(chi) sin(phi), b = U sin(chi).
U = 0 (no flow, no motion) gives Q = 0.
"""

from __future__ import annotations

import numpy as np

COORDS = ("theta1", "theta2", "phi", "chi")
UNITS = ("rad", "rad", "rad", "rad")


def to_similarity(q, qd, airspeed, L: float):
    """(X (n,4) = theta1, theta2, phi, chi; U (n,)) for q, qd (n,2) and airspeed (n,)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qd = np.atleast_2d(np.asarray(qd, dtype=float))
    V = np.broadcast_to(np.asarray(airspeed, dtype=float), (len(q),))
    a = L * qd[:, 0]
    b = L * qd[:, 1]
    h = np.hypot(V, a)
    X = np.column_stack((q[:, 0], q[:, 1], np.arctan2(a, V), np.arctan2(b, h)))
    return X, np.hypot(h, b)


def from_similarity(X, U, L: float):
    """(q (n,2), qd (n,2), airspeed (n,)) of similarity coordinates X (n,4) at speeds U (n,)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    U = np.broadcast_to(np.asarray(U, dtype=float), (len(X),))
    phi, chi = X[:, 2], X[:, 3]
    V = U * np.cos(chi) * np.cos(phi)
    qd = np.column_stack((U * np.cos(chi) * np.sin(phi) / L, U * np.sin(chi) / L))
    return X[:, :2].copy(), qd, V
