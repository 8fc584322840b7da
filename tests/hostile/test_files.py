"""Hostile ingest folders and results files: one-line errors (file and HDF5 path), exit 2,
nothing written; or, for one bad file in a case folder, that case stored incomplete with the
reason while the others go on. Generated Fluent scripts pass ``--``."""

from __future__ import annotations

import os

import h5py
import numpy as np
import pytest

from orchestrator.app.ingest import HISTORY_COLUMNS
from orchestrator.io.spec import validate_case

from ..conftest import paper_data
from .helpers import REPO, assert_refused, run_cli

HEADER = ",".join(HISTORY_COLUMNS) + "\n"
ROWS = "".join(f"{0.002 * i},0,0,0,0,0,0,0,0,1,1\n" for i in range(6))


def _case_yaml(name: str) -> str:
    return validate_case(paper_data(name=name, backend={"kind": "vacuum"},
                                    time={"t_end": 0.01}), "t").to_yaml()


def _fluent(tmp_path, n=2):
    root = tmp_path / "fluent"
    for i in range(n):
        d = root / f"c{i}"
        d.mkdir(parents=True)
        (d / "case.yaml").write_text(_case_yaml(f"c{i}"))
        (d / "hinge_history.csv").write_text(HEADER + ROWS)
    return root


def _fifo(p):
    os.mkfifo(p)


# id -> (change to folder c0, expected reason fragment stored for c0)
INCOMPLETE = {
    "history-dir": (lambda d: _replace_dir(d / "hinge_history.csv"), "not a regular file"),
    "history-fifo": (lambda d: _replace(d / "hinge_history.csv", _fifo), "not a regular file"),
    "history-dev-zero": (lambda d: _replace(d / "hinge_history.csv",
                                            lambda p: p.symlink_to("/dev/zero")),
                         "not a regular file"),
    "history-loop": (lambda d: _replace(d / "hinge_history.csv", lambda p: p.symlink_to(p)),
                     "symlink loop"),
    "history-huge": (lambda d: os.truncate(d / "hinge_history.csv", 300 * 2 ** 20),
                     "larger than the limit"),
    "history-truncated": (lambda d: (d / "hinge_history.csv").write_text(HEADER + ROWS + "0.1,1"),
                          "truncated row"),
    "history-nan": (lambda d: (d / "hinge_history.csv").write_text(
        HEADER + ROWS + "0.1,nan,0,0,0,0,0,0,0,1,1\n"), "non-finite value"),
    "history-fields": (lambda d: (d / "hinge_history.csv").write_text(HEADER + ROWS + "0.1,1\n"),
                       "expected 11 fields"),
    "history-missing": (lambda d: (d / "hinge_history.csv").unlink(), "is missing"),
    "report-dir": (lambda d: (d / "x.out").mkdir(), "not a regular file"),
    "report-fifo": (lambda d: _fifo(d / "x.out"), "not a regular file"),
    "report-no-columns": (lambda d: (d / "x.out").write_text("title only\n"),
                          "not a Fluent report file"),
    "report-1000-columns": (lambda d: (d / "x.out").write_text(
        '"t"\n' + " ".join(f'"c{i}"' for i in range(1000)) + "\n"), "more than 256"),
    "report-bad-row": (lambda d: (d / "x.out").write_text('"t"\n"a" "b"\n1 2\n3 x\n'),
                       "not a number"),
}


def _replace(p, make):
    p.unlink()
    make(p)


def _replace_dir(p):
    p.unlink()
    p.mkdir()


@pytest.mark.parametrize("key", list(INCOMPLETE))
def test_bad_file_marks_the_case_incomplete_and_goes_on(key, tmp_path, capsys):
    root = _fluent(tmp_path)
    change, reason = INCOMPLETE[key]
    change(root / "c0")
    out = tmp_path / "f.h5"
    code, stdout, err, took = run_cli(capsys, "ingest", root, "--out", out)
    assert code == 0 and "Traceback" not in err and took < 5, err
    with h5py.File(out, "r") as f:
        by_name = {g.attrs["name"]: g for g in f["cases"].values()}
        assert by_name["c0"].attrs["status"] == "incomplete"
        assert reason in by_name["c0"].attrs["reason"]
        assert by_name["c1"].attrs["status"] == "complete"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.h5", "fluent"]


