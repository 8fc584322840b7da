"""Minimum constant driving torques for deployment within t_max (the paper's Table 3).

For one case (mode, airspeed, wing) the feasible region F of constant torques (T1, T2) in
[0, cap]^2 N*m, "both axes latch by t_max", is mapped adaptively
(:mod:`orchestrator.app.feasibility`) and every answer is read from that map:

* the paper's metric, the smallest ``T* = max(T1, T2)``, with its ``pair``; and the smallest
  T1 + T2;
* ``T1_given_T2``: the smallest T1 with the case's own T2 (and ``T2_given_T1`` likewise), from a
  line search on that line (coarse steps up to the first deployment, then bisection);
* the frontier: the smallest deploying T1 on every ``topology`` row of T2;
* the margins of the chosen pair: how far each torque may fall and rise, the other held, and
  still deploy (line searches from the pair); where a rise fails, the pair sits next to a
  "more torque fails" zone and the most robust pair within 10 % of T* is recommended.

No answer assumes that more torque never hurts. Each minimum carries a certificate: the samples
below its level, all failing, and the spacing of the cells that cover that region. ``status``
is ``ok (certified to h N*m)``, ``non-monotone: ...`` (with where) or ``cannot deploy``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..cosim.loop import RunResult, run
from ..io.build import setup_of
from ..io.spec import CaseSpec
from .feasibility import Certificate, FeasibilityMap, MapSettings, Margins, find_minima
from .surfaces import with_torques


@dataclass
class MinTorqueResult:
    """Outcome of the search for one case; torques in N*m, times in s, angles in deg."""

    name: str
    mode: str
    airspeed: float
    status: str                       # 'ok (certified ...)' | 'non-monotone: ...' | 'cannot ...'
    tol: float                        # the lattice unit: resolution of every minimum
    cap: float
    T_minmax: float = math.nan
    pair: tuple[float, float] = (math.nan, math.nan)
    deploy_time: float = math.nan
    T_minsum: float = math.nan
    pair_sum: tuple[float, float] = (math.nan, math.nan)
    T1_given_T2: float = math.nan
    T2_given_T1: float = math.nan
    given: tuple[float, float] = (math.nan, math.nan)
    frontier: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    certificate: Certificate | None = None
    margins: Margins | None = None
    robust_pair: tuple[float, float] = (math.nan, math.nan)
    robust_margins: Margins | None = None
    hazard: tuple | None = None       # ((T1, T2) deploys, (T1', T2') >= it fails) or None
    hazard_area: float = 0.0          # N*m^2 of the map that fails above a deploying pair
    topology: dict = field(default_factory=dict)
    furthest_deg: tuple[float, float] = (math.nan, math.nan)
    evaluations: int = 0
    best_run: RunResult | None = None
    fmap: FeasibilityMap | None = None
    lines: list = field(default_factory=list)     # (T1, T2, deployed, t) of line searches
    notes: list[str] = field(default_factory=list)

    @property
    def found(self) -> bool:
        return math.isfinite(self.T_minmax)


class _Evaluator:
    """Cached deployment runs of one case at constant torques (t_end = t_max)."""

    def __init__(self, spec: CaseSpec, outcomes=None):
        from .outcomes import deploy_outcomes

        self.spec = spec
        self._outcomes = outcomes or deploy_outcomes
        self.setup = setup_of(spec)
        self.time = replace(self.setup.time, t_end=spec.time.t_max)
        self.cache: dict[tuple[float, float], RunResult] = {}
        self.outcomes: dict[tuple[float, float], tuple[bool, float]] = {}

    def run(self, T1: float, T2: float) -> RunResult:
        key = (round(T1, 12), round(T2, 12))
        if key not in self.cache:
            integ = self.setup.integrator(with_torques(self.spec, T1, T2))
            self.cache[key] = run(integ, self.setup.backend, self.time, self.setup.coupling)
        return self.cache[key]

    def ok(self, T1: float, T2: float) -> bool:
        """Deploys by t_max (from a full run)."""
        r = self.run(T1, T2)
        return r.deployed and r.deploy_time <= self.spec.time.t_max + 1e-12

    def batch(self, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(deployed by t_max, deploy time [s]) for an (n, 2) array of torque pairs [N*m]: one
        batched co-simulation of the pairs not run yet (:func:`deploy_outcomes`), cached."""
        pairs = np.asarray(pairs, dtype=float).reshape(-1, 2)
        keys = [(round(a, 12), round(b, 12)) for a, b in pairs]
        todo = sorted(set(keys) - set(self.outcomes))
        if todo:
            out = self._outcomes(self.spec, np.array(todo), t_end=self.time.t_max)
            for k, dep, t in zip(todo, out.deployed, out.deploy_time):
                ok = bool(dep) and t <= self.spec.time.t_max + 1e-12
                self.outcomes[k] = (ok, float(t) if ok else math.nan)
        ok = np.array([self.outcomes[k][0] for k in keys], dtype=bool)
        return ok, np.array([self.outcomes[k][1] for k in keys], dtype=float)

    @property
    def evaluations(self) -> int:
        """Distinct torque pairs co-simulated (outcome-only and full runs)."""
        return len(set(self.outcomes) | set(self.cache))


