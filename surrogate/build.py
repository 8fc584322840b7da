"""Sampling the panel backend on the similarity grid, and validating the result.

``build(specs)`` (what ``foldwing surrogate build SPEC`` runs):

1. the panel backend of the spec (its ``backend: panel`` options) and a twin without skin
   friction (same options, ``skin_friction=False``);
2. the tables on a uniform grid in (theta1, theta2, phi, chi) at one reference speed
   (node values of A curvature-corrected, see ``curvature_corrected``):
   ``A = Q(no friction) / (rho U^2)`` on every node; the friction part
   ``B = (Q - Q(no friction)) / (rho U^2 Cf(Re))`` and ``G`` on every ``friction_stride``-th
   node (friction is a small, smooth share of the moments), interpolated onto the full grid;
3. a check that the decomposition is exact for this kernel: at sampled nodes the tables must
   reproduce the panel model at two other speeds (other Reynolds numbers) to round-off;
4. validation on held-out random states (reproducible seed), stored in the file:
   ``window`` - uniform in the sampled coordinate box, speeds log-uniform over the spec's
   airspeeds / 2 .. x 2 (errors of the coefficients Q / (rho U^2));
   ``envelope`` - physical states at each airspeed of the spec: theta uniform over the joint
   ranges, omega1, omega2 uniform over ``ENVELOPE_RATES`` (errors of Q).

Default ranges: theta over each joint's [stowed, deployed] (the stops and latches keep the
chain there); phi and chi over [-0.42, pi/2] rad (the lower end moved to a node so that zero
rate is a node, where a held or latched axis sits): every non-negative rate at every airspeed
including still air, and reverse rates down to L omega1 = -0.45 V, L omega2 = -0.45 sqrt(V^2 +
(L omega1)^2) (-6.0 rad/s at 10 m/s for the paper wing). The paper cases' trajectories stay
inside (measured: omega1 <= 23 rad/s, omega2 <= 122 rad/s, rates >= 0; see tests/surrogate).
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
from collections.abc import Iterator
from concurrent.futures import Executor

import numpy as np

from orchestrator.cosim.panel_backend import PanelBackend
from orchestrator.cosim.panel_batch import BatchHingeMoments
from orchestrator.errors import SpecError
from orchestrator.io.build import chain_of, joints_of
from orchestrator.io.spec import CaseSpec
from orchestrator.physics.aero import cached_panel_model
from orchestrator.physics.aero.separated import friction_coefficient

from .grid import Axis, Grid, resample
from .model import COLUMNS, Surrogate, dependencies, error_stats, wing_hash
from .similarity import COORDS, from_similarity

DEFAULT_COUNTS = (25, 25, 49, 49)
RATE_WINDOW = (-0.4, 0.5 * math.pi)
FRICTION_STRIDE = 2
#: > 0: rate axes uniform in asinh(x / RATE_SCALE) (spacing ~ sqrt(RATE_SCALE^2 + x^2));
#: 0: uniform in phi, chi (the default: the denser-at-zero layout measured worse overall)
RATE_SCALE = 0.0
#: rate ranges of the envelope validation [rad/s]: the paper cases' measured maxima
#: (23 and 122 rad/s with the ``planform`` law, 19 and 88 with ``independence``) with a margin,
#: and small reverse rates
ENVELOPE_RATES = ((-2.0, 30.0), (-4.0, 140.0))
CHUNK = 20000


def panel_backends(spec: CaseSpec, chain=None) -> tuple[PanelBackend, PanelBackend]:
    """The spec's panel backend and its twin without skin friction (same options)."""
    if spec.backend.kind != "panel":
        raise SpecError(f"backend.kind: a surrogate is sampled from the panel model; the spec "
                        f"has {spec.backend.kind!r} (use backend: {{kind: panel}})")
    chain = chain if chain is not None else chain_of(spec)
    on = PanelBackend.from_spec(spec, chain)
    m = on.model
    off_model = cached_panel_model(m.planform, m.n_chord, m.n_span,
                                   **{**m.options, "skin_friction": False})
    off = PanelBackend(chain, off_model, spec.airspeed, spec.air.density, spec.air.viscosity,
                       added_mass=spec.backend.added_mass)
    return on, off


