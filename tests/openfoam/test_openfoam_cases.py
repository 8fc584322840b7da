"""OpenFOAM case generation: golden files, the mesh layout, the pose flow, hostile input."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from orchestrator import __version__
from orchestrator.errors import SpecError
from orchestrator.io.openfoam import generate, mesh_of, pose_flow
from orchestrator.io.openfoam_mesh import LEVELS
from orchestrator.io.spec import load_case

from ..fluent.fluent_helpers import paper_case

HERE = Path(__file__).parent
GOLDEN = HERE / "golden"
TREE = HERE / "data" / "tree"


def smoke_spec(**changes):
    """The recorded smoke case (synchronous 40 m/s, one pose at 80/80 deg, tiny mesh)."""
    spec = load_case(TREE / "of_smoke" / "case.yaml")
    return spec.replace(**changes) if changes else spec


def _files(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): p.read_text() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_golden_case_files(tmp_path):
    spec = smoke_spec()
    generate([spec], tmp_path / "out")
    files = _files(tmp_path / "out")
    assert set(files) == {
        "manifest.csv", "submit.sh", "of_smoke/case.yaml",
        *(f"of_smoke/pose00/{f}" for f in (
            "Allrun", "system/blockMeshDict", "system/topoSetDict", "system/createBafflesDict",
            "system/controlDict", "system/fvSchemes", "system/fvSolution",
            "system/decomposeParDict", "constant/transportProperties",
            "constant/turbulenceProperties", "0.orig/U", "0.orig/p", "0.orig/k",
            "0.orig/omega", "0.orig/nut"))}
    for name, text in files.items():
        text = text.replace(f"foldwing-cosim {__version__}", "foldwing-cosim <version>") \
                   .replace(f",{__version__}\n", ",<version>\n")
        golden = GOLDEN / name
        if os.environ.get("FOLDWING_UPDATE_GOLDEN") == "1":
            golden.parent.mkdir(parents=True, exist_ok=True)
            golden.write_text(text)
        assert text == golden.read_text(), (f"{name} changed; review the diff and rerun with "
                                            "FOLDWING_UPDATE_GOLDEN=1 to accept it")
    assert os.access(tmp_path / "out" / "of_smoke" / "pose00" / "Allrun", os.X_OK)


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return {"y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


@pytest.mark.parametrize("t1, t2", [(0.0, 0.0), (90.0, 90.0), (80.0, 80.0), (30.0, 60.0)])
def test_pose_flow_is_the_paper_chain_typed_independently(t1, t2):
    """Paper layout: axis 2 = body y, axis 1 = plate z, R0 maps W (x LE, y thickness, z span)
    to the stowed joint frame; the air moves at (-V, 0, 0) in the body frame."""
    spec = paper_case("synchronous_40")
    flow = pose_flow(spec, t1, t2)
    R0 = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    R_W = _rot("y", np.radians(t2)) @ _rot("z", np.radians(t1)) @ R0
    assert np.allclose(flow.U_w, R_W.T @ [-40.0, 0.0, 0.0], atol=1e-12)
    assert np.allclose(flow.a2_w, R_W.T @ [0.0, 1.0, 0.0], atol=1e-12)
    assert np.allclose(flow.a1_w, R_W.T @ _rot("y", np.radians(t2)) @ [0.0, 0.0, 1.0],
                       atol=1e-12)
    if (t1, t2) == (90.0, 90.0):  # deployed: the flow comes at the leading edge, 0 incidence
        assert np.allclose(flow.U_w, [-40.0, 0.0, 0.0], atol=1e-12)


def test_mesh_levels_and_stated_cell_counts():
    spec = paper_case("synchronous_40")
    counts = {}
    for level in LEVELS:
        m = mesh_of(spec, level)
        assert m.plate_faces == m.sx[1].cells * m.sz[1].cells
        assert m.cells == (sum(s.cells for s in m.sx) * sum(s.cells for s in m.sy)
                           * sum(s.cells for s in m.sz))
        counts[level] = m.cells
        # the plate's edges are block boundaries: the plate's faces are mesh faces
        assert np.allclose([m.x[1], m.x[2], m.z[1], m.z[2]], [-0.1875, 0.0625, 0.03, 1.453])
    assert [counts[lv] for lv in LEVELS] == sorted(counts.values())    # coarsest first


@pytest.mark.parametrize("changes, message", [
    ({"wing.planform.tip_chord": 0.2}, r"^wing.planform: the OpenFOAM generator meshes "
                                        r"rectangular plates only"),
    ({"wing.planform.root_le": [0.0625, 0.01, 0.03]}, r"^wing.planform.root_le: the OpenFOAM "
                                                       r"plate lies in the W plane y = 0"),
])
def test_unsupported_geometry_is_refused_and_nothing_written(tmp_path, changes, message):
    with pytest.raises(SpecError, match=message):
        generate([smoke_spec(**changes)], tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_non_finite_values_are_refused(tmp_path):
    spec = smoke_spec().model_copy(update={"airspeed": float("nan")})
    with pytest.raises(SpecError, match=r"must be a finite number"):
        generate([spec], tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("changes, message", [
    ({"openfoam.mesh": "huge"}, r"openfoam.mesh"),
    ({"openfoam.ranks": 0}, r"openfoam.ranks"),
    ({"openfoam.average_last": 50}, r"average_last must be <= iterations"),
    ({"openfoam.poses": []}, r"openfoam: needs at least one pose \(poses\) or a prescribed"),
    ({"openfoam.poses": [{"theta1_deg": 0.0, "theta2_deg": "0; rm -rf /"}]},
     r"openfoam.poses\[0\].theta2_deg: must be a number"),
])
def test_bad_openfoam_settings_name_the_field(changes, message):
    with pytest.raises(SpecError, match=message):
        smoke_spec(**changes)


def test_hostile_name_never_reaches_a_script(tmp_path):
    spec = smoke_spec().model_copy(update={"name": "x$(touch pwned)"})
    with pytest.raises(SpecError, match=r"^name: must be 1-64 ASCII letters"):
        generate([spec], tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_existing_output_is_never_overwritten(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.h5").write_text("precious")
    with pytest.raises(SpecError, match="exists and is not an empty folder"):
        generate([smoke_spec()], out)
    assert (out / "results.h5").read_text() == "precious"


def test_openfoam_settings_are_not_part_of_a_case_without_them():
    """Adding the optional section changed no existing case_id (results files stay valid)."""
    spec = paper_case("synchronous_40")
    assert spec.openfoam is None and "openfoam" not in spec.canonical_json()
    assert "openfoam" not in spec.to_yaml()
    assert smoke_spec().openfoam is not None


def test_a_second_allrun_in_the_same_folder_leaves(tmp_path):
    """Two runners on one folder (a second `cfd run`, a requeued array task) would corrupt
    it: the second Allrun exits 75 at once and leaves status.txt alone."""
    import fcntl
    import subprocess

    generate([smoke_spec()], tmp_path / "out")
    pose = tmp_path / "out" / "of_smoke" / "pose00"
    (pose / "status.txt").write_text("running\n")
    with open(pose / ".foldwing-allrun.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        r = subprocess.run(["./Allrun", "1"], cwd=pose, capture_output=True, text=True,
                           timeout=60)
    assert r.returncode == 75 and "another Allrun is running" in r.stderr
    assert (pose / "status.txt").read_text() == "running\n"
    assert not (pose / "constant" / "polyMesh").exists()


@pytest.mark.parametrize("log, reason", [
    ("trapFpe: Floating point exception trapping enabled (FOAM_SIGFPE).\n\n"
     "--> FOAM FATAL ERROR: \ncannot find file \"points\"\n\n    From function x\n",
     "failed: blockMesh exit 1: cannot find file \"points\""),
    ("trapFpe: Floating point exception trapping enabled (FOAM_SIGFPE).\n"
     "#1  Foam::sigFpe::sigHandler(int) at ??:?\n",
     "failed: blockMesh exit 1: divergence: floating point exception or NaN (see log.blockMesh)"),
    ("***Negative volume detected\n", "failed: blockMesh exit 1: negative cell volumes "
                                      "(see log.blockMesh)"),
])
def test_allrun_reports_the_reason_of_a_failed_tool(tmp_path, log, reason):
    """A tool that fails (a stand-in on PATH printing a solver's log) gives status.txt one line
    with the reason; the start-up banner that mentions floating point exceptions is not one."""
    import subprocess

    generate([smoke_spec()], tmp_path / "out")
    pose = tmp_path / "out" / "of_smoke" / "pose00"
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "log.txt").write_text(log)
    for tool in ("blockMesh", "topoSet", "createBaffles", "decomposePar", "simpleFoam"):
        (fake / tool).write_text(f"#!/bin/sh\ncat '{fake}/log.txt'\nexit 1\n")
        (fake / tool).chmod(0o755)
    env = {**os.environ, "PATH": f"{fake}:{os.environ['PATH']}"}
    r = subprocess.run(["./Allrun", "1"], cwd=pose, env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1
    assert (pose / "status.txt").read_text() == reason + "\n"
