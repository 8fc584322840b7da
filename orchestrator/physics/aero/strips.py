"""Per-strip blend of the attached (vortex-lattice) and separated (flat-plate) branches.

Frame W and units as in ``planform``. Per spanwise strip, with ``u`` the air velocity relative to
the
wing at the strip's mid-chord point (``v_air_w - omega_w x r``):

- chordwise speed from the LE ``u_c = -u_x``, normal speed ``u_n = u_y`` (with the default
  ``independence`` law the spanwise ``u_z`` is ignored by the pressure loads: cross-flow
  principle; it only enters skin friction. The ``planform`` law, ``yawed``, replaces the
  separated normal force and its centre of pressure below with ones of the whole velocity);
- signed local incidence ``alpha = atan2(u_n, u_c)`` in (-pi, pi]; positive alpha pushes the plate
  toward +y_w; |alpha| > pi/2 means the flow comes from the TE;
- separation weight ``w``: a smoothstep in sin(alpha_w) between alpha_lo and alpha_hi, tabulated
  (``separated.separation_weight``), with the folded incidence
  ``alpha_w = atan2(sqrt(u_n^2 + (omega_z c)^2 / 12), |u_c|)``: the RMS normal velocity over the
  chord
  (exact for the linear distribution a pitch rate omega_z makes), so a plate pitching in still air
  is
  treated as separated whatever its pivot;
- attached loads: the forward lattice's strip loads if ``u_c >= 0`` else the reverse lattice's
  (switching only where ``w == 1``, so the blend stays continuous);
- separated loads: normal force ``q_in S_strip C_N(alpha_f) sign(u_n)`` (+ optional rotational
  circulation ``pi rho S_strip u_c omega_z c / 4``, the thin-airfoil pitch-rate lift about
  mid-chord)
  at the law's centre of pressure, plus the quadratic rotational-drag couple
  ``-0.5 rho C_D90 omega_z |omega_z| c^4 dz / 32`` of the plate pitching about its mid-chord;
- total = (1 - w) attached + w separated + skin friction: per strip, both faces,
  ``rho C_f FF S_strip |u_t| u_t`` along the in-plane velocity u_t = (u_x, 0, u_z) at mid-chord,
  with one
  C_f per evaluation from the wing Reynolds number rho U c_mac / mu, U = area-weighted mean |u_t|
  (the component build-up practice, e.g. Raymer sec. 12.5).

The loop over states and strips is compiled (``strip_kernel.blend``, from the laws of
``separated`` and ``yawed``); :class:`StripBlend` holds its arrays for one wing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .lattice import StripGeometry
from .separated import separation_weight_table
from .yawed import SEPARATED_LAWS, planform_tables, span_shapes


@dataclass(frozen=True)
class BlendParams:
    """Switches and constants of the strip nonlinearity (angles in radians).

    ``law``: the separated-flow law, ``independence`` (``separated``: the chordwise velocity
    only) or ``planform`` (``yawed``: the whole velocity; needs the wing's ``aspect_ratio``).
    """

    cd90: float
    k_shape: float
    alpha_lo: float
    alpha_hi: float
    post_stall: bool = True
    skin_friction: bool = True
    rotational_circulation: bool = True
    form_factor: float = 1.0
    law: str = "independence"
    aspect_ratio: float = 0.0
    weight_table: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.law not in SEPARATED_LAWS:
            raise ValueError(f"separated law must be one of {', '.join(SEPARATED_LAWS)}, "
                             f"got {self.law!r}")
        if self.law == "planform" and not self.aspect_ratio > 0.0:
            raise ValueError("the planform law needs the wing's aspect_ratio > 0")
        object.__setattr__(self, "weight_table",
                           separation_weight_table(self.alpha_lo, self.alpha_hi))


@dataclass(frozen=True)
class StripState:
    """Per-strip loads and diagnostics (leading batch axes ..., then the strip axis)."""

    force: np.ndarray  # (..., ns, 3) N, W axes
    moment: np.ndarray  # (..., ns, 3) N*m about the W origin
    alpha: np.ndarray  # (..., ns) signed local incidence, rad
    weight: np.ndarray  # (..., ns) separation weight in [0, 1]
    q_in: np.ndarray  # (..., ns) in-plane dynamic pressure, Pa


def strip_loads(
    att: np.ndarray,
    u: np.ndarray,
    omega_z: np.ndarray,
    rho: float,
    mu: float,
    geo: StripGeometry,
    p: BlendParams,
) -> StripState:
    """Blend the branches. ``att`` (n, ns, 12): rho-less attached [F, M] forward then reverse
    (or (n, ns, 6), forward only, when no strip sees flow from the TE, ``u_x > 0``);
    ``u`` (n, ns, 3) local air velocity at the mid-chord points; ``omega_z`` (n,) pitch rate."""
    return StripBlend(geo, p)(att, u, omega_z, rho, mu)[0]


class StripBlend:
    """The strip nonlinearity of one wing and one set of :class:`BlendParams`: the arrays the
    compiled :func:`~orchestrator.physics.aero.strip_kernel.blend` takes, built once."""

    def __init__(self, geo: StripGeometry, p: BlendParams) -> None:
        # imported with the first model, not with the package: numba's import costs ~0.5 s,
        # which a process that only reads the package's laws or tables does not pay
        from . import strip_kernel as _k

        self._kernel = _k.blend
        self.p = p
        shapes = span_shapes(geo.z, geo.dz, geo.area)
        self.geo = np.ascontiguousarray(np.vstack(
            (geo.chord, geo.dz, geo.z, geo.x_mid, geo.area, shapes[0], shapes[1])))
        planform = p.law == "planform"
        # (the independence law reads no table: any valid aspect ratio fills the slots)
        tables = planform_tables(p.aspect_ratio if p.aspect_ratio > 0.0 else 1.0)
        prm = np.zeros(9)
        prm[_k.CD90], prm[_k.K_SHAPE] = p.cd90, p.k_shape
        prm[_k.SIN_LO] = np.sin(p.alpha_lo)
        prm[_k.FORM_FACTOR], prm[_k.ASPECT_RATIO] = p.form_factor, p.aspect_ratio
        prm[_k.YAW_RATIO] = tables.yaw_ratio
        prm[_k.X_LE], prm[_k.Y0], prm[_k.MEAN_CHORD] = geo.x_le, geo.y0, geo.mean_chord
        self.prm = prm
        flags = np.zeros(4, dtype=np.bool_)
        flags[_k.PLANFORM], flags[_k.POST_STALL] = planform, p.post_stall
        flags[_k.SKIN_FRICTION] = p.skin_friction
        flags[_k.ROTATIONAL_CIRCULATION] = p.rotational_circulation
        self.flags = flags
        self.tables = (*p.weight_table, *tables[1:])
        w_nodes, w_values = p.weight_table
        #: the separation measure from which a strip is fully separated (weight 1): its
        #: attached loads are not needed (``form_kernel``); inf without the separated branch
        self.sep_floor = (float(w_nodes[-1]) if p.post_stall and w_values[-1] == 1.0
                          else math.inf)
        self.chord = np.ascontiguousarray(self.geo[_k.CHORD])
        #: the blend kernel's wing arrays, in its argument order (geo, prm, flags, tables)
        self.arrays = (self.geo, self.prm, self.flags, *self.tables)

    def __call__(self, att: np.ndarray, u: np.ndarray, omega_z: np.ndarray, rho: float,
                 mu: float, per_strip: bool = True) -> tuple[StripState | None, np.ndarray]:
        """(per-strip state, totals (n, 6): force and moment about the W origin) of ``att``
        (n, ns, 6 or 12), ``u`` (n, ns, 3), ``omega_z`` (n,) as in :func:`strip_loads`; without
        ``per_strip`` the totals alone (and None for the state)."""
        att = np.ascontiguousarray(att, dtype=float)
        u = np.ascontiguousarray(u, dtype=float)
        # writable (a broadcast view is read-only: numba would compile the kernel again for it)
        oz = np.require(np.broadcast_to(np.asarray(omega_z, dtype=float), u.shape[:1]),
                        requirements=("C", "W"))
        n, ns = u.shape[:2]
        m = n if per_strip else 0   # the per-strip outputs are not written without per_strip
        force = np.empty((m, ns, 3))
        moment = np.empty((m, ns, 3))
        alpha = np.empty((m, ns))
        weight = np.empty((m, ns))
        q_in = np.empty((m, ns))
        totals = np.empty((n, 6))
        self._kernel(att, u, oz, float(rho), float(mu), *self.arrays, per_strip, force,
                     moment, alpha, weight, q_in, totals)
        if not per_strip:
            return None, totals
        return StripState(force=force, moment=moment, alpha=alpha, weight=weight,
                          q_in=q_in), totals
