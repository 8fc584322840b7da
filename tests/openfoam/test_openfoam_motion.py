"""Prescribed motion: the trajectory, the motion table's rotation convention, the stowed turn,
and (with OpenFOAM) the moved mesh against the chain's own rotation."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

from orchestrator.app.cfd import ingest_poses, openfoam_missing
from orchestrator.errors import SpecError
from orchestrator.io.build import chain_of
from orchestrator.io.openfoam import generate
from orchestrator.io.openfoam_motion import (
    check_layout,
    motion_table,
    ramp,
    rotation_of_table,
    stowed_rotation,
    trajectory_of,
)
from orchestrator.physics.kinematics import rotation

from .test_openfoam_cases import smoke_spec

RAMP = {"kind": "ramp", "t_end": 0.01, "duration": 0.01, "theta_end_deg": [20.0, 10.0]}


def motion_spec(**motion):
    return smoke_spec().replace(name="of_motion", **{"openfoam.motion": {**RAMP, **motion}})


def test_ramp_starts_stowed_ends_at_the_target_and_its_rate_is_its_derivative():
    spec = motion_spec(t_end=0.02, duration=0.012)
    traj = ramp(spec.openfoam.motion, 1e-4)
    assert np.array_equal(traj.theta[0], [0.0, 0.0])
    assert np.allclose(traj.theta[-1], np.radians([20.0, 10.0]), atol=1e-15)
    fd = np.gradient(traj.theta, traj.t, axis=0)
    away = np.abs(traj.t - 0.012) > 2e-4  # the rate has a corner where the ramp ends
    away[[0, -1]] = False  # one-sided differences there
    assert np.allclose(traj.omega[away], fd[away], atol=1e-3 * np.abs(traj.omega).max())
    assert np.all(traj.omega[traj.t > 0.012] == 0.0)


def test_table_rotation_is_the_chain_rotation_from_the_stowed_pose():
    """Table row (0, theta2, theta1) in the measured convention Rx Ry Rz equals
    R_W(q) R_W(0)^T of the chain, for poses over the whole deployment."""
    spec = smoke_spec()
    chain = chain_of(spec)
    R_stowed = chain.wing_rotation(np.zeros(2))
    for t1, t2 in [(0, 0), (20, 10), (90, 90), (45, 130), (-30, 60)]:
        q = np.radians([t1, t2])
        expected = chain.wing_rotation(q) @ R_stowed.T
        assert np.allclose(rotation_of_table(0.0, t2, t1), expected, atol=1e-12)


def test_table_rows():
    traj = ramp(motion_spec().openfoam.motion, 0.002)
    text = motion_table(traj)
    rows = re.findall(r"^\(([^ \n]+) \(\(0 0 0\) \(0 ([^ \n]+) ([^ )\n]+)\)\)\)$", text, re.M)
    assert text.startswith(f"{len(traj.t)}\n(") and len(rows) == len(traj.t)
    for (t, a2, a1), ti, th in zip(rows, traj.t, traj.theta):
        assert float(t) == ti and float(a2) == math.degrees(th[1]) \
            and float(a1) == math.degrees(th[0])


def test_stowed_rotation_axis_angle_reproduces_the_stowed_attitude():
    spec = smoke_spec()
    axis, angle = stowed_rotation(spec)
    R0 = np.array(spec.wing.stowed_attitude, float)
    assert np.allclose(rotation(axis, math.radians(angle)), R0, atol=1e-12)


def test_other_layouts_are_refused():
    spec = motion_spec().replace(**{"joints.axis1.point": [0.0, 0.0, 0.1]})
    with pytest.raises(SpecError, match="^joints: OpenFOAM prescribed motion needs the paper's"):
        check_layout(spec)
    with pytest.raises(SpecError, match="^joints:"):
        trajectory_of(spec)


def test_motion_folder_files(tmp_path):
    generate([motion_spec()], tmp_path / "out")
    m = tmp_path / "out" / "of_motion" / "motion"
    control = (m / "system" / "controlDict").read_text()
    assert "application     pimpleFoam;" in control and "deltaT          0.002;" in control
    assert "endTime         0.01;" in control
    assert "movingWallVelocity" in (m / "0.orig" / "U").read_text()
    assert "tabulated6DoFMotion" in (m / "constant" / "dynamicMeshDict").read_text()
    assert "transformPoints -rotate-angle '((" in (m / "Allrun").read_text()
    manifest = (tmp_path / "out" / "manifest.csv").read_text().splitlines()
    assert manifest[-1].startswith("1,of_motion,") and ",motion,," in manifest[-1]


def _points(path: Path) -> np.ndarray:
    body = path.read_text()
    body = body[body.index("}") + 1:]
    n = int(re.search(r"^\s*(\d+)\s*$", body, re.M).group(1))
    a = np.array(re.findall(r"\(([-0-9.eE+]+) ([-0-9.eE+]+) ([-0-9.eE+]+)\)", body), float)
    assert len(a) == n
    return a


@pytest.mark.slow
@pytest.mark.skipif(openfoam_missing() is not None, reason=f"{openfoam_missing()}")
def test_moved_mesh_is_the_chain_rotation_and_ingest_reads_the_motion(tmp_path):
    """The mesh written at t_end equals R_W(q(t_end)) applied to the wing-axes mesh (the stowed
    turn and the table both checked against the chain), and ingest projects the loads."""
    spec = motion_spec()
    generate([spec], tmp_path / "out")
    m = tmp_path / "out" / "of_motion" / "motion"
    r = subprocess.run(["./Allrun", "1"], cwd=m, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (m / "status.txt").read_text()
    assert (m / "status.txt").read_text().startswith("finished: 5 time steps of 0.002 s")
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copytree(m / "system", bare / "system")
    env = {**os.environ, "WM_PROJECT_DIR": os.environ.get("WM_PROJECT_DIR",
                                                          "/usr/share/openfoam")}
    subprocess.run(["blockMesh", "-case", str(bare)], capture_output=True, check=True, env=env)
    x_w = _points(bare / "constant" / "polyMesh" / "points")
    chain = chain_of(spec)
    for folder, q in (("constant", (0.0, 0.0)), ("0.01", np.radians([20.0, 10.0]))):
        x = _points(m / folder / "polyMesh" / "points")
        assert np.abs(x - x_w @ chain.wing_rotation(np.array(q)).T).max() < 1e-8, folder
    with h5py.File(tmp_path / "m.h5", "w") as f:
        lines = ingest_poses(tmp_path / "out", f)
        g = f["openfoam/of_motion/motion"]
        assert any(line.startswith("of_motion/motion: complete, 5 steps") for line in lines)
        assert np.allclose(g["t"][()], np.arange(1, 6) * 0.002)
        assert np.all(np.isfinite(g["Q"][()])) and np.all(np.isfinite(g["Q_panel"][()]))
        pose = chain.pose(g["theta"][-1])
        assert math.isclose(g["Q"][-1][0], g["M_b"][-1] @ pose.a1_b, rel_tol=1e-12)


def test_cosim_trajectory_holds_the_latched_pose_past_the_cfd_end():
    """The co-simulation stops at the final latch (0.49 s); the table outlasts t_end by a step
    with the deployed pose held, so the CFD never runs past its motion data."""
    from orchestrator.io.spec import load_case

    from ..conftest import PAPER_DIR

    spec = load_case(PAPER_DIR / "synchronous_40.yaml").replace(
        openfoam={"poses": [], "motion": {"kind": "cosim", "t_end": 0.5}})
    traj = trajectory_of(spec)
    assert traj.t[-1] >= 0.5 + 0.002 - 1e-12 and np.allclose(np.diff(traj.t), 0.002)
    assert np.allclose(traj.theta[-1], np.radians([90.0, 90.0]), atol=1e-9)
    tail = traj.t > 0.495
    assert np.all(traj.omega[tail] == 0.0) and np.ptp(traj.theta[tail], axis=0).max() == 0.0
