"""Smoke test with the real solver: generate a tiny mesh, 20 iterations of simpleFoam on one
rank, ingest the forces. Skipped, saying why, where OpenFOAM is not installed (CI installs it:
``.ci/run``)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from orchestrator.app.cfd import openfoam_missing
from orchestrator.io.openfoam import mesh_of

from .test_openfoam_cases import TREE, smoke_spec

MISSING = openfoam_missing()
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(MISSING is not None, reason=f"{MISSING}; the OpenFOAM smoke "
                                 "test needs it (apt-get install openfoam)")]


def _foldwing(*args, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def _ingest_has_the_panel_models_sign_and_size(tmp_path: Path) -> None:
    """Ingest ``cases``: 20 iterations on 4 cells per chord are far from converged; what a
    broken setup would miss: the normal force has the panel model's sign and size (+-25 %),
    and the axis-1 hinge moment (the normal force's moment about the root) too."""
    r = _foldwing("ingest", "cases", "--out", "of.h5", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with h5py.File(tmp_path / "of.h5") as f:
        g = f["openfoam/of_smoke"]
        Q, Q_panel = g["Q"][0], g["Q_panel"][0]
        F, F_panel = g["F_w"][0], g["F_panel_w"][0]
    assert np.sign(F[1]) == np.sign(F_panel[1]) and abs(F[1] / F_panel[1] - 1) < 0.25
    assert np.sign(Q[0]) == np.sign(Q_panel[0]) and abs(Q[0] / Q_panel[0] - 1) < 0.25


def test_generate_run_ingest(tmp_path):
    (tmp_path / "smoke.yaml").write_text((TREE / "of_smoke" / "case.yaml").read_text())
    r = _foldwing("generate", "--solver", "openfoam", "smoke.yaml", "--out", "cases",
                  cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = _foldwing("cfd", "run", "cases", "--no-progress", cwd=tmp_path)
    pose = tmp_path / "cases" / "of_smoke" / "pose00"
    assert r.returncode == 0, (r.stdout, r.stderr, (pose / "status.txt").read_text())
    # 20 iterations cannot meet residualControl: finished, and said to be not converged
    assert re.search(r"of_smoke/pose00: finished: not converged: 20 iterations of simpleFoam "
                     r"on 1 ranks in \d+ s without meeting residualControl", r.stdout)
    # the mesh has the cell count the manifest states, and the plate its faces
    log = (pose / "log.blockMesh").read_text()
    mesh = mesh_of(smoke_spec())
    assert f"nCells: {mesh.cells}\n" in log
    assert f"Converted {mesh.plate_faces} faces" in (pose / "log.createBaffles").read_text()
    # blockMesh's own points: the wall cells have the stated height (the y lines nearest the
    # plate's plane) and the far field its distance
    text = (pose / "constant/polyMesh/points").read_text()
    body = text[text.index("(", text.index("\n", text.index("FoamFile"))) + 1:]
    y = np.array(re.findall(r"\(\S+ (\S+) \S+\)", body), dtype=float)
    assert np.min(y[y > 1e-12]) == pytest.approx(mesh.first_cell, rel=1e-6)
    assert y.max() == pytest.approx(mesh.y[2], rel=1e-9)
    # a rerun skips the finished pose
    r = _foldwing("cfd", "run", "cases", "--no-progress", cwd=tmp_path)
    assert r.returncode == 0 and "(already)" in r.stdout
    _ingest_has_the_panel_models_sign_and_size(tmp_path)


def test_slab_generate_run_ingest(tmp_path):
    """The wing as a slab of the planform's thickness: blockMesh makes the stated cells and
    wall faces (no baffles), its points put the slab's faces at y = +-t/2 with the stated
    wall cell beyond them, and the solver's loads have the panel model's sign and size."""
    import yaml

    data = yaml.safe_load((TREE / "of_smoke" / "case.yaml").read_text())
    data["openfoam"]["plate"] = "slab"
    (tmp_path / "slab.yaml").write_text(yaml.safe_dump(data))
    r = _foldwing("generate", "--solver", "openfoam", "slab.yaml", "--out", "cases",
                  cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    pose = tmp_path / "cases" / "of_smoke" / "pose00"
    assert not (pose / "system" / "createBafflesDict").exists()
    r = _foldwing("cfd", "run", "cases", "--no-progress", cwd=tmp_path)
    assert r.returncode == 0, (r.stdout, r.stderr, (pose / "status.txt").read_text())
    mesh = mesh_of(smoke_spec(openfoam={**data["openfoam"]}))
    assert mesh.slab
    assert f"nCells: {mesh.cells}\n" in (pose / "log.blockMesh").read_text()
    boundary = (pose / "constant/polyMesh/boundary").read_text()
    assert re.search(r"wing\s*\{\s*type\s+wall;[^}]*nFaces\s+" + str(mesh.plate_faces) + ";",
                     boundary)
    assert "wing_master" not in boundary
    text = (pose / "constant/polyMesh/points").read_text()
    body = text[text.index("(", text.index("\n", text.index("FoamFile"))) + 1:]
    y = np.abs(np.array(re.findall(r"\(\S+ (\S+) \S+\)", body), dtype=float))
    half = 0.5 * data["wing"]["planform"]["thickness"]
    assert np.min(np.abs(y - half)) < 1e-12
    assert np.min(y[y > half + 1e-12]) - half == pytest.approx(mesh.first_cell, rel=1e-6)
    _ingest_has_the_panel_models_sign_and_size(tmp_path)
