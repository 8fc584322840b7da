"""Synthetic 'high-fidelity' histories: co-simulations with a perturbed panel model, noise on the
recorded hinge moments, written as the Fluent case folders ``foldwing ingest`` reads."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from orchestrator.app.ingest import HISTORY, HISTORY_COLUMNS
from orchestrator.cosim.loop import run
from orchestrator.io.build import chain_of, coupling_of, dynamics_of, integrator_of, time_of
from surrogate.calibrate import CalibratedPanelBackend


def perturbed_run(spec, params):
    """One co-simulation of ``spec`` with the calibrated-panel backend at ``params``."""
    chain = chain_of(spec)
    backend = CalibratedPanelBackend(spec, params, chain)
    dyn = dynamics_of(spec, replace(chain, added_mass_w=backend.added_inertia_w))
    return run(integrator_of(spec, dyn), backend, time_of(spec), coupling_of(spec))


def write_fluent_folders(specs, params, out: Path, *, noise_frac: float, seed: int):
    """Case folders (case.yaml + hinge_history.csv) under ``out``; Gaussian noise of
    ``noise_frac`` times each axis' hinge-moment range (over all cases) on the moments.
    Returns the noise standard deviations (2,) [N*m]."""
    runs = [(s, perturbed_run(s, params)) for s in specs]
    allQ = np.concatenate([r.arrays["hinge_moment_aero"] for _, r in runs])
    sigma = noise_frac * np.ptp(allQ, axis=0)
    rng = np.random.default_rng(seed)
    out.mkdir(parents=True, exist_ok=True)
    for spec, r in runs:
        a = r.arrays
        Q = a["hinge_moment_aero"] + rng.normal(size=a["hinge_moment_aero"].shape) * sigma
        locked = (a["joint_status"] == 0) | (a["joint_status"] == 2)
        rows = np.column_stack((a["t"], a["theta"], a["omega"], Q, a["torque_drive"],
                                locked.astype(float)))
        d = out / spec.name
        d.mkdir(exist_ok=True)
        (d / "case.yaml").write_text(spec.to_yaml())
        lines = [",".join(HISTORY_COLUMNS)] + [",".join(f"{v:.17g}" for v in row) for row in rows]
        (d / HISTORY).write_text("\n".join(lines) + "\n")
    return sigma
