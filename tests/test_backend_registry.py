"""The backend registry: every place that lists backend kinds is derived from it, and the
``io`` layer never imports the ``surrogate`` package (surrogate registers itself)."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest
from pydantic import ValidationError

from orchestrator.errors import SpecError
from orchestrator.io.backend_registry import (
    BACKENDS,
    default_kinds,
    reference_row,
    register_backend,
)
from orchestrator.io.backend_specs import VacuumBackendSpec
from orchestrator.io.spec import CaseSpec, validate_case

from .conftest import REPO, paper_spec


def _imports(path) -> set[str]:
    """Top-level names of every module ``path`` imports (absolute imports; relative ones stay
    inside orchestrator)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


def test_no_io_module_imports_surrogate():
    modules = sorted((REPO / "orchestrator" / "io").rglob("*.py"))
    assert len(modules) > 10
    offenders = [p.name for p in modules if "surrogate" in _imports(p)]
    assert offenders == []


def test_the_scan_sees_function_level_imports(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from surrogate.backend import SurrogateBackend\n")
    assert "surrogate" in _imports(probe)


@pytest.mark.slow
def test_surrogate_registers_itself_through_its_entry_point():
    model, _ = BACKENDS["surrogate"]
    assert model.__module__ == "surrogate.plugin"
    code = ("import sys, orchestrator.io.spec as s; "
            "s.validate_case({**s.CaseSpec.model_validate(s.load_case(sys.argv[1]).data())"
            ".data(), 'backend': {'kind': 'surrogate', 'file': 'x.h5'}}); "
            "print(sorted(m for m in sys.modules if m.startswith('surrogate')))")
    p = subprocess.run([sys.executable, "-c", code, str(REPO / "cases/paper/synchronous_40.yaml")],
                       capture_output=True, text=True, check=True)
    # parsing a surrogate spec loads only the light plugin module, not the surrogate itself
    assert p.stdout.strip() == "['surrogate', 'surrogate.plugin']"


@pytest.mark.slow
def test_spec_union_and_cli_choices_follow_the_registry():
    spec = paper_spec()
    for kind in BACKENDS:
        data = {**spec.data(), "backend": {"kind": kind}}
        if kind in default_kinds():
            assert validate_case(data).backend.kind == kind
        else:
            with pytest.raises(SpecError, match="backend"):
                validate_case(data)
    assert default_kinds() == ["vacuum", "analytic", "panel", "openfoam"]
    with pytest.raises(SpecError) as err:
        validate_case({**spec.data(), "backend": {"kind": "fluent-live"}})
    assert str(err.value) == ("spec: backend: must have 'kind' one of "
                              + ", ".join(f"'{k}'" for k in BACKENDS) + ", got 'fluent-live'")
    p = subprocess.run([sys.executable, "-m", "orchestrator", "run", "--help"],
                       capture_output=True, text=True, check=True)
    assert "{vacuum,analytic,panel,openfoam}" in p.stdout


def test_readme_backend_row_is_the_registry():
    readme = (REPO / "README.md").read_text()
    assert f"| `backend` | {reference_row()}" in readme
    for kind in BACKENDS:
        assert f"kind: {kind}" in reference_row()


def test_registration_refuses_a_mismatched_or_taken_kind():
    with pytest.raises(ValueError, match="Literal"):
        register_backend("wind-tunnel", VacuumBackendSpec, lambda spec, chain: None)
    with pytest.raises(ValueError, match="already registered"):
        register_backend("vacuum", VacuumBackendSpec, lambda spec, chain: None)
    with pytest.raises(ValidationError):
        CaseSpec.model_validate({**paper_spec().data(), "backend": {"kind": "vacuum", "x": 1}})


def test_kind_traits_come_from_the_spec_models():
    """What reports, spec loading and batching need of a kind is read from its spec model
    (one entry in one place): a kind without traits gets the defaults."""
    from orchestrator.io.backend_registry import description, lane_fields, path_fields

    for kind, (model, _) in BACKENDS.items():
        assert description(kind) == getattr(model, "DESCRIPTION", f"the {kind} backend")
    assert description("panel").startswith("the built-in quasi-steady panel model")
    assert description("nonesuch") == "the nonesuch backend"
    assert path_fields("surrogate") == ("file",) and path_fields("panel") == ()
    assert lane_fields("analytic") == ("stiffness", "damping", "neutral_deg")
    assert lane_fields("panel") == lane_fields("nonesuch") == ()


def test_a_new_kinds_path_fields_are_resolved_and_its_lane_fields_batch(monkeypatch, tmp_path):
    """A kind registered with PATH_FIELDS gets its relative paths made absolute against the
    spec's folder, with no name of it anywhere else; LANE_FIELDS decide what may differ within
    a batch (analytic constants: yes; a panel's cd90: no)."""
    from typing import ClassVar, Literal

    from orchestrator.app.batch import batch_key
    from orchestrator.io.spec import _resolve_backend_file
    from orchestrator.io.spec_base import _Strict

    class ToySpec(_Strict):
        PATH_FIELDS: ClassVar[tuple[str, ...]] = ("table", "mesh")
        kind: Literal["toy"]

    monkeypatch.setitem(BACKENDS, "toy", (ToySpec, lambda spec, chain: None))
    case = {"backend": {"kind": "toy", "table": "t.h5", "mesh": "/abs/m.msh", "other": "x.h5"}}
    out = _resolve_backend_file(case, tmp_path)["backend"]
    assert out == {"kind": "toy", "table": str(tmp_path / "t.h5"), "mesh": "/abs/m.msh",
                   "other": "x.h5"}
    a = paper_spec(backend={"kind": "analytic", "stiffness": [1.0, 2.0]})
    b = paper_spec(backend={"kind": "analytic", "stiffness": [3.0, 4.0], "damping": [0.1, 0]})
    assert batch_key(a) == batch_key(b)
    assert batch_key(paper_spec(backend={"kind": "panel", "cd90": 1.1})) != \
        batch_key(paper_spec(backend={"kind": "panel", "cd90": 1.2}))
