"""Hostile inputs to the newer surfaces (surrogate files, OpenFOAM trees, validate-aero tables,
generated trees, uncertain specs, lock files): one-line errors, exit 2, nothing written; or,
for one bad case among good ones, that case skipped with a warning and the others kept."""

from __future__ import annotations

import fcntl
import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.stats  # noqa: F401  (imported once here, not inside a timed refusal)
import yaml

from .helpers import PAPER_WING, REPO, assert_refused, run_cli

OPENFOAM_TREE = REPO / "tests" / "openfoam" / "data" / "tree"
VACUUM = "base: paper_wing.yaml\nname: h\nbackend: {kind: vacuum}\ntime: {t_end: 0.02}\n"


def test_surrogate_axis_without_nodes_is_refused(tmp_path, capsys):
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    with h5py.File(tmp_path / "s.h5", "w") as f:
        f.attrs.update({"schema_name": "foldwing-surrogate", "schema_version": "1.0"})
        for name in ("theta1", "theta2", "phi", "chi"):
            f[f"grid/{name}"] = np.zeros(0) if name == "theta1" else np.linspace(0, 1, 3)
    spec = tmp_path / "c.yaml"
    spec.write_text(VACUUM.replace("{kind: vacuum}", "{kind: surrogate, file: s.h5}"))
    assert_refused(capsys, tmp_path, ["run", spec, "--out", tmp_path / "r.h5"],
                   "grid axis theta1: must hold at least 2 nodes")


def _openfoam_tree(tmp_path) -> Path:
    """The recorded OpenFOAM smoke tree with a second case ``of_bad`` beside it."""
    tree = tmp_path / "tree"
    shutil.copytree(OPENFOAM_TREE, tree)
    shutil.copytree(tree / "of_smoke", tree / "of_bad")
    yaml = tree / "of_bad" / "case.yaml"
    yaml.write_text(yaml.read_text().replace("name: of_smoke", "name: of_bad"))
    return tree


@pytest.mark.parametrize("status", [" \n\t\n", "finished " + "x" * 5000 + "\n"],
                         ids=["whitespace-only", "5-kB"])
def test_openfoam_bad_status_skips_only_its_case(status, tmp_path, capsys):
    tree = _openfoam_tree(tmp_path)
    (tree / "of_bad" / "pose00" / "status.txt").write_text(status)
    code, out, err, _ = run_cli(capsys, "ingest", tree, "--out", tmp_path / "of.h5")
    assert "Traceback" not in err
    with h5py.File(tmp_path / "of.h5", "r") as f:
        assert f["openfoam/of_smoke/status"][0].decode().startswith("finished")
        if status.strip():   # too long: that case is skipped with one warning line
            assert code == 0 and "of_bad" not in f["openfoam"], err
            (line,) = err.strip().splitlines()
            assert line.startswith("warning: of_bad: skipped") and "4096 bytes" in line
        else:                # blank: the pose never ran
            assert code == 0 and "of_bad/pose00: incomplete (never ran" in out, out
            assert f["openfoam/of_bad/status"][0] == b""


def test_openfoam_manifest_field_over_128_kib_is_refused(tmp_path, capsys, monkeypatch):
    from orchestrator.app import cfd

    monkeypatch.setattr(cfd, "openfoam_missing", lambda: None)
    tree = tmp_path / "tree"
    shutil.copytree(OPENFOAM_TREE, tree)
    manifest = tree / "manifest.csv"
    manifest.write_text(manifest.read_text().rstrip("\n") + "x" * 200_000 + "\n")
    assert_refused(capsys, tmp_path, ["cfd", "run", tree], "manifest.csv: not a readable CSV")


def _poses_csv(tmp_path, rows: str) -> Path:
    from orchestrator.app.validate_aero import COLUMNS

    p = tmp_path / "poses.csv"
    p.write_text(",".join(COLUMNS) + "\n" + rows)
    return p