@dataclass(frozen=True)
class Line:
    """The torque of ``axis`` (0: T1, 1: T2) going from ``start`` to ``stop`` [N*m], the other
    axis held at ``other``."""

    axis: int
    other: float
    start: float
    stop: float

    def pair(self, x: float) -> tuple[float, float]:
        return (x, self.other) if self.axis == 0 else (self.other, x)


def search_lines(evaluate, lines: list[Line], step: float, unit: float
                 ) -> list[tuple[tuple[float, float] | None, list[tuple[float, bool]]]]:
    """Where the outcome first changes from its value at the start, along each line.

    Every line is sampled every ``step`` and all of them in one call of ``evaluate`` (one batch
    of runs); then every first change is bisected to ``unit``, one batch per round. Returns per
    line ((last x like the start, first x unlike it), or None if nothing changes; every sample
    as (x, outcome))."""
    coarse = []
    for ln in lines:
        span, sign = abs(ln.stop - ln.start), (1.0 if ln.stop >= ln.start else -1.0)
        n = max(0, math.ceil(span / step - 1e-9))
        coarse.append([ln.start + sign * min(k * step, span) for k in range(n + 1)])
    flat = [ln.pair(x) for ln, xs in zip(lines, coarse) for x in xs]
    ok = iter(evaluate(np.array(flat, dtype=float).reshape(-1, 2))[0])
    samples = [[(x, bool(next(ok))) for x in xs] for xs in coarse]
    brackets = []
    for smp in samples:
        k = next((k for k in range(1, len(smp)) if smp[k][1] != smp[0][1]), None)
        brackets.append(None if k is None else [smp[k - 1][0], smp[k][0]])
    while True:
        open_ = [i for i, b in enumerate(brackets)
                 if b is not None and abs(b[1] - b[0]) > unit * (1 + 1e-9)]
        if not open_:
            break
        mids = [0.5 * sum(brackets[i]) for i in open_]
        res = evaluate(np.array([lines[i].pair(m) for i, m in zip(open_, mids)], dtype=float))[0]
        for i, m, v in zip(open_, mids, res):
            samples[i].append((m, bool(v)))
            brackets[i] = [m, brackets[i][1]] if bool(v) == samples[i][0][1] else \
                [brackets[i][0], m]
    return [(None if b is None else (b[0], b[1]), smp) for b, smp in zip(brackets, samples)]


