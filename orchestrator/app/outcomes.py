"""Outcome-only runs of one case at many constant drive-torque pairs (feasibility maps).

:func:`deploy_outcomes` runs the case once per torque pair as one batch
(:mod:`orchestrator.cosim.batch`) and keeps what a feasibility search needs, not the histories.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..cosim.batch import MEMORY_LIMIT, Lane, Outcomes, lane_outcomes
from ..cosim.integrator import ChainIntegrator
from ..cosim.joints import DriveLaw
from ..io.build import setup_of
from ..io.model_specs import MAX_TORQUE
from ..io.spec import CaseSpec, load_case


def deploy_outcomes(spec: CaseSpec | str | Path, torque_pairs, *, t_end: float | None = None,
                    memory_limit: int = MEMORY_LIMIT) -> Outcomes:
    """Deploy ``spec`` once per constant torque pair (T1, T2) and report the outcomes.

    Each run is exactly ``run_case`` of the spec with ``drive`` replaced by
    ``{axis1: {law: constant, torque: T1}, axis2: {law: constant, torque: T2}}`` and
    ``time.t_end`` replaced by ``t_end``: ``round(t_end / dt)`` coupling steps from the stowed
    pose, stopping early once both axes have arrived.

    Parameters
    ----------
    spec
        The case (a validated spec or a single-case spec file).
    torque_pairs
        (n, 2) array-like of drive torques [N*m] about axis 1 and axis 2 (finite).
    t_end
        End of each run [s]; default the spec's ``time.t_end`` (which defaults to t_max). A
        feasibility search within the deployment limit passes ``t_end = spec.time.t_max``.
    memory_limit
        Working-memory bound [bytes] of one chunk of lanes; the outputs (~100 bytes per pair)
        come on top.

    Returns
    -------
    Outcomes
        In the order of ``torque_pairs``: ``deployed`` (n,) bool, both axes arrived at their
        deployed angles (latched, or on a non-latching deployed stop) by the end of the run;
        ``deploy_time`` (n,) [s], the later of the two arrivals (nan unless both arrived);
        ``arrival`` (n, 2) [s], each axis's first arrival (nan if none); ``furthest_deg``
        (n, 2) [deg], the largest angle of each axis over the step boundaries (what
        ``mintorque`` reports for a case that cannot deploy); ``outcome`` the run's text
        ('deployed', 'not deployed by t_end', 'failed: reason') and ``failed`` (n,) bool. A
        failed run (diverged, backend error) fails alone.

    Notes
    -----
    Explicit coupling is batched; implicit coupling runs pair by pair in the scalar loop (same
    outcomes, scalar speed), as do fewer than ``orchestrator.cosim.batch.min_lanes`` pairs.
    The signature and the meaning of the fields are stable.
    """
    # a generator: the lanes are built chunk by chunk, never all at once
    return lane_outcomes(deploy_lanes(spec, torque_pairs, t_end=t_end),
                         memory_limit=memory_limit)


def deploy_lanes(spec: CaseSpec | str | Path, torque_pairs, *, t_end: float | None = None
                 ) -> Iterator[Lane]:
    """The lanes of :func:`deploy_outcomes` (its arguments), built one by one as they are
    taken; the arguments are checked at once."""
    spec = spec if isinstance(spec, CaseSpec) else load_case(spec)
    pairs = np.asarray(torque_pairs, dtype=float).reshape(-1, 2)
    if not np.isfinite(pairs).all():
        raise ValueError("torque_pairs must be finite")
    if pairs.size and np.abs(pairs).max() > MAX_TORQUE:
        raise ValueError(f"torque_pairs must be within [-{MAX_TORQUE:g}, {MAX_TORQUE:g}] N*m "
                         f"(a spec's constant torque), got {np.abs(pairs).max():g}")
    setup = setup_of(spec)
    base = setup.integrator()
    time = replace(setup.time, t_end=spec.time.end if t_end is None else float(t_end))
    if not (time.t_end > 0 and math.isfinite(time.t_end)):
        raise ValueError(f"t_end must be positive and finite, got {t_end!r}")

    def lane(T1: float, T2: float) -> Lane:
        drives = (DriveLaw("constant", float(T1)), DriveLaw("constant", float(T2)))
        return Lane(ChainIntegrator(base.dynamics, base.joints, drives, base.sequence),
                    setup.backend, time, setup.coupling)

    return (lane(T1, T2) for T1, T2 in pairs)
