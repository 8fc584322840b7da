"""``foldwing uncertainty``: the study end to end on the vacuum backend, where every sample's
minimum torque is known in closed form (see test_ray_minimum), and its refusals."""

from __future__ import annotations

import math
import re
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
def test_interrupted_minimum_torque_study_resumes(tmp_path, monkeypatch):
    """The samples (one batch key) run in tasks of GROUP_SAMPLES, here 2: a Ctrl-C as the
    fourth task starts keeps the three finished tasks' 6 samples; the rerun computes the
    other 6 in 3 tasks."""
    from orchestrator.app import uncertainty

    monkeypatch.setattr(uncertainty, "GROUP_SAMPLES", 2)
    design = load_design(vacuum_study(tmp_path))
    assert len(design.all_cases) == 12
    out = tmp_path / "r.h5"
    with pytest.raises(KeyboardInterrupt):
        run_design(design, out, _StopAfter(3), progress=False, metric="rays", cap=80, tol=2)
    again = _StopAfter()
    stats = run_design(design, out, again, progress=False, metric="rays", cap=80, tol=2)
    assert (stats.skipped, stats.computed, again.started) == (6, 6, 3)
    assert np.isfinite(read_outputs(design, out)["min_torque"]).all()


@pytest.mark.parametrize("inputs, message", [
    ({"wing.span": {"dist": "uniform", "low": 1, "high": 2}},
     "uncertain.inputs.wing.span: no such field in the case"),
    ({"wing.mass": {"dist": "normal", "mean": 1.5, "std": 0.5}},
     "uncertain.inputs.wing.mass: the distribution reaches"),
    ({"wing.mass": {"dist": "beta", "low": 1, "high": 2}},
     "uncertain.inputs.wing.mass: must have 'dist' one of"),
    ({}, "uncertain.inputs: must have at least 1 entry, got 0"),
    ({"time.substeps": {"dist": "uniform", "low": 1, "high": 4}},
     "uncertain.inputs.time.substeps: an integer field (it holds 1); an uncertain input "
     "takes real values: sweep it instead"),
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
    code, _, err = cli("sweep", vacuum_study(tmp_path), "--out", tmp_path / "s.h5")
    assert code == 2 and len(err.splitlines()) == 1
    assert "uncertain: a study section, not part of a case; run `foldwing uncertainty" in err


def test_validate_accepts_a_study_file(tmp_path, cli):
    """validate checks an uncertainty study as `uncertainty` reads it (every sample), says
    what it would run and lists its cases; a bad section is one line, exit 2."""
    code, out, err = cli("validate", vacuum_study(tmp_path))
    assert code == 0 and err == "", err
    lines = out.splitlines()
    assert "valid uncertainty study" in lines[0] and "2 case(s) x 6 samples = 12 sample " \
        "cases; sobol, N = 2 base samples" in lines[0]
    assert lines[1] == "# uncertain inputs (d = 1): wing.cg.0"
    assert [line.split()[1] for line in lines[2:]] == ["vq-nonfixed-first", "vq-fixed-first"]
    bad = vacuum_study(tmp_path, inputs={"wing.mass": {"dist": "normal", "mean": 1.5,
                                                       "std": 0.5}})
    code, out, err = cli("validate", bad)
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert "uncertain.inputs.wing.mass: the distribution reaches" in err
    data = yaml.safe_load(bad.read_text())
    del data["uncertain"]
    data["limits"] = {"latch_energy": 20.0, "lock_torque": -1.0}
    bad.write_text(yaml.safe_dump(data))
    code, out, err = cli("validate", bad)
    assert code == 2 and err.strip().endswith("limits.lock_torque: must be > 0, got -1")
    data["limits"]["lock_torque"] = 50.0
    bad.write_text(yaml.safe_dump(data))
    code, out, err = cli("validate", bad)
    assert code == 0 and "valid design study (`foldwing design`) of 2 case(s); limits: " \
        "latch_energy 20.0, lock_torque 50.0" in out


@pytest.mark.slow
def test_samples_on_the_command_line(tmp_path, cli):
    """--samples N replaces uncertain.samples (N (d + 2) sample cases per case for sobol),
    checked as the field is: one line naming --samples, exit 2."""
    spec = vacuum_study(tmp_path)
    code, out, err = cli("uncertainty", spec, "--out", tmp_path / "u.h5", "--metric", "none",
                         "--samples", "4")
    assert code == 0, err
    assert out.startswith(f"{tmp_path / 'u.h5'}: 24 sample cases (2 cases x 12 samples)")
    with h5py.File(tmp_path / "u.h5", "r") as f:
        assert f["uncertainty"].attrs["samples"] == 4
    for bad, message in (("6", "--samples: must be a power of 2"),
                         ("1", "--samples: must be >= 2")):
        code, out, err = cli("uncertainty", spec, "--out", tmp_path / "x.h5", "--samples", bad)
        assert code == 2 and err.startswith(f"error: {message}") and len(err.splitlines()) == 1
        assert not (tmp_path / "x.h5").exists()


@pytest.mark.slow
def test_no_progress_bar_on_a_non_terminal_stderr_and_a_small_study_warns(tmp_path):
    """stderr redirected to a file: no progress bar (--progress forces one); N = 2 base
    samples: the total indices come with their half-width and a one-line warning."""
    import subprocess
    import sys

    spec = vacuum_study(tmp_path)
    for extra, bar in (((), False), (("--progress",), True), (("--no-progress",), False)):
        with open(tmp_path / "err.log", "w") as log:
            p = subprocess.run([sys.executable, "-m", "orchestrator", "uncertainty", str(spec),
                                "--out", str(tmp_path / "u.h5"), "--metric", "none",
                                "--force", *extra], stderr=log, stdout=subprocess.PIPE,
                               text=True, timeout=300)
        err = (tmp_path / "err.log").read_bytes().decode()   # keep the \r of a bar
        assert p.returncode == 0, err
        assert ("%|" in err) is bar and ("\r" in err) is bar, err
        warnings = [line for line in err.splitlines() if line.startswith("warning: ")]
        assert len(warnings) == 1 and warnings[0].startswith(
            "warning: Sobol indices from N = 2 base samples: bootstrap 95 % half-widths up "
            "to "), err
        assert "read them as a ranking at most" in warnings[0]
        assert re.search(r"mean total index \d+\.\d\d \+- \d+\.\d\d over the cases", p.stdout)


def test_uncertainty_help_states_the_code_s_rays_and_the_measured_slowdown(cli):
    from orchestrator.app.ray_minimum import RAYS, SEARCH_SLOWDOWN

    from ..conftest import REPO

    code, out, _ = cli("uncertainty", "--help")
    text = " ".join(out.split())
    assert code == 0 and f"rays ({len(RAYS)} torque directions, batched)" in text
    assert f"~{SEARCH_SLOWDOWN:g}x slower" in text and "--samples N" in text
    readme = " ".join((REPO / "docs" / "performance.md").read_text().split())
    assert f"ray metric at {SEARCH_SLOWDOWN:g}x the samples per second" in readme


@pytest.mark.slow
def test_samples_run_without_a_metric_are_not_taken_for_minima(tmp_path, cli):
    spec = vacuum_study(tmp_path)
    out = tmp_path / "n.h5"
    assert cli("uncertainty", spec, "--out", out, "--metric", "none", "--quiet")[0] == 0
    code, _, err = cli("uncertainty", spec, "--out", out, "--quiet")
    assert code == 2 and "computed with metric none" in err


def test_another_study_is_refused_where_one_is_stored_and_more_samples_are_not(tmp_path, cli):
    """A second study written into a file that holds another's analysis (other uncertain
    inputs) is refused: one line naming --out, exit 2, the file unchanged; the same study
    again (resumed) and with more samples is not; --force starts afresh."""
    spec = vacuum_study(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    spec2 = vacuum_study(other, inputs={"plate.mass": {"dist": "uniform", "low": 0.2,
                                                      "high": 0.4}})
    out = tmp_path / "u.h5"
    args = ("--out", out, "--metric", "none", "--quiet")
    assert cli("uncertainty", spec, *args)[0] == 0
    before = out.read_bytes()
    code, _, err = cli("uncertainty", spec2, *args)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"error: --out: {out} holds the study of wing.cg.0 over 2 base "
                          "cases, not this one") and "--force" in err
    assert out.read_bytes() == before
    assert cli("uncertainty", spec, *args)[0] == 0                      # resumed
    assert cli("uncertainty", spec, *args, "--samples", "4")[0] == 0    # grown
    assert cli("uncertainty", spec2, *args, "--force")[0] == 0
    with h5py.File(out, "r") as f:
        assert f["uncertainty"].attrs["paths"] == '["plate.mass"]'
