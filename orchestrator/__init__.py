"""foldwing-cosim: coupled CFD / rigid-body co-simulation of orthogonal biaxial folding wings.

    import orchestrator as fw
    result = fw.run_case("cases/paper/nonfixed_first_40.yaml")
    print(result.outcome, result.deploy_time)
    results = fw.run_batch(["cases/paper/synchronous_40.yaml", "cases/paper/fixed_first_40.yaml"])
    ok = fw.deploy_outcomes("cases/paper/synchronous_40.yaml", [(18, 2), (10, 2)]).deployed
"""

import os
from importlib.metadata import PackageNotFoundError, version

# One BLAS thread per process unless the user chose otherwise (read when numpy first loads, so
# set here, before any module of the package imports it): the panel kernel's small products run
# several times slower when OpenBLAS spreads them over cores that pool workers already use.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

try:
    __version__ = version("foldwing-cosim")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+source"

__all__ = ["CaseSpec", "Outcome", "Outcomes", "RunResult", "Verdict", "__version__",
           "deploy_outcomes", "load_case", "load_cases", "open_results", "run_batch", "run_case"]

_LAZY = {"CaseSpec": "orchestrator.io.spec", "load_case": "orchestrator.io.spec",
         "load_cases": "orchestrator.io.spec", "run_case": "orchestrator.app.runner",
         "RunResult": "orchestrator.cosim.loop", "open_results": "orchestrator.results",
         "run_batch": "orchestrator.app.batch", "deploy_outcomes": "orchestrator.app.outcomes",
         "Outcomes": "orchestrator.cosim.batch", "Outcome": "orchestrator.cosim.outcome",
         "Verdict": "orchestrator.cosim.outcome"}


def __getattr__(name: str):
    """The public API, imported on first use (``import orchestrator`` stays light)."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'orchestrator' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The module's names with the lazily imported public API (tab completion)."""
    return sorted(set(globals()) | set(__all__))
