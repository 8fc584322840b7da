"""``backend: {kind: surrogate, file: S.h5}``: hinge moments from a surrogate file.

Per call: the chain state -> similarity coordinates (two atan2, two sqrt) -> one multilinear
lookup of five tabulated columns -> ``Q_i = rho U^2 (A_i + Cf(Re) B_i)`` (``surrogate.similarity``).
Like the panel backend it is quasi-steady (``qdd`` is not used) and it hands the panel model's
added (fluid) inertia to the dynamics as ``added_inertia_w`` (``orchestrator.io.build.setup_of``).

Outside the sampled range (a coordinate beyond the grid by more than 1e-9 rad, round-off)
nothing is extrapolated: ``out_of_range: refuse`` (default) raises,
so the run ends as ``failed: ... state outside the surrogate's sampled range: ...``;
``out_of_range: clamp`` evaluates at the nearest point of the range, counts the call in
``clamped_calls`` (worst excursion per coordinate in ``worst_excursion``), returns
``details = {"clamped": True}`` and warns once per backend.
"""

from __future__ import annotations

import functools
import math
import warnings
from pathlib import Path

import numpy as np

from orchestrator.cosim.backends import HingeLoads
from orchestrator.errors import SpecError
from orchestrator.io.build import joints_of
from orchestrator.physics.aero.separated import friction_coefficient_scalar

from .grid import corner_factors
from .model import RANGE_TOL, Surrogate, dependencies, load, wing_hash


class OutOfRangeError(ValueError):
    """A state outside the surrogate's sampled range (with ``out_of_range: refuse``)."""


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, mtime_ns: int, size: int) -> Surrogate:
    return load(path)


