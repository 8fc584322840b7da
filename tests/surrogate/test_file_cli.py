"""The surrogate file, `backend: surrogate`, range handling and the CLI: what is stored, what is
refused (exit 2, one line), what happens outside the sampled range. Small grid (mechanics)."""

from __future__ import annotations

import json
import math
import shutil
import warnings

import h5py
import numpy as np
import pytest

from orchestrator.cosim.loop import run
from orchestrator.errors import SpecError
from orchestrator.io.build import setup_of
from surrogate.backend import SurrogateBackend
from surrogate.model import SCHEMA_NAME, load, wing_hash

from .conftest import PAPER, SMALL_GRID, paper, with_backend


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_file_round_trip_keeps_tables_plan_settings_and_validation(small_surrogate):
    s, path = small_surrogate
    r = load(path)
    assert r.grid == s.grid
    assert np.array_equal(r.table, s.table)  # the build rounds to float32, the file stores it
    assert r.wing_hash == s.wing_hash == wing_hash(paper("synchronous_10"))
    assert r.sampling["counts"] == list(SMALL_GRID)
    assert r.sampling["airspeeds"] == [10.0, 20.0, 30.0, 40.0, 50.0]
    assert "multilinear" in r.fit["method"] and "refused" in r.fit["range_handling"]
    for name in ("window", "envelope"):
        v = r.validation[name]
        assert v["states"].shape[1] == 5 and v["panel"].shape == v["surrogate"].shape
        assert np.all(np.isfinite(v["rms_pct_of_range"]))
    with h5py.File(path) as f:
        assert f.attrs["schema_name"] == SCHEMA_NAME
        assert json.loads(f.attrs["panel_options"])["n_span"] == 40
        assert f["table"].dtype == np.float32


def test_surrogate_coupled_run_from_a_spec_in_another_folder(small_surrogate, tmp_path,
                                                             monkeypatch, cli):
    """`file:` relative to the spec's folder, run from elsewhere; the case deploys."""
    _, path = small_surrogate
    d = tmp_path / "specs"
    d.mkdir()
    shutil.copy(PAPER / "paper_wing.yaml", d)
    shutil.copy(path, d / "s.h5")
    (d / "case.yaml").write_text(
        "base: paper_wing.yaml\nname: sur40\nmode: nonfixed-first\nairspeed: 40.0\n"
        "drive: {axis1: {law: constant, torque: 15.0}, axis2: {law: constant, torque: 8.0}}\n"
        "backend: {kind: surrogate, file: s.h5}\n")
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("run", d / "case.yaml", "--out", tmp_path / "r.h5")
    assert code == 0, err
    assert "surrogate backend" in out and "deployed in" in out


@pytest.mark.parametrize("problem", ["missing", "garbage", "truncated", "no-table",
                                     "results-file", "major-version", "other-wing",
                                     "other-axis", "joint-range"])
