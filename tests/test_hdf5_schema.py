"""Schema 2.0 of results files: texts as UTF-8 str, events.axis 1 or 2, schema 1.x still read."""

from __future__ import annotations

import math
import shutil

import h5py
import numpy as np
import pytest

from orchestrator.app.runner import run_case
from orchestrator.cosim.outcome import Outcome, Verdict
from orchestrator.io.hdf5 import write_run
from orchestrator.results import open_results

from .conftest import PAPER_DIR, vacuum_case

# The layout of schema 1.0, spelled out (not imported): fixed-length bytes, axis 0 or 1.
OLD_EVENT_DTYPE = np.dtype([("time", "f8"), ("axis", "i1"), ("kind", "S16"), ("omega", "f8"),
                            ("energy", "f8")])
OLD_TEXT_LENGTHS = {"case_id": 16, "name": 64, "mode": 16, "outcome": 160}


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    spec = vacuum_case("fixed-first", 20.0, 5.0)
    result = run_case(spec)
    assert result.outcome == "deployed"
    path = tmp_path_factory.mktemp("schema") / "run.h5"
    write_run(path, spec, result)
    return path, spec, result


def test_texts_are_variable_length_utf8_and_read_as_str(run_file):
    path, spec, _ = run_file
    with h5py.File(path, "r") as f:
        assert f.attrs["schema_version"] == "2.0"
        g = f["cases"][spec.case_id]
        info = h5py.check_string_dtype(g["events"].dtype["kind"])
        assert info.encoding == "utf-8" and info.length is None
        for name in OLD_TEXT_LENGTHS:
            info = h5py.check_string_dtype(f["summary"].dtype[name])
            assert info.encoding == "utf-8" and info.length is None, name
    with open_results(path) as r:
        ev = r.array(spec.case_id, "events")
        assert ev["kind"].tolist() and all(type(k) is str for k in ev["kind"])
        s = r.summary()
        assert [type(s[0][k]) for k in OLD_TEXT_LENGTHS] == [str] * 4
        assert (s[0]["case_id"], s[0]["name"], s[0]["outcome"]) == (spec.case_id, spec.name,
                                                                  "deployed")
        (case,) = r.cases()
        assert type(case.name) is str and type(case.outcome) is Outcome
        assert case.outcome.verdict is Verdict.DEPLOYED and case.outcome == "deployed"


def test_events_axis_is_1_or_2_and_matches_the_arrival_of_that_axis(run_file):
    path, spec, result = run_file
    with open_results(path) as r:
        ev = r.array(spec.case_id, "events")
        arrival = r.case(spec.case_id).arrival
    assert set(ev["axis"].tolist()) == {1, 2}
    for axis in (1, 2):   # the stop of axis a at its arrival time (a separate attribute)
        hits = ev[(ev["axis"] == axis) & np.isin(ev["kind"], ["latch", "stop_high"])]
        assert math.isclose(hits["time"][0], arrival[axis - 1], rel_tol=0, abs_tol=1e-12)
    # the same events as the run returned them, whose axis is an index 0/1
    assert [(e.axis + 1, e.kind) for e in result.events] == list(zip(ev["axis"].tolist(),
                                                                     ev["kind"].tolist()))


def _make_schema_1(path):
    """Rewrite a 2.0 file in the 1.0 layout, as foldwing wrote it before."""
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = "1.0"
        for g in f["cases"].values():
            new = g["events"][()]
            old = np.array([(t, a - 1, k, w, e) for t, a, k, w, e in new.tolist()],
                           dtype=OLD_EVENT_DTYPE)
            units = g["events"].attrs["units"]
            del g["events"]
            g.create_dataset("events", data=old).attrs["units"] = units
        s = f["summary"][()]
        fields = [(n, f"S{OLD_TEXT_LENGTHS[n]}" if n in OLD_TEXT_LENGTHS else s.dtype[n])
                  for n in s.dtype.names]
        del f["summary"]
        f.create_dataset("summary", data=s.astype(np.dtype(fields)))


