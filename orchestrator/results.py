"""Reading results files: cases with their spec fields, arrays with units, filters.

    from orchestrator.results import open_results
    with open_results("study.h5") as r:
        for c in r.cases(mode="synchronous", status="complete"):
            theta = r.array(c.case_id, "theta")          # (n, 2) [rad]
            print(c.name, c.airspeed, c.deploy_time, theta.units)

A file of schema 1.x is read as schema 2.0 (``events.axis`` 1 or 2, every text ``str``; see
:mod:`orchestrator.io.schema`). A file of another schema version, or one that is not a foldwing
results file, raises :class:`~orchestrator.errors.SpecError` naming the versions; a corrupt
file raises it too, and so does any attribute or dataset of the wrong type, shape or size, or
a soft or external link, with the file and the HDF5 path in the message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .cosim.outcome import Outcome
from .errors import SpecError
from .io.h5read import MAX_TEXT, Checked, as_str, open_h5
from .io.safe_yaml import load_yaml_text
from .io.schema import (
    CASE,
    MINTORQUE,
    SURFACES,
    as_text,
    events_of,
)
from .io.schema_check import check_results_root


class UnitArray(np.ndarray):
    """A numpy array with a ``units`` string."""

    units: str = ""


@dataclass(frozen=True)
class CaseInfo:
    case_id: str
    name: str
    mode: str
    airspeed: float
    source: str
    status: str
    outcome: Outcome      # the stored text, with its verdict and reason
    deploy_time: float
    arrival: tuple[float, float]
    latch_omega: tuple[float, float]
    latch_energy: tuple[float, float]
    spec: dict

    @property
    def torques(self) -> tuple[float, float]:
        d = self.spec.get("drive")
        out = []
        for a in ("axis1", "axis2"):
            v = d.get(a) if isinstance(d, dict) else None
            t = v.get("torque") if isinstance(v, dict) else None
            out.append(float(t) if _is_number(t) else math.nan)
        return tuple(out)


@dataclass(frozen=True)
class OpenFoamPoses:
    """One ``/openfoam/<case>`` group (``foldwing ingest`` of an OpenFOAM tree): the static
    poses of one case, CFD beside the panel model at the same pose.

    ``theta`` (n, 2) [rad]; ``airspeed`` (n,) [m/s]; ``Q``, ``Q_se``, ``Q_panel`` (n, 2)
    [N*m] hinge moments about axes 1 and 2 (positive drives theta positive), the CFD's mean,
    its standard error (0 for a steady run) and the panel model's; ``F_w``, ``F_panel_w``
    (n, 3) [N] force in wing axes W (y normal to the plate); ``status``, ``solver``,
    ``pose_class`` one text per pose; ``converged`` (n,) bool.
    """

    name: str
    case_id: str
    mesh: str
    cells: int
    theta: np.ndarray
    airspeed: np.ndarray
    Q: np.ndarray
    Q_se: np.ndarray
    Q_panel: np.ndarray
    F_w: np.ndarray
    F_panel_w: np.ndarray
    status: tuple[str, ...]
    solver: tuple[str, ...]
    pose_class: tuple[str, ...]
    converged: np.ndarray


@dataclass(frozen=True)
class ModeChoice:
    """Per airspeed, which mode needs the least torque over the samples of a study.

    ``airspeeds`` (a,) [m/s]; ``modes`` the m mode names; ``probability`` (a, m) the share of
    samples in which each mode is the least (ties excluded); ``tie`` and ``none`` (a,) the
    shares of samples with a tie (modes within ``resolution`` [N*m]) and with no mode that
    deploys; ``metric`` the output compared (``min_torque``, or the deployment time)."""

    metric: str
    resolution: float
    airspeeds: np.ndarray
    modes: tuple[str, ...]
    probability: np.ndarray
    tie: np.ndarray
    none: np.ndarray


@dataclass(frozen=True)
class UncertaintyStudy:
    """The ``/uncertainty`` group (``foldwing uncertainty``): m samples of d inputs, B base
    cases (mode x airspeed).

    ``unit``, ``values`` (m, d): the sample points in the unit hypercube and their SI values
    (the dotted spec fields ``paths``); ``bases`` (name, mode, airspeed [m/s]) per base case;
    ``outputs[name]`` (B, m) with its ``units`` (``deploy_time`` [s], ``latch_energy_1/2``
    [J], ``lock_torque_1/2``, ``drive_torque``, ``min_torque`` [N*m]; nan: not reached);
    ``sobol[name][key]`` (B, d) for key S1, ST, S1_conf, ST_conf (method sobol only, else
    empty)."""

    method: str
    samples: int
    seed: int
    metric: str
    paths: tuple[str, ...]
    inputs: dict
    unit: np.ndarray
    values: np.ndarray
    bases: tuple[tuple[str, str, float], ...]
    outputs: dict[str, UnitArray]
    mode_choice: ModeChoice
    sobol: dict[str, dict[str, np.ndarray]]


@dataclass(frozen=True)
class DesignRecord:
    """One ``/design/<case>`` group (``foldwing design``): p candidate torque pairs.

    ``pairs`` (p, 2) [N*m]; ``costs`` (p, 4) in the columns ``cost_names`` (drive_torque
    [N*m], latch_energy [J], lock_torque [N*m], deploy_time [s]); ``peak_omega`` (p, 2)
    [rad/s]; ``pareto``, ``admissible`` (p,) bool; ``recommended`` the row of the
    recommendation or None; ``margins`` its margin to each limit; ``limits`` the spec's
    ``limits:``; ``note`` why nothing is admissible (if so); ``damper`` the sized damper's
    attributes (empty without one)."""

    name: str
    mode: str
    airspeed: float
    note: str
    cost_names: str
    limits: dict
    recommended: int | None
    pairs: np.ndarray
    costs: np.ndarray
    peak_omega: np.ndarray
    pareto: np.ndarray
    admissible: np.ndarray
    margins: dict[str, float]
    damper: dict


_TEXTS = tuple(CASE.attr(k) for k in ("name", "mode", "source", "status", "outcome"))
# what reports read of a /mintorque/<case> group (kinds and lengths from the schema)
_MINTORQUE_READ = tuple(MINTORQUE.attr(k) for k in (
    "mode", "status", "best_case_id", "airspeed", "T_minmax", "T1_given_T2", "T2_given_T1",
    "tol", "deploy_time", "pair", "given", "furthest_deg"))
_SURFACE_READ = (SURFACES.attr("mode"), SURFACES.attr("airspeed"))


class Results:
    """An open results file (use as a context manager). Every attribute and dataset read
    through it is checked (type, shape, size; spec YAML with the spec guards): a file made by
    someone else fails with a one-line SpecError naming the file and the HDF5 path."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.f = open_h5(self.path)
        self.c = Checked(self.f, str(path))
        try:
            self._check_root()
        except BaseException:
            self.f.close()
            raise

    def _check_root(self) -> None:
        self.major = check_results_root(self.f, self.c, self.path)

    def __enter__(self) -> Results:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.f.close()

    def _info(self, cid: str, g: h5py.Group) -> CaseInfo:
        c = self.c
        text = {a.name: c.attr(g, a, cid if a.name == "name" else "") for a in _TEXTS}
        spec_yaml = c.text(g, "spec_yaml", "", MAX_TEXT)
        spec = load_yaml_text(spec_yaml, f"{self.path}: {g.name} attribute 'spec_yaml'") \
            if spec_yaml else {}
        nan2 = (math.nan, math.nan)
        return CaseInfo(case_id=cid, name=text["name"], mode=text["mode"],
                        airspeed=c.number(g, "airspeed", math.nan),
                        source=text["source"] or "foldwing", status=text["status"],
                        outcome=Outcome.parse(text["outcome"]),
                        deploy_time=c.number(g, "deploy_time", math.nan),
                        arrival=c.numbers(g, "arrival", 2, nan2),
                        latch_omega=c.numbers(g, "latch_omega", 2, nan2),
                        latch_energy=c.numbers(g, "latch_energy", 2, nan2), spec=spec)

    def _cases_group(self) -> h5py.Group | None:
        return self.c.member(self.f, "cases") if "cases" in self.f else None

    def cases(self, *, mode: str | None = None, airspeed: float | None = None,
              status: str | None = None, source: str | None = None) -> list[CaseInfo]:
        """Cases, optionally filtered (airspeed to 1e-9 m/s), sorted by mode, airspeed, name."""
        out = []
        group = self._cases_group()
        for cid, g in self.c.members(group) if group is not None else []:
            c = self._info(cid, g)
            if ((mode is None or c.mode == mode) and (status is None or c.status == status)
                    and (source is None or c.source == source)
                    and (airspeed is None or abs(c.airspeed - airspeed) < 1e-9)):
                out.append(c)
        return sorted(out, key=lambda c: (c.mode, c.airspeed, c.name))

    def case(self, case_id: str) -> CaseInfo:
        group = self._cases_group()
        if group is None or case_id not in group:
            raise SpecError(f"{self.path}: no case {str(case_id)[:80]}")
        return self._info(case_id, self.c.member(group, case_id))

    def array(self, case_id: str, name: str) -> UnitArray:
        group = self._cases_group()
        if group is None or case_id not in group:
            raise SpecError(f"{self.path}: no case {str(case_id)[:80]}")
        g = self.c.member(group, case_id)
        if name not in g:
            raise SpecError(f"{self.path}: case {case_id} has no dataset {name!r} "
                            f"(has {', '.join(sorted(g))[:200]})")
        dims = next((d.dims for d in CASE.datasets if d.name == name), None)
        shape = {"ndim": 1} if dims is not None and len(dims) == 1 else \
            {"ndim": 2, "cols": dims[1]} if dims is not None else {}
        arr = self.c.dataset(g, name, numeric=name != "events", **shape)
        if name == "events":
            arr = events_of(arr, self.major)
        arr = arr.view(UnitArray)
        if shape and name != "t" and "t" in g:
            n = self.c.member(g, "t", h5py.Dataset).shape
            if n[:1] != arr.shape[:1]:
                raise self.c.fail(f"{g.name}/{name}", f"has {arr.shape[0]} rows, t has "
                                  f"{n[0] if n else 0}")
        arr.units = self.c.text(g[name], "units", "", 200)
        return arr

    def summary(self) -> np.ndarray:
        """The ``/summary`` table, one row per complete case (text fields as ``str``;
        airspeed m/s, T1/T2 N*m, times s, latch_omega rad/s, latch_energy J); empty when the
        file has none."""
        if "summary" not in self.f:
            return np.zeros(0, dtype=[("case_id", object)])
        return as_text(self.c.dataset(self.f, "summary", ndim=1, numeric=False))

    def group(self, name: str) -> h5py.Group | None:
        """A top-level group such as ``mintorque`` or ``surfaces`` (None if absent), its
        members checked for what reports read from them."""
        if name not in self.f:
            return None
        g = self.c.member(self.f, name)
        for _, m in self.c.members(g):
            if name == "mintorque":
                self._check_mintorque(m)
            elif name == "surfaces":
                self._check_surface(m)
        return g

    def openfoam(self) -> list[OpenFoamPoses]:
        """Every ``/openfoam/<case>`` group (empty when the file has none), checked: shapes
        agree with the pose count, texts are ``str``."""
        if "openfoam" not in self.f:
            return []
        c = self.c
        out = []
        for name, g in c.members(c.member(self.f, "openfoam")):
            theta = c.dataset(g, "theta", ndim=2, cols=2)
            n = len(theta)

            def rows(key, cols, g=g, n=n):
                a = c.dataset(g, key, ndim=2, cols=cols)
                if len(a) != n:
                    raise c.fail(f"{g.name}/{key}", f"{len(a)} rows for {n} poses")
                return np.asarray(a, dtype=float)

            def texts(key, g=g, n=n):
                a = c.dataset(g, key, ndim=1, numeric=False)
                if len(a) != n:
                    raise c.fail(f"{g.name}/{key}", f"{len(a)} entries for {n} poses")
                return tuple(as_str(x) for x in a)

            airspeed = c.dataset(g, "airspeed", ndim=1)
            converged = c.dataset(g, "converged", ndim=1)
            for key, a in (("airspeed", airspeed), ("converged", converged)):
                if len(a) != n:
                    raise c.fail(f"{g.name}/{key}", f"{len(a)} entries for {n} poses")
            out.append(OpenFoamPoses(
                name=name, case_id=c.text(g, "case_id", "", 64), mesh=c.text(g, "mesh", "", 32),
                cells=int(c.number(g, "cells", 0)), theta=np.asarray(theta, dtype=float),
                airspeed=np.asarray(airspeed, dtype=float), Q=rows("Q", 2),
                Q_se=rows("Q_se", 2), Q_panel=rows("Q_panel", 2), F_w=rows("F_w", 3),
                F_panel_w=rows("F_panel_w", 3), status=texts("status"),
                solver=texts("solver"), pose_class=texts("pose_class"),
                converged=np.asarray(converged) != 0))
        return out

    def uncertainty(self) -> UncertaintyStudy | None:
        """The ``/uncertainty`` group (None when the file has none), checked: shapes agree
        with the sample, input and base counts, texts are ``str``."""
        if "uncertainty" not in self.f:
            return None
        c = self.c
        g = c.member(self.f, "uncertainty")
        unit = np.asarray(c.array(g, "unit", (None, None)), dtype=float)
        m, d = unit.shape
        values = np.asarray(c.array(g, "values", (m, d)), dtype=float)
        paths = c.json(g, "paths", list)
        if len(paths) != d or not all(isinstance(x, str) for x in paths):
            raise c.fail(f"{g.name} attribute 'paths'", f"must be {d} texts")
        raw = c.dataset(g, "bases", ndim=1, numeric=False)
        if raw.dtype.names is None or not {"name", "mode", "airspeed"} <= set(raw.dtype.names) \
                or raw.dtype["airspeed"].kind not in "fiu":
            raise c.fail(f"{g.name}/bases", "must be a table of name, mode, airspeed [m/s]")
        bases = tuple((as_str(r["name"]), as_str(r["mode"]), float(r["airspeed"])) for r in raw)
        outputs = {}
        og = c.member(g, "outputs")
        for name, d_ in c.members(og, h5py.Dataset):
            out = np.asarray(c.array(og, name, (len(bases), m)), dtype=float).view(UnitArray)
            out.units = c.text(d_, "units", "", 32)
            outputs[name] = out
        mc = c.member(g, "mode_choice")
        airspeeds = np.asarray(c.array(mc, "airspeeds", (None,)), dtype=float)
        modes = tuple(as_str(x) for x in c.dataset(mc, "modes", ndim=1, numeric=False))
        probability = np.asarray(c.array(mc, "probability", (len(airspeeds), len(modes))),
                                 dtype=float)
        shares = {key: np.asarray(c.array(mc, key, (len(airspeeds),)), dtype=float)
                  for key in ("tie", "none")}
        choice = ModeChoice(metric=c.text(mc, "metric", "", 64),
                            resolution=c.number(mc, "resolution", math.nan),
                            airspeeds=airspeeds, modes=modes, probability=probability,
                            **shares)
        sobol: dict[str, dict[str, np.ndarray]] = {}
        if "sobol" in g:
            for name, h in c.members(c.member(g, "sobol")):
                sobol[name] = {}
                for key in ("S1", "ST", "S1_conf", "ST_conf"):
                    sobol[name][key] = np.asarray(c.array(h, key, (len(bases), d)), dtype=float)
        return UncertaintyStudy(
            method=c.text(g, "method", "", 16), samples=c.whole(g, "samples"),
            seed=c.whole(g, "seed"), metric=c.text(g, "metric", "", 64),
            paths=tuple(paths), inputs=c.json(g, "inputs", dict), unit=unit,
            values=values, bases=bases, outputs=outputs, mode_choice=choice, sobol=sobol)

    def designs(self) -> list[DesignRecord]:
        """Every ``/design/<case>`` group (empty when the file has none), checked: every
        dataset has one row per candidate pair, texts are ``str``."""
        if "design" not in self.f:
            return []
        c = self.c
        out = []
        for name, g in c.members(c.member(self.f, "design")):
            pairs = np.asarray(c.array(g, "pairs", (None, 2)), dtype=float)
            n = len(pairs)
            arrays = {key: np.asarray(c.array(g, key, shape), dtype=bool if len(shape) == 1
                                      else float)
                      for key, shape in (("costs", (n, 4)), ("peak_omega", (n, 2)),
                                         ("pareto", (n,)), ("admissible", (n,)))}
            row = c.whole(g, "recommended", -1)
            if not -1 <= row < n:
                raise c.fail(f"{g.name} attribute 'recommended'", f"must be -1 ... {n - 1}")
            margins = {k[len("margin_"):]: c.number(g, k) for k in g.attrs
                       if k.startswith("margin_")}
            damper = {}
            for key in ("damper_axis", "damper_c", "damper_energy", "damper_deploy_time"):
                if key in g.attrs:
                    damper[key[len("damper_"):]] = c.number(g, key)
            for key in ("damper_status", "damper_device"):
                if key in g.attrs:
                    damper[key[len("damper_"):]] = c.text(g, key, "", MAX_TEXT)
            out.append(DesignRecord(
                name=name, mode=c.text(g, "mode", "", 32),
                airspeed=c.number(g, "airspeed", math.nan), note=c.text(g, "note", "", MAX_TEXT),
                cost_names=c.text(g, "costs", "", MAX_TEXT), limits=c.json(g, "limits", dict),
                recommended=None if row < 0 else row, pairs=pairs, margins=margins,
                damper=damper, **arrays))
        return out

    def _check_mintorque(self, m: h5py.Group) -> None:
        for a in _MINTORQUE_READ:
            self.c.attr(m, a, "") if a.when else self.c.attr(m, a)

    def _check_surface(self, s: h5py.Group) -> None:
        """What reports read of a surface: mode, airspeed and the datasets, their lengths
        consistent (``T1`` (n,), ``T2`` (m,), ``deploy_time`` (n, m))."""
        c = self.c
        for a in _SURFACE_READ:
            c.attr(s, a)
        lengths: dict[str, int] = {}
        for item in SURFACES.datasets:
            arr = c.dataset(s, item.name, ndim=len(item.dims))
            want = tuple(lengths.setdefault(d, n) if isinstance(d, str) else d
                         for d, n in zip(item.dims, arr.shape))
            if arr.shape != want:
                raise c.fail(f"{s.name}/{item.name}", f"must have shape "
                             f"({', '.join(map(str, want))}), got {arr.shape}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def open_results(path: str | Path) -> Results:
    return Results(path)