def test_bad_surrogate_input_exits_2_with_one_line(problem, small_surrogate, tmp_path, cli):
    _, good = small_surrogate
    f = tmp_path / "s.h5"
    spec = paper("nonfixed_first_40")
    backend = {"kind": "surrogate", "file": str(f)}
    expect = {"missing": "no such surrogate file", "garbage": "not a readable HDF5 file",
              "truncated": "not a readable HDF5 file", "no-table": "corrupt surrogate file",
              "results-file": "not a foldwing surrogate file",
              "major-version": "schema version 2.0 is not readable",
              "other-wing": "built for another wing", "other-axis": "built for another wing",
              "joint-range": "joint axis2 range"}[problem]
    over = {}
    if problem == "garbage":
        f.write_text("not hdf5\n")
    elif problem == "truncated":
        f.write_bytes(good.read_bytes()[:50000])
    elif problem != "missing":
        shutil.copy(good, f)
    if problem == "no-table":
        with h5py.File(f, "a") as h:
            del h["table"]
    elif problem == "results-file":
        f.unlink()  # a surrogate file is never overwritten by a results file
        code, _, err = cli("run", PAPER / "fixed_first_10.yaml", "--out", f)
        assert code == 0, err
    elif problem == "major-version":
        with h5py.File(f, "a") as h:
            h.attrs["schema_version"] = "2.0"
    elif problem == "other-wing":
        over = {"wing": {**spec.wing.model_dump(mode="json"),
                         "planform": {**spec.wing.planform.model_dump(mode="json"),
                                      "root_chord": 0.3, "tip_chord": 0.3}}}
    elif problem == "other-axis":
        j = spec.joints.model_dump(mode="json")
        j["axis1"]["point"] = [0.0, 0.0, 0.05]
        over = {"joints": j}
    elif problem == "joint-range":
        j = spec.joints.model_dump(mode="json")
        j["axis2"]["deployed_deg"] = 100.0
        over = {"joints": j}
    case = with_backend(spec, backend, **over)
    spec_file = tmp_path / "case.yaml"
    spec_file.write_text(case.to_yaml())
    code, out, err = cli("run", spec_file, "--out", tmp_path / "out.h5")
    assert code == 2
    line = one_error_line(err)
    assert line.startswith("error: backend.file: ") and expect in line, line
    if problem in ("other-wing",):
        assert "planform.root_chord" in line and "planform.tip_chord" in line
    assert not (tmp_path / "out.h5").exists()
    if problem not in ("other-wing", "other-axis", "joint-range"):  # the file itself is bad
        code, _, err = cli("surrogate", "check", f)
        assert code == 2 and expect in one_error_line(err)


def test_build_and_check_cli(tmp_path, cli):
    out = tmp_path / "s.h5"
    code, text, err = cli("surrogate", "build", PAPER / "synchronous_30.yaml", "--out", out,
                          "--grid", "5,5,7,7", "--validation", "200", "--quiet")
    assert code == 0, err
    assert "validation envelope" in text and out.exists()
    code, text, err = cli("surrogate", "check", out)
    assert code == 0 and "check: ok" in text, text + err
    with h5py.File(out, "a") as h:  # damage the tables: check must notice (exit 1)
        h["table"][2, 2, 3, 3, 0] += 1.0
    code, text, _ = cli("surrogate", "check", out)
    assert code == 1 and "damaged" in text
    for args, msg in ((("--grid", "4,5,7,7"), "must be odd"), (("--grid", "5,5"), "four point"),
                      (("--workers", "0"), "--workers")):
        code, _, err = cli("surrogate", "build", PAPER / "synchronous_30.yaml", "--out",
                           tmp_path / "t.h5", *args)
        assert code == 2 and msg in one_error_line(err)
    code, _, err = cli("surrogate", "build", PAPER / "synchronous_30.yaml", "--out", tmp_path)
    assert code == 2 and "is a directory" in one_error_line(err)
    vac = tmp_path / "vac.yaml"
    vac.write_text(with_backend(paper("synchronous_30"), {"kind": "vacuum"}).to_yaml())
    code, _, err = cli("surrogate", "build", vac, "--out", tmp_path / "t.h5")
    assert code == 2 and "sampled from the panel model" in one_error_line(err)


