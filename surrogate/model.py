"""The hinge-moment surrogate: tables on a similarity grid, its identity, and its HDF5 file.

File layout (``schema_name = foldwing-surrogate``, ``schema_version = 1.0``)::

    /                 attrs: schema_name, schema_version, tool_version, created, kind,
                             wing_hash, dependencies (JSON), panel_options (JSON),
                             source_spec_yaml, reference_length [m], mean_chord [m],
                             similarity (the formula), columns, coordinates
    /grid/<coord>     the nodes of each axis (units attr)
    /table            grid shape + (5,) float32: A1, A2, B1, B2, G (see ``similarity``)
    /added_mass_per_density   (6,6) the panel model's added inertia / rho, W axes about P1
    /sampling         attrs: method, counts, ranges, friction_stride, reference_speed,
                             density, viscosity, states, seconds
    /fit              attrs: method, dtype, range_handling
    /validation/<set> datasets states (n,5: theta1, theta2, omega1, omega2, V), panel (n,2),
                      surrogate (n,2); attrs seed, description, rms_pct_of_range (2,),
                      max_pct_of_range (2,), range (2,) [N*m]

The identity: ``wing_hash`` is a hash of what the tables depend on (:func:`dependencies`: the
planform, the stowed attitude, the joint axes and points). A spec whose hash differs is refused
when the surrogate is loaded for it. Mass, inertia, drives, airspeed and air do not enter (the
similarity scaling carries airspeed, density and viscosity exactly); the joint ranges must lie
inside the surrogate's theta range (checked separately).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from orchestrator import __version__
from orchestrator.errors import SpecError
from orchestrator.io.hdf5 import atomic_h5
from orchestrator.physics.aero.separated import friction_coefficient

from .grid import Axis, Grid, interpolate
from .similarity import COORDS, UNITS, to_similarity

SCHEMA_NAME = "foldwing-surrogate"
SCHEMA_VERSION = "1.0"
KIND = "panel-grid"
COLUMNS = ("A1", "A2", "B1", "B2", "G")
SIMILARITY = ("Q_i = rho U^2 (A_i + Cf(Re) B_i), Re = rho U mean_chord G / mu, "
              "U = sqrt(V^2 + (L w1)^2 + (L w2)^2), phi = atan2(L w1, V), "
              "chi = atan2(L w2, sqrt(V^2 + (L w1)^2)), L = reference_length")
#: a coordinate outside the grid by less than this [rad] is round-off, not a range excursion
RANGE_TOL = 1e-9


def dependencies(spec) -> dict:
    """What the surrogate's tables depend on, from a case spec (JSON-able, canonical)."""
    w, j = spec.wing, spec.joints
    return {
        "planform": w.planform.model_dump(mode="json"),
        "stowed_attitude": [list(r) for r in w.stowed_attitude],
        "axis1": {"axis": list(j.axis1.axis), "point": list(j.axis1.point)},
        "axis2": {"axis": list(j.axis2.axis), "point": list(j.axis2.point)},
    }


