"""Empirical laws of the separated-flow (post-stall) branch of a flat plate, and the stall blend.

Angles in radians. ``alpha_f`` is the *folded* incidence in [0, pi/2]: the angle between the local
in-plane (chordwise-normal) velocity and the plate, regardless of which edge faces the flow.
Coefficients are per unit in-plane dynamic pressure 0.5*rho*(u_c^2 + u_n^2) and per strip area.

Sources (see ``docs/aero-sources.md`` in the repository):

- C_D90 of a finite plate: Viterna & Corrigan (1982) C_D,max = 1.11 + 0.018 AR (2-D limit 2.01),
  as implemented in WISDEM/AirfoilPreppy; AR 5.7 -> 1.21, inside the recommended 1.20 +- 0.05 band
  (Matthews, Aeronautical Engineer's Data Book Fig. 5.13: AR 1 -> 1.17, 2-D -> 1.98).
- Post-stall normal force: the Lindenburg (ECN-RX--01-004) family
  C_N = C_D90 sin a / (k + (1 - k) sin a), resultant normal to the plate (Ortiz, Rival & Wood 2015).
  Lindenburg's 2-D airfoil value k = 0.56 puts C_N far below the attached VLM value at stall, which
  would make a stall drop; here ``k`` is fitted so the law passes through the wing's own attached
  C_N at the stall angle (``fit_shape_k``), which makes C_N(alpha) continuous and monotone.
- Centre of pressure: x_cp/c = 0.25 + 0.25 s(alpha) from the windward edge, s rising 0 -> 1 from
  the start of the blend to 90 deg, linear in sin(alpha) with its starting corner rounded to C1
  (AirfoilPreppy's C_M extrapolation also reaches 0.5c at 90 deg).
- Skin friction: flat-plate laminar (Blasius 1.328/sqrt(Re)) or mixed laminar-turbulent
  (Prandtl-Schlichting 0.074 Re^-0.2 - 1742/Re, transition at Re 5e5; Schlichting, Boundary-Layer
  Theory, ch. 21), whichever is larger, per face,
  with Hoerner's thickness form factor 1 + 2 t/c + 60 (t/c)^4.
"""

from __future__ import annotations

import math

import numpy as np


def cd90_finite_ar(aspect_ratio: float) -> float:
    """Normal-force coefficient of a flat plate face-on, finite AR (Viterna & Corrigan 1982)."""
    return float(min(1.11 + 0.018 * aspect_ratio, 2.01))


def normal_coefficient(sin_alpha: float, cd90: float, k: float) -> float:
    """Separated-branch normal-force coefficient C_N >= 0 of ``sin_alpha`` = sin(alpha_f),
    monotone, C_N(90 deg) = cd90 (floats or arrays alike)."""
    return cd90 * sin_alpha / (k + (1.0 - k) * sin_alpha)


def fit_shape_k(alpha_stall: float, cn_stall: float, cd90: float) -> float:
    """k such that ``normal_coefficient(alpha_stall) == cn_stall`` (clipped to [0.02, 1])."""
    sa = np.sin(alpha_stall)
    k = sa * (cd90 / max(cn_stall, 1e-9) - 1.0) / (1.0 - sa)
    return float(np.clip(k, 0.02, 1.0))


