"""The shipped OpenFOAM sample (``cases/samples/openfoam``): a real run's outputs in the tree
``generate`` writes, so ``ingest`` and ``report`` can be tried without OpenFOAM. Its case
files are today's generator output, its loads agree with the committed study row of the same
pose (a second path through the code), and the report shows them."""

from __future__ import annotations

import csv
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from orchestrator.errors import SpecError
from orchestrator.io.openfoam import generate
from orchestrator.io.spec import load_case
from orchestrator.results import open_results

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "cases" / "samples" / "openfoam"
CASE = "nonfixed_first_20_at_45_0"
STUDY = REPO / "validation" / "openfoam" / "qualified" / "poses.csv"
OUTPUTS = ("postProcessing/", "status.txt")


def _files(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): p.read_text() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_sample_case_files_are_what_generate_writes_today(tmp_path):
    spec = load_case(SAMPLE / CASE / "case.yaml")
    generate([spec], tmp_path / "g")
    shipped = {k: v for k, v in _files(SAMPLE).items()
               if not any(o in k for o in OUTPUTS) and not k.endswith("README.md")}
    assert shipped == _files(tmp_path / "g")


def test_sample_ingests_to_the_committed_study_row_and_reports_it(tmp_path, cli):
    row = next(r for r in csv.DictReader(STUDY.open()) if r["mesh"] == "coarse"
               and r["plate"] == "baffle" and r["airspeed [m/s]"] == "20"
               and (r["theta1 [deg]"], r["theta2 [deg]"]) == ("45", "0"))
    tree = tmp_path / "sample"
    shutil.copytree(SAMPLE, tree)
    code, out, err = cli("ingest", tree, "--out", tmp_path / "of.h5")
    assert code == 0, err
    assert f"{CASE}/pose00: complete" in out
    with open_results(tmp_path / "of.h5") as r:
        (poses,) = r.openfoam()
    assert poses.name == CASE and poses.mesh == "coarse" and poses.cells == int(row["cells [-]"])
    assert np.degrees(poses.theta[0]) == pytest.approx([45.0, 0.0], abs=1e-12)
    # the study's table (collect) and ingest read the same run: 4 significant digits
    for i, key in ((0, "Q1"), (1, "Q2")):
        assert f"{poses.Q[0, i]:.4g}" == row[f"{key} cfd [N*m]"]
        assert f"{poses.Q_panel[0, i]:.4g}" == row[f"{key} panel [N*m]"]
    assert poses.status[0].startswith("finished") and poses.converged[0]
    assert poses.solver == ("pimpleFoam",) and poses.pose_class == ("separated-low-ar",)
    code, _, err = cli("report", tmp_path / "of.h5", "--out", tmp_path / "rep")
    assert code == 0, err
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "OpenFOAM static poses (ingested)" in page
    cells = re.findall(r"<td>([^<]*)</td>", page.split('id="openfoam"')[1])
    err1 = f"{100 * (poses.Q_panel[0, 0] / poses.Q[0, 0] - 1):+.1f} %"
    assert [CASE, "45, 0", "20"] == cells[:3] and err1 in cells
    assert f"{poses.Q[0, 0]:.4g} +- {poses.Q_se[0, 0]:.2g}" in cells


def test_a_pose_table_of_the_wrong_length_is_refused(tmp_path, cli):
    tree = tmp_path / "sample"
    shutil.copytree(SAMPLE, tree)
    code, _, err = cli("ingest", tree, "--out", tmp_path / "of.h5")
    assert code == 0, err
    with h5py.File(tmp_path / "of.h5", "a") as f:
        g = f["openfoam"][CASE]
        del g["Q_panel"]
        g["Q_panel"] = np.zeros((2, 2))
    with open_results(tmp_path / "of.h5") as r, \
            pytest.raises(SpecError, match=rf"/openfoam/{CASE}/Q_panel: 2 rows for 1 poses"):
        r.openfoam()
    code, _, err = cli("report", tmp_path / "of.h5", "--out", tmp_path / "rep")
    assert code == 2 and "2 rows for 1 poses" in err and "Traceback" not in err
    assert not (tmp_path / "rep" / "index.html").exists()
