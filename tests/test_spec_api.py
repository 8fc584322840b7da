"""`foldwing validate` prints the values a run uses; `CaseSpec.replace` validates, renames."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from orchestrator.errors import SpecError
from orchestrator.io.build import backend_of, chain_of
from orchestrator.io.spec import load_case, validate_case

from .conftest import PAPER_DIR


def test_validate_prints_the_resolved_spec_in_si(cli):
    spec = load_case(PAPER_DIR / "synchronous_40.yaml")
    assert spec.wing.inertia.unit == "kg*mm^2" and spec.backend.cd90 is None
    code, out, _ = cli("validate", PAPER_DIR / "synchronous_40.yaml")
    assert code == 0 and out.startswith(f"# case_id: {spec.case_id}\n")
    data = yaml.safe_load(out)
    inertia = data["wing"]["inertia"]
    assert inertia["unit"] == "kg*m^2" and "matrix" not in inertia
    assert np.allclose([inertia["xx"], inertia["yy"], inertia["zz"]],
                       np.diag(spec.wing.inertia.tensor_si()), rtol=1e-12)
    assert data["time"]["t_end"] == spec.time.end == 1.0
    model = backend_of(spec, chain_of(spec)).model  # the numbers the run uses
    b = data["backend"]
    assert b["cd90"] == pytest.approx(model.cd90, rel=1e-12)
    assert (b["n_chord"], b["n_span"]) == (6, 40) and b["n_chord"] * b["n_span"] > 0
    assert "null" not in out.split("assumptions:")[0]
    again = validate_case(data, "resolved")  # still a valid spec of the same physics
    assert np.allclose(again.wing.inertia.tensor_si(), spec.wing.inertia.tensor_si())
    assert again.resolved() == data


def test_replace_validates_and_renames():
    spec = load_case(PAPER_DIR / "synchronous_40.yaml")
    slow = spec.replace(airspeed=30.0)
    assert slow.airspeed == 30.0 and slow.name != spec.name and "v30" in slow.name
    assert slow.case_id != spec.case_id and spec.airspeed == 40.0  # the original is untouched
    with pytest.raises(SpecError, match=r"airspeed.*> 0"):
        spec.replace(airspeed=-30.0)
    with pytest.raises(SpecError, match="nope"):
        spec.replace(**{"wing.nope": 1.0})
    t = spec.replace(**{"drive.axis1.torque": 12.0}, drive__axis2__torque=3.0)
    assert t.drive.axis1.torque == 12.0 and t.drive.axis2.torque == 3.0
    assert t.name.startswith("synchronous_40-T1-12-T2-3")
    assert spec.replace(airspeed=30.0, name="mine").name == "mine"
    swept = validate_case(spec.replace(name="paper-synchronous-v40").model_dump(mode="json"))
    assert swept.replace(airspeed=30.0).name == "paper-synchronous-v30"
    assert spec.replace() is spec


def test_a_field_added_later_keeps_old_case_ids_at_its_default():
    """A field of ``LATER_DEFAULTS`` at its default is left out of the spec's data (so its
    case_id is what it was); another value is another case. ``backend.separated`` is always
    written (its default changed), and the model generation is part of every case_id."""
    from orchestrator.io import spec as spec_module
    from orchestrator.io.spec import load_case

    from .conftest import PAPER_DIR

    spec = load_case(PAPER_DIR / "synchronous_40.yaml")
    assert spec.backend.separated == "planform"
    assert spec.data()["backend"]["separated"] == "planform"
    external = spec.replace(backend={"kind": "external", "command": ["true"]})
    assert "answer_timeout" not in external.data()["backend"]
    slower = external.replace(**{"backend.answer_timeout": 60.0})
    assert slower.data()["backend"]["answer_timeout"] == 60.0
    assert slower.case_id != external.case_id
    data = spec.data()
    data["backend"]["separated"] = "independence"
    other = type(spec).model_validate(data)
    assert other.backend.separated == "independence" and other.case_id != spec.case_id
    assert type(spec).model_validate(other.data()).case_id == other.case_id
    ids = spec.case_id
    spec_module.MODEL_GENERATION -= 1
    try:
        assert spec.case_id != ids
    finally:
        spec_module.MODEL_GENERATION += 1


def test_stored_spec_yaml_is_what_pyyaml_safe_dump_writes_and_reads_back():
    """``dump_yaml`` (libyaml's emitter) against PyYAML's pure-Python ``safe_dump``: the same
    text for every paper case, sampled uncertain cases (floats of every length) and strings
    the YAML 1.1 and 1.2 schemas read differently; each reads back as the same spec."""
    from orchestrator.io.safe_yaml import dump_yaml, load_yaml_text
    from orchestrator.uq.design import load_design

    specs = [load_case(p) for p in sorted(PAPER_DIR.glob("*_[0-9]*.yaml"))]
    specs += load_design(PAPER_DIR / "uncertain.yaml", samples=2).all_cases[::9]
    for spec in specs:
        text = spec.to_yaml()
        assert text == yaml.safe_dump(spec.data(), sort_keys=False)
        assert validate_case(load_yaml_text(text, "t"), "t").case_id == spec.case_id
    odd = {"yes": "yes", "on": ["on", "n", "1:30", "2026-12-24", "1e-3", "~", "", "é ü"],
           "nested": {"x": 1.0000000000000002, "big": 1e300, "tiny": 5e-324}}
    assert dump_yaml(odd) == yaml.safe_dump(odd, sort_keys=False)
