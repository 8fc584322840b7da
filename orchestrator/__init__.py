"""foldwing-cosim: coupled CFD / rigid-body co-simulation of orthogonal biaxial folding wings.

    import orchestrator as fw
    result = fw.run_case("cases/paper/nonfixed_first_40.yaml")
    print(result.outcome, result.deploy_time)
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("foldwing-cosim")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+source"

__all__ = ["CaseSpec", "RunResult", "__version__", "load_case", "load_cases", "open_results",
           "run_case"]

_LAZY = {"CaseSpec": "orchestrator.io.spec", "load_case": "orchestrator.io.spec",
         "load_cases": "orchestrator.io.spec", "run_case": "orchestrator.app.runner",
         "RunResult": "orchestrator.cosim.loop", "open_results": "orchestrator.results"}


def __getattr__(name: str):
    """The public API, imported on first use (``import orchestrator`` stays light)."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'orchestrator' has no attribute {name!r}")
