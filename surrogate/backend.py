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

from .grid import pack_axes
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


_ONE_LANE = np.zeros(1, dtype=np.int64)   # the lanes argument of a one-lane lookup


def _lookup_constants(s: Surrogate, clamp: bool) -> tuple:
    """The arguments of :func:`surrogate.lane_kernel.lane_moments` after the per-lane ones:
    the table, the axes' constants, the reference length [m] and ``clamp``."""
    return (np.ascontiguousarray(s.table, dtype=float),
            *pack_axes(_axis_constants(s), RANGE_TOL), float(s.reference_length), clamp)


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
        # the batch lanes' lookup on one lane: its per-lane airspeed, rho and k_re (the
        # Reynolds number per unit U G) and the table's constants
        self.per_lane = (np.array([self.airspeed]), np.array([self.rho]),
                         np.array([self.rho * surrogate.mean_chord / self.mu]))
        self._table = _lookup_constants(surrogate, clamp=out_of_range == "clamp")
        self._lookup = None   # surrogate.lane_kernel.lane_moments, on the first call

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

    def hinge_moments(self, t, q, qd, qdd) -> HingeLoads:
        """Hinge moments [N*m] at angles ``q`` [rad] and rates ``qd`` [rad/s] (``t`` and
        ``qdd`` are not used: quasi-steady): the compiled lookup of the batch lanes
        (:func:`surrogate.lane_kernel.lane_moments`) on one lane."""
        if self._lookup is None:
            from .lane_kernel import lane_moments

            self._lookup = lane_moments
        Y = np.array((q[0], q[1], qd[0], qd[1]), dtype=float).reshape(4, 1)
        Q, outside, X = self._lookup(_ONE_LANE, Y, *self.per_lane, *self._table)
        if not outside[0]:
            return tuple.__new__(HingeLoads, (float(Q[0, 0]), float(Q[1, 0]), None))
        self._outside(*X[0].tolist(), self.airspeed, qd)
        return tuple.__new__(HingeLoads, (float(Q[0, 0]), float(Q[1, 0]), {"clamped": True}))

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
        from .lane_kernel import lane_moments

        first = backends[0]
        self.surrogate = first.surrogate
        if any(b.surrogate is not first.surrogate or b.out_of_range != first.out_of_range
               for b in backends):
            raise ValueError("surrogate lanes of one batch need the same surrogate file and "
                             "out_of_range")
        self.refuse = first.out_of_range == "refuse"
        # each lane's V, rho and k_re as its scalar backend holds them
        self.airspeed, self.rho, self.k_re = (
            np.concatenate([b.per_lane[i] for b in backends]) for i in range(3))
        self.clamped_calls = 0
        self._warned = False
        self._constants = first._table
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
