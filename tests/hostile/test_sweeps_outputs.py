"""Hostile sweeps (up to 100,000 cases, refused in under a second) and hostile --out targets
(a spec, a foreign or corrupt file, a folder, a FIFO: never overwritten)."""

from __future__ import annotations

import os

import h5py
import pytest
import yaml

from orchestrator.io.spec import load_cases

from .helpers import PAPER_WING, assert_refused, run_cli

VACUUM = "base: paper_wing.yaml\nname: sw\nbackend: {kind: vacuum}\ntime: {t_end: 0.02}\n"
BIG = {"airspeed": list(range(1, 101)), "drive.axis1.torque": [i / 10 for i in range(1000)]}


def _sweep(sweep: dict) -> str:
    return VACUUM + "sweep: " + yaml.safe_dump(sweep, default_flow_style=True, width=10 ** 9)


# id -> (spec text, extra CLI arguments, fragment)
SWEEPS = {
    "100k-default-cap": (_sweep(BIG), [], "must expand to <= 10000 cases (--max-cases), got "
                         "100000"),
    "1e6-cases": (_sweep({"airspeed": list(range(1, 101)), "gravity": list(range(100)),
                          "drive.axis1.torque": list(range(100))}), ["--max-cases", "100000"],
                  "got 1000000"),
    "100k-bad-last-value": (_sweep({**BIG, "airspeed": list(range(1, 100)) + [-1]}),
                            ["--max-cases", "100000"], "[sweep.airspeed = -1]: airspeed: must "
                            "be > 0, got -1"),
    "100k-bool-value": (_sweep({**BIG, "drive.axis1.torque": [True] + BIG["drive.axis1.torque"]
                                [1:]}), ["--max-cases", "100000"], "must be a number, got true"),
    "100k-duplicate-value": (_sweep({**BIG, "airspeed": [1] + list(range(1, 100))}),
                             ["--max-cases", "100000"], "sweep.airspeed: lists 1 twice"),
    "100k-name-collision": (_sweep({**BIG, "drive.axis1.torque": [1, 1.0] + list(range(2, 1000))}),
                            ["--max-cases", "100000"], "case names are not unique"),
    "max-cases-zero": (_sweep({"airspeed": [10, 20]}), ["--max-cases", "0"],
                       "--max-cases: must be in [1, 100000]"),
    "max-cases-small": (_sweep({"airspeed": [10, 20, 30]}), ["--max-cases", "2"],
                        "must expand to <= 2 cases"),
    "key-name": (_sweep({"name": ["a", "b"]}), [], "sweep.name: not a sweepable field path"),
    "key-dotdot": (_sweep({"../x": [1]}), [], "not a sweepable field path"),
    "key-deep": (_sweep({".".join(["a"] * 9): [1]}), [], "not a sweepable field path"),
    "values-scalar": (VACUUM + "sweep: {airspeed: 10}\n", [], "must be a non-empty list"),
    "values-empty": (VACUUM + "sweep: {airspeed: []}\n", [], "must be a non-empty list"),
    "values-10001": (_sweep({"drive.axis1.torque": [i / 1000 for i in range(10001)]}), [],
                     "(at most 10000)"),
    "sweep-not-map": (VACUUM + "sweep: [airspeed]\n", [], "sweep: must be a mapping"),
    "sweep-bad-mode": (_sweep({"mode": ["synchronous", "sideways"]}), [],
                       "[sweep.mode = 'sideways']: mode: must be one of"),
    "sweep-yes": (VACUUM + "sweep: {airspeed: [10, yes]}\n", [], "must be a number, got 'yes'"),
    "sweep-interaction": (_sweep({"time.dt": [0.001, 0.5]}), [], "t_end must be >= dt"),
    "linked-not-list": (_sweep({"airspeed": {"values": [10], "also": "gravity"}}), [],
                        "sweep.airspeed.also: must be a list of 1-8 field paths"),
    "linked-bad-path": (_sweep({"airspeed": {"values": [10], "also": ["../x"]}}), [],
                        "sweep.airspeed.also: not a sweepable field path (../x)"),
    "linked-unknown-key": (_sweep({"airspeed": {"values": [10], "alsoo": ["gravity"]}}), [],
                           "sweep.airspeed.alsoo: unknown key"),
    "linked-twice": (_sweep({"airspeed": [10, 20], "gravity": {"values": [9.8],
                                                               "also": ["airspeed"]}}), [],
                     "sweep.gravity: airspeed is swept twice"),
    "linked-inside": (_sweep({"wing.planform": [{"span": 1.0}], "airspeed": {
        "values": [9.8], "also": ["wing.planform.span"]}}), [], "swept twice (or inside"),
    "linked-bad-value": (_sweep({"wing.planform.root_chord": {
        "values": [0.2, -0.1], "also": ["wing.planform.tip_chord"]}}), [],
        "[sweep.wing.planform.root_chord = -0.1]: wing.planform"),
}


@pytest.mark.slow
@pytest.mark.parametrize("key", list(SWEEPS))
def test_hostile_sweep_is_refused_fast(key, tmp_path, capsys):
    text, extra, fragment = SWEEPS[key]
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    (tmp_path / "sweep.yaml").write_text(text)
    assert_refused(capsys, tmp_path, ["sweep", tmp_path / "sweep.yaml", "--out",
                                      tmp_path / "out.h5", "--quiet", *extra], fragment)


