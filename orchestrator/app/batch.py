"""Run many cases as batches: cases that share a wing advance together (``run_batch``).

Cases are grouped by :func:`batch_key` (what the lanes of one batch must share: the backend and
its lattice or table, the wing geometry a surrogate table was made for, the joint axes, dt and
sub-steps, the dynamics model); each group runs as one batch (:mod:`orchestrator.cosim.batch`),
so the result of every case is that of :func:`orchestrator.run_case` (to the aero kernels'
round-off, ~1e-15 relative) in a fraction of the time. Implicit coupling runs case by case
(the scalar loop).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from ..cosim.batch import MEMORY_LIMIT, Lane, run_lanes
from ..cosim.loop import RunResult
from ..io.backend_registry import lane_fields, wing_per_lane
from ..io.build import setup_of
from ..io.spec import CaseSpec, load_case


def batch_key(spec: CaseSpec) -> str:
    """Cases with the same key run in one batch: same backend (its lattice, cd90, added mass,
    surrogate file; the kind's ``lane_fields``, e.g. analytic constants, may differ), wing
    planform (unless the kind's ``wing_per_lane``, e.g. the panel model's) and stowed attitude,
    joint axes and points, dt, sub-steps, dynamics model (and mode, for the paper's equations)
    and coupling scheme. Drives, joint stops and losses, mode, airspeed, air, gravity, masses
    and times may differ between the lanes."""
    d = spec.model_dump(mode="json")
    kind = d["backend"]["kind"]
    backend = {k: v for k, v in d["backend"].items() if k not in lane_fields(kind)}
    shared = {
        "backend": backend,
        "planform": None if wing_per_lane(kind) else d["wing"]["planform"],
        "stowed_attitude": d["wing"]["stowed_attitude"],
        "axes": [[d["joints"][a]["axis"], d["joints"][a]["point"]] for a in ("axis1", "axis2")],
        "dt": d["time"]["dt"],
        "substeps": d["time"]["substeps"],
        "dynamics": d["dynamics"],
        "mode": d["mode"] if d["dynamics"] == "paper" else None,
        "scheme": d["coupling"]["scheme"],
    }
    return json.dumps(shared, sort_keys=True)


def lane_of(spec: CaseSpec) -> Lane:
    """The batch lane of one case (what ``run_case`` would run)."""
    setup = setup_of(spec)
    return Lane(setup.integrator(), setup.backend, setup.time, setup.coupling)


def run_batch(specs: Iterable[CaseSpec | str | Path], *, memory_limit: int = MEMORY_LIMIT
              ) -> list[RunResult]:
    """Co-simulate many cases, batched by wing; one :class:`RunResult` per spec, in order.

    Parameters
    ----------
    specs
        Validated specs or single-case spec files.
    memory_limit
        Working-memory bound [bytes] of one chunk of lanes (state arrays, aero kernel,
        histories being recorded); the returned histories come on top
        (``(n_steps + 1) * 28 * 8`` bytes per case).

    Returns
    -------
    list of RunResult
        As :func:`orchestrator.run_case` returns them: the same channels, events, arrival and
        outcome (a case that fails does so alone, with the scalar run's reason), so
        ``orchestrator.io.hdf5.write_run`` stores them unchanged. Explicit coupling is batched;
        implicit coupling runs case by case, and so do groups of fewer than
        ``orchestrator.cosim.batch.min_lanes`` cases (where a batch starts to pay: from one
        lane on the panel backend, from 2 on the surrogate).
    """
    specs = [s if isinstance(s, CaseSpec) else load_case(s) for s in specs]
    groups: dict[str, list[int]] = {}
    for i, spec in enumerate(specs):
        groups.setdefault(batch_key(spec), []).append(i)
    results: list[RunResult | None] = [None] * len(specs)
    for idx in groups.values():
        lanes = (lane_of(specs[i]) for i in idx)   # built as the chunks take them
        for i, result in zip(idx, run_lanes(lanes, memory_limit=memory_limit)):
            results[i] = result
    return results
