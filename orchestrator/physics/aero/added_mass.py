"""Added mass of the flat plate moving normal to itself (strip theory), wing frame W, SI units.

Per strip of chord c and width dz (2-D thin-plate potential flow, e.g. Newman, Marine
Hydrodynamics, 1977, sec. 4.13): added mass ``rho pi c^2 / 4 dz`` for normal translation of its
mid-chord point and added inertia ``rho pi c^4 / 128 dz`` for pitching about its mid-chord (about
z_w). Spanwise 3-D relief is neglected (conservative: it overestimates by a few per cent at AR ~6).

With the generalised acceleration ``a = [a_origin_w (3), omega_dot_w (3)]`` of the wing (inertial
acceleration of the W origin and angular acceleration, W axes), the reaction on the wing is
``[F; M_origin] = -M_a a`` with the symmetric positive semi-definite 6x6 matrix
``M_a = rho * sum_strips (m' J^T J + I' e e^T)``, ``J = [n^T, (r_mid x n)^T]``, ``e = [0,0,0,
0,0,1]``.
Only the acceleration term is modelled: the velocity-dependent Kirchhoff/Munk terms are left to the
quasi-steady branches. A dynamics model can add ``J_q^T M_a J_q`` to its mass matrix instead (then
do
not also pass accelerations to ``PanelModel.evaluate``, or the effect is counted twice).
"""

from __future__ import annotations

import numpy as np

from .lattice import StripGeometry


def added_mass_matrix_per_density(geo: StripGeometry) -> np.ndarray:
    """6x6 added-mass matrix about the W origin divided by the air density [m^3, m^4, m^5]."""
    n = np.array([0.0, 1.0, 0.0])
    r = geo.mid_points
    j = np.concatenate((np.broadcast_to(n, r.shape), np.cross(r, n)), axis=1)  # (ns, 6)
    m = 0.25 * np.pi * geo.chord**2 * geo.dz
    ma = np.einsum("k,ki,kj->ij", m, j, j)
    ma[5, 5] += np.sum(np.pi / 128.0 * geo.chord**4 * geo.dz)
    return ma