def smoothstep(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """C1 cubic blend weight: 0 below ``lo``, 1 above ``hi``, monotone in between."""
    t = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


#: nodes of the separation-weight table (uniform in sin(alpha) over the blend window)
WEIGHT_TABLE_NODES = 401


def separation_weight_table(alpha_lo: float, alpha_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """(sin^2(alpha) nodes, weights) of the blend: a cubic smoothstep in sin(alpha), exactly 0 at
    ``alpha_lo`` and 1 at ``alpha_hi`` (radians), sampled on nodes uniform in sin(alpha). The
    separation weight of a strip is :func:`table_interp` of sin^2 of its folded incidence in it
    (0 below the window, 1 above, monotone and continuous; the interpolation departs from the
    cubic by < 1e-5).

    A smoothstep in sin(alpha) keeps the blended C_N monotone for AR 2-15 (one in sin^2 steepens
    the upper half of the window and makes a small stall dip for AR >= 8).
    """
    s = np.linspace(math.sin(alpha_lo), math.sin(alpha_hi), WEIGHT_TABLE_NODES)
    return s * s, smoothstep(s, s[0], s[-1])


def separation_measure(un: float, uc: float, omega_z: float, chord: float) -> float:
    """What the separation weight of a strip is read at (:func:`separation_weight_table`):
    sin^2 of its folded incidence, with the pitch rate's normal velocity averaged over the
    chord, ``pw / (pw + uc^2)``, ``pw = un^2 + (omega_z c)^2 / 12`` (``un`` normal and ``uc``
    chordwise air velocity [m/s], ``omega_z`` pitch rate [rad/s], ``chord`` [m]). At or above
    the table's last node the weight is 1: the strip's attached loads weigh nothing."""
    pw = un * un + (omega_z * chord) * (omega_z * chord) / 12.0
    return pw / (pw + uc * uc + 1e-300)


def table_interp(x: float, nodes: np.ndarray, values: np.ndarray, even: bool = False,
                 guess: int = -1) -> float:
    """``np.interp`` of one float in a table with increasing ``nodes``: the lookup of every
    tabulated law (the separation weight of ``separation_weight_table``, and the ``yawed``
    tables), written out so that it compiles to a short loop; held at the end values outside
    the nodes. ``even``: the nodes are evenly spaced (a linspace), so x's interval is first
    guessed from x and checked (the same interval, in a division instead of ~9 halvings);
    ``guess`` >= 0: the caller's guess of the interval, checked the same way (the separation
    weight's sin^2 nodes: :func:`root_guess`)."""
    last = len(nodes) - 1
    if x <= nodes[0]:
        return values[0]
    if x >= nodes[last]:
        return values[last]
    lo = -1
    if even:
        guess = int((x - nodes[0]) / (nodes[last] - nodes[0]) * last)
    if even or guess >= 0:   # the guess is right, or one off by rounding
        g = min(guess, last - 1)
        if nodes[g] <= x < nodes[g + 1]:
            lo = g
        elif g + 1 < last and nodes[g + 1] <= x < nodes[g + 2]:
            lo = g + 1
        elif g > 0 and nodes[g - 1] <= x < nodes[g]:
            lo = g - 1
    if lo < 0:
        # bisection for the last node at or below x, in a fixed number of halvings whose
        # choice is a select, not a branch (a branch per halving mispredicts half the time)
        lo, size = 0, last + 1
        while size > 1:
            half = size >> 1
            lo = lo + half if nodes[lo + half] <= x else lo
            size -= half
    hi = lo + 1
    t = (x - nodes[lo]) / (nodes[hi] - nodes[lo])
    return values[lo] + t * (values[hi] - values[lo])


def root_guess(x: float, root_lo: float, scale: float) -> int:
    """The interval of ``x`` in a table whose nodes are the squares of evenly spaced values
    from ``root_lo`` >= 0 (``scale``: intervals per unit of those values), as a guess for
    :func:`table_interp` (which checks it): 0 for x below the first node or not a number."""
    u = (math.sqrt(x) - root_lo) * scale if x > root_lo * root_lo else 0.0
    return int(u) if u < 1e9 else 0


#: half width of the quadratic rounding of the centre-of-pressure ramp's start (ramp units)
CP_RAMP_ROUNDING = 0.05


def cp_from_windward(sin_alpha: float, sin_lo: float, eps: float = CP_RAMP_ROUNDING) -> float:
    """Separated-branch centre of pressure, fraction of chord from the windward edge, for one
    incidence: 0.25 at the blend's start (``sin_lo`` = sin(alpha_lo)), rising linearly in
    ``sin_alpha`` to 0.5 at 90 deg (sin <= 1 keeps it <= 0.5).

    The ramp ``x = (sin_alpha - sin_lo) / (1 - sin_lo)`` enters as max(x, 0) with its corner
    rounded, (x + eps)^2 / (4 eps) for |x| < eps, so the law is C1 (above the linear law by at
    most eps/16 of the chord). A corner in a load law is a slope discontinuity of the hinge
    moment: integrated across it, the coupling's trapezoidal load keeps an O(dt^2) error whose
    constant depends on where the corner falls in the step, so the error ratio per halving of
    dt never settles at 4.
    """
    x = (sin_alpha - sin_lo) / (1.0 - sin_lo)
    ramp = max(x, 0.0) if abs(x) >= eps else (x + eps) * (x + eps) / (4.0 * eps)
    return 0.25 + 0.25 * ramp


def friction_coefficient(reynolds: np.ndarray) -> np.ndarray:
    """Skin-friction coefficient of one face of a flat plate; Re is floored at 1 (the force goes as
    Cf u^2, so it still vanishes with the speed)."""
    re = np.maximum(reynolds, 1.0)
    return np.maximum(1.328 / np.sqrt(re), 0.074 * re**-0.2 - 1742.0 / re)


def friction_coefficient_scalar(reynolds: float) -> float:
    """``friction_coefficient`` for one Python float (fast path)."""
    re = reynolds if reynolds > 1.0 else 1.0
    return max(1.328 / math.sqrt(re), 0.074 * re**-0.2 - 1742.0 / re)


def form_factor(thickness_ratio: float) -> float:
    """Hoerner's thickness form factor for skin-friction drag of a section."""
    t = thickness_ratio
    return 1.0 + 2.0 * t + 60.0 * t**4