def panel_options(model) -> dict:
    """The resolved options of a panel model (recorded in the surrogate file)."""
    opts = {k: v for k, v in model.options.items() if k != "added_mass"}
    opts.update(n_chord=model.n_chord, n_span=model.n_span, cd90=model.cd90)
    return opts


def reference_length(model) -> float:
    """Distance from P1 to the planform's area centroid (mid-chord) [m]."""
    g = model.geometry
    c = (g.mid_points * g.area[:, None]).sum(axis=0) / g.area.sum()
    L = float(np.linalg.norm(c))
    return L if L > 1e-3 * model.planform.span else model.planform.span


def friction_speed_ratio(model, v_w: np.ndarray, w_w: np.ndarray, U: np.ndarray) -> np.ndarray:
    """G: area-weighted mean in-plane speed |(u_x, u_z)| at the strips' mid-chord points over U
    (the kernel's friction Reynolds number is rho U mean_chord G / mu)."""
    g = model.geometry
    r = g.mid_points  # (ns,3)
    u = v_w[:, None, :] - np.cross(w_w[:, None, :], r[None, :, :])
    ut = np.sqrt(u[..., 0] ** 2 + u[..., 2] ** 2)
    return (ut @ g.area) / g.area.sum() / np.where(U > 0, U, 1.0)


@functools.lru_cache(maxsize=4)
def _evaluators(spec_json: str, params: tuple | None):
    spec = CaseSpec.model_validate_json(spec_json)
    if params:
        from .calibrate import CalibratedPanel

        model = CalibratedPanel(spec)
        p = dict(params)

        def ev(friction):
            return lambda q, qd, V: model.moments(q, qd, V, spec.air.density, spec.air.viscosity,
                                                  p, friction=friction)

        return ev(True), ev(False)
    on, off = panel_backends(spec)
    return BatchHingeMoments(on), BatchHingeMoments(off)


def _task(spec_json: str, friction: bool, q, qd, V, params: tuple | None = None) -> np.ndarray:
    on, off = _evaluators(spec_json, params)
    return (on if friction else off)(q, qd, V)


def evaluate_panel(spec: CaseSpec, q, qd, V, *, friction: bool = True,
                   workers: int | Executor = 1, progress=None,
                   calibration: dict | None = None) -> np.ndarray:
    """Panel hinge moments (n,2) for many states, optionally on a process pool (``workers``
    processes, or an executor of :func:`panel_pool`); ``calibration``: parameters of
    ``surrogate.calibrate.CalibratedPanel`` (None: the plain panel model of the spec)."""
    sj = spec.canonical_json()
    params = tuple(sorted(calibration.items())) if calibration else None
    n = len(q)
    chunks = [slice(s, min(s + CHUNK, n)) for s in range(0, n, CHUNK)]
    out = np.empty((n, 2))
    if isinstance(workers, int) and (workers <= 1 or len(chunks) == 1):
        for sl in chunks:
            out[sl] = _task(sj, friction, q[sl], qd[sl], V[sl], params)
            if progress:
                progress(sl.stop - sl.start)
        return out
    with contextlib.ExitStack() as stack:
        pool = workers if not isinstance(workers, int) else stack.enter_context(
            panel_pool(spec, workers, calibration))
        futs = [(sl, pool.submit(_task, sj, friction, q[sl], qd[sl], V[sl], params))
                for sl in chunks]
        for sl, fut in futs:
            out[sl] = fut.result()
            if progress:
                progress(sl.stop - sl.start)
    return out


