"""``foldwing uncertainty``: the study end to end on the vacuum backend, where every sample's
minimum torque is known in closed form (see test_ray_minimum), and its refusals."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from orchestrator.app.uncertainty import read_outputs, run_design
from orchestrator.uq.design import load_design

from ..conftest import PAPER_DIR
from .test_ray_minimum import inertias
from .test_uncertain_runs import _StopAfter

TMAX = 0.5  # s: 250 steps a run (the minima scale as 1 / t_max^2)


def vacuum_study(tmp_path: Path, **uncertain) -> Path:
    spec = {
        "base": "paper_wing.yaml", "name": "vq", "backend": {"kind": "vacuum"}, "gravity": 0.0,
        "time": {"t_max": TMAX},
        "sweep": {"mode": ["nonfixed-first", "fixed-first"]},
        "uncertain": {"samples": 2, "seed": 4, "inputs": {
            "wing.cg.0": {"dist": "uniform", "low": 0.6, "high": 0.8},
        }} | uncertain,
    }
    (tmp_path / "paper_wing.yaml").write_text((PAPER_DIR / "paper_wing.yaml").read_text())
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(spec))
    return p


@pytest.mark.slow
def test_uncertainty_cli_mode_choice_and_minima(tmp_path, cli):
    spec = vacuum_study(tmp_path)
    out = tmp_path / "u.h5"
    code, stdout, err = cli("uncertainty", spec, "--out", out, "--cap", "80", "--tol", "0.25",
                            "--quiet")
    assert code == 0, err
    assert "nonfixed-first 100%" in stdout
    design = load_design(spec)
    with h5py.File(out, "r") as f:
        g = f["uncertainty"]
        T = g["outputs/min_torque"][()]
        assert g["mode_choice/probability"][()].tolist() == [[1.0, 0.0]]
        assert g["sobol/min_torque/ST"].shape == (2, 1)
        assert g["convergence/min_torque/ST"].shape[1:] == (2, 1)
        assert np.array_equal(g["values"][()], design.values)
    # nonfixed-first: T1 = T2 = T on the best ray, T = 2 Theta (sqrt I1 + sqrt I2)^2 / t_max^2
    for k, case in enumerate(design.cases[0]):
        I1, I2 = inertias(case)
        exact = math.pi * (math.sqrt(I1) + math.sqrt(I2)) ** 2 / TMAX ** 2
        assert exact - 1e-3 <= T[0, k] <= exact + 0.25 + 1e-3
    # fixed-first needs more (axis 2 then swings the stowed wing: a far larger inertia)
    assert np.all(T[1] > T[0])
    # the stored run of each sample is the run at its minimum: it deploys, by t_max
    dt = read_outputs(design, out)["deploy_time"]
    assert np.all(dt <= TMAX) and np.all(dt > 0.95 * TMAX)   # the minimum nearly uses t_max
    # a rerun computes nothing
    code, stdout, _ = cli("uncertainty", spec, "--out", out, "--cap", "80", "--tol", "0.25",
                          "--quiet")
    assert code == 0 and "0 computed, 12 already complete" in stdout
    # another metric (or tolerance) into the same file is refused, naming the option
    for other in (["--metric", "none"], ["--cap", "80", "--tol", "0.5"]):
        code, _, err = cli("uncertainty", spec, "--out", out, *other, "--quiet")
        assert code == 2 and err.startswith("error: --metric:") and len(err.splitlines()) == 1


@pytest.mark.slow
def test_interrupted_minimum_torque_study_resumes(tmp_path):
    design = load_design(vacuum_study(tmp_path))
    out = tmp_path / "r.h5"
    with pytest.raises(KeyboardInterrupt):
        run_design(design, out, _StopAfter(3), progress=False, metric="rays", cap=80, tol=2)
    again = _StopAfter()
    stats = run_design(design, out, again, progress=False, metric="rays", cap=80, tol=2)
    assert (stats.skipped, stats.computed, again.started) == (3, 9, 9)
    assert np.isfinite(read_outputs(design, out)["min_torque"]).all()


@pytest.mark.parametrize("inputs, message", [
    ({"wing.span": {"dist": "uniform", "low": 1, "high": 2}},
     "uncertain.inputs.wing.span: no such field in the case"),
    ({"wing.mass": {"dist": "normal", "mean": 1.5, "std": 0.5}},
     "uncertain.inputs.wing.mass: the distribution reaches"),
    ({"wing.mass": {"dist": "beta", "low": 1, "high": 2}},
     "uncertain.inputs.wing.mass: must have 'dist' one of"),
])
def test_bad_uncertain_section_is_one_line_exit_2(tmp_path, cli, inputs, message):
    spec = vacuum_study(tmp_path, inputs=inputs)
    out = tmp_path / "bad.h5"
    code, stdout, err = cli("uncertainty", spec, "--out", out, "--quiet")
    assert code == 2 and len(err.splitlines()) == 1 and message in err, err
    assert not out.exists() and stdout == ""


def test_samples_must_be_a_power_of_two_for_sobol(tmp_path, cli):
    code, _, err = cli("uncertainty", vacuum_study(tmp_path, samples=6), "--out",
                       tmp_path / "x.h5")
    assert code == 2 and "uncertain.samples: must be a power of 2" in err


def test_case_commands_point_to_the_study_command(tmp_path, cli):
    code, _, err = cli("validate", vacuum_study(tmp_path))
    assert code == 2 and len(err.splitlines()) == 1
    assert "uncertain: a study section, not part of a case; run `foldwing uncertainty" in err


def test_samples_run_without_a_metric_are_not_taken_for_minima(tmp_path, cli):
    spec = vacuum_study(tmp_path)
    out = tmp_path / "n.h5"
    assert cli("uncertainty", spec, "--out", out, "--metric", "none", "--quiet")[0] == 0
    code, _, err = cli("uncertainty", spec, "--out", out, "--quiet")
    assert code == 2 and "computed with metric none" in err
