"""submit.sh / run.sh: syntax, and a task run against a fake `fluent` (and a fake `sbatch`)."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest
from fluent_helpers import PAPER

from orchestrator.io.fluent import generate
from orchestrator.io.spec import load_cases

BASH = shutil.which("bash")
pytestmark = pytest.mark.skipif(BASH is None, reason="bash is not installed")

FAKE_FLUENT = """#!/bin/sh
{ echo "cwd=$(pwd -P)"; echo "ntasks=${SLURM_NTASKS:-}"; for a in "$@"; do echo "arg=$a"; done
  echo "journal=$(test -f run.jou && echo yes)"
  echo "mesh=$(test -e folding_wing.cas.h5 && echo yes)"
} > "$FAKE_LOG"
"""
FAKE_SBATCH = """#!/bin/sh
{ echo "batch=$FOLDWING_BATCH_DIR"; for a in "$@"; do echo "arg=$a"; done; } > "$FAKE_LOG"
"""


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    root = tmp_path_factory.mktemp("scripts")
    cases = load_cases(PAPER / "study.yaml")
    out = root / "batch dir"          # a space in the user's path must not matter
    generate(cases, out)
    (out / "folding_wing.cas.h5").write_text("fake mesh")
    fakebin = root / "bin"
    fakebin.mkdir()
    for name, text in (("fluent", FAKE_FLUENT), ("sbatch", FAKE_SBATCH)):
        (fakebin / name).write_text(text)
        (fakebin / name).chmod(0o755)
    return root, out, fakebin, cases


def _env(root, fakebin, **extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "FOLDWING_"))}
    env.update(PATH=f"{fakebin}:{env['PATH']}", FAKE_LOG=str(root / "log.txt"),
               FLUENT_ROOT=str(root / "no-such-fluent"))
    env.update(extra)
    return env


def _log(root) -> list[str]:
    return (root / "log.txt").read_text().splitlines()


def test_scripts_pass_bash_n(batch):
    _, out, _, cases = batch
    scripts = [out / "submit.sh"] + [out / c.name / "run.sh" for c in cases]
    for s in scripts:
        res = subprocess.run([BASH, "-n", str(s)], capture_output=True, text=True)
        assert res.returncode == 0, (s, res.stderr)
        assert os.access(s, os.X_OK)


def test_no_output_path_in_any_file(batch):
    root, out, _, _ = batch
    for p in out.rglob("*"):
        if p.is_file():
            assert str(root) not in p.read_text(), p


def test_array_task_runs_its_folder(batch):
    root, out, fakebin, cases = batch
    (root / "log.txt").unlink(missing_ok=True)
    res = subprocess.run([BASH, str(out / "submit.sh")], cwd=root, capture_output=True,
                         text=True, env=_env(root, fakebin, SLURM_ARRAY_TASK_ID="7",
                                             SLURM_NTASKS="16"))
    assert res.returncode == 0, res.stderr
    log = _log(root)
    assert log[0] == f"cwd={(out / cases[7].name).resolve()}"
    assert log[1] == "ntasks=16"
    assert [x[4:] for x in log if x.startswith("arg=")] == ["3ddp", "-g", "-t16", "-i",
                                                           "run.jou"]
    assert "journal=yes" in log and "mesh=yes" in log
    assert (out / cases[7].name / "folding_wing.cas.h5").is_symlink()


def test_spooled_copy_finds_the_batch(batch, tmp_path):
    """sbatch runs a copy of the script: the batch folder comes from the environment."""
    root, out, fakebin, cases = batch
    spool = tmp_path / "spool"
    spool.mkdir()
    shutil.copy(out / "submit.sh", spool / "slurm_script")
    for extra in ({"FOLDWING_BATCH_DIR": str(out)}, {"SLURM_SUBMIT_DIR": str(out)}):
        res = subprocess.run([BASH, str(spool / "slurm_script")], cwd=tmp_path,
                             capture_output=True, text=True,
                             env=_env(root, fakebin, SLURM_ARRAY_TASK_ID="0", **extra))
        assert res.returncode == 0, res.stderr
        assert _log(root)[0] == f"cwd={(out / cases[0].name).resolve()}"
        assert "-t32" in [x[4:] for x in _log(root)]   # no SLURM_NTASKS: the spec's cores
    res = subprocess.run([BASH, str(spool / "slurm_script")], cwd=tmp_path,
                         capture_output=True, text=True,
                         env=_env(root, fakebin, SLURM_ARRAY_TASK_ID="0"))
    assert res.returncode == 2 and "batch folder not found" in res.stderr


def test_fluent_root_is_used_when_present(batch, tmp_path):
    root, out, fakebin, cases = batch
    fluent_root = tmp_path / "v232" / "fluent"
    (fluent_root / "bin").mkdir(parents=True)
    (fluent_root / "bin" / "fluent").write_text(FAKE_FLUENT.replace("cwd=", "root=yes cwd="))
    (fluent_root / "bin" / "fluent").chmod(0o755)
    res = subprocess.run([BASH, str(out / cases[2].name / "run.sh")], cwd=tmp_path,
                         capture_output=True, text=True,
                         env=_env(root, fakebin, FLUENT_ROOT=str(fluent_root)))
    assert res.returncode == 0, res.stderr
    assert _log(root)[0].startswith("root=yes cwd=")
    assert "using fluent from PATH" not in res.stderr


def test_bad_task_ids_and_missing_mesh(batch, tmp_path):
    root, out, fakebin, cases = batch
    for task in ("15", "x", "-1"):
        res = subprocess.run([BASH, str(out / "submit.sh")], capture_output=True, text=True,
                             env=_env(root, fakebin, SLURM_ARRAY_TASK_ID=task))
        assert res.returncode == 2 and "SLURM_ARRAY_TASK_ID must be 0-14" in res.stderr
    lone = tmp_path / "lone"
    generate(cases[:1], lone)
    res = subprocess.run([BASH, str(lone / cases[0].name / "run.sh")], capture_output=True,
                         text=True, env=_env(root, fakebin))
    assert res.returncode == 2 and "folding_wing.cas.h5 not found" in res.stderr


def test_submission_calls_sbatch_on_itself(batch, tmp_path):
    root, out, fakebin, _ = batch
    res = subprocess.run([BASH, str(out / "submit.sh"), "--hold"], cwd=tmp_path,
                         capture_output=True, text=True, env=_env(root, fakebin))
    assert res.returncode == 0, res.stderr
    here = str(out.resolve())
    assert _log(root) == [f"batch={here}", f"arg=--chdir={here}", f"arg={here}/submit.sh",
                          "arg=--hold"]
