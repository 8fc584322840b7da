"""Static (and steady-rotation) polar of a ``PanelModel`` in uniform flow, wing frame W, SI units.

Convention (chosen so that positive alpha gives lift toward +y_w, the standard airfoil sense):
the air velocity relative to the W origin is ``V * (-cos a, +sin a, 0)``: it comes from the LE
(moves toward -x_w) and, for a > 0, moves toward +y_w, so the plate is pushed toward +y_w.
a = 90 deg is face-on with the air moving along +y_w, a = 180 deg is edge-on with flow from the TE.

Coefficients on the dynamic pressure q = 0.5 rho V^2 and the planform area S:

- CN = F_y / (q S) (normal, +y_w), CL = F . (sin a, cos a, 0) / (q S) (normal to the wind, in the
  x-y plane, +y_w at a = 0), CD = F . (-cos a, sin a, 0) / (q S) (along the wind);
- CM = M_z,ref / (q S c_mac): pitching moment (+ = nose up, LE toward +y_w) about the spanwise line
  (parallel to z_w) through x_w = x_le - c_mac / 4, y_w = y_plane, i.e. the quarter chord of the
  mean
  aerodynamic chord measured from the (unswept) LE; for a rectangular wing the root quarter-chord
  line;
- x_cp_over_c = (x_le - x_cp) / c_mac with x_cp = (M_z + y_plane F_x) / F_y the chordwise position
  of
  the resultant normal force (nan where F_y = 0).

The returned dict also holds ``force_w`` (n,3), ``moment_w`` (n,3) about the W origin and the air
velocities ``v_air_w`` (n,3), so callers can form hinge moments with ``panel.hinge_moment``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .panel import PanelModel


def uniform_flow(alpha_rad: np.ndarray, V: float) -> np.ndarray:
    """(n,3) air velocity in W for incidence ``alpha_rad`` (see the module convention)."""
    a = np.asarray(alpha_rad, dtype=float).reshape(-1)
    return V * np.column_stack((-np.cos(a), np.sin(a), np.zeros_like(a)))


def static_polar(
    model: PanelModel,
    alpha_deg: Any,
    V: float,
    rho: float,
    mu: float,
    rate_w: Any = None,
) -> dict[str, np.ndarray]:
    """Polar over ``alpha_deg`` at airspeed ``V`` [m/s]; ``rate_w`` (3,) optional steady rotation
    [rad/s, W axes, about the W origin]. Returns arrays CL, CD, CN, CM, x_cp_over_c, alpha_deg,
    force_w, moment_w, v_air_w."""
    if not V > 0.0:
        raise ValueError("static_polar needs V > 0 (coefficients are on 0.5 rho V^2)")
    adeg = np.asarray(alpha_deg, dtype=float).reshape(-1)
    a = np.radians(adeg)
    v = uniform_flow(a, V)
    w = np.zeros_like(v) if rate_w is None else np.broadcast_to(np.asarray(rate_w, float), v.shape)
    force, moment = model.evaluate_batch(v, w, rho, mu)
    pf = model.planform
    qs = 0.5 * rho * V * V * pf.area
    c = pf.mean_aero_chord
    x_le, y0, _ = pf.root_le
    lift_dir = np.column_stack((np.sin(a), np.cos(a), np.zeros_like(a)))
    drag_dir = v / V
    x_ref = x_le - 0.25 * c
    # moment about the reference line: M_z - (r_ref x F)_z with r_ref = (x_ref, y0, *)
    m_ref = moment[:, 2] - (x_ref * force[:, 1] - y0 * force[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cp = (moment[:, 2] + y0 * force[:, 0]) / force[:, 1]
        xcp_c = np.where(force[:, 1] != 0.0, (x_le - x_cp) / c, np.nan)
    return {
        "alpha_deg": adeg,
        "CL": np.sum(force * lift_dir, axis=1) / qs,
        "CD": np.sum(force * drag_dir, axis=1) / qs,
        "CN": force[:, 1] / qs,
        "CM": m_ref / (qs * c),
        "x_cp_over_c": xcp_c,
        "force_w": force,
        "moment_w": moment,
        "v_air_w": v,
    }