@contextlib.contextmanager
def panel_pool(spec: CaseSpec, workers: int, calibration: dict | None = None
               ) -> Iterator[Executor]:
    """A pool of ``workers`` processes (``orchestrator.app.execution.executor``) for
    :func:`evaluate_panel` of ``spec``, started after this process has built the spec's panel
    evaluators and loaded their compiled kernels: forked workers inherit them instead of
    building and loading them again (~1-2 s each, for every pool)."""
    from orchestrator.app.execution import executor

    sj = spec.canonical_json()
    params = tuple(sorted(calibration.items())) if calibration else None
    for ev in _evaluators(sj, params):   # built and compiled here, inherited by the workers
        ev(np.zeros((1, 2)), np.zeros((1, 2)), np.full(1, float(spec.airspeed)))
    with executor(workers) as pool:
        yield pool


def _check_specs(specs: list[CaseSpec]) -> CaseSpec:
    if not specs:
        raise SpecError("no cases to build a surrogate for")
    s0 = specs[0]
    h = wing_hash(s0)
    for s in specs[1:]:
        if wing_hash(s) != h:
            raise SpecError(f"{s.name}: wing or joint geometry differs from {s0.name}'s; one "
                            "surrogate serves one wing (build one per wing)")
        if s.backend != s0.backend:
            raise SpecError(f"{s.name}: backend options differ from {s0.name}'s")
    panel_backends(s0)  # refuses a non-panel backend with a one-line error
    return s0


def _grids(specs, counts: tuple, phi, chi, rate_scale: float, friction_stride: int
           ) -> tuple[Grid, Grid]:
    """The sampling grid (theta over the union of the cases' joint ranges, phi and chi over
    their windows) and its friction sub-grid, checked."""
    joints = [joints_of(s) for s in specs]   # rad
    th = [(min(j[ax].stowed for j in joints), max(j[ax].deployed for j in joints))
          for ax in (0, 1)]
    if len(counts) != 4:
        raise SpecError(f"--grid: four point counts (theta1, theta2, phi, chi), got {counts}")
    try:
        grid = Grid((Axis(COORDS[0], th[0][0], th[0][1], counts[0]),
                     Axis(COORDS[1], th[1][0], th[1][1], counts[1]),
                     rate_axis(COORDS[2], phi, counts[2], rate_scale),
                     rate_axis(COORDS[3], chi, counts[3], rate_scale)))
        coarse = grid.sub(friction_stride)
    except ValueError as exc:
        raise SpecError(f"--grid: {exc}") from None
    if not (-0.5 * math.pi <= phi[0] and phi[1] <= 0.5 * math.pi
            and -0.5 * math.pi <= chi[0] and chi[1] <= 0.5 * math.pi):
        raise SpecError("phi and chi ranges must lie in [-pi/2, pi/2]")
    return grid, coarse


def _description(grid: Grid, coarse: Grid, counts: tuple, friction_stride: int, U_ref: float,
                 rho: float, mu: float, airspeeds: list, seconds: float,
                 curvature_correction: bool) -> dict:
    """The file's ``sampling`` and ``fit`` records: how the table was sampled and is read."""
    sampling = {"method": "tensor grid, uniform per axis, C order (last axis fastest)",
                "coordinates": list(COORDS), "counts": list(counts),
                "ranges": [[a.lo, a.hi] for a in grid.axes],
                "warp": [[a.warp, a.scale] for a in grid.axes],
                "friction_stride": friction_stride, "reference_speed": U_ref,
                "density": rho, "viscosity": mu, "airspeeds": airspeeds,
                "states": grid.size + coarse.size, "seconds": seconds,
                "source": "panel backend (orchestrator.cosim.panel_backend), batch"}
    fit = {"method": "multilinear (tensor-product linear) interpolation on the grid, "
                     "compiled lookup (surrogate.lane_kernel); equal to scipy "
                     "RegularGridInterpolator (method='linear') on the stored node values",
           "node_values": ("curvature-corrected A (f - sum_d delta_d^2 f / 12: no mean "
                           "bias; exact along theta at the stops and along phi/chi at zero "
                           "rate)") if curvature_correction else "sampled values",
           "friction": f"B, G sampled every {friction_stride} nodes, multilinear onto the grid",
           "dtype": "float32 in the file",
           "range_handling": "a coordinate beyond the grid by > 1e-9 rad: "
                             "refused (out_of_range: refuse) or clamped and counted "
                             "(out_of_range: clamp); never extrapolated"}
    return {"sampling": sampling, "fit": fit}