GOOD_ROW = "coarse,100,40,synchronous,80,80,10.0,finished,300,1,0.1,1.1,2,0.1,2.1,0.5,0.6,12\n"
TABLES = {
    "200-kB-field": (GOOD_ROW.replace("synchronous", "x" * 200_000), "not a readable CSV file"),
    "binary": (random.Random(0).randbytes(20_000).decode("utf-8", "replace"),
               "not a readable CSV file"),
    "all-garbage": ("".join(f"zz{i},a,b,c\n" for i in range(50)),
                    "line 2: mesh must be one of coarse, medium, fine, got 'zz0'"),
    "garbage-number": (GOOD_ROW.replace(",80,80,", ",80,north,"),
                       "line 2: theta2 [deg] must be a finite number, got 'north'"),
}


@pytest.mark.parametrize("key", list(TABLES))
def test_validate_aero_table_refused(key, tmp_path, capsys):
    rows, fragment = TABLES[key]
    table = _poses_csv(tmp_path, rows)
    assert_refused(capsys, tmp_path, ["validate-aero", "--table", table], fragment)


def test_validate_aero_table_good_row_still_prints(tmp_path, capsys):
    code, out, err, _ = run_cli(capsys, "validate-aero", "--table", _poses_csv(tmp_path, GOOD_ROW))
    assert code == 0 and "| synchronous | 80, 80 |" in out, err


def test_validate_aero_out_naming_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "study").write_text("mine\n")
    assert_refused(capsys, tmp_path, ["validate-aero", "--collect", "--out", tmp_path / "study"],
                   "exists and is not a folder")


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_generate_removes_temp_trees_of_dead_writers(tmp_path, capsys):
    """A writer SIGKILLed in the middle of its tree write leaves ``.out.tmp-<pid>``: the next
    run removes those of dead pids and keeps a live writer's."""
    spec = tmp_path / "case.yaml"
    shutil.copy(OPENFOAM_TREE / "of_smoke" / "case.yaml", spec)
    dead, live = tmp_path / f".out.tmp-{_dead_pid()}", tmp_path / f".out.tmp-{os.getppid()}"
    for d in (dead, live):
        (d / "of_smoke").mkdir(parents=True)
        (d / "of_smoke" / "half").write_text("x")
    code, _, err, _ = run_cli(capsys, "generate", spec, "--solver", "openfoam",
                              "--out", tmp_path / "out")
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["case.yaml", "out", live.name])


def test_generate_refuses_when_out_gains_a_file_while_rendering(tmp_path, capsys, monkeypatch):
    from orchestrator.io import openfoam

    spec = tmp_path / "case.yaml"
    shutil.copy(OPENFOAM_TREE / "of_smoke" / "case.yaml", spec)
    out = tmp_path / "out"
    out.mkdir()
    real = openfoam.write_tree

    def intruder(target, files, executables):   # someone writes into --out meanwhile
        (target / "theirs.txt").write_text("keep me")
        real(target, files, executables)

    monkeypatch.setattr(openfoam, "write_tree", intruder)
    code, _, err, _ = run_cli(capsys, "generate", spec, "--solver", "openfoam", "--out", out)
    assert code == 2 and "Traceback" not in err and "no longer an empty folder" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.yaml", "out"]
    assert [p.name for p in out.iterdir()] == ["theirs.txt"]


def _study(tmp_path, inputs: dict, sweep: dict | None = None) -> Path:
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    spec = {"base": "paper_wing.yaml", "name": "vq", "backend": {"kind": "vacuum"},
            "gravity": 0.0, "time": {"t_max": 0.5},
            "sweep": sweep or {"mode": ["nonfixed-first", "fixed-first"]},
            "uncertain": {"samples": 2, "seed": 4, "inputs": inputs}}
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(spec))
    return p


