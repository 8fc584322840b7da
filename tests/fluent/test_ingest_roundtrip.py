"""Ingest: the UDF's hinge_history.csv (from the C harness) back into HDF5."""

from __future__ import annotations

import re
import shutil

import h5py
import numpy as np
import pytest
from fluent_helpers import (
    GCC,
    build_harness,
    harness_config,
    paper_case,
    read_csv,
    render,
    run_serial,
)

from orchestrator.app.ingest import HISTORY_COLUMNS, ingest
from orchestrator.errors import SpecError
from orchestrator.results import open_results


@pytest.fixture(scope="module")
def fluent_run(tmp_path_factory):
    if GCC is None:
        pytest.skip("gcc not found")
    root = tmp_path_factory.mktemp("ingest")
    spec = paper_case("nonfixed_first_40", **{"backend": {"kind": "analytic"}})
    cases = render([spec], root / "cases")
    case_dir = cases / spec.name
    exe = build_harness(case_dir, root / "harness")
    cfg = harness_config(spec, case_dir, root / "harness.cfg", dup_every=0)
    run_serial(exe, cfg, case_dir)
    assert (case_dir / "hinge_history.csv").exists()
    return spec, cases


def _copy(cases, tmp_path):
    """A copy of the rendered (and harness-run) case folders to modify."""
    work = tmp_path / "cases"
    shutil.copytree(cases, work)
    return work


def test_round_trip_equals_the_history(fluent_run, tmp_path):
    spec, cases = fluent_run
    out = tmp_path / "fluent.h5"
    (line,) = ingest(cases, out)
    assert "incomplete" not in line
    names, rows = read_csv(cases / spec.name / "hinge_history.csv")
    assert names == HISTORY_COLUMNS
    with open_results(out) as r:
        (c,) = r.cases(source="fluent")
        assert c.status == "complete" and c.name == spec.name
        cid = f"fluent-{spec.case_id}"
        assert np.array_equal(r.array(cid, "t"), rows[:, 0])          # %.17g round trips
        assert np.array_equal(r.array(cid, "theta"), rows[:, 1:3])
        assert np.array_equal(r.array(cid, "omega"), rows[:, 3:5])
        assert np.array_equal(r.array(cid, "hinge_moment_aero"), rows[:, 5:7])
        assert np.array_equal(r.array(cid, "torque_drive"), rows[:, 7:9])
        assert r.array(cid, "theta").units == "rad"