def build(specs, *, counts=DEFAULT_COUNTS, phi=RATE_WINDOW, chi=RATE_WINDOW,
          friction_stride: int = FRICTION_STRIDE, n_validation: int = 4000, seed: int = 0,
          workers: int = 1, progress: bool = False, curvature_correction: bool = True,
          rate_scale: float | None = None, calibration: dict | None = None) -> Surrogate:
    """Sample, fit and validate a surrogate for the cases ``specs`` (one wing);
    ``calibration``: sample the calibrated panel model (``surrogate.calibrate``) instead."""
    specs = [specs] if isinstance(specs, CaseSpec) else list(specs)
    spec = _check_specs(specs)
    rate_scale = RATE_SCALE if rate_scale is None else float(rate_scale)
    t_start = time.perf_counter()
    chain = chain_of(spec)
    on, off = panel_backends(spec, chain)
    model = on.model
    rho, mu = spec.air.density, spec.air.viscosity
    airspeeds = sorted({float(s.airspeed) for s in specs})
    U_ref = float(math.exp(np.mean(np.log(airspeeds))))
    L = reference_length(model)
    counts = tuple(int(c) for c in counts)
    grid, coarse = _grids(specs, counts, phi, chi, rate_scale, friction_stride)

    # one pool for every evaluation (its workers forked with the evaluators built), if the
    # grid is more than one task's chunk
    pool = (panel_pool(spec, workers, calibration) if workers > 1 and grid.size > CHUNK
            else contextlib.nullcontext(1))
    with pool as workers:
        bar = None
        if progress:
            from tqdm import tqdm

            check = 2 * min(CHECK_STATES, coarse.size)  # _check_decomposition: two speeds
            bar = tqdm(total=grid.size + coarse.size + check, unit="state", desc="surrogate",
                       dynamic_ncols=True)
        tick = bar.update if bar is not None else None

        # 1. pressure part on the full grid
        X = grid.points()
        q, qd, V = from_similarity(X, U_ref, L)
        cal = dict(calibration) if calibration else None
        A = evaluate_panel(spec, q, qd, V, friction=False, workers=workers, progress=tick,
                           calibration=cal)
        A /= rho * U_ref ** 2
        # 2. friction part on the coarse grid
        Xc = coarse.points()
        qc, qdc, Vc = from_similarity(Xc, U_ref, L)
        Q_on = evaluate_panel(spec, qc, qdc, Vc, friction=True, workers=workers, progress=tick,
                              calibration=cal)
        Ac = A.reshape(grid.shape + (2,))[tuple(slice(None, None, friction_stride)
                                                for _ in range(4))].reshape(-1, 2)
        v_w, w_w, *_ = BatchHingeMoments(on).wing_flow(qc, qdc, Vc)
        G = friction_speed_ratio(model, v_w, w_w, np.full(len(Xc), U_ref))
        cf = friction_coefficient(rho * U_ref * model.geometry.mean_chord * G / mu)
        B = (Q_on / (rho * U_ref ** 2) - Ac) / cf[:, None]
        _check_decomposition(spec, on, Xc, Ac, B, G, L, U_ref, seed, cal, tick)
        if bar is not None:
            bar.close()
        if curvature_correction:
            A = curvature_corrected(A.reshape(grid.shape + (2,)), exact_nodes(grid)).reshape(-1, 2)
        coarse_table = np.concatenate((B, G[:, None]), axis=1).reshape(coarse.shape + (3,))
        BG = resample(coarse, coarse_table, grid).reshape(-1, 3)
        table = np.concatenate((A, BG), axis=1).reshape(grid.shape + (len(COLUMNS),))
        table = table.astype(np.float32).astype(float)  # what the file stores
        seconds = time.perf_counter() - t_start

        s = Surrogate(
            grid=grid, table=table, reference_length=L, mean_chord=model.geometry.mean_chord,
            added_mass_per_density=model.added_mass_matrix(1.0), wing_hash=wing_hash(spec),
            dependencies=dependencies(spec), panel_options=panel_options(model),
            source_spec_yaml=spec.to_yaml(),
            **_description(grid, coarse, counts, friction_stride, U_ref, rho, mu, airspeeds,
                           seconds, curvature_correction),
        )
        if cal:
            s.panel_options["calibration"] = cal
            s.sampling["source"] = ("calibrated panel model (surrogate.calibrate.CalibratedPanel, "
                                    "parameters in panel_options.calibration), batch")
        s.validation = validate(s, spec, airspeeds, n=n_validation, seed=seed, workers=workers,
                                calibration=cal)
        return s


