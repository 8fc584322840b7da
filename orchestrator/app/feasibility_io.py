"""``/feasibility/<case>`` in a results file: the map behind a case's minimum torques.

Layout (torques in N*m, times in s)::

    /feasibility/<case>/   attrs: mode, airspeed, cap, grid, topology, unit (the resolution),
                                  evaluations, regions, holes, hazard_area [N*m^2]
        samples            (n, 5) T1, T2, deployed (0/1), deploy_time (nan: not deployed by
                           t_max), source (0: map, 1: line search)
        region             (m, m) uint8 on the lattice T = k * unit: 0 fails, 1 deploys,
                           2 fails although a smaller pair deploys (hazard); gzip
        boundary/<k>       (p, 2) polylines of the boundary of F
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FAILS, DEPLOYS, HAZARD = 0, 1, 2


def write_map(f, name: str, res) -> None:
    """Store the map of a :class:`~orchestrator.app.mintorque.MinTorqueResult`."""
    fmap = res.fmap
    g = f.require_group("feasibility")
    if name in g:
        del g[name]
    m = g.create_group(name)
    s = fmap.settings
    m.attrs.update({"mode": res.mode, "airspeed": res.airspeed, "cap": s.cap, "grid": s.grid,
                    "topology": fmap.top * fmap.unit, "unit": fmap.unit,
                    "evaluations": res.evaluations, "hazard_area": res.hazard_area,
                    "regions": res.topology.get("regions", 0),
                    "holes": res.topology.get("holes", 0), "units": "N*m, s"})
    T1, T2, ok, t = fmap.samples()
    rows = [np.column_stack([T1, T2, ok, t, np.zeros_like(T1)])]
    if res.lines:
        a = np.array(res.lines, dtype=float)
        rows.append(np.column_stack([a[:, 0], a[:, 1], a[:, 2], np.full(len(a), np.nan),
                                     np.ones(len(a))]))
    d = m.create_dataset("samples", data=np.vstack(rows))
    d.attrs["columns"] = "T1, T2, deployed, deploy_time, source (0 map, 1 line search)"
    region = fmap.raster().astype(np.uint8)
    region[fmap.hazard()] = HAZARD
    d = m.create_dataset("region", data=region, compression="gzip", shuffle=True)
    d.attrs["values"] = "0 fails, 1 deploys, 2 fails although a smaller pair deploys"
    b = m.create_group("boundary")
    for k, line in enumerate(fmap.boundary()):
        b.create_dataset(str(k), data=line)


@dataclass
class StoredMap:
    """A map read back for plotting and checks."""

    name: str
    mode: str
    airspeed: float
    cap: float
    unit: float
    samples: np.ndarray
    region: np.ndarray
    boundary: list[np.ndarray]
    attrs: dict


def read_map(group, name: str) -> StoredMap:
    """Read ``/feasibility/<name>`` (``group`` is the /feasibility group)."""
    m = group[name]
    a = dict(m.attrs)
    samples = np.asarray(m["samples"][()], dtype=float)
    region = np.asarray(m["region"][()], dtype=np.uint8)
    if samples.ndim != 2 or samples.shape[1] != 5 or region.ndim != 2 or \
            region.shape[0] != region.shape[1]:
        raise ValueError(f"/feasibility/{name}: samples must be (n, 5) and region square")
    lines = [np.asarray(m["boundary"][k][()], dtype=float)
             for k in sorted(m["boundary"], key=int)] if "boundary" in m else []
    return StoredMap(name=name, mode=str(a.get("mode", "")), airspeed=float(a["airspeed"]),
                     cap=float(a["cap"]), unit=float(a["unit"]), samples=samples,
                     region=region, boundary=lines, attrs=a)
