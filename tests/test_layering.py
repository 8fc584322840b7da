"""The layers import downward only, with no exceptions: every module of ``orchestrator`` and
``surrogate`` belongs to one layer of :data:`LAYERS` and imports only its own layer and those
below it.

Checked two ways: the import statements of every module (relative and absolute, also inside
functions), and the modules a fresh interpreter has loaded after importing all of physics.
"""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from .conftest import REPO

PKG = REPO / "orchestrator"

#: bottom to top: the orchestrator subpackages and modules of each layer (``surrogate``: the
#: package of that name, a backend plugin)
LAYERS = (
    # the stdlib and third-party libraries only: errors, numba decorators, the interrupt flag,
    # owned child processes and their watchdog, logging set-up
    {"errors", "compiled", "interrupts", "watchdog", "children", "logs"},
    {"physics"},   # kinematics, dynamics, aerodynamics
    {"cosim"},     # the chain integrator, coupling loop, backends, batches, wire protocol
    {"io"},        # specs, the backend registry, HDF5 schema and writers, solver generators
    {"results", "uq"},   # the results readers; sampling designs and statistics
    {"app"},       # studies, sweeps, searches, reports
    {"surrogate", "peers"},   # the surrogate plugin; reference peer programs
    {"cli", "cli_options", "cli_uq", "__main__", "__init__"},   # the commands, the API facade
)
LEVEL = {unit: level for level, units in enumerate(LAYERS) for unit in units}


def _unit(path) -> str:
    """The layer unit of a source file: 'surrogate', or the orchestrator subpackage or
    top-level module ('cosim', 'results', '__init__')."""
    parts = path.relative_to(REPO).with_suffix("").parts
    return "surrogate" if parts[0] == "surrogate" else parts[1]


def _targets(path, source: str | None = None) -> set[str]:
    """Dotted orchestrator-relative names ('cosim.loop', 'io') that ``path`` (or ``source``
    placed at ``path``) imports; 'surrogate' for that package."""
    pkg = path.relative_to(REPO).with_suffix("").parts[:-1]
    out = set()
    text = path.read_text() if source is None else source
    for node in ast.walk(ast.parse(text, str(path))):
        if isinstance(node, ast.ImportFrom):
            base = list(pkg[: len(pkg) - node.level + 1]) if node.level else []
            names = [".".join(base + node.module.split("."))] if node.module else [
                ".".join(base + [a.name]) for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        out |= {n.split(".", 1)[1] for n in names if n.startswith("orchestrator.")}
        out |= {"surrogate" for n in names if n.split(".")[0] == "surrogate"}
    return out


def _sources():
    return sorted(PKG.rglob("*.py")) + sorted((REPO / "surrogate").rglob("*.py"))


def test_every_module_has_a_layer():
    units = {_unit(p) for p in _sources()}
    assert len(units) >= 15 and not units - set(LEVEL), sorted(units - set(LEVEL))


@pytest.mark.parametrize("level", range(len(LAYERS)))
def test_a_layer_imports_only_itself_and_below(level):
    modules = [p for p in _sources() if LEVEL.get(_unit(p)) == level]
    assert modules
    bad = []
    for path in modules:
        for target in _targets(path):
            top = target.split(".")[0]
            if top != "__version__" and LEVEL.get(top, len(LAYERS)) > level:
                bad.append(f"{path.relative_to(REPO)} imports {target} (layer {top})")
    assert not bad, "\n".join(bad)


def test_the_check_sees_a_back_edge():
    """The scan resolves a relative import inside a function, and an absolute one."""
    probe = PKG / "cosim" / "probe.py"
    found = _targets(probe, "def f():\n    from ..app import sweep\n    import surrogate.build\n")
    assert found == {"app", "surrogate"} and LEVEL["app"] > LEVEL["cosim"]


def test_importing_all_of_physics_loads_nothing_above_it():
    code = ("import pkgutil, sys, orchestrator.physics as p\n"
            "for m in pkgutil.walk_packages(p.__path__, 'orchestrator.physics.'):\n"
            "    __import__(m.name)\n"
            "print(' '.join(sorted(m for m in sys.modules if m.startswith(('orchestrator', "
            "'surrogate')))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout.split()
    assert len(out) > 10 and "orchestrator.physics.aero.panel" in out
    above = [m for m in out if m not in ("orchestrator", "orchestrator.compiled")
             and not m.startswith("orchestrator.physics")]
    assert not above, above


#: functions allowed beyond 80 lines, with the measured reason: the strip blend is the panel
#: model's innermost loop; split into compiled helpers (called or inlined) the batch
#: outcomes of 512 lanes took 1.7-2.5x the CPU time (paired runs)
LONG_KERNELS = {"orchestrator/physics/aero/strip_kernel.py": {"blend"}}


def test_no_function_is_longer_than_80_lines():
    """Every function and method of the package reads on one screen (docstring included),
    but for the hot kernels of :data:`LONG_KERNELS`."""
    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                allowed = LONG_KERNELS.get(str(path.relative_to(REPO)), set())
                if lines > 80 and node.name not in allowed:
                    long.append(f"{path.relative_to(REPO)}:{node.lineno} {node.name}: {lines}")
    assert not long, "\n".join(long)