def rate_axis(name: str, window, n: int, scale: float = 0.0) -> Axis:
    """A rate-direction axis over ``window`` with a node at 0 (zero rate: a held or latched
    axis), its lower end moved to the nearest node (when the window holds 0). Nodes uniform in
    phi (chi), or for ``scale > 0`` in asinh(x / scale) (denser at zero rate)."""
    warp, sc = ("asinh", scale) if scale > 0 else ("linear", 1.0)
    a = Axis(name, float(window[0]), float(window[1]), n, warp, sc)
    if a.lo < 0.0 < a.hi and n >= 3:
        k = min(max(round((n - 1) * -a.s_lo / (a.s_hi - a.s_lo)), 1), n - 2)
        s_lo = -k * a.s_hi / (n - 1 - k)
        a = Axis(name, float(a.from_s(s_lo)), a.hi, n, warp, sc)
    return a


def exact_nodes(grid: Grid) -> list[np.ndarray]:
    """Per axis, the nodes where the approximant stays exact along that axis: the theta
    axes' ends (the joint stops, where a held or latched axis sits) and the rate axes' zero
    (zero rate). On those planes the states of a held/latched axis are met exactly."""
    out = []
    for d, a in enumerate(grid.axes):
        m = np.zeros(a.n, dtype=bool)
        if d < 2:
            m[[0, -1]] = True
        else:
            z = np.flatnonzero(np.abs(a.nodes) < 1e-12)
            m[z] = True
        out.append(m)
    return out


def curvature_corrected(T: np.ndarray, exact: list[np.ndarray] | None = None) -> np.ndarray:
    """Node values for a multilinear *approximant* without the O(h^2) mean bias of linear
    interpolation: ``c = f - (1/12) sum_d delta_d^2 f`` (delta_d^2 the second difference along
    grid axis d, i.e. in the axis coordinate s in which the interpolation is linear; at the
    ends the neighbour's). For a smooth f the cell-mean error of linear interpolation is
    h^2 f''/12 per axis, always of the sign of the curvature; subtracting it leaves an error
    that averages to zero over each cell (the leading term of the least-squares fit of the
    multilinear spline). ``exact[d]``: nodes not corrected along axis d (the approximant then
    equals f there in that direction)."""
    T = np.asarray(T, dtype=float)
    out = T.copy()
    for d in range(T.ndim - 1):
        if T.shape[d] < 3:
            continue
        x = np.moveaxis(T, d, 0)
        d2 = np.empty_like(x)
        d2[1:-1] = x[2:] - 2.0 * x[1:-1] + x[:-2]
        d2[0] = d2[1]
        d2[-1] = d2[-2]
        if exact is not None:
            d2[exact[d]] = 0.0
        out -= np.moveaxis(d2, 0, d) / 12.0
    return out


CHECK_STATES = 500  # coarse states re-evaluated at two other speeds by _check_decomposition


