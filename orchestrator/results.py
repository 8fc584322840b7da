"""Reading results files: cases with their spec fields, arrays with units, filters.

    from orchestrator.results import open_results
    with open_results("study.h5") as r:
        for c in r.cases(mode="synchronous", status="complete"):
            theta = r.array(c.case_id, "theta")          # (n, 2) [rad]
            print(c.name, c.airspeed, c.deploy_time, theta.units)

A file of another schema (major) version, or one that is not a foldwing results file, raises
:class:`~orchestrator.errors.SpecError` naming both versions; a corrupt file raises it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import yaml

from .errors import SpecError
from .io.hdf5 import SCHEMA_NAME, SCHEMA_VERSION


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
    outcome: str
    deploy_time: float
    arrival: tuple[float, float]
    latch_omega: tuple[float, float]
    latch_energy: tuple[float, float]
    spec: dict

    @property
    def torques(self) -> tuple[float, float]:
        d = self.spec.get("drive", {})
        return tuple(float(d.get(a, {}).get("torque", math.nan)) for a in ("axis1", "axis2"))


class Results:
    """An open results file (use as a context manager)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self.f = h5py.File(self.path, "r")
        except FileNotFoundError:
            raise SpecError(f"{path}: no such file") from None
        except OSError as exc:
            raise SpecError(f"{path}: not a readable HDF5 file ({exc})") from None
        name = self.f.attrs.get("schema_name")
        version = str(self.f.attrs.get("schema_version", "?"))
        if name != SCHEMA_NAME:
            self.f.close()
            raise SpecError(f"{path}: not a foldwing results file (schema_name {name!r})")
        if version.split(".")[0] != SCHEMA_VERSION.split(".")[0]:
            self.f.close()
            raise SpecError(f"{path}: schema version {version} is not readable by this "
                            f"version of foldwing (reads {SCHEMA_VERSION}); no migration known")

    def __enter__(self) -> Results:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.f.close()

    def _info(self, cid: str, g: h5py.Group) -> CaseInfo:
        a = g.attrs

        def pair(key):
            v = a.get(key, (math.nan, math.nan))
            return (float(v[0]), float(v[1]))

        return CaseInfo(case_id=cid, name=str(a.get("name", cid)), mode=str(a.get("mode", "")),
                        airspeed=float(a.get("airspeed", math.nan)),
                        source=str(a.get("source", "foldwing")), status=str(a.get("status", "")),
                        outcome=str(a.get("outcome", "")),
                        deploy_time=float(a.get("deploy_time", math.nan)),
                        arrival=pair("arrival"), latch_omega=pair("latch_omega"),
                        latch_energy=pair("latch_energy"),
                        spec=yaml.safe_load(a.get("spec_yaml", "{}")) or {})

    def cases(self, *, mode: str | None = None, airspeed: float | None = None,
              status: str | None = None, source: str | None = None) -> list[CaseInfo]:
        """Cases, optionally filtered (airspeed to 1e-9 m/s), sorted by mode, airspeed, name."""
        out = []
        for cid, g in self.f.get("cases", {}).items():
            c = self._info(cid, g)
            if ((mode is None or c.mode == mode) and (status is None or c.status == status)
                    and (source is None or c.source == source)
                    and (airspeed is None or abs(c.airspeed - airspeed) < 1e-9)):
                out.append(c)
        return sorted(out, key=lambda c: (c.mode, c.airspeed, c.name))

    def case(self, case_id: str) -> CaseInfo:
        if case_id not in self.f.get("cases", {}):
            raise SpecError(f"{self.path}: no case {case_id}")
        return self._info(case_id, self.f["cases"][case_id])

    def array(self, case_id: str, name: str) -> UnitArray:
        g = self.f["cases"][case_id]
        if name not in g:
            raise SpecError(f"{self.path}: case {case_id} has no dataset {name!r} "
                            f"(has {', '.join(sorted(g))})")
        d = g[name]
        arr = np.asarray(d[()]).view(UnitArray)
        arr.units = str(d.attrs.get("units", ""))
        return arr

    def group(self, name: str) -> h5py.Group | None:
        """A top-level group such as ``mintorque`` or ``surfaces`` (None if absent)."""
        return self.f.get(name)


def open_results(path: str | Path) -> Results:
    return Results(path)
