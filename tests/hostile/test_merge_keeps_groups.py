"""Adding cases to a results file keeps every group and root attribute the command does not
own: ``sweep`` and ``uncertainty`` into a file that holds ``/mintorque``, ``/feasibility``,
``/surfaces``, ``/design``, ``/openfoam``, ``/uncertainty`` and the root ``reference_yaml``
leave each of them exactly as it was (every dataset and attribute compared)."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from orchestrator.app.design import Limits, design_case, write_design
from orchestrator.io.hdf5 import atomic_h5

from ..conftest import PAPER_DIR, vacuum_case
from ..uq.test_uncertainty_cli import vacuum_study

OPENFOAM_TREE = Path(__file__).parents[1] / "openfoam" / "data" / "tree"


def _snapshot(f: h5py.File, skip: tuple[str, ...]) -> dict[str, object]:
    """Every dataset's values and every attribute outside ``skip``, keyed by HDF5 path."""
    out: dict[str, object] = {f"/@{k}": v for k, v in f.attrs.items()}

    def visit(name: str, obj) -> None:
        if name.split("/")[0] in skip:
            return
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]
        for k, v in obj.attrs.items():
            if k not in ("DIMENSION_LIST", "REFERENCE_LIST"):
                out[f"{name}@{k}"] = v

    f.visititems(visit)
    return out


def _equal(a: object, b: object) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.names is None and a.dtype.kind == "f":
        return np.array_equal(a, b, equal_nan=True)
    return a.shape == b.shape and bool(np.all(a == b))


def _vacuum_sweep(tmp_path: Path) -> Path:
    spec = {"base": "paper_wing.yaml", "name": "add", "mode": "fixed-first",
            "backend": {"kind": "vacuum"}, "time": {"t_end": 0.3},
            "sweep": {"drive.axis1.torque": [3.0, 4.0]}}
    (tmp_path / "paper_wing.yaml").write_text((PAPER_DIR / "paper_wing.yaml").read_text())
    p = tmp_path / "add.yaml"
    p.write_text(yaml.safe_dump(spec))
    return p


@pytest.fixture(scope="module")
def full_file(tmp_path_factory) -> Path:
    """A results file with one group of every kind, each written by the command that owns
    it."""
    from orchestrator.cli import main

    tmp = tmp_path_factory.mktemp("full")
    out = tmp / "full.h5"
    study = vacuum_study(tmp)
    assert main(["uncertainty", str(study), "--out", str(out), "--cap", "40", "--tol", "2",
                 "--quiet"]) == 0
    mt = vacuum_case("nonfixed-first", 5.0, 5.0, gravity=0.0, time={"t_max": 0.5}, name="mt")
    mt_yaml = tmp / "mt.yaml"
    mt_yaml.write_text(yaml.safe_dump({"base": "paper_wing.yaml", "name": "mt",
                                       "mode": "nonfixed-first", "gravity": 0.0,
                                       "backend": {"kind": "vacuum"},
                                       "time": {"t_max": 0.5}}))
    assert main(["mintorque", str(mt_yaml), "--out", str(out), "--cap", "40", "--grid", "3",
                 "--topology", "20", "--tol", "2", "--surface", "3", "--quiet"]) == 0
    res = design_case(mt, Limits(latch_energy=30.0), cap=24.0, grid=3)
    with atomic_h5(out, update=True) as f:
        write_design(f, res, Limits(latch_energy=30.0))
        f.attrs["reference_yaml"] = (PAPER_DIR / "reference.yaml").read_text()
    tree = tmp / "tree"
    shutil.copytree(OPENFOAM_TREE, tree)
    assert main(["ingest", str(tree), "--out", str(out), "--quiet"]) == 0
    with h5py.File(out, "r") as f:
        assert {"mintorque", "feasibility", "surfaces", "design", "openfoam",
                "uncertainty"} <= set(f), sorted(f)
    return out


def _vacuum_case_yaml(tmp_path: Path, name: str, design: bool) -> Path:
    (tmp_path / "paper_wing.yaml").write_text((PAPER_DIR / "paper_wing.yaml").read_text())
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump({"base": "paper_wing.yaml", "name": name, "gravity": 0.0,
                                 "mode": "nonfixed-first", "backend": {"kind": "vacuum"},
                                 "time": {"t_max": 0.5}}
                                | ({"limits": {"latch_energy": 30.0}} if design else {})))
    return p


ARGS = {"run": (), "mintorque": ("--cap", "40", "--grid", "3", "--topology", "20", "--tol", "2"),
        "design": ("--cap", "24", "--grid", "3")}


@pytest.mark.slow
@pytest.mark.parametrize("command", ["sweep", "uncertainty", "run", "mintorque", "design"])
def test_adding_cases_keeps_every_other_group(full_file, command, tmp_path, cli):
    out = tmp_path / "full.h5"
    shutil.copy2(full_file, out)
    owned = ("cases", "summary") + {"uncertainty": ("uncertainty",), "design": ("design",),
                                    "mintorque": ("mintorque", "feasibility")}.get(command, ())
    with h5py.File(out, "r") as f:
        before = _snapshot(f, owned)
        old_cases = set(f["cases"])
    if command == "sweep":
        code, _, err = cli("sweep", _vacuum_sweep(tmp_path), "--out", out, "--quiet")
    elif command in ARGS:
        spec = _vacuum_case_yaml(tmp_path, "other", command == "design")
        code, _, err = cli(command, spec, "--out", out, *ARGS[command], "--quiet")
    else:   # the file's study grown to more samples (another study there is refused)
        study = vacuum_study(tmp_path)
        code, _, err = cli("uncertainty", study, "--out", out, "--cap", "40", "--tol", "2",
                           "--samples", "4", "--quiet")
    assert code == 0, err
    with h5py.File(out, "r") as f:
        after = _snapshot(f, owned)
        new_cases = set(f["cases"])
        assert "reference_yaml" in f.attrs
        if command == "design":  # a design stores its group only
            assert "design/other" in f and "design/mt" in f
        else:  # the command added its cases beside the old ones
            assert old_cases < new_cases
    lost = sorted(set(before) - set(after))
    assert not lost, f"{command} dropped {lost[:5]}"
    changed = sorted(k for k in before if not _equal(before[k], after[k]))
    assert not changed, f"{command} changed {changed[:5]}"
