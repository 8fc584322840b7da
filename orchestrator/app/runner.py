"""Run one case: spec -> backend and dynamics -> co-simulation -> :class:`RunResult`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..cosim.error_estimate import estimate_coupling_error
from ..cosim.loop import RunResult, run
from ..io.build import setup_of
from ..io.spec import CaseSpec, load_case


def run_case(case: CaseSpec | str | Path, backend: str | None = None,
             error_estimate: bool = False,
             progress: Callable[[float], None] | None = None) -> RunResult:
    """Co-simulate one case (a validated spec or a single-case spec file); ``backend`` overrides
    the spec's backend kind (and so its case_id). ``error_estimate``: also run it at dt/2 and
    keep the coupling-error estimate (:class:`CouplingErrorEstimate`) in
    ``result.meta['error_estimate']``. An interrupt is raised on with what is worth keeping
    as ``exc.run_result``: the rows so far (``meta['interrupted']``), or the finished run
    when the estimate was interrupted. ``progress(t)`` is called after every coupling step
    with the flow time t [s] reached. A backend with a ``summary()`` (what its solver cost:
    the OpenFOAM backend's coupling dt, CFD steps and wall time) leaves it in
    ``result.meta['backend_summary']``."""
    spec = case if isinstance(case, CaseSpec) else load_case(case)
    setup = setup_of(spec.with_backend(backend))
    result = run(setup.integrator(), setup.backend, setup.time, setup.coupling,
                 progress=progress)   # an interrupt carries the rows so far (cosim.loop.run)
    if callable(getattr(setup.backend, "summary", None)):
        result.meta["backend_summary"] = setup.backend.summary()
    if error_estimate:
        try:
            result.meta["error_estimate"] = estimate_coupling_error(
                setup.integrator, setup.backend, setup.time, setup.coupling, result)
        except KeyboardInterrupt as exc:   # the run itself is finished: it is what is kept
            exc.run_result = result
            raise
    return result