def _check_decomposition(spec, on, Xc, Ac, B, G, L, U_ref, seed, cal, tick) -> None:
    """The tables must reproduce the panel model at other speeds (other Re) to round-off."""
    rng = np.random.default_rng(seed + 7)
    k = rng.choice(len(Xc), size=min(CHECK_STATES, len(Xc)), replace=False)
    rho, mu = spec.air.density, spec.air.viscosity
    c = on.model.geometry.mean_chord
    worst = 0.0
    for U in (U_ref / 4.0, U_ref * 3.0):
        q, qd, V = from_similarity(Xc[k], U, L)
        Q = evaluate_panel(spec, q, qd, V, friction=True, workers=1, calibration=cal)
        cf = friction_coefficient(rho * U * c * G[k] / mu)
        pred = rho * U * U * (Ac[k] + cf[:, None] * B[k])
        scale = np.abs(Q).max(axis=0) + 1e-30
        worst = max(worst, float((np.abs(pred - Q).max(axis=0) / scale).max()))
        if tick:
            tick(len(k))
    if worst > 1e-6:
        raise RuntimeError(f"the panel kernel's loads are not rho U^2 (A + Cf(Re) B) "
                           f"(relative mismatch {worst:.2g}); the similarity scaling of this "
                           "surrogate does not hold for it")


def validate(s: Surrogate, spec: CaseSpec, airspeeds, *, n: int = 4000, seed: int = 0,
             workers: int | Executor = 1, calibration: dict | None = None) -> dict:
    """Held-out random states: the ``window`` and ``envelope`` sets (module docstring)."""
    rho, mu = spec.air.density, spec.air.viscosity
    rng = np.random.default_rng(seed)
    out = {}
    # window: uniform in the sampled coordinate box
    X = rng.uniform(s.grid.lo, s.grid.hi, size=(n, 4))
    U = np.exp(rng.uniform(math.log(0.5 * min(airspeeds)), math.log(2.0 * max(airspeeds)), n))
    q, qd, V = from_similarity(X, U, s.reference_length)
    P = evaluate_panel(spec, q, qd, V, workers=workers, calibration=calibration)
    S = s.moments(q, qd, V, rho, mu)
    scale = (rho * U * U)[:, None]
    st = error_stats(P / scale, S / scale)
    out["window"] = {"states": np.column_stack((q, qd, V)), "panel": P, "surrogate": S,
                     "seed": seed, "rms_pct_of_range": st["rms_pct_of_range"],
                     "max_pct_of_range": st["max_pct_of_range"], "range": st["range"],
                     "description": "uniform in the sampled (theta1, theta2, phi, chi) box, U "
                     "log-uniform in [0.5 min V, 2 max V]; errors of Q / (rho U^2) in % of "
                     "its range over the set (range attr: of Q / (rho U^2))"}
    # envelope: physical states at each airspeed
    m = max(n // len(airspeeds), 200)
    rows, P_all, S_all, rms, mx = [], [], [], [], []
    for Va in airspeeds:
        q = np.column_stack([rng.uniform(s.grid.axes[d].lo, s.grid.axes[d].hi, m)
                             for d in (0, 1)])
        qd = np.column_stack([rng.uniform(*ENVELOPE_RATES[d], m) for d in (0, 1)])
        Vv = np.full(m, Va)
        Xe, _ = s.coordinates(q, qd, Vv)
        keep = ~s.outside(Xe).any(axis=1)
        q, qd, Vv = q[keep], qd[keep], Vv[keep]
        P = evaluate_panel(spec, q, qd, Vv, workers=workers, calibration=calibration)
        S = s.moments(q, qd, Vv, rho, mu)
        st = error_stats(P, S)
        rows.append(np.column_stack((q, qd, Vv)))
        P_all.append(P)
        S_all.append(S)
        rms.append(st["rms_pct_of_range"])
        mx.append(st["max_pct_of_range"])
    out["envelope"] = {
        "states": np.concatenate(rows), "panel": np.concatenate(P_all),
        "surrogate": np.concatenate(S_all), "seed": seed, "airspeeds": np.array(airspeeds),
        "rms_pct_of_range": np.max(rms, axis=0), "max_pct_of_range": np.max(mx, axis=0),
        "rms_pct_of_range_by_airspeed": np.array(rms),
        "max_pct_of_range_by_airspeed": np.array(mx),
        "rates": np.array(ENVELOPE_RATES),
        "description": "per airspeed: theta uniform over the joint ranges, omega1, omega2 "
        "uniform over the rates attr [rad/s]; errors of Q in % of its range at that airspeed "
        "(rms/max attrs: the worst airspeed)"}
    return out
