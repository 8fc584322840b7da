"""Deployment-time surfaces over a (T1, T2) grid (the data of the paper's Figs. 12-25)."""

from __future__ import annotations

import math

import numpy as np

from ..io.spec import CaseSpec


def with_torques(spec: CaseSpec, T1: float, T2: float) -> CaseSpec:
    """``spec`` with constant drive torques T1, T2 [N*m]."""
    data = spec.model_dump(mode="json")
    data["drive"] = {"axis1": {"law": "constant", "torque": float(T1)},
                     "axis2": {"law": "constant", "torque": float(T2)}}
    return CaseSpec.model_validate(data)


def deploy_time_surface(spec: CaseSpec, T1: np.ndarray, T2: np.ndarray,
                        t_end: float) -> np.ndarray:
    """Deployment time [s] at every (T1[i], T2[j]) [N*m]; nan where not deployed by ``t_end``
    [s]. The runs are ``run_case`` of the spec at those constant torques, all of them one
    batch (:func:`orchestrator.app.outcomes.deploy_outcomes`)."""
    from .outcomes import deploy_outcomes

    T1, T2 = np.asarray(T1, dtype=float), np.asarray(T2, dtype=float)
    pairs = np.stack(np.meshgrid(T1, T2, indexing="ij"), axis=-1).reshape(-1, 2)
    o = deploy_outcomes(spec, pairs, t_end=t_end)
    return np.where(o.deployed, o.deploy_time, math.nan).reshape(len(T1), len(T2))


def surface_task(spec_json: str, T1: list[float], T2: list[float], t_end: float):
    """Worker entry point: (case name, T1, T2, deploy-time array)."""
    spec = CaseSpec.model_validate_json(spec_json)
    return spec.name, np.array(T1), np.array(T2), deploy_time_surface(spec, np.array(T1),
                                                                       np.array(T2), t_end)


def write_surface(f, spec: CaseSpec, T1, T2, td) -> None:
    g = f.require_group("surfaces")
    if spec.name in g:
        del g[spec.name]
    s = g.create_group(spec.name)
    s.attrs.update({"mode": spec.mode, "airspeed": spec.airspeed, "case_id": spec.case_id})
    for name, data, unit in (("T1", T1, "N*m"), ("T2", T2, "N*m"), ("deploy_time", td, "s")):
        s.create_dataset(name, data=data).attrs["units"] = unit
    s["deploy_time"].attrs["note"] = "nan: not deployed by the end of the run"