def test_sweep_names_are_valid_for_any_value(tmp_path):
    """Values that do not spell a name (1e+06, lists, odd strings) give valid, distinct names."""
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    (tmp_path / "s.yaml").write_text(_sweep({
        "joints.axis1.friction_speed": [1e-07, 1e2], "wing.cg": [[0, 0, 0.1], [0, 0, 0.2]],
        "assumptions.note": ["a b", "a/b", "a_b"]}))
    names = [c.name for c in load_cases(tmp_path / "s.yaml")]
    assert len(set(names)) == len(names) == 12
    assert all(n.replace("_", "").replace("-", "").isalnum() and not n.startswith("-")
               for n in names)


def _results_file(path):
    with h5py.File(path, "w") as f:
        f.attrs.update({"schema_name": "foldwing-results", "schema_version": "3.0"})


# id -> (how to make --out, fragment)
OUTS = {
    "the-spec-itself": (None, "is a file of another kind"),
    "yaml-notes": (lambda p: p.write_text("name: x\n"), "never overwritten"),
    "foreign-hdf5": (lambda p: h5py.File(p, "w").close(), "an HDF5 file of another tool"),
    "surrogate-file": (lambda p: _schema(p, "foldwing-surrogate"), "a foldwing surrogate file"),
    "empty-file": (lambda p: p.write_bytes(b""), "is empty; pass --force"),
    "corrupt-hdf5": (lambda p: p.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100),
                     "cannot be read; pass --force"),
    "directory": (lambda p: p.mkdir(), "is a directory"),
    "fifo": (lambda p: os.mkfifo(p), "not a regular file"),
    "dev-null-link": (lambda p: p.symlink_to("/dev/null"), "not a regular file"),
    "other-version": (_results_file, "schema version 3.0 is not readable"),
}


def _schema(p, name):
    with h5py.File(p, "w") as f:
        f.attrs["schema_name"] = name


@pytest.mark.parametrize("command", ["run", "ingest", "mintorque"])
@pytest.mark.parametrize("key", list(OUTS))
def test_hostile_out_is_never_overwritten(key, command, tmp_path, capsys):
    make, fragment = OUTS[key]
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    spec = tmp_path / "case.yaml"
    spec.write_text(VACUUM)
    out = spec if make is None else tmp_path / "out.h5"
    if make is not None:
        make(out)
    src = {"run": [spec], "mintorque": [spec], "ingest": [tmp_path]}[command]
    if command == "ingest":
        (tmp_path / "c1").mkdir()
        (tmp_path / "c1" / "case.yaml").write_text(load_cases(spec)[0].to_yaml())
    assert_refused(capsys, tmp_path, [command, *src, "--out", out], fragment)


def test_missing_folder(tmp_path, capsys):
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    (tmp_path / "case.yaml").write_text(VACUUM)
    assert_refused(capsys, tmp_path, ["run", tmp_path / "case.yaml", "--out",
                                      tmp_path / "no" / "x.h5"], "folder")


def test_polar_csv_needs_force_and_never_replaces_another_file(tmp_path, capsys):
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    spec = tmp_path / "case.yaml"
    spec.write_text("base: paper_wing.yaml\nname: p\n")
    out = tmp_path / "p.csv"
    out.write_text("my,data\n")
    assert_refused(capsys, tmp_path, ["polar", spec, "--alpha", "0:10:5", "--out", out,
                                      "--force"], "never overwritten")
    out.unlink()
    assert run_cli(capsys, "polar", spec, "--alpha", "0:10:5", "--out", out)[0] == 0
    assert_refused(capsys, tmp_path, ["polar", spec, "--alpha", "0:10:5", "--out", out],
                   "a foldwing polar CSV); pass --force")
    assert run_cli(capsys, "polar", spec, "--alpha", "0:20:5", "--out", out, "--force")[0] == 0
    assert len(out.read_text().splitlines()) == 6


def test_run_adds_its_case_and_force_replaces(tmp_path, capsys):
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text(VACUUM)
    b.write_text(VACUUM.replace("name: sw", "name: other") + "airspeed: 30\n")
    out = tmp_path / "r.h5"
    for spec in (a, b, a):
        assert run_cli(capsys, "run", spec, "--out", out)[0] == 0
    with h5py.File(out, "r") as f:
        assert sorted(f["cases"][c].attrs["name"] for c in f["cases"]) == ["other", "sw"]
        assert len(f["summary"]) == 2
    assert run_cli(capsys, "run", b, "--out", out, "--force")[0] == 0
    with h5py.File(out, "r") as f:
        assert [f["cases"][c].attrs["name"] for c in f["cases"]] == ["other"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.yaml", "b.yaml",
                                                          "paper_wing.yaml", "r.h5"]


def test_a_linked_axis_sets_its_fields_together_and_is_named_by_its_own(tmp_path):
    """``{values: [...], also: [...]}``: every linked field takes the axis's value in each
    case (a chord sweep that keeps the wing rectangular), the product runs over the axes,
    not the fields, and names come from the axis's own field."""
    (tmp_path / "paper_wing.yaml").write_text(PAPER_WING)
    (tmp_path / "s.yaml").write_text(_sweep({
        "wing.planform.root_chord": {"values": [0.2, 0.25],
                                     "also": ["wing.planform.tip_chord"]},
        "airspeed": [20, 40]}))
    cases = load_cases(tmp_path / "s.yaml")
    got = {c.name: (c.wing.planform.root_chord, c.wing.planform.tip_chord, c.airspeed)
           for c in cases}
    assert got == {"sw-v20-root_chord-0p2": (0.2, 0.2, 20), "sw-v40-root_chord-0p2": (0.2, 0.2, 40),
                   "sw-v20-root_chord-0p25": (0.25, 0.25, 20),
                   "sw-v40-root_chord-0p25": (0.25, 0.25, 40)}

