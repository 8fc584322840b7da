"""The layers import downward only: physics (numpy, and numba through ``compiled``) <- cosim <-
io <- app.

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

#: layer -> the orchestrator subpackages/modules it may import besides itself
ALLOWED = {
    # compiled: the numba decorators of the compiled laws (numba and the stdlib only)
    "physics": {"compiled"},
    # frames: RunResult's optional table views; peers.protocol: the coupling wire format;
    # children: the owned process of a peer (stdlib only); interrupts: one flag, no imports
    "cosim": {"physics", "compiled", "errors", "frames", "peers.protocol", "children",
              "interrupts"},
}


def _targets(path) -> set[str]:
    """Dotted orchestrator-relative names ('cosim.loop', 'io') that ``path`` imports."""
    pkg = path.relative_to(REPO).with_suffix("").parts[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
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


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_what_is_below_it(layer):
    modules = sorted((PKG / layer).rglob("*.py"))
    assert len(modules) >= 5
    bad = []
    for path in modules:
        for target in _targets(path):
            top = target.split(".")[0]
            if top not in {layer, "__version__"} and top not in ALLOWED[layer] \
                    and target not in ALLOWED[layer]:
                bad.append(f"{path.relative_to(REPO)} imports {target}")
    assert not bad, "\n".join(bad)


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