def test_outside_the_range_refuse_raises_and_clamp_counts(small_surrogate):
    """Axis 2 turning backwards fast at 10 m/s (chi = atan2(L omega2, V) = -1.31 rad, below
    the sampled range): refuse -> an error naming the coordinate; clamp -> evaluated at the
    range's edge, counted, flagged in details, one warning. Never a silent extrapolation."""
    _, path = small_surrogate
    s = load(path)
    lo = s.grid.axes[3].lo
    assert -0.45 < lo < -0.3
    b = SurrogateBackend(s, 10.0, 1.2, 2e-5)
    with pytest.raises(ValueError, match=rf"chi = -1.308\d* rad not in \[{lo:.6g}, 1.5708\]"):
        b.hinge_moments(0.0, (0.2, 0.3), (0.0, -50.0), (0, 0))
    with pytest.raises(ValueError, match=r"theta2 = 1.7 rad not in \[0, 1.5708\]"):
        b.hinge_moments(0.0, (0.2, 1.7), (0.0, 1.0), (0, 0))
    c = SurrogateBackend(s, 10.0, 1.2, 2e-5, out_of_range="clamp")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        Q1 = c.hinge_moments(0.0, (0.2, 0.3), (0.0, -50.0), (0, 0))
        Q2 = c.hinge_moments(0.0, (0.2, 0.3), (0.0, -60.0), (0, 0))
        Q3 = c.hinge_moments(0.0, (0.2, 0.3), (0.0, 1.0), (0, 0))  # inside: not flagged
    assert len(w) == 1 and "clamped" in str(w[0].message)
    assert c.clamped_calls == 2 and Q1.details == {"clamped": True} and Q3.details is None
    chi = math.atan2(-60 * s.reference_length, 10.0)
    assert c.worst_excursion[3] == pytest.approx(lo - chi, rel=1e-12)
    # at the edge: the tables' answer at chi = lo for that speed
    U = math.hypot(10.0, 60 * s.reference_length)
    edge = s.moments([(0.2, 0.3)], [(0.0, U * math.sin(lo) / s.reference_length)],
                     U * math.cos(lo), 1.2, 2e-5)
    assert Q2[:2] == pytest.approx(tuple(edge[0]), rel=1e-9)


def test_refused_state_ends_the_run_as_failed_with_the_reason(small_surrogate):
    """Through the coupling loop: a backend error is a failed run with the message."""
    s_, path = small_surrogate
    spec = with_backend(paper("nonfixed_first_40"), {"kind": "surrogate", "file": str(path)})
    setup = setup_of(spec)
    b = setup.backend
    original = b.hinge_moments

    def reverse_axis2(t, q, qd, qdd):  # a backend driven into a state it never sampled
        return original(t, q, (qd[0], -abs(qd[1]) - 200.0), qdd)

    b.hinge_moments = reverse_axis2
    r = run(setup.integrator(), b, setup.time, setup.coupling)
    assert r.outcome.startswith("failed: backend 'surrogate' raised at step 0")
    assert "outside the surrogate's sampled range: chi" in r.outcome


def test_wing_hash_ignores_what_the_tables_do_not_depend_on():
    a = paper("nonfixed_first_40")
    for over in ({"airspeed": 12.0}, {"mode": "synchronous"},
                 {"air": {"density": 1.0, "viscosity": 1e-5}},
                 {"drive": {"axis1": {"law": "constant", "torque": 1.0},
                            "axis2": {"law": "constant", "torque": 2.0}}}):
        assert wing_hash(with_backend(a, {"kind": "panel"}, **over)) == wing_hash(a)
    w = a.wing.model_dump(mode="json")
    w["mass"] = 2.0
    assert wing_hash(with_backend(a, {"kind": "panel"}, wing=w)) == wing_hash(a)
    w["planform"]["root_le"] = [0.07, 0.0, 0.03]
    assert wing_hash(with_backend(a, {"kind": "panel"}, wing=w)) != wing_hash(a)


def test_spec_validation_of_the_surrogate_backend(tmp_path, cli):
    bad = with_backend(paper("nonfixed_first_40"), {"kind": "panel"}).model_dump(mode="json")
    bad["backend"] = {"kind": "surrogate", "file": "s.h5", "out_of_range": "extrapolate"}
    import yaml

    p = tmp_path / "b.yaml"
    p.write_text(yaml.safe_dump(bad))
    code, _, err = cli("validate", p)
    assert code == 2
    assert "backend.out_of_range: must be one of 'refuse' or 'clamp', got 'extrapolate'" in err
    bad["backend"] = {"kind": "surrogate"}
    p.write_text(yaml.safe_dump(bad))
    code, _, err = cli("validate", p)
    assert code == 2 and "backend.file: required field is missing" in err
    with pytest.raises(SpecError, match="no such surrogate file"):
        setup_of(with_backend(paper("nonfixed_first_40"),
                              {"kind": "surrogate", "file": str(tmp_path / "none.h5")}))