CG0 = {"wing.cg.0": {"dist": "uniform", "low": 0.6, "high": 0.8}}
STUDIES = {
    "truncnormal-no-mass": (
        {"wing.mass": {"dist": "truncnormal", "mean": 1.5, "std": 0.01, "low": 3, "high": 4}},
        None, "uncertain.inputs.wing.mass: low, high: hold a probability of 0"),
    "uncertain-and-swept": (
        {"airspeed": {"dist": "uniform", "low": 10, "high": 20}}, {"airspeed": [30, 40]},
        "uncertain.inputs.airspeed: is also swept (sweep.airspeed)"),
    "also-inside-a-swept-list": (
        {"wing.planform.root_chord": {"dist": "uniform", "low": 0.2, "high": 0.25,
                                      "also": ["wing.cg.0"]}}, {"wing.cg": [[0.7, 0, 0]]},
        "(also wing.cg.0) is also swept (sweep.wing.cg)"),
    "uncertain-field-linked-to-a-sweep": (
        {"wing.planform.tip_chord": {"dist": "uniform", "low": 0.2, "high": 0.25}},
        {"wing.planform.root_chord": {"values": [0.2, 0.25],
                                      "also": ["wing.planform.tip_chord"]}},
        "uncertain.inputs.wing.planform.tip_chord: is also swept (sweep.wing.planform."
        "root_chord.also: wing.planform.tip_chord)"),
    "also-naming-another-input": (
        {"wing.planform.root_chord": {"dist": "uniform", "low": 0.2, "high": 0.25,
                                      "also": ["wing.planform.tip_chord"]},
         "wing.planform.tip_chord": {"dist": "uniform", "low": 0.2, "high": 0.25}}, None,
        "wing.planform.tip_chord is already set by inputs.wing.planform.root_chord"),
}


@pytest.mark.parametrize("key", list(STUDIES))
def test_uncertain_study_refused(key, tmp_path, capsys):
    inputs, sweep, fragment = STUDIES[key]
    spec = _study(tmp_path, inputs, sweep)
    assert_refused(capsys, tmp_path, ["uncertainty", spec, "--out", tmp_path / "u.h5"], fragment)


@pytest.mark.slow
def test_uncertainty_resume_into_a_case_without_metric_cap(tmp_path, capsys):
    spec = _study(tmp_path, CG0)
    out = tmp_path / "u.h5"
    assert run_cli(capsys, "uncertainty", spec, "--out", out, "--metric", "none", "-q")[0] == 0
    with h5py.File(out, "a") as f:
        for g in f["cases"].values():
            g.attrs["metric"] = "rays"
            g.attrs.pop("metric_cap", None)
    assert_refused(capsys, tmp_path, ["uncertainty", spec, "--out", out],
                   "holds samples of this study computed with metric rays (cap None")


def test_lock_file_that_is_a_fifo_is_refused(tmp_path, capsys):
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    (tmp_path / "c.yaml").write_text(VACUUM)
    os.mkfifo(tmp_path / ".r.h5.lock")
    assert_refused(capsys, tmp_path, ["run", tmp_path / "c.yaml", "--out", tmp_path / "r.h5"],
                   "the lock file .r.h5.lock is not a regular file", code=75)


def test_lock_holder_command_line_reaches_the_terminal_escaped(tmp_path, capsys):
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    (tmp_path / "c.yaml").write_text(VACUUM)
    holder = {"pid": 1, "host": "h\x1b]0;owned\x07", "command": "foldwing \x1b[2J\x1b[31mrun"}
    with open(tmp_path / ".r.h5.lock", "w") as fh:   # another writer holds the lock
        fh.write(json.dumps(holder))
        fh.flush()
        fcntl.flock(fh, fcntl.LOCK_EX)
        err = assert_refused(capsys, tmp_path, ["run", tmp_path / "c.yaml", "--out",
                                                tmp_path / "r.h5"], "being written by", code=75)
    assert "\x1b" not in err and "\x07" not in err
    assert "foldwing \\x1b[2J\\x1b[31mrun" in err and "h\\x1b]0;owned\\x07" in err


def test_error_lines_show_control_characters_escaped(tmp_path, capsys):
    err = assert_refused(capsys, tmp_path, ["validate", tmp_path / "x\x1b[2J.yaml"], ".yaml")
    assert "\x1b" not in err and "x\\x1b[2J.yaml" in err
