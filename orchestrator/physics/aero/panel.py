"""Quasi-steady panel model of a rigid flat wing from 0 to 360 deg incidence, in the wing frame W.

Frame (see ``planform``): W is the wing's CAD frame, origin at the axis-1 hinge point P1, x_w
chordwise
toward the LE, y_w the plate normal, z_w spanwise toward the tip. SI units throughout.

Inputs of an evaluation:

- ``v_air_w`` (3,): velocity of the AIR relative to the W origin, in W axes [m/s]
  (= R_W^T (V_air_body - v_P1_body)). A wing moving forward through still air has v_air_w ~ -x_w.
- ``omega_w`` (3,): the wing's angular velocity in W axes [rad/s]. The air velocity relative to the
  wing at a point r (W) is ``v_air_w - omega_w x r``: rotation is about the W origin, so rotation
  about
  a hinge elsewhere enters through ``v_air_w`` (the origin's own velocity), never by moving the
  mesh.
- ``rho`` [kg/m^3], ``mu`` [Pa*s].

Outputs: force on the wing [N] and moment about the W origin [N*m], W axes, the aerodynamic load ON
the
wing (face-on flow along -y_w pushes the wing toward -y_w). Use ``hinge_moment`` for the moment
about
any axis. Signs of strip diagnostics are defined in ``strips``.

Model (details and sources in README.md of this package):
attached branch = horseshoe vortex lattice with a wake fixed in W (forward lattice for flow from the
LE, mirrored lattice for flow from the TE), full local velocity in the boundary condition and in the
Kutta-Joukowski forces, precomputed as per-strip quadratic forms of the state (AVL-style unit
solutions
of one LU factorisation); separated branch = finite-AR flat-plate normal force with moving centre of
pressure; the two blended per spanwise strip on the strip's local incidence; skin friction from the
local Reynolds number; optional rotational circulation and added mass (both on by default).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .added_mass import added_mass_matrix_per_density
from .lattice import StripGeometry, build_lattice, strip_geometry
from .planform import Planform
from .separated import cd90_finite_ar, fit_shape_k, form_factor
from .strips import BlendParams, StripBlend, StripState, strip_loads
from .vlm import direct_strip_loads, rigid_velocity_map, strip_quadratic_forms
from .yawed import DEFAULT_SEPARATED

#: Default mesh, chosen from the convergence study in README.md (bench/aero_convergence.py).
DEFAULT_N_CHORD = 6
DEFAULT_N_SPAN = 40
#: Default stall: blend from (12 - 5) deg to (12 + 5) deg of local incidence.
DEFAULT_ALPHA_STALL_DEG = 12.0
DEFAULT_STALL_HALF_WIDTH_DEG = 5.0


@dataclass(frozen=True)
class StripLoads:
    """Per-spanwise-strip loads of one evaluation (W frame, SI).

    ``alpha_local``: signed local incidence [rad] at the strip's mid-chord, atan2(u_n, u_c) with
    u_c = -u_x (flow from the LE positive) and u_n = u_y; ``cn`` / ``ct``: normal (+y_w) and
    chordwise
    (+x_w, toward the LE) force coefficients on the local in-plane dynamic pressure and the strip
    area
    (0 where that pressure vanishes); ``x_cp_over_c``: where the strip's normal force acts,
    fraction of
    the local chord aft of the LE (nan where the normal force vanishes); ``separation_weight``: 0
    fully
    attached, 1 fully separated; ``force_w`` / ``moment_w`` (n,3): strip loads, moment about the W
    origin. Sum of strips = total minus the added-mass part.
    """

    z: np.ndarray
    dz: np.ndarray
    chord: np.ndarray
    alpha_local: np.ndarray
    separation_weight: np.ndarray
    q_local: np.ndarray
    cn: np.ndarray
    ct: np.ndarray
    x_cp_over_c: np.ndarray
    force_w: np.ndarray
    moment_w: np.ndarray


class _StripInputs(NamedTuple):
    """What the lazy ``WingLoads.strips`` needs to rebuild the per-strip loads."""

    att: np.ndarray  # (ns,6) rho-less attached strip loads [F, M] of the forward lattice
    att_rev: np.ndarray | None  # same for the reverse lattice (None: no strip sees TE flow)
    u: np.ndarray  # (ns,3) air velocity relative to the wing at the strip mid-chord points
    omega_z: float
    rho: float
    mu: float
    geo: StripGeometry
    params: BlendParams


@dataclass(eq=False)
class WingLoads:
    """Loads of one evaluation: ``force_w`` [N], ``moment_w`` [N*m] about the W origin, W axes.

    Totals include the added-mass reaction (also given separately). ``strips`` is computed on first
    access with the general (batch) strip code, so the hot path does not pay for it.
    """

    force_w: np.ndarray
    moment_w: np.ndarray
    added_mass_force_w: np.ndarray
    added_mass_moment_w: np.ndarray
    _inputs: _StripInputs = field(repr=False)

    @functools.cached_property
    def strips(self) -> StripLoads:
        i = self._inputs
        g = i.geo
        att = np.concatenate((i.att, i.att if i.att_rev is None else i.att_rev), axis=1)
        st = strip_loads(att[None], i.u[None], np.array([i.omega_z]), i.rho, i.mu, g, i.params)
        f = st.force[0]
        m = st.moment[0]
        qa = st.q_in[0] * g.area
        with np.errstate(divide="ignore", invalid="ignore"):
            cn = np.where(qa > 0.0, f[:, 1] / qa, 0.0)
            ct = np.where(qa > 0.0, f[:, 0] / qa, 0.0)
            x_cp = (m[:, 2] + g.y0 * f[:, 0]) / f[:, 1]
            xc = np.where(np.abs(f[:, 1]) > 0.0, (g.x_le - x_cp) / g.chord, np.nan)
        return StripLoads(
            z=g.z, dz=g.dz, chord=g.chord, alpha_local=st.alpha[0],
            separation_weight=st.weight[0], q_local=st.q_in[0], cn=cn, ct=ct,
            x_cp_over_c=xc, force_w=f, moment_w=m,
        )


#: the products s_i s_j (i <= j) of the state s = (v, omega) that the batch path multiplies
_ROWS, _COLS = np.triu_indices(6)


def _form_kernel():
    """The compiled batch forms, imported with the first batch (as ``strips`` imports its
    kernel with the first model: a process that only reads the package's laws pays no numba
    import)."""
    from . import form_kernel

    return form_kernel


def _upper_triangle(q: np.ndarray) -> np.ndarray:
    """(rows, 36) forms on kron(s, s) -> (rows, 21) forms on s_i s_j, i <= j: the same
    values for every s (the off-diagonal pair's coefficients added)."""
    q = q.reshape(len(q), 6, 6)
    out = q[:, _ROWS, _COLS].copy()
    off = _ROWS != _COLS
    out[:, off] += q[:, _COLS[off], _ROWS[off]]
    return out


class PanelModel:
    """Precomputed quasi-steady panel model of one rigid planform (see the module docstring).

    Parameters
    ----------
    planform: the wing (W frame).
    n_chord, n_span: cosine-spaced lattice panels; the ``n_span`` columns are also the strips.
    cd90: face-on normal-force coefficient; None -> Viterna & Corrigan 1.11 + 0.018 AR (finite AR).
    added_mass: apply the added-mass reaction when accelerations are passed to ``evaluate``.
    rotational_circulation: pitch-rate (rotational) lift in the separated branch.
    post_stall: False keeps only the attached lattice (plus friction if enabled), e.g. for VLM
    checks.
    skin_friction: flat-plate skin friction from the local Reynolds number.
    alpha_stall_deg, stall_half_width_deg: the blend runs over stall -+ half width (local
    incidence).
    separated: the separated-flow law, ``independence`` (the chordwise velocity only; module
    ``separated``) or ``planform`` (the whole velocity and the planform as the flow sees it;
    module ``yawed``).
    """

    def __init__(
        self,
        planform: Planform,
        n_chord: int = DEFAULT_N_CHORD,
        n_span: int = DEFAULT_N_SPAN,
        *,
        cd90: float | None = None,
        added_mass: bool = True,
        rotational_circulation: bool = True,
        post_stall: bool = True,
        skin_friction: bool = True,
        alpha_stall_deg: float = DEFAULT_ALPHA_STALL_DEG,
        stall_half_width_deg: float = DEFAULT_STALL_HALF_WIDTH_DEG,
        separated: str = DEFAULT_SEPARATED,
    ) -> None:
        if not isinstance(planform, Planform):
            raise TypeError("planform must be a Planform")
        if not (0.0 < stall_half_width_deg < alpha_stall_deg < 90.0 - stall_half_width_deg):
            raise ValueError("need 0 < stall_half_width_deg < alpha_stall_deg < 90 - half width")
        self.planform = planform
        self.n_chord = int(n_chord)
        self.n_span = int(n_span)
        self.cd90 = cd90_finite_ar(planform.aspect_ratio) if cd90 is None else float(cd90)
        if not (math.isfinite(self.cd90) and self.cd90 > 0.0):
            raise ValueError(f"cd90 must be positive, got {cd90!r}")
        self.added_mass = bool(added_mass)
        self.options = dict(
            cd90=cd90, added_mass=added_mass, rotational_circulation=rotational_circulation,
            post_stall=post_stall, skin_friction=skin_friction, alpha_stall_deg=alpha_stall_deg,
            stall_half_width_deg=stall_half_width_deg, separated=separated,
        )
        self.lattice_forward = build_lattice(planform, n_chord, n_span, reverse=False)
        self.lattice_reverse = build_lattice(planform, n_chord, n_span, reverse=True)
        self.geometry = strip_geometry(planform, n_span)
        q_fwd = strip_quadratic_forms(self.lattice_forward)
        q_rev = strip_quadratic_forms(self.lattice_reverse)
        ns = self.n_span
        self._q = np.ascontiguousarray(np.concatenate((q_fwd, q_rev), axis=1).reshape(ns * 12, 36))
        # the batch path: the forms are symmetric in s, so s_i s_j and s_j s_i share one column
        # (21 products instead of 36; Q_ij + Q_ji folded into the upper triangle)
        self._qt = _upper_triangle(self._q).T.copy()
        # the forward lattice's columns alone (a state with no strip in TE flow)
        self._qt_fwd = np.ascontiguousarray(
            self._qt.reshape(len(self._qt), self.n_span, 12)[:, :, :6].reshape(len(self._qt), -1))
        self._umid = np.ascontiguousarray(
            rigid_velocity_map(self.geometry.mid_points).reshape(ns * 3, 6))
        self._umid_t = np.ascontiguousarray(self._umid.T)
        # single-state fast path: one matvec on kron([s, 1], [s, 1]) gives the forward-lattice strip
        # loads (ns*6 rows, quadratic in s) and the mid-chord air velocities (3*ns rows as x.., y..,
        # z.., linear in s); the reverse-lattice rows are only multiplied when a strip sees TE flow
        q49 = np.zeros((ns * 9, 7, 7))
        q49[: ns * 6, :6, :6] = q_fwd.reshape(ns * 6, 6, 6)
        q49[ns * 6 :, :6, 6] = self._umid.reshape(ns, 3, 6).transpose(1, 0, 2).reshape(3 * ns, 6)
        self._q49 = np.ascontiguousarray(q49.reshape(ns * 9, 49))
        q49r = np.zeros((ns * 6, 7, 7))
        q49r[:, :6, :6] = q_rev.reshape(ns * 6, 6, 6)
        self._q49_rev = np.ascontiguousarray(q49r.reshape(ns * 6, 49))
        a_s = math.radians(alpha_stall_deg)
        dlt = math.radians(stall_half_width_deg)
        s0 = np.array([-math.cos(a_s), math.sin(a_s), 0.0, 0.0, 0.0, 0.0])
        #: wing attached-lattice normal-force coefficient at the stall angle (k fit anchor)
        self.cn_attached_at_stall = float(
            (q_fwd @ np.kron(s0, s0))[:, 1].sum() / (0.5 * planform.area))
        self.params = BlendParams(
            cd90=self.cd90,
            k_shape=fit_shape_k(a_s, self.cn_attached_at_stall, self.cd90),
            alpha_lo=a_s - dlt,
            alpha_hi=a_s + dlt,
            post_stall=bool(post_stall),
            skin_friction=bool(skin_friction),
            rotational_circulation=bool(rotational_circulation),
            form_factor=form_factor(planform.thickness_ratio),
            law=separated,
            aspect_ratio=planform.aspect_ratio,
        )
        self._blend = StripBlend(self.geometry, self.params)
        self._ma = added_mass_matrix_per_density(self.geometry)
        self._zeros3 = np.zeros(3)
        self._zeros3.flags.writeable = False

    # ------------------------------------------------------------------ public API
    def added_mass_matrix(self, rho: float) -> np.ndarray:
        """6x6 added-mass matrix about the W origin (W axes): [F; M] = -M_a [a_origin;
        omega_dot]."""
        return rho * self._ma

    def evaluate(
        self,
        v_air_w: Any,
        omega_w: Any,
        rho: float,
        mu: float,
        *,
        omega_dot_w: Any = None,
        a_origin_w: Any = None,
    ) -> WingLoads:
        """Aerodynamic loads on the wing for one state (see the module docstring for
        frames/signs)."""
        s = np.ones(7)
        s[:3] = v_air_w
        s[3:6] = omega_w
        ns = self.n_span
        ss = np.multiply.outer(s, s).ravel()
        r = self._q49 @ ss
        u3 = r[ns * 6 :].reshape(3, ns)
        y = r[: ns * 6].reshape(ns, 6)
        if u3[0].max() <= 0.0:
            y_rev, att = None, y[None]
        else:
            y_rev = (self._q49_rev @ ss).reshape(ns, 6)
            att = np.concatenate((y, y_rev), axis=1)[None]
        oz = float(s[5])
        tot = self._blend(att, u3.T[None], np.array([oz]), rho, mu, per_strip=False)[1][0]
        force, moment = tot[:3], tot[3:]
        fa = ma = self._zeros3
        if self.added_mass and (omega_dot_w is not None or a_origin_w is not None):
            acc = np.zeros(6)
            if a_origin_w is not None:
                acc[:3] = a_origin_w
            if omega_dot_w is not None:
                acc[3:] = omega_dot_w
            fm = -rho * (self._ma @ acc)
            fa, ma = fm[:3], fm[3:]
            force = force + fa
            moment = moment + ma
        inputs = _StripInputs(y, y_rev, u3.T, oz, rho, mu, self.geometry, self.params)
        return WingLoads(force, moment, fa, ma, inputs)

    @property
    def form_arrays(self) -> tuple:
        """What ``form_kernel.attached_inputs`` takes of this model, between the states and
        its outputs (the products' factors, the mid-chord map, the folded forms, the chords
        and the full-separation floor); ``self.blend_arrays``: what the strip blend takes."""
        b = self._blend
        return (_ROWS, _COLS, self._umid_t, self._qt, self._qt_fwd, b.chord, b.sep_floor)

    @property
    def blend_arrays(self) -> tuple:
        """The wing's arrays of ``strip_kernel.blend`` (``StripBlend.arrays``)."""
        return self._blend.arrays

    def evaluate_batch(
        self, v_air_w: Any, omega_w: Any, rho: float, mu: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Quasi-steady loads for many states: (n,3) inputs -> force_w (n,3), moment_w (n,3)."""
        tot = self._batch(v_air_w, omega_w, rho, mu, per_strip=False)[1]
        return tot[:, :3], tot[:, 3:]

    def evaluate_batch_strips(
        self, v_air_w: Any, omega_w: Any, rho: float, mu: float
    ) -> StripState:
        """Like ``evaluate_batch`` but returns the per-strip state (arrays (n, n_span, ...))."""
        return self._batch(v_air_w, omega_w, rho, mu, per_strip=True)[0]

    def _batch(self, v_air_w: Any, omega_w: Any, rho: float, mu: float,
               per_strip: bool) -> tuple[StripState | None, np.ndarray]:
        v = np.atleast_2d(np.asarray(v_air_w, dtype=float))
        w = np.atleast_2d(np.asarray(omega_w, dtype=float))
        v, w = np.broadcast_arrays(v, w)
        s = np.ascontiguousarray(np.concatenate((v, w), axis=1))
        n = s.shape[0]
        u = np.empty((n, self.n_span, 3))
        att = np.empty((n, self.n_span, 12))
        _form_kernel().attached_inputs(s, *self.form_arrays, u, att.reshape(n, -1))
        return self._blend(att, u, s[:, 5], rho, mu, per_strip)

    def evaluate_direct(self, v_air_w: Any, omega_w: Any, rho: float, mu: float) -> WingLoads:
        """Naive reference path: rebuild the lattice(s), the influence matrix and the midpoint
        velocity tensor and solve for this one state, then apply the same strip blend.

        Same result as ``evaluate`` (without added mass) to round-off; used by the tests and by
        ``bench/aero.py`` as the rebuild-and-solve baseline.
        """
        s = np.concatenate((np.asarray(v_air_w, dtype=float), np.asarray(omega_w, dtype=float)))
        geo = strip_geometry(self.planform, self.n_span)
        u = (rigid_velocity_map(geo.mid_points) @ s)[None]
        fwd = -u[0, :, 0] >= 0.0
        att = np.zeros((self.n_span, 12))
        for reverse, needed, cols in ((False, fwd.any(), slice(0, 6)),
                                      (True, (~fwd).any(), slice(6, 12))):
            if needed:
                lat = build_lattice(self.planform, self.n_chord, self.n_span, reverse=reverse)
                att[:, cols] = direct_strip_loads(lat, s, 1.0)
        st = strip_loads(att[None], u, s[5:6], rho, mu, geo, self.params)
        z = np.zeros(3)
        return WingLoads(st.force[0].sum(axis=0), st.moment[0].sum(axis=0), z, z,
                         _StripInputs(att[:, :6], att[:, 6:], u[0], float(s[5]), rho, mu, geo,
                                      self.params))


def hinge_moment(loads_or_moment: Any, force_w: Any, point_w: Any, axis_w: Any) -> Any:
    """Moment about the axis through ``point_w`` along ``axis_w`` (normalised here), W frame.

    ``loads_or_moment`` is a ``WingLoads`` (then ``force_w`` may be None; if given it must equal
    ``loads.force_w``) or a moment about the W origin (3,) or (n,3) with ``force_w`` of the same
    shape.
    M_p = M_0 - p x F, hinge moment = axis . M_p. Returns a float (an (n,) array for batches).
    """
    if isinstance(loads_or_moment, WingLoads):
        if force_w is not None and not np.allclose(force_w, loads_or_moment.force_w):
            raise ValueError("force_w differs from loads.force_w; pass None with a WingLoads")
        m0, f = loads_or_moment.moment_w, loads_or_moment.force_w
    else:
        if force_w is None:
            raise ValueError("force_w is required when a moment vector is given")
        m0, f = loads_or_moment, force_w
    if len(m0) == 3 and np.ndim(m0) == 1 and np.ndim(f) == 1 and np.ndim(point_w) == 1:
        mx, my, mz = _floats3(m0)
        fx, fy, fz = _floats3(f)
        px, py, pz = _floats3(point_w)
        ax, ay, az = _floats3(axis_w)
        na = math.sqrt(ax * ax + ay * ay + az * az)
        return (ax * (mx - (py * fz - pz * fy)) + ay * (my - (pz * fx - px * fz))
                + az * (mz - (px * fy - py * fx))) / na
    m0 = np.asarray(m0, dtype=float)
    f = np.asarray(f, dtype=float)
    p = np.asarray(point_w, dtype=float)
    axv = np.asarray(axis_w, dtype=float)
    axv = axv / np.linalg.norm(axv, axis=-1, keepdims=True)
    return np.sum(axv * (m0 - np.cross(p, f)), axis=-1)


def _floats3(v: Any) -> list[float]:
    return v.tolist() if isinstance(v, np.ndarray) else [float(x) for x in v]


@functools.lru_cache(maxsize=32)
def cached_panel_model(planform: Planform, n_chord: int = DEFAULT_N_CHORD,
                       n_span: int = DEFAULT_N_SPAN, **options: Any) -> PanelModel:
    """Process-wide cache of built models (the build costs ~0.1 s; a model is read-only)."""
    return PanelModel(planform, n_chord, n_span, **options)