def test_odd_report_column_names_are_made_safe_and_distinct(tmp_path, capsys):
    root = _fluent(tmp_path, 1)
    (root / "c0" / "..out").write_text('"t"\n"a" "a" "" "/" ".." "-rf" "' + "x" * 300
                                       + '"\n1 2 3 4 5 6 7\n')
    assert run_cli(capsys, "ingest", root, "--out", tmp_path / "f.h5")[0] == 0
    with h5py.File(tmp_path / "f.h5", "r") as f:
        (g,) = f["cases"].values()
        (rep,) = g["fluent_reports"].values()
        names = sorted(rep)
        assert len(names) == 7 and all(n.replace("_", "a").isalnum() or "-" in n
                                       for n in names)
        assert "a" in names and "a_2" in names and not any(n.startswith("-") for n in names)


REFUSED = {
    "no-folders": (lambda root: [os.remove(p) for p in root.glob("*/case.yaml")],
                   "no case folders"),
    "case-yaml-bad": (lambda root: (root / "c0" / "case.yaml").write_text("airspeed: yes\n"),
                      "must be a number, got 'yes'"),
    "case-yaml-dup": (lambda root: (root / "c0" / "case.yaml").write_text(
        "name: a\nname: b\n"), "duplicate key 'name'"),
    "wrong-header": (lambda root: (root / "c0" / "hinge_history.csv").write_text("a,b\n1,2\n"),
                     "hinge_history.csv:1: wrong header"),
}


@pytest.mark.parametrize("key", list(REFUSED))
def test_ingest_refused(key, tmp_path, capsys):
    root = _fluent(tmp_path)
    REFUSED[key][0](root)
    assert_refused(capsys, tmp_path, ["ingest", root, "--out", tmp_path / "f.h5"],
                   REFUSED[key][1])


@pytest.fixture(scope="module")
def good_results(tmp_path_factory):
    d = tmp_path_factory.mktemp("res")
    (d / "paper_wing.yaml").write_text((REPO / "cases/paper/paper_wing.yaml").read_text())
    (d / "c.yaml").write_text("base: paper_wing.yaml\nname: good\nbackend: {kind: vacuum}\n"
                              "time: {t_end: 0.02}\n")
    from orchestrator.cli import main

    assert main(["run", str(d / "c.yaml"), "--out", str(d / "r.h5")]) == 0
    return d / "r.h5"


def _case(f):
    return next(iter(f["cases"].values()))


def _set(key, value):
    return lambda f: _case(f).attrs.__setitem__(key, value)


def _dataset(name, data):
    def change(f):
        g = _case(f)
        del g[name]
        g[name] = data
    return change


