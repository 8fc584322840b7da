"""The strip nonlinearity of ``strips``, compiled: one loop for one state and for a batch.

Frame W, units and signs as in ``strips`` (whose module docstring states the model). The laws
are the Python functions of ``separated`` and ``yawed``, compiled here (numba, through
:mod:`orchestrator.compiled`, which flushes the cached kernel when one of their sources
changes); this module only strings them together per strip. ``PanelModel.evaluate`` (one state)
and ``PanelModel.evaluate_batch`` (many) both run :func:`blend`, so the two paths cannot drift.

Arrays (n states, ns strips)::

    att (n, ns, 6 or 12)  rho-less attached strip loads [F, M]: forward lattice, then reverse
    u (n, ns, 3)          local air velocity at the strips' mid-chord points [m/s]
    omega_z (n,)          pitch rate [rad/s]
    geo (7, ns)           chord, dz, z, x_mid, area [m, m^2], S_even, S_odd (``yawed``)
    force, moment (n, ns, 3), alpha, weight, q_in (n, ns)   outputs, per strip
    totals (n, 6)         outputs: the sums over the strips [F, M]
"""

from __future__ import annotations

import math

import numpy as np

from ...compiled import jit, refresh_cache
from . import separated, yawed

# compiled one by one, not inlined (numba's IR inlining doubled the first compilation, ~10 s,
# for a few percent of speed)
_normal = jit(separated.normal_coefficient)
_cp = jit(separated.cp_from_windward)
_interp = jit(separated.table_interp)
_measure = jit(separated.separation_measure)
_root_guess = jit(separated.root_guess)
_friction = jit(separated.friction_coefficient_scalar)
_flow = jit(yawed.planform_flow)
_seen = jit(yawed.seen_aspect_ratio)
_low_ar = jit(yawed.low_ar_normal)
_cp_planform = jit(yawed.planform_cp)

#: the rows of ``geo``
CHORD, DZ, Z, X_MID, AREA, S_EVEN, S_ODD = range(7)
#: the entries of ``prm`` (floats) and ``flags`` (booleans) of :func:`blend`
(CD90, K_SHAPE, SIN_LO, FORM_FACTOR, ASPECT_RATIO, YAW_RATIO, X_LE, Y0, MEAN_CHORD) = range(9)
PLANFORM, POST_STALL, SKIN_FRICTION, ROTATIONAL_CIRCULATION = range(4)