def search(spec: CaseSpec, cap: float = 100.0, tol: float = 0.1, grid: int = 11,
           topology: float = 5.0, progress=None, outcomes=None) -> MinTorqueResult:
    """Map the feasible torques of one case and read its minima (see the module docstring).

    Parameters
    ----------
    spec : the case; its drive laws are replaced by constant torques.
    cap : the map covers [0, cap]^2 N*m.
    tol : requested resolution [N*m]; the lattice unit used (``result.tol``) is <= tol.
    grid : coarse samples per axis. topology : smallest quadtree cell [N*m].
    progress : optional callable(n) told of every n runs done.
    outcomes : what runs the batches of torque pairs, with the signature of
        :func:`orchestrator.app.outcomes.deploy_outcomes` (the default); e.g.
        :meth:`orchestrator.app.shared_batches.SharedBatches.deploy_outcomes`.
    """
    settings = MapSettings(cap=cap, grid=grid, topology=max(topology, tol), resolution=tol)
    ev = _Evaluator(spec, outcomes)
    d = spec.drive
    given = (getattr(d.axis1, "torque", math.nan), getattr(d.axis2, "torque", math.nan))
    fmap = FeasibilityMap(ev.batch, settings, progress=progress).build()
    res = MinTorqueResult(name=spec.name, mode=spec.mode, airspeed=spec.airspeed,
                          status="", tol=fmap.unit, cap=cap, given=given, fmap=fmap)
    mins = find_minima(fmap)
    res.notes += mins.notes
    res.topology = fmap.topology()
    if mins.minmax is None:
        r = ev.run(cap, cap)
        res.furthest_deg = tuple(float(x) for x in np.degrees(np.nanmax(r.arrays["theta"], 0)))
        res.best_run = r
        res.status = (f"cannot deploy: no pair up to {cap:g} N*m deploys by t_max = "
                      f"{spec.time.t_max:g} s ({fmap.evaluations} pairs sampled); furthest "
                      f"angles {res.furthest_deg[0]:.1f} / {res.furthest_deg[1]:.1f} deg at "
                      f"({cap:g}, {cap:g})")
        res.evaluations = ev.evaluations
        return res
    u = fmap.unit
    res.pair = (mins.minmax[0] * u, mins.minmax[1] * u)
    res.T_minmax = max(res.pair)
    res.pair_sum = (mins.minsum[0] * u, mins.minsum[1] * u)
    res.T_minsum = sum(res.pair_sum)
    res.certificate = mins.certificate
    res.robust_pair = (mins.robust[0] * u, mins.robust[1] * u)
    step = cap / (settings.grid - 1)
    lines = _margin_lines(res.pair, cap) + _margin_lines(res.robust_pair, cap)
    have_given = not any(math.isnan(g) for g in given)
    if have_given:
        lines += [Line(0, given[1], 0.0, cap), Line(1, given[0], 0.0, cap)]
    found = search_lines(ev.batch, lines, step, u)
    for ln, (_, smp) in zip(lines, found):
        res.lines += [(*ln.pair(x), v) for x, v in smp]
    res.margins = _margins(lines[:4], found[:4])
    res.robust_margins = _margins(lines[4:8], found[4:8])
    if have_given:
        for attr, (hit, smp) in zip(("T1_given_T2", "T2_given_T1"), found[8:]):
            setattr(res, attr, 0.0 if smp[0][1] else (math.nan if hit is None else hit[1]))
    res.best_run = ev.run(*res.pair)
    res.deploy_time = res.best_run.deploy_time
    res.frontier = _frontier(fmap)
    res.hazard = fmap.hazard_evidence()
    res.hazard_area = float(fmap.hazard().sum()) * u * u
    res.status = _status(res)
    res.evaluations = ev.evaluations
    return res


def _margin_lines(pair: tuple[float, float], cap: float) -> list[Line]:
    """T1 falling to 0 and rising to the cap with T2 held, then the same for T2."""
    return [Line(axis, pair[1 - axis], pair[axis], stop) for axis in (0, 1)
            for stop in (0.0, cap)]


def _margins(lines: list[Line], found) -> Margins:
    """Margins from the four line searches of :func:`_margin_lines` (the pair must deploy):
    up to the last deploying sample before the first failure, or to the edge."""
    out = []
    for ln, (hit, smp) in zip(lines, found):
        if not smp[0][1]:
            raise ValueError(f"margins of {ln.pair(ln.start)}: the pair does not deploy")
        out.append((abs(ln.stop - ln.start), True) if hit is None
                   else (abs(hit[0] - ln.start), False))
    (d1, z1), (u1, c1), (d2, z2), (u2, c2) = out
    return Margins(T1_down=d1, T1_up=u1, T2_down=d2, T2_up=u2, to_zero=(z1, z2),
                   to_cap=(c1, c2))