def test_a_schema_1_file_is_read_as_schema_2(run_file, tmp_path):
    path, spec, _ = run_file
    with open_results(path) as r:
        want = r.array(spec.case_id, "events")
    old = tmp_path / "old.h5"
    shutil.copy(path, old)
    _make_schema_1(old)
    with h5py.File(old, "r") as f:   # really the old layout
        raw = f["cases"][spec.case_id]["events"][()]
        assert raw.dtype["kind"].kind == "S" and set(raw["axis"].tolist()) == {0, 1}
    with open_results(old) as r:
        got = r.array(spec.case_id, "events")
        assert got["axis"].tolist() == want["axis"].tolist()
        assert got["kind"].tolist() == want["kind"].tolist()
        assert all(type(k) is str for k in got["kind"])
        assert r.summary()[0]["name"] == spec.name


def test_adding_to_a_schema_1_file_upgrades_it_whole(run_file, tmp_path, cli):
    path, spec, _ = run_file
    old = tmp_path / "old.h5"
    shutil.copy(path, old)
    _make_schema_1(old)
    code, _, err = cli("run", PAPER_DIR / "synchronous_40.yaml", "--out", old, "--backend",
                       "vacuum")
    assert code == 0, err
    with h5py.File(old, "r") as f:
        assert f.attrs["schema_version"] == "2.0" and f.attrs["upgraded_from"] == "schema 1.x"
        assert len(f["summary"]) == 2
        for g in f["cases"].values():
            assert set(g["events"][()]["axis"].tolist()) == {1, 2}, g.name
            assert h5py.check_string_dtype(g["events"].dtype["kind"]).length is None


def test_a_sweep_resumed_on_a_schema_1_file_upgrades_the_cases_it_keeps(tmp_path, cli):
    shutil.copy(PAPER_DIR / "paper_wing.yaml", tmp_path / "paper_wing.yaml")
    spec = tmp_path / "s.yaml"
    spec.write_text("base: paper_wing.yaml\nname: s\nbackend: {kind: vacuum}\nmode: fixed-first\n"
                    "drive: {axis1: {torque: 20.0}, axis2: {torque: 5.0}}\n"
                    "sweep:\n  airspeed: [10.0, 20.0]\n")
    out = tmp_path / "o.h5"
    assert cli("sweep", spec, "--out", out, "--max-cases", "1")[0] == 2  # nothing written
    one = tmp_path / "one.yaml"
    one.write_text(spec.read_text().replace("[10.0, 20.0]", "[10.0]"))
    assert cli("sweep", one, "--out", out)[0] == 0
    _make_schema_1(out)
    code, stdout, err = cli("sweep", spec, "--out", out)
    assert code == 0 and "1 computed, 1 already complete" in stdout, (stdout, err)
    with h5py.File(out, "r") as f:
        assert f.attrs["schema_version"] == "2.0" and len(f["cases"]) == 2
        for g in f["cases"].values():
            assert set(g["events"][()]["axis"].tolist()) == {1, 2}, g.name


def test_a_schema_1_file_that_cannot_be_upgraded_is_refused_and_kept(run_file, tmp_path, cli):
    path, spec, _ = run_file
    old = tmp_path / "old.h5"
    shutil.copy(path, old)
    _make_schema_1(old)
    with h5py.File(old, "a") as f:   # an events table of another layout
        g = f["cases"][spec.case_id]
        del g["events"]
        g.create_dataset("events", data=np.array([[1.0, 2.0]]))
    before = old.read_bytes()
    code, out, err = cli("run", PAPER_DIR / "synchronous_40.yaml", "--out", old, "--backend",
                         "vacuum")
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert err.startswith(f"error: {old}: /cases/{spec.case_id}/events: cannot be upgraded "
                          "from schema 1.x")
    assert old.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["old.h5"]