def load_surrogate(path: str | Path) -> Surrogate:
    """``load`` with a per-process cache keyed by path, modification time and size."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        raise SpecError(f"{p}: no such surrogate file") from None
    return _load_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)


def _differences(a, b, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{prefix}{k}.")
        return out
    return [] if a == b else [prefix.rstrip(".")]


def check_spec(s: Surrogate, spec, where: str = "backend.file") -> None:
    """Refuse a spec whose wing/joint geometry or joint ranges the surrogate does not cover."""
    h = wing_hash(spec)
    if h != s.wing_hash:
        diff = _differences(s.dependencies, dependencies(spec)) or ["(hash only)"]
        raise SpecError(f"{where}: {s.path} was built for another wing (wing hash {s.wing_hash}, "
                        f"this spec {h}; differs in {', '.join(diff[:4])})")
    for d, (j, joint) in enumerate(zip((spec.joints.axis1, spec.joints.axis2), joints_of(spec))):
        a = s.grid.axes[d]
        lo, hi = joint.stowed, joint.deployed
        if lo < a.lo - RANGE_TOL or hi > a.hi + RANGE_TOL:
            raise SpecError(f"{where}: joint axis{d + 1} range [{j.stowed_deg:g}, "
                            f"{j.deployed_deg:g}] deg is not inside the surrogate's "
                            f"[{math.degrees(a.lo):g}, {math.degrees(a.hi):g}] deg")


def _axis_constants(s: Surrogate) -> dict[str, list]:
    """The lookup's constants per coordinate (theta1, theta2, phi, chi): ``lo``, ``hi`` [rad]
    (the sampled range), ``s_lo`` (the first node in the axis coordinate s), ``inv_step``
    (1 / node spacing in s), ``last`` (the last cell index, nodes - 2), ``asinh`` (s =
    asinh(x / scale), else s = x) and ``inv_scale`` (1 / scale [1/rad])."""
    axes = s.grid.axes
    return {"lo": [a.lo for a in axes], "hi": [a.hi for a in axes],
            "s_lo": [a.s_lo for a in axes], "inv_step": [1.0 / a.step for a in axes],
            "last": [a.n - 2 for a in axes], "asinh": [a.warp == "asinh" for a in axes],
            "inv_scale": [1.0 / a.scale for a in axes]}


class SurrogateBackend:
    name = "surrogate"

    @property
    def min_batch_lanes(self) -> int:
        """Fewest lanes worth a batch: the spec model's floor (one number for both)."""
        from .plugin import SurrogateBackendSpec

        return SurrogateBackendSpec.MIN_BATCH_LANES

    @classmethod
    def lane_evaluator(cls, backends) -> SurrogateLanes:
        """The batch evaluator of ``backends`` (one per lane: the same surrogate and
        out_of_range; see :mod:`orchestrator.cosim.lane_backends`)."""
        return SurrogateLanes(backends)

    def __init__(self, surrogate: Surrogate, airspeed: float, density: float, viscosity: float,
                 *, out_of_range: str = "refuse", added_mass: bool = True):
        if out_of_range not in ("refuse", "clamp"):
            raise ValueError(f"out_of_range must be refuse or clamp, got {out_of_range!r}")
        self.surrogate = surrogate
        self.airspeed = float(airspeed)
        self.rho = float(density)
        self.mu = float(viscosity)
        self.out_of_range = out_of_range
        self.added_inertia_w = surrogate.added_mass_per_density * density if added_mass else None
        self.clamped_calls = 0
        self.worst_excursion = [0.0, 0.0, 0.0, 0.0]
        self._warned = False
        ax = _axis_constants(surrogate)
        self._lo = ax["lo"]
        self._hi = ax["hi"]
        self.hinge_moments = self._kernel()

    @classmethod
    def from_spec(cls, spec, chain=None) -> SurrogateBackend:
        b = spec.backend
        try:
            s = load_surrogate(Path(b.file).expanduser())
        except SpecError as exc:
            raise SpecError(f"backend.file: {exc}") from None
        check_spec(s, spec)
        return cls(s, spec.airspeed, spec.air.density, spec.air.viscosity,
                   out_of_range=b.out_of_range, added_mass=b.added_mass)

    def _kernel(self):
        """``hinge_moments(t, q, qd, qdd)`` as a closure over local constants: the
        multilinear lookup of ``surrogate.grid.scalar_interpolator`` written out inline (the
        tests check it against the vectorised ``Surrogate.moments`` and scipy)."""
        sg = self.surrogate
        T = np.ascontiguousarray(sg.table, dtype=float)
        k = T.shape[-1]
        ax = _axis_constants(sg)
        (lo0, lo1, lo2, lo3) = ax["lo"]
        (hi0, hi1, hi2, hi3) = ax["hi"]
        (s0, s1, s2, s3) = ax["s_lo"]
        (iv0, iv1, iv2, iv3) = ax["inv_step"]
        (m0, m1, m2, m3) = ax["last"]
        (ah0, ah1, ah2, ah3) = ax["asinh"]
        (c0, c1, c2, c3) = ax["inv_scale"]
        asinh = math.asinh
        t0lo, t0hi = lo0 - RANGE_TOL, hi0 + RANGE_TOL
        t1lo, t1hi = lo1 - RANGE_TOL, hi1 + RANGE_TOL
        t2lo, t2hi = lo2 - RANGE_TOL, hi2 + RANGE_TOL
        t3lo, t3hi = lo3 - RANGE_TOL, hi3 + RANGE_TOL
        L = sg.reference_length
        V = self.airspeed
        VV = V * V
        rho = self.rho
        k_re = self.rho * sg.mean_chord / self.mu
        buf = np.empty(16)
        sqrt = math.sqrt
        atan2 = math.atan2
        cf_of = friction_coefficient_scalar
        new = tuple.__new__
        outside = self._outside

        def hinge_moments(t, q, qd, qdd) -> HingeLoads:
            x0 = q[0]
            x1 = q[1]
            a = L * qd[0]
            b = L * qd[1]
            hh = VV + a * a
            U2 = hh + b * b
            if U2 == 0.0:
                return new(HingeLoads, (0.0, 0.0, None))
            x2 = atan2(a, V)
            x3 = atan2(b, sqrt(hh))
            details = None
            if not (t0lo <= x0 <= t0hi and t1lo <= x1 <= t1hi and t2lo <= x2 <= t2hi
                    and t3lo <= x3 <= t3hi):
                x0, x1, x2, x3 = outside(x0, x1, x2, x3, V, qd)
                details = {"clamped": True}
            u = ((asinh(x0 * c0) if ah0 else x0) - s0) * iv0
            i0 = int(u)
            i0 = m0 if i0 > m0 else (0 if i0 < 0 else i0)
            f0 = u - i0
            u = ((asinh(x1 * c1) if ah1 else x1) - s1) * iv1
            i1 = int(u)
            i1 = m1 if i1 > m1 else (0 if i1 < 0 else i1)
            f1 = u - i1
            u = ((asinh(x2 * c2) if ah2 else x2) - s2) * iv2
            i2 = int(u)
            i2 = m2 if i2 > m2 else (0 if i2 < 0 else i2)
            f2 = u - i2
            u = ((asinh(x3 * c3) if ah3 else x3) - s3) * iv3
            i3 = int(u)
            i3 = m3 if i3 > m3 else (0 if i3 < 0 else i3)
            f3 = u - i3
            (w00, w01, w10, w11), (e, g, h, j) = corner_factors(f0, f1, f2, f3)
            buf[:] = (w00 * e, w00 * g, w00 * h, w00 * j, w01 * e, w01 * g, w01 * h, w01 * j,
                      w10 * e, w10 * g, w10 * h, w10 * j, w11 * e, w11 * g, w11 * h, w11 * j)
            A1, A2, B1, B2, G = buf.dot(
                T[i0:i0 + 2, i1:i1 + 2, i2:i2 + 2, i3:i3 + 2].reshape(16, k)).tolist()
            U = sqrt(U2)
            cf = cf_of(k_re * U * G)
            s = rho * U2
            return new(HingeLoads, (s * (A1 + cf * B1), s * (A2 + cf * B2), details))

        return hinge_moments

    def _outside(self, x0, x1, x2, x3, V, qd):
        x = [x0, x1, x2, x3]
        if self.out_of_range == "refuse":
            raise OutOfRangeError(out_of_range_text(self.surrogate, x, V, qd))
        self.clamped_calls += 1
        for d in range(4):
            c = min(max(x[d], self._lo[d]), self._hi[d])
            self.worst_excursion[d] = max(self.worst_excursion[d], abs(x[d] - c))
            x[d] = c
        if not self._warned:
            self._warned = True
            warn_clamped(self.surrogate, [x0, x1, x2, x3], stacklevel=4)
        return x