def wing_hash(spec) -> str:
    text = json.dumps(dependencies(spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(f"{SCHEMA_NAME}-{SCHEMA_VERSION}\n{text}".encode()).hexdigest()[:16]


@dataclass
class Surrogate:
    """In-memory surrogate (see the module docstring for the meaning of the fields)."""

    grid: Grid
    table: np.ndarray
    reference_length: float
    mean_chord: float
    added_mass_per_density: np.ndarray
    wing_hash: str
    dependencies: dict
    panel_options: dict
    source_spec_yaml: str = ""
    sampling: dict = field(default_factory=dict)
    fit: dict = field(default_factory=dict)
    validation: dict = field(default_factory=dict)
    path: Path | None = None

    # ------------------------------------------------------------------ evaluation
    def coordinates(self, q, qd, airspeed):
        return to_similarity(q, qd, airspeed, self.reference_length)

    def outside(self, X: np.ndarray) -> np.ndarray:
        """(n,4) bool: coordinate outside the sampled range (beyond a round-off margin)."""
        return (X < self.grid.lo - RANGE_TOL) | (X > self.grid.hi + RANGE_TOL)

    def moments(self, q, qd, airspeed, rho: float, mu: float, *, clamp: bool = False):
        """Hinge moments (n,2) [N*m]; states outside the range raise unless ``clamp``."""
        X, U = self.coordinates(q, qd, airspeed)
        bad = self.outside(X)
        if bad.any() and not clamp:
            k = int(np.flatnonzero(bad.any(axis=1))[0])
            raise ValueError(self.describe_outside(X[k]))
        return self.moments_at(np.clip(X, self.grid.lo, self.grid.hi), U, rho, mu)

    def moments_at(self, X, U, rho, mu) -> np.ndarray:
        """Hinge moments (n,2) [N*m] at similarity coordinates X (n,4) inside the grid (no range
        check; a cell index is kept in the grid, so X a round-off outside extrapolates) and flow
        speeds U (n,) [m/s]; ``rho`` [kg/m^3] and ``mu`` [Pa*s] floats or (n,) arrays."""
        t = interpolate(self.grid, self.table, X)
        re = rho * U * self.mean_chord * t[:, 4] / mu
        cf = friction_coefficient(re)
        return (rho * U * U)[:, None] * (t[:, 0:2] + cf[:, None] * t[:, 2:4])

    def describe_outside(self, x) -> str:
        parts = []
        for d, a in enumerate(self.grid.axes):
            if x[d] < a.lo - RANGE_TOL or x[d] > a.hi + RANGE_TOL:
                parts.append(f"{a.name} = {x[d]:.6g} rad not in [{a.lo:.6g}, {a.hi:.6g}]")
        return ("state outside the surrogate's sampled range: " + ", ".join(parts)
                + " (phi, chi: rate directions, see surrogate.similarity)")

    # ------------------------------------------------------------------ file
    def save(self, path: str | Path) -> None:
        """Write atomically (temporary file + rename)."""
        with atomic_h5(path, results=False) as f:
            a = f.attrs
            a["schema_name"] = SCHEMA_NAME
            a["schema_version"] = SCHEMA_VERSION
            a["tool_version"] = __version__
            a["created"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            a["kind"] = KIND
            a["wing_hash"] = self.wing_hash
            a["dependencies"] = json.dumps(self.dependencies, sort_keys=True)
            a["panel_options"] = json.dumps(self.panel_options, sort_keys=True)
            a["source_spec_yaml"] = self.source_spec_yaml
            a["reference_length"] = self.reference_length
            a["mean_chord"] = self.mean_chord
            a["similarity"] = SIMILARITY
            a["columns"] = json.dumps(COLUMNS)
            a["coordinates"] = json.dumps(COORDS)
            g = f.create_group("grid")
            for ax, unit in zip(self.grid.axes, UNITS):
                d = g.create_dataset(ax.name, data=ax.nodes)
                d.attrs["units"] = unit
                d.attrs["warp"] = ax.warp
                d.attrs["scale"] = ax.scale
            # uncompressed: gzip saved a fifth of the 30 MB of the default grid and cost 2 s
            # to write and 0.4 s to read (0.06 s without)
            d = f.create_dataset("table", data=self.table.astype(np.float32))
            d.attrs["columns"] = json.dumps(COLUMNS)
            d.attrs["units"] = "1 (A, B per rho U^2; G per U)"
            d = f.create_dataset("added_mass_per_density", data=self.added_mass_per_density)
            d.attrs["units"] = "m^3, m^4, m^5 blocks (times rho: kg, kg*m, kg*m^2)"
            for name, attrs in (("sampling", self.sampling), ("fit", self.fit)):
                grp = f.create_group(name)
                for k, v in attrs.items():
                    grp.attrs[k] = json.dumps(v) if isinstance(v, (dict, list, tuple)) else v
            vg = f.create_group("validation")
            for name, v in self.validation.items():
                sg = vg.create_group(name)
                for k in ("states", "panel", "surrogate"):
                    sg.create_dataset(k, data=v[k])
                sg["states"].attrs["columns"] = "theta1, theta2 [rad], omega1, omega2 [rad/s], V"
                sg["panel"].attrs["units"] = "N*m"
                sg["surrogate"].attrs["units"] = "N*m"
                for k, val in v.items():
                    if k not in ("states", "panel", "surrogate"):
                        sg.attrs[k] = val


def load(path: str | Path) -> Surrogate:
    """Read a surrogate file; any problem is a one-line :class:`SpecError`."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: no such surrogate file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise SpecError(f"{path}: not a readable HDF5 file ({_first_line(exc)})") from None
    with f:
        name = f.attrs.get("schema_name")
        version = str(f.attrs.get("schema_version", "?"))
        if name != SCHEMA_NAME:
            raise SpecError(f"{path}: not a foldwing surrogate file (schema_name {name!r}, "
                            f"expected {SCHEMA_NAME!r})")
        if version.split(".")[0] != SCHEMA_VERSION.split(".")[0]:
            raise SpecError(f"{path}: surrogate schema version {version} is not readable by "
                            f"this version of foldwing (reads {SCHEMA_VERSION})")
        try:
            a = f.attrs
            axes = []
            for cname in COORDS:
                d = f["grid"][cname]
                nodes = np.asarray(d[()], dtype=float)
                if nodes.ndim != 1 or nodes.size < 2:
                    raise ValueError(f"grid axis {cname}: must hold at least 2 nodes, got "
                                     f"shape {nodes.shape}")
                ax = Axis(cname, float(nodes[0]), float(nodes[-1]), len(nodes),
                          str(d.attrs.get("warp", "linear")), float(d.attrs.get("scale", 1.0)))
                if not np.allclose(nodes, ax.nodes, rtol=0, atol=1e-12 * (1 + abs(ax.hi))):
                    raise ValueError(f"grid axis {cname}: nodes do not follow its warp")
                axes.append(ax)
            grid = Grid(tuple(axes))
            table = np.asarray(f["table"][()], dtype=float)
            if table.shape != grid.shape + (len(COLUMNS),):
                raise ValueError(f"table shape {table.shape} does not match the grid "
                                 f"{grid.shape} x {len(COLUMNS)}")
            if not np.all(np.isfinite(table)):
                raise ValueError("table holds non-finite values")
            am = np.asarray(f["added_mass_per_density"][()], dtype=float)
            if am.shape != (6, 6):
                raise ValueError("added_mass_per_density is not 6x6")
            s = Surrogate(
                grid=grid, table=table, reference_length=float(a["reference_length"]),
                mean_chord=float(a["mean_chord"]), added_mass_per_density=am,
                wing_hash=str(a["wing_hash"]), dependencies=json.loads(a["dependencies"]),
                panel_options=json.loads(a["panel_options"]),
                source_spec_yaml=str(a.get("source_spec_yaml", "")),
                sampling=_attrs(f.get("sampling")), fit=_attrs(f.get("fit")),
                validation={k: _validation(g) for k, g in f.get("validation", {}).items()},
                path=path)
        except (KeyError, ValueError, TypeError, OSError) as exc:
            raise SpecError(f"{path}: corrupt surrogate file ({_first_line(exc)})") from None
    if not (math.isfinite(s.reference_length) and s.reference_length > 0
            and math.isfinite(s.mean_chord) and s.mean_chord > 0):
        raise SpecError(f"{path}: corrupt surrogate file (bad reference lengths)")
    return s


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0][:200]


def _attrs(g) -> dict:
    if g is None:
        return {}
    out = {}
    for k, v in g.attrs.items():
        if isinstance(v, str) and v[:1] in "[{":
            with contextlib.suppress(ValueError):
                v = json.loads(v)
        out[k] = v.item() if isinstance(v, np.generic) else v
    return out


def _validation(g: h5py.Group) -> dict:
    out = {k: np.asarray(g[k][()]) for k in ("states", "panel", "surrogate")}
    for k, v in g.attrs.items():
        out[k] = v
    return out


def error_stats(panel: np.ndarray, surrogate: np.ndarray) -> dict:
    """Per-axis RMS and max error in % of the panel moments' range over the set."""
    err = surrogate - panel
    rng = np.ptp(panel, axis=0)
    rng = np.where(rng > 0, rng, 1.0)
    return {"range": rng, "rms_pct_of_range": 100 * np.sqrt((err ** 2).mean(axis=0)) / rng,
            "max_pct_of_range": 100 * np.abs(err).max(axis=0) / rng}