def _frontier(fmap: FeasibilityMap) -> np.ndarray:
    """(smallest deploying T1, T2) on every topology row of the map [N*m]; nan: none."""
    r = fmap.raster()
    rows = []
    for j in range(0, fmap.n, fmap.top):
        col = np.flatnonzero(r[:, j])
        rows.append((col[0] * fmap.unit if len(col) else math.nan, j * fmap.unit))
    return np.array(rows, dtype=float).reshape(-1, 2)


def _status(res: MinTorqueResult) -> str:
    cert = res.certificate.describe()
    parts = []
    if res.hazard is not None:
        (a, b), (c, d) = res.hazard
        parts.append(f"more torque fails: ({a:.3g}, {b:.3g}) deploys, ({c:.3g}, {d:.3g}) "
                     f"does not ({res.hazard_area:.0f} N*m^2 of the map fails above a "
                     "deploying pair)")
    m = res.margins
    if m is not None and ((not m.to_cap[0] and m.T1_up < res.cap) or
                          (not m.to_cap[1] and m.T2_up < res.cap)):
        parts.append(f"the minimum fails if a torque rises: margins {m.describe()}")
    topo = res.topology
    if topo.get("regions", 1) > 1:
        parts.append(f"F has {topo['regions']} separate regions")
    if topo.get("holes", 0):
        parts.append(f"F has {topo['holes']} holes")
    if not parts:
        return f"ok ({cert})"
    return "non-monotone: " + "; ".join(parts) + f"; minimum {cert}"


def write_result(f, spec: CaseSpec, res: MinTorqueResult) -> None:
    """Store ``res`` under /mintorque/<name> and /feasibility/<name>, and its best run under
    /cases (HDF5 file ``f``)."""
    from ..io.hdf5 import write_case
    from .feasibility_io import write_map

    g = f.require_group("mintorque")
    if spec.name in g:
        del g[spec.name]
    m = g.create_group(spec.name)
    cert = res.certificate
    m.attrs.update({"mode": res.mode, "airspeed": res.airspeed, "status": res.status,
                    "tol": res.tol, "cap": res.cap, "T_minmax": res.T_minmax,
                    "pair": np.array(res.pair), "deploy_time": res.deploy_time,
                    "T_minsum": res.T_minsum, "pair_sum": np.array(res.pair_sum),
                    "T1_given_T2": res.T1_given_T2, "T2_given_T1": res.T2_given_T1,
                    "given": np.array(res.given), "furthest_deg": np.array(res.furthest_deg),
                    "certificate_level": cert.level if cert else math.nan,
                    "certificate_spacing": cert.spacing if cert else math.nan,
                    "certificate_samples_below": cert.samples_below if cert else 0,
                    "robust_pair": np.array(res.robust_pair),
                    "hazard_area": res.hazard_area,
                    "evaluations": res.evaluations, "units": "N*m, s, deg"})
    for key, mg in (("margins", res.margins), ("robust_margins", res.robust_margins)):
        if mg is not None:
            m.attrs[key] = np.array([mg.T1_down, mg.T1_up, mg.T2_down, mg.T2_up])
            m.attrs[key + "_edge"] = np.array([*mg.to_zero, *mg.to_cap], dtype=np.int8)
    if res.hazard is not None:
        m.attrs["hazard_evidence"] = np.array(res.hazard, dtype=float)
    d = m.create_dataset("frontier", data=res.frontier)
    d.attrs["columns"] = "T1_min, T2"
    d.attrs["units"] = "N*m"
    if res.fmap is not None:
        write_map(f, spec.name, res)
    if res.best_run is not None:
        pair = res.pair if res.found else (res.cap, res.cap)
        best_spec = with_torques(spec, *pair)
        g_case = write_case(f["cases"], best_spec, res.best_run)
        m.attrs["best_case_id"] = g_case.attrs["case_id"]


def search_task(spec_json: str, cap: float, tol: float, grid: int, topology: float
                ) -> MinTorqueResult:
    """Worker entry point (picklable arguments)."""
    return search(CaseSpec.model_validate_json(spec_json), cap, tol, grid, topology)