def out_of_range_text(surrogate: Surrogate, x, V: float, qd) -> str:
    """Why a state is refused: its coordinates x (4,), airspeed V [m/s], rates qd [rad/s]."""
    return (surrogate.describe_outside(x) + f"; V = {V:g} m/s, omega = ({float(qd[0]):.6g}, "
            f"{float(qd[1]):.6g}) rad/s")


def warn_clamped(surrogate: Surrogate, x, stacklevel: int = 2) -> None:
    """The one warning of a backend that clamps (``out_of_range: clamp``)."""
    warnings.warn(f"surrogate {surrogate.path}: {surrogate.describe_outside(x)}; clamped to the "
                  "range (out_of_range: clamp), further calls counted in clamped_calls",
                  RuntimeWarning, stacklevel=stacklevel)


class SurrogateLanes:
    """The lanes of a batch on one surrogate: one compiled loop over the lanes
    (:func:`surrogate.lane_kernel.lane_moments`, the scalar lookup per lane); a state outside
    the sampled range fails its lane (``out_of_range: refuse``, the scalar backend's reason) or
    is clamped (``clamp``: counted in ``clamped_calls``, warned about once), as in the scalar
    backend."""

    name = "surrogate"
    needs_acceleration = False

    def __init__(self, backends):
        from .lane_kernel import lane_moments, pack_axes

        first = backends[0]
        sg = self.surrogate = first.surrogate
        if any(b.surrogate is not first.surrogate or b.out_of_range != first.out_of_range
               for b in backends):
            raise ValueError("surrogate lanes of one batch need the same surrogate file and "
                             "out_of_range")
        self.refuse = first.out_of_range == "refuse"
        self.airspeed = np.array([b.airspeed for b in backends])
        self.rho = np.array([b.rho for b in backends])
        # the scalar backend's rho * mean_chord / mu, in its order of operations
        self.k_re = np.array([b.rho * sg.mean_chord / b.mu for b in backends])
        self.clamped_calls = 0
        self._warned = False
        self._constants = (np.ascontiguousarray(sg.table, dtype=float),
                           *pack_axes(_axis_constants(sg)), float(sg.reference_length),
                           not self.refuse)
        self._kernel = lane_moments

    def moments(self, lanes, t, Y, acc):
        """``(Q (2, n) [N*m], errors {column: reason})`` of the lanes ``lanes`` (n,) at states
        ``Y`` (>= 4, n) (see :mod:`orchestrator.cosim.lane_backends`); ``t`` and ``acc`` are
        not used (quasi-steady)."""
        lanes = np.asarray(lanes, dtype=np.int64)
        # (one layout, so one compiled specialisation: Y[:4] of a C-ordered Y is not copied)
        Y = np.ascontiguousarray(Y[:4], dtype=float)
        Q, outside, X = self._kernel(lanes, Y, self.airspeed, self.rho, self.k_re,
                                     *self._constants)
        bad = np.flatnonzero(outside)
        if not len(bad):
            return Q, {}
        sg = self.surrogate
        if self.refuse:
            return Q, {int(c): out_of_range_text(sg, X[c], float(self.airspeed[lanes[c]]),
                                                 Y[2:4, c]) for c in bad}
        if not self._warned:
            self._warned = True
            warn_clamped(sg, X[bad[0]], stacklevel=3)
        self.clamped_calls += len(bad)
        return Q, {}