@jit
def blend(att, u, omega_z, rho, mu, geo, prm, flags, w_nodes, w_values, seen_nodes, lam_nodes,
          slope_nodes, stall_ar, stall_alpha, per_strip, force, moment, alpha, weight, q_in,
          totals):
    """Blend the attached and separated branches strip by strip (``strips.strip_loads``);
    writes the outputs in place: ``totals`` always, the per-strip arrays only if
    ``per_strip`` (a co-simulation needs the totals alone; the incidence's atan2 is a fifth
    of the blend). A strip with flow from the TE needs the reverse lattice's loads (``att``
    with 12 columns): raises ValueError otherwise."""
    n, ns = u.shape[0], u.shape[1]
    rev = att.shape[2] == 12
    cd90, k_shape, sin_lo = prm[CD90], prm[K_SHAPE], prm[SIN_LO]
    aspect_ratio, yaw = prm[ASPECT_RATIO], prm[YAW_RATIO]
    x_le, y0 = prm[X_LE], prm[Y0]
    planform, post_stall = flags[PLANFORM], flags[POST_STALL]
    area_sum = 0.0
    for j in range(ns):
        area_sum += geo[AREA, j]
    friction_scale = rho * prm[MEAN_CHORD] / (mu * area_sum)
    w_root = math.sqrt(w_nodes[0])   # the weight's nodes are squares of evenly spaced sines
    w_scale = (len(w_nodes) - 1) / (math.sqrt(w_nodes[len(w_nodes) - 1]) - w_root)
    ut_strip = np.empty(ns)
    for i in range(n):
        oz = omega_z[i]
        cf = 0.0
        if flags[SKIN_FRICTION]:  # one C_f per state: the area-weighted mean in-plane speed
            s = 0.0
            for j in range(ns):
                ut_strip[j] = math.sqrt(u[i, j, 0] * u[i, j, 0] + u[i, j, 2] * u[i, j, 2])
                s += ut_strip[j] * geo[AREA, j]
            cf = _friction(s * friction_scale)
        for m in range(6):
            totals[i, m] = 0.0
        for j in range(ns):
            ux, un, uz = u[i, j, 0], u[i, j, 1], u[i, j, 2]
            c, dz, z, area = geo[CHORD, j], geo[DZ, j], geo[Z, j], geo[AREA, j]
            uc = -ux
            fwd = uc >= 0.0
            if not (fwd or rev):
                raise ValueError("strip_loads: TE flow needs the reverse lattice's loads")
            o = 0 if fwd else 6
            q = 0.5 * rho * (uc * uc + un * un)
            a = c * dz
            w = 0.0
            wn = 0.0
            m_cp = 0.0
            if post_stall:
                x = _measure(un, uc, oz, c)
                w = _interp(x, w_nodes, w_values, False, _root_guess(x, w_root, w_scale))
            if w != 0.0:   # the separated branch (a weight of 0 adds nothing to any load)
                if planform:
                    nrm, sa, q2, c2, odd = _flow(ux, un, uz, cd90, k_shape)
                    if yaw <= 0.0 or uz * uz > yaw * (ux * ux):  # a seen AR below 2
                        seen = _seen(c2, aspect_ratio)
                        nrm = _low_ar(nrm, sa, q2, un, _interp(seen, seen_nodes, lam_nodes, True),
                                      _interp(seen, stall_ar, stall_alpha),
                                      _interp(seen, seen_nodes, slope_nodes, True))
                    n_sep = (rho * a) * nrm
                else:
                    sa = math.sin(math.atan2(abs(un), abs(uc)))   # of the folded incidence
                    sign = 1.0 if un > 0.0 else (-1.0 if un < 0.0 else 0.0)
                    n_sep = q * a * _normal(sa, cd90, k_shape) * sign
                if flags[ROTATIONAL_CIRCULATION]:
                    n_sep += (0.25 * math.pi * rho) * a * c * uc * oz
                xw = _cp(sa, sin_lo)
                if planform:   # the centre of pressure moves along the span too
                    xw, spread = _cp_planform(xw, c2, odd, geo[S_EVEN, j], geo[S_ODD, j])
                    n_sep *= spread
                x_cp = x_le - (xw if fwd else 1.0 - xw) * c
                m_rd = (-0.5 / 32.0 * rho * cd90) * oz * abs(oz) * c * c * c * c * dz
                wn = w * n_sep
                m_cp = x_cp * wn + w * m_rd
            v = 1.0 - w
            fx = fy = fz = mx = my = mz = 0.0
            if v != 0.0:   # else the attached loads weigh nothing (and may not be written)
                fx = rho * att[i, j, o] * v
                fy = rho * att[i, j, o + 1] * v
                fz = rho * att[i, j, o + 2] * v
                mx = rho * att[i, j, o + 3] * v
                my = rho * att[i, j, o + 4] * v
                mz = rho * att[i, j, o + 5] * v
            fy += wn
            mx -= z * wn
            mz += m_cp
            if flags[SKIN_FRICTION]:   # both faces, along the in-plane velocity
                f = (rho * prm[FORM_FACTOR]) * area * ut_strip[j] * cf
                sfx = f * ux
                sfz = f * uz
                fx += sfx
                fz += sfz
                mx += y0 * sfz
                my += z * sfx - geo[X_MID, j] * sfz
                mz -= y0 * sfx
            if per_strip:
                q_in[i, j] = q
                alpha[i, j] = math.atan2(un, uc)
                weight[i, j] = w
                force[i, j, 0] = fx
                force[i, j, 1] = fy
                force[i, j, 2] = fz
                moment[i, j, 0] = mx
                moment[i, j, 1] = my
                moment[i, j, 2] = mz
            totals[i, 0] += fx
            totals[i, 1] += fy
            totals[i, 2] += fz
            totals[i, 3] += mx
            totals[i, 4] += my
            totals[i, 5] += mz


refresh_cache(__name__, [separated, yawed])
