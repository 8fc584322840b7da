"""The ``/uncertainty`` group of a results file: the design, every output per case, the
mode choice per airspeed, the Sobol indices and their convergence with the sample count.

Layout (all SI; arrays in design order, ``b`` a base case, ``k`` a sample, ``j`` an input)::

    /uncertainty                attrs: method, samples (N), seed, metric, inputs (JSON of the
                                distributions), paths (the d dotted fields), n_boot, level
      unit (m, d)               the sample points in the unit hypercube
      values (m, d)             the input values
      bases                     compound (name, mode, airspeed) per base case
      outputs/<name> (B, m)     every output of every case (nan: missing or not reached)
      mode_choice/probability (n_airspeeds, n_modes), tie, none (n_airspeeds,), airspeeds,
                                modes; attrs metric, resolution (modes closer tie)
      sobol/<name>/{S1, ST, S1_conf, ST_conf} (B, d)      (method sobol only)
      convergence/<name>/{sizes, ST, ST_conf}             ST (n_sizes, B, d)
"""

from __future__ import annotations

import json

import h5py
import numpy as np

from ..uq.design import Design
from .uncertainty import OUTPUTS, convergence, mode_choice, sensitivities

#: fewer base samples than this and the Sobol indices are flagged as not to be read as
#: numbers (their bootstrap half-widths shrink as 1/sqrt(N): ~0.1-0.5 at N = 16 on the paper
#: example, so ~0.03-0.1 at 256)
MIN_SOBOL_SAMPLES = 256


def sobol_warning(g: h5py.Group) -> str:
    """One sentence when the Sobol indices of the ``/uncertainty`` group ``g`` rest on fewer
    than :data:`MIN_SOBOL_SAMPLES` base samples (with the largest bootstrap half-width
    stored), else ''."""
    if "sobol" not in g:
        return ""
    n = int(g.attrs["samples"])
    if n >= MIN_SOBOL_SAMPLES:
        return ""
    conf = [float(np.nanmax(h["ST_conf"][()])) for h in g["sobol"].values()
            if np.isfinite(h["ST_conf"][()]).any()]
    widest = f"bootstrap 95 % half-widths up to {max(conf):.2g}; " if conf else ""
    return (f"Sobol indices from N = {n} base samples: {widest}read them as a ranking at "
            f"most, not as numbers (N >= {MIN_SOBOL_SAMPLES} for that: --samples)")


#: outputs whose Sobol indices are computed (the others are stored as distributions only)
SOBOL_OUTPUTS = ("min_torque", "deploy_time", "latch_energy_1", "latch_energy_2",
                 "lock_torque_1", "lock_torque_2")


def choice_metric(outputs: dict[str, np.ndarray]) -> str:
    """The metric a mode is chosen by: the minimum torque when it was searched, else the peak
    drive torque of the run (both N*m)."""
    return "min_torque" if np.isfinite(outputs["min_torque"]).any() else "drive_torque"


def _bases_table(design: Design) -> np.ndarray:
    return np.array([(b.name.encode(), b.mode.encode(), b.airspeed) for b in design.bases],
                    dtype=[("name", "S64"), ("mode", "S16"), ("airspeed", "f8")])


def study_of(design: Design) -> dict:
    """What tells one study from another in ``/uncertainty`` (the sample count aside: a
    study grown to more samples is the same study): its method, seed, uncertain inputs (the
    stored JSON) and base cases."""
    u = design.uncertain
    return {"method": u.method, "seed": int(u.seed), "paths": json.dumps(design.paths),
            "inputs": json.dumps({k: v.model_dump(mode="json") for k, v in u.inputs.items()}),
            "bases": _bases_table(design).tolist()}


def stored_study(g: h5py.Group) -> dict | None:
    """:func:`study_of` as stored in the ``/uncertainty`` group ``g`` (None when it cannot be
    read as one: a file made elsewhere)."""
    try:
        bases = g["bases"][()]
        return {"method": str(g.attrs["method"]), "seed": int(g.attrs["seed"]),
                "paths": str(g.attrs["paths"]), "inputs": str(g.attrs["inputs"]),
                "bases": bases.tolist()}
    except (KeyError, TypeError, ValueError, OSError):
        return None


def write_uncertainty(f: h5py.File, design: Design, outputs: dict[str, np.ndarray],
                      metric: str | None, tol: float = 0.0) -> None:
    """(Re)write ``/uncertainty`` of the open results file ``f``; ``tol`` [N*m] the
    resolution of the per-sample minimum (modes closer than that tie)."""
    if "uncertainty" in f:
        del f["uncertainty"]
    u = design.uncertain
    g = f.create_group("uncertainty")
    study = study_of(design)
    g.attrs.update({"method": u.method, "samples": u.samples, "seed": u.seed,
                    "metric": metric or "spec drive laws", "paths": study["paths"],
                    "inputs": study["inputs"], "units": "SI (outputs: s, J, N*m)"})
    g.create_dataset("unit", data=design.unit)
    g.create_dataset("values", data=design.values)
    g.create_dataset("bases", data=_bases_table(design))
    og = g.create_group("outputs")
    for name, arr in outputs.items():
        d = og.create_dataset(name, data=arr)
        d.attrs["units"], d.attrs["description"] = OUTPUTS[name]
    by = choice_metric(outputs)
    choice = mode_choice(design, outputs[by], by, tol if by == "min_torque" else 0.0)
    mc = g.create_group("mode_choice")
    mc.attrs["metric"] = by
    mc.attrs["resolution"] = choice.resolution
    mc.create_dataset("probability", data=choice.probability)
    mc.create_dataset("tie", data=choice.tie)
    mc.create_dataset("none", data=choice.none)
    mc.create_dataset("airspeeds", data=np.array(choice.airspeeds))
    mc.create_dataset("modes", data=np.array([m.encode() for m in choice.modes]))
    if u.method != "sobol":
        return
    sg, cg = g.create_group("sobol"), g.create_group("convergence")
    for name in SOBOL_OUTPUTS:
        idx = sensitivities(design, outputs[name])
        h = sg.create_group(name)
        for key in ("S1", "ST", "S1_conf", "ST_conf"):
            h.create_dataset(key, data=np.array([getattr(r, key) for r in idx]))
        h.attrs["level"] = idx[0].level
        sizes, ST, conf = convergence(design, outputs[name])
        c = cg.create_group(name)
        c.create_dataset("sizes", data=sizes)
        c.create_dataset("ST", data=ST)
        c.create_dataset("ST_conf", data=conf)
