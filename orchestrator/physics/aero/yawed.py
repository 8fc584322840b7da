"""The ``planform`` separated-flow law: a flat plate in yawed flow, as the flow sees it.

Frame W and units as in ``planform`` (x_w chordwise toward the LE, y_w the plate normal, z_w
spanwise toward the tip; SI, angles in radians). Per strip, with ``u = (u_x, u_n, u_z)`` the
local air velocity relative to the wing at the strip's mid-chord point:

- true incidence ``a``: the angle between ``u`` and the plate plane,
  ``sin a = |u_n| / |u|``; the normal force is referred to the whole dynamic pressure
  ``0.5 rho |u|^2`` (the ``independence`` law of ``separated`` drops ``u_z`` from both);
- in-plane flow direction: ``cos^2 psi = u_x^2 / (u_x^2 + u_z^2)`` (0 yaw: chordwise flow,
  ``psi = 90 deg``: flow along the span), and the aspect ratio of the plate as that flow sees it,
  ``A(psi) = AR cos^2 psi + sin^2 psi / AR`` (span across the flow over length along it,
  interpolated in the in-plane dynamic-pressure fractions: ``AR`` chordwise, ``1/AR`` spanwise);
- ``C_N = C_N,hi + lam (1 - s) (C_N,lo - C_N,hi)``, with ``lam = 1 - smoothstep(A; 1, 2)``:
  a plate seen with ``A >= 2`` takes the wing's own chordwise law ``C_N,hi``
  (``separated.normal_coefficient`` at the true incidence, stall at 12 deg); one seen with
  ``A <= 1`` stalls late (the window A = 1-2 is a choice: the low-AR data used here cover
  AR 0.5-1; ``lam`` and ``K_p`` are tabulated in A, ``_seen_table``) and takes the
  low-aspect-ratio plate law (Polhamus' decomposition: the slender-wing potential term with
  Helmbold's slope, plus the side edges' vortex lift with the suction analogy's slender-wing
  constant ``K_v = pi``)

      C_N,lo = K_p(A) sin a' cos a' + K_v sin^2 a',  K_p(A) = 2 pi A / (2 + sqrt(A^2 + 4)),

  at ``a' = min(a, alpha_m(A))``: up to the low-AR plate's stall ``alpha_m`` (Torres & Mueller:
  35, 33, 28 deg at AR 0.5, 0.75, 1; linear in between, held outside) and held there past it
  (low-AR plates keep their normal force past the angle of most lift), while ``s``, a cubic
  smoothstep in ``a`` from ``alpha_m`` to 90 deg, passes the law to the wing's ``C_N,hi``;
  face-on the law is the wing's, so face-on it does not depend on the flow direction;
- centre of pressure: the plate's own law along the flow direction, ``x_w(a)`` =
  ``separated.cp_from_windward(a)`` of the plate's length from its windward edge (c/4 at the
  stall, c/2 face-on), projected on both in-plane axes with the dynamic-pressure fractions:
  on the chord at ``1/2 - (1/2 - x_w) cos^2 psi`` from the windward chord edge; on the span as a
  load distribution ``1 + t (sin^2 psi S_even(z) + sign(u_z) sin^2 psi S_odd(z))`` with
  ``t = 4 (1/2 - x_w)``, whose centroid lies ``(1/2 - x_w) sin^2 psi`` of the span from mid-span
  toward the windward end (the root if ``u_z > 0``). ``S_even``, ``S_odd``
  (``span_shapes``) are the even and odd parts of ``3 (1 - zeta)^2 - 1``, ``zeta`` the distance
  from the windward end over the span: a non-negative distribution for every ``t <= 1`` with its
  centroid at ``(1 - t/2) / 2``; it moves the load along the span and keeps its total.

At zero yaw (``u_z = 0``) on a wing of ``AR >= 2`` (the paper's is 5.7) ``lam = 0`` and the law is
the ``independence`` law to round-off (a plate of AR < 2 is a low-AR plate at any yaw); face-on
both parts give ``C_D90`` at mid-chord, so the result does not depend on the direction of the
(vanishing) in-plane flow; ``lam``, ``cos^2 psi`` and ``sin^2 psi sign(u_z)`` are continuous in
``u``, so the loads are continuous across every yaw and incidence.

Sources: docs/aero-sources.md (Helmbold, Polhamus' decomposition and suction analogy, Torres &
Mueller's stall angles) and validation/plates/.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from .separated import smoothstep

#: selectable separated-flow laws (``backend.separated``)
SEPARATED_LAWS = ("independence", "planform")
#: the default law (of ``PanelModel`` and of a spec's ``backend.separated``)
DEFAULT_SEPARATED = "planform"
#: stall incidence of low-aspect-ratio plates against aspect ratio (Torres & Mueller 2004, as
#: in validation/plates/low_ar_lift.csv: alpha_m of AR 0.5, 0.75, 1) [-], [rad]
LOW_AR_STALL = (np.array([0.5, 0.75, 1.0]), np.radians([35.0, 33.0, 28.0]))
#: vortex-lift constant of the low-AR plate's side edges: the suction analogy's slender limit
VORTEX_LIFT = math.pi
#: seen aspect ratios between which the law passes from the low-AR plate to the wing's law
LOW_AR_BLEND = (1.0, 2.0)


def helmbold_slope(aspect_ratio: np.ndarray) -> np.ndarray:
    """Helmbold's lift slope of a flat rectangular wing [1/rad] for aspect ratio(s) > 0."""
    return 2.0 * np.pi * aspect_ratio / (2.0 + np.sqrt(aspect_ratio * aspect_ratio + 4.0))