def test_truncated_history_keeps_good_rows_and_nothing_else_changes(fluent_run, tmp_path):
    spec, cases = fluent_run
    work = _copy(cases, tmp_path)
    out = tmp_path / "mixed.h5"
    with h5py.File(out, "w") as f:  # a file that already holds another result
        f.attrs.update({"schema_name": "foldwing-results", "schema_version": "1.0"})
        g = f.create_group("cases").create_group("other")
        g.attrs["status"] = "complete"
        g.create_dataset("t", data=np.arange(3.0))
    hist = work / spec.name / "hinge_history.csv"
    text = hist.read_text()
    hist.write_text(text[: len(text) // 2].rsplit("\n", 1)[0] + "\n0.5,1.0,2")  # cut mid-row
    good = len(text[: len(text) // 2].rsplit("\n", 1)[0].split("\n")) - 1
    (line,) = ingest(work, out)
    assert "incomplete" in line and "truncated row" in line
    with h5py.File(out, "r") as f:
        g = f["cases"][f"fluent-{spec.case_id}"]
        assert g.attrs["status"] == "incomplete" and "truncated" in g.attrs["reason"]
        assert g["t"].shape == (good,)
        assert np.array_equal(f["cases"]["other"]["t"][()], np.arange(3.0))


def test_wrong_header_is_a_one_line_error(fluent_run, tmp_path, cli):
    spec, cases = fluent_run
    work = _copy(cases, tmp_path)
    hist = work / spec.name / "hinge_history.csv"
    hist.write_text("time,angle\n0,0\n")
    with pytest.raises(SpecError, match=r"hinge_history\.csv:1: wrong header"):
        ingest(work, tmp_path / "x.h5")
    code, _, err = cli("ingest", work, "--out", tmp_path / "y.h5")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "hinge_history.csv:1:" in err
    assert not (tmp_path / "y.h5").exists()


def test_fluent_report_file_columns_are_kept(fluent_run, tmp_path):
    spec, cases = fluent_run
    work = _copy(cases, tmp_path)
    (work / spec.name / "hinge-rfile.out").write_text(
        '"hinge-rfile"\n"Time Step" "hinge-moment-1" "flow-time"\n'
        '("Time Step" "hinge-moment-1" "flow-time")\n1 0.5 0.002\n2 0.75 0.004\n')
    ingest(work, tmp_path / "r.h5")
    with h5py.File(tmp_path / "r.h5", "r") as f:
        rep = f["cases"][f"fluent-{spec.case_id}"]["fluent_reports"]["hinge-rfile"]
        assert list(rep["hinge-moment-1"][()]) == [0.5, 0.75]
        assert list(rep["flow-time"][()]) == [0.002, 0.004]


def test_restart_replay_keeps_the_last_rows(fluent_run, tmp_path):
    """A restarted Fluent run appends the replayed steps again: the last row per time wins."""
    spec, cases = fluent_run
    work = _copy(cases, tmp_path)
    hist = work / spec.name / "hinge_history.csv"
    lines = hist.read_text().splitlines(keepends=True)
    replay = lines[50:60]
    hist.write_text("".join(lines[:70] + replay + lines[60:]))
    ingest(work, tmp_path / "r.h5")
    names, rows = read_csv(cases / spec.name / "hinge_history.csv")
    with open_results(tmp_path / "r.h5") as r:
        cid = f"fluent-{spec.case_id}"
        assert r.case(cid).status == "complete"
        assert np.array_equal(r.array(cid, "t"), rows[:, 0])


@pytest.fixture(scope="module")
def reported_run(tmp_path_factory):
    """The C harness with offset hinges (P1 moves with theta2) writing Fluent's report file."""
    if GCC is None:
        pytest.skip("gcc not found")
    root = tmp_path_factory.mktemp("reported")
    spec = paper_case("synchronous_40", **{"joints.axis1.point": [0.03, 0.0, 0.02],
                                           "joints.axis2.point": [0.0, 0.05, -0.01]})
    cases = render([spec], root / "cases")
    case_dir = cases / spec.name
    exe = build_harness(case_dir, root / "harness")
    cfg = harness_config(spec, case_dir, root / "harness.cfg", dup_every=0, report=1)
    run_serial(exe, cfg, case_dir)
    return spec, cases


def test_fluent_reports_cross_check_the_udf(reported_run, tmp_path):
    spec, cases = reported_run
    _, h = read_csv(cases / spec.name / "hinge_history.csv")
    assert np.ptp(h[:, 2]) > 1.0                      # theta2 sweeps: P1 and a1 move
    (line,) = ingest(cases, tmp_path / "r.h5")
    assert "Fluent reports vs UDF hinge moments: OK" in line and "over 500 steps" in line
    with h5py.File(tmp_path / "r.h5", "r") as f:
        g = f["cases"][f"fluent-{spec.case_id}"]
        assert g.attrs["report_check"] == "ok" and g.attrs["status"] == "complete"
        rep = g["fluent_reports"]["fw-loads"]
        assert len(rep["fw-wing-mx-p1"]) == 500 and list(rep["Time_Step"][:2]) == [1, 2]


def _edit_column(path, name, factor):
    lines = path.read_text().splitlines()
    j = re.findall(r'"([^"]*)"', lines[1]).index(name)
    for k in range(3, len(lines)):
        v = lines[k].split()
        v[j] = repr(float(v[j]) * factor)
        lines[k] = " ".join(v)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("column,factor", [
    ("fw-plate-my-p2", 2.0), ("fw-wing-fy", 0.5), ("fw-wing-mx-p1", 0.5), ("fw-wing-mz-p1", 2.0)])
def test_report_mismatch_is_flagged(reported_run, tmp_path, column, factor):
    """A UDF summing its partitions twice, or a moment about the wrong point, shows (the
    wing force enters Q1 through the moving P1: (P1_0 - P1) x F)."""
    spec, cases = reported_run
    work = _copy(cases, tmp_path)
    _edit_column(work / spec.name / "fw-loads.out", column, factor)
    (line,) = ingest(work, tmp_path / "r.h5")
    assert "Fluent reports vs UDF hinge moments: MISMATCH" in line
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert f["cases"][f"fluent-{spec.case_id}"].attrs["report_check"] == "mismatch"


def test_report_parts_of_a_restarted_run_are_merged(reported_run, tmp_path):
    spec, cases = reported_run
    work = _copy(cases, tmp_path)
    rep = work / spec.name / "fw-loads.out"
    lines = rep.read_text().splitlines(keepends=True)
    head, body = lines[:3], lines[3:]
    (rep.parent / "fw-loads.out.1").write_text("".join(head + body[:120]))
    rep.write_text("".join(head + body[100:]))       # steps 101.. again after a restart
    (line,) = ingest(work, tmp_path / "r.h5")
    assert "OK" in line and "over 500 steps" in line
    with h5py.File(tmp_path / "r.h5", "r") as f:
        ts = f["cases"][f"fluent-{spec.case_id}"]["fluent_reports"]["fw-loads"]["Time_Step"]
        assert list(ts[()]) == list(range(1, 501))


@pytest.mark.parametrize("status", [
    "failed: 812: Update-Dynamic-Mesh failed. Negative cell volume detected. (fluent.log)",
    "interrupted: Fluent killed by signal 9 during a fresh run; run.sh again restarts",
    "running: a fresh run (run.jou) since 2025-01-01 10:00:00"])
def test_run_status_is_reported(fluent_run, tmp_path, status, cli):
    spec, cases = fluent_run
    work = _copy(cases, tmp_path)
    (work / spec.name / "status.txt").write_text(status + "\n")
    code, out, _ = cli("ingest", work, "--out", tmp_path / "r.h5")
    assert code == 1 and f"incomplete (run {status}" in out  # nothing usable: exit 1
    with h5py.File(tmp_path / "r.h5", "r") as f:
        g = f["cases"][f"fluent-{spec.case_id}"]
        assert g.attrs["status"] == "incomplete" and g.attrs["run_status"] == status
    (work / spec.name / "status.txt").write_text("complete: a fresh run (run.jou), 500 steps\n")
    (line,) = ingest(work, tmp_path / "s.h5")
    assert "incomplete" not in line