H5 = {
    "schema-missing": (lambda f: f.attrs.__delitem__("schema_name"),
                       "not a foldwing results file"),
    "schema-int": (lambda f: f.attrs.__setitem__("schema_name", np.arange(3)),
                   "attribute 'schema_name': must be a text"),
    "schema-3": (lambda f: f.attrs.__setitem__("schema_version", "3.0"), "schema version 3.0"),
    "schema-no-version": (lambda f: f.attrs.__delitem__("schema_version"),
                          "no schema_version attribute is not readable"),
    "cases-dataset": (lambda f: (f.__delitem__("cases"), f.create_dataset("cases", data=[1])),
                      "/cases: must be a group"),
    "cases-softlink": (lambda f: (f.move("cases", "c2"), f.__setitem__(
        "cases", h5py.SoftLink("/c2"))), "/cases: is a SoftLink"),
    "case-external": (lambda f: f["cases"].__setitem__("ext", h5py.ExternalLink(
        "/etc/passwd", "/")), "/cases/ext: is a ExternalLink"),
    "name-array": (_set("name", np.arange(4)), "attribute 'name': must be a text"),
    "airspeed-text": (_set("airspeed", "fast"), "attribute 'airspeed': must be a number"),
    "arrival-3": (_set("arrival", np.zeros(3)), "attribute 'arrival': must be 2 numbers"),
    "spec-python-tag": (_set("spec_yaml", "a: !!python/object/apply:os.system [id]\n"),
                        "attribute 'spec_yaml': line 1: tag"),
    "spec-deep": (_set("spec_yaml", "a: " + "[" * 100 + "]" * 100), "nested deeper"),
    "spec-huge": (_set("spec_yaml", "#" * 300_000), "more than 256000"),
    "outcome-long": (_set("outcome", "x" * 10_000), "attribute 'outcome': 10000 characters"),
    "theta-3-cols": (_dataset("theta", np.zeros((11, 3))), "theta: must have 2 columns"),
    "theta-text": (_dataset("theta", np.array([b"a", b"b"])), "theta: must be numeric"),
    "t-2d": (_dataset("t", np.zeros((11, 2))), "/t: must have 1 dimension"),
    "theta-rows": (_dataset("theta", np.zeros((3, 2))), "has 3 rows, t has 11"),
    "theta-group": (lambda f: (_case(f).__delitem__("theta"), _case(f).create_group("theta")),
                    "theta: must be a dataset"),
    "units-int": (lambda f: _case(f)["t"].attrs.__setitem__("units", 5),
                  "attribute 'units': must be a text"),
    "reference-tag": (lambda f: f.attrs.__setitem__("reference_yaml", "a: !!binary aGk=\n"),
                      "attribute 'reference_yaml'"),
    "reference-rows": (lambda f: f.attrs.__setitem__(
        "reference_yaml", "table3: [{mode: s, airspeed: fast}]\n"), "table3[0]"),
    "mintorque-pair": (lambda f: f.create_group("mintorque/x").attrs.update(
        {"mode": "s", "status": "ok", "pair": np.zeros(3)}), "/mintorque/x attribute"),
    "surface-shape": (lambda f: _surface(f), "deploy_time: must have shape (2, 3)"),
    "not-hdf5": (None, "not a readable HDF5 file"),
    "fifo": ("fifo", "not a regular file"),
}


def _surface(f):
    s = f.create_group("surfaces/x")
    s.attrs.update({"mode": "s", "airspeed": 1.0})
    s["T1"], s["T2"], s["deploy_time"] = np.zeros(2), np.zeros(3), np.zeros((3, 2))


@pytest.mark.parametrize("key", list(H5))
def test_hostile_results_file(key, good_results, tmp_path, capsys):
    change, fragment = H5[key]
    f = tmp_path / "in.h5"
    if change is None:
        f.write_text("not hdf5")
    elif change == "fifo":
        os.mkfifo(f)
    else:
        f.write_bytes(good_results.read_bytes())
        with h5py.File(f, "a") as h:
            change(h)
    err = assert_refused(capsys, tmp_path, ["report", f, "--out", tmp_path / "rep"], fragment)
    assert str(f) in err


@pytest.mark.slow
def test_stored_names_cannot_leave_the_report_folder(good_results, tmp_path, capsys):
    f = tmp_path / "in.h5"
    f.write_bytes(good_results.read_bytes())
    with h5py.File(f, "a") as h:
        _case(h).attrs["name"] = "../../evil"
    assert run_cli(capsys, "report", f, "--out", tmp_path / "rep")[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.h5", "rep"]
    assert any(p.name.startswith("case_") and "evil" in p.name
               for p in (tmp_path / "rep").iterdir())


def test_generated_scripts_pass_double_dash(tmp_path, capsys):
    (tmp_path / "c.yaml").write_text(_case_yaml("g"))
    assert run_cli(capsys, "generate", tmp_path / "c.yaml", "--out", tmp_path / "out")[0] == 0
    assert 'ln -s -- "../$case_file" "$case_file"' in (tmp_path / "out/g/run.sh").read_text()


@pytest.mark.parametrize("text,fragment", [
    ("name: g\nfluent: {wing_zone: quit}\n", "TUI command word"),
    ("name: g\nfluent: {case_file: --help.msh}\n", "fluent.case_file: must match"),
    ("name: --version\n", "name: must match"),
    ("name: g\nfluent: {wall_zones: [w1, -w2]}\n", "fluent.wall_zones[1]: must match"),
])
def test_generate_refuses(text, fragment, tmp_path, capsys):
    (tmp_path / "paper_wing.yaml").write_text((REPO / "cases/paper/paper_wing.yaml").read_text())
    (tmp_path / "c.yaml").write_text("base: paper_wing.yaml\n" + text)
    assert_refused(capsys, tmp_path, ["generate", tmp_path / "c.yaml", "--out",
                                      tmp_path / "out"], fragment)