def span_shapes(z: np.ndarray, dz: np.ndarray, area: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(S_even, S_odd) (ns,) of the strips at mid-span ``z`` [m], widths ``dz`` [m], areas
    ``area`` [m^2]: the even and odd parts (about mid-span) of ``3 (1 - zeta)^2 - 1`` with
    ``zeta = (z - z_root) / span``, each less its area-weighted mean (so a distribution
    ``1 + t S`` keeps the total load on any strip spacing)."""
    root = float(np.min(z - 0.5 * dz))
    span = float(np.max(z + 0.5 * dz)) - root
    zeta = (z - root) / span
    even = 1.5 * ((1.0 - zeta) ** 2 + zeta * zeta) - 1.0
    odd = 1.5 * (1.0 - 2.0 * zeta)
    mean = area / area.sum()
    return even - even @ mean, odd - odd @ mean


def seen_aspect_ratio(cos2_psi, aspect_ratio: float):
    """The aspect ratio of the plate as air flowing in its plane at angle ``psi`` to the chord
    sees it: ``A cos^2 psi + sin^2 psi / A`` (span over length along the flow; ``A`` the
    plate's span / chord; ``cos2_psi`` 1 for chordwise flow or none in the plane)."""
    inv = 1.0 / aspect_ratio
    return (aspect_ratio - inv) * cos2_psi + inv


def planform_flow(ux: float, un: float, uz: float, cd90: float,
                  k_shape: float) -> tuple[float, float, float, float, float]:
    """The flow terms of the ``planform`` law at one strip, and its normal force at a seen
    aspect ratio of 2 or more (the wing's own chordwise law at the true incidence).

    Parameters
    ----------
    ux, un, uz : local air velocity relative to the wing at the strip's mid-chord point, W
        axes [m/s].
    cd90, k_shape : face-on coefficient and shape of the wing's chordwise law
        (``separated.normal_coefficient``).

    Returns
    -------
    (n, sin_a, q2, cos2_psi, sin2_psi_signed) : ``n`` the normal force per unit density and
    strip area, signed along +y_w, ``0.5 |u|^2 C_N sign(u_n)`` [m^2/s^2]; ``sin_a`` the sine of
    the true incidence; ``q2 = |u|^2``; ``cos2_psi`` cos^2 of the in-plane flow direction (1 with
    no in-plane flow); ``sin2_psi_signed`` ``sin^2 psi sign(u_z)``.
    """
    ux2 = ux * ux
    uz2 = uz * uz
    ut2 = ux2 + uz2
    q2 = ut2 + un * un
    umag = math.sqrt(q2)
    sa = abs(un) / (umag + 1e-300)
    ut2 += 1e-300
    n = (0.5 * cd90) * un * umag / (k_shape + (1.0 - k_shape) * sa)
    return n, sa, q2, (ux2 + 1e-300) / ut2, uz * abs(uz) / ut2


def low_ar_normal(n_wing: float, sin_a: float, q2: float, un: float, lam: float,
                  stall: float, slope: float) -> float:
    """The ``planform`` law's normal force (per unit density and strip area, as ``n_wing`` of
    :func:`planform_flow`) where the plate is seen with an aspect ratio A whose tables
    (:func:`planform_tables`) give ``lam`` (the low-AR plate's share), ``stall`` (its stall
    incidence alpha_m [rad]) and ``slope`` (Helmbold's K_p): the low-AR plate law blended in
    with ``lam (1 - s)`` (module docstring)."""
    sh = min(sin_a, 1.0)
    a = math.asin(sh)
    if a < stall:   # sin and cos of a itself (a < 35 deg: 1 - sh^2 keeps its digits)
        ch = math.sqrt(1.0 - sh * sh)
    else:   # the low-AR plate's law is held at its stall and passes to the wing's by face-on
        t = (a - stall) / (0.5 * math.pi - stall)
        lam *= 1.0 - t * t * (3.0 - 2.0 * t)   # times the low-AR plate's share
        sh, ch = math.sin(stall), math.cos(stall)
    low_ar = slope * ch + VORTEX_LIFT * sh
    sign = 1.0 if un > 0.0 else (-1.0 if un < 0.0 else 0.0)
    low_ar *= sh * (0.5 * sign) * q2   # 0.5 |u|^2 sign(u_n) C_N,lo
    return n_wing + lam * (low_ar - n_wing)


#: nodes of the tables in the seen aspect ratio (``_seen_table``)
SEEN_TABLE_NODES = 401


@functools.lru_cache(maxsize=64)
def _seen_table(aspect_ratio: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(seen AR nodes from the smaller of AR and 1/AR to ``LOW_AR_BLEND[1]``, lam, Helmbold
    slope): linear interpolation in it departs from the formulas by < 1e-5 (above the last node
    lam is 0)."""
    lo = min(aspect_ratio, 1.0 / aspect_ratio, LOW_AR_BLEND[0])
    seen = np.linspace(lo, LOW_AR_BLEND[1], SEEN_TABLE_NODES)
    return seen, 1.0 - smoothstep(seen, *LOW_AR_BLEND), helmbold_slope(seen)


def yaw_ratio(aspect_ratio: float) -> float:
    """(u_z / u_x)^2 above which the seen aspect ratio is below ``LOW_AR_BLEND[1]``, so
    :func:`low_ar_normal` acts (0 when the wing's own aspect ratio is below it: the branch may
    act at any yaw)."""
    hi = LOW_AR_BLEND[1]
    if aspect_ratio <= hi or aspect_ratio <= 1.0:
        return 0.0
    c2 = (hi - 1.0 / aspect_ratio) / (aspect_ratio - 1.0 / aspect_ratio)
    return (1.0 - c2) / c2


class PlanformTables(NamedTuple):
    """The tables of the ``planform`` law of one wing (:func:`planform_tables`)."""

    yaw_ratio: float
    seen_nodes: np.ndarray
    lam_nodes: np.ndarray
    slope_nodes: np.ndarray
    stall_ar: np.ndarray
    stall_alpha: np.ndarray


@functools.lru_cache(maxsize=64)
def planform_tables(aspect_ratio: float) -> PlanformTables:
    """:class:`PlanformTables` of a wing of span / chord ``aspect_ratio``."""
    return PlanformTables(yaw_ratio(aspect_ratio), *_seen_table(aspect_ratio), *LOW_AR_STALL)


def planform_cp(xw: float, cos2_psi: float, sin2_psi_signed: float, s_even: float,
                s_odd: float) -> tuple[float, float]:
    """Centre of pressure of the ``planform`` law in both in-plane axes, at one strip.

    ``xw``: the plate's centre of pressure along the flow, fraction of its length from the
    windward edge (``separated.cp_from_windward`` of the true incidence); ``cos2_psi``,
    ``sin2_psi_signed`` from :func:`planform_flow`; ``s_even``, ``s_odd``: the strip's
    :func:`span_shapes`. Returns (chordwise fraction from the windward chord edge, spanwise
    distribution factor multiplying the strip's normal force).
    """
    d = 0.5 - xw
    spread = (abs(sin2_psi_signed) * s_even + sin2_psi_signed * s_odd) * (4.0 * d) + 1.0
    return 0.5 - d * cos2_psi, spread
