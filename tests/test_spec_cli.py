"""Case specs and the CLI contract: resolved specs, one-line errors, exit 2, nothing written."""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from orchestrator.cosim.sequences import SEQUENCES
from orchestrator.errors import SpecError
from orchestrator.io.spec import _merge, load_case, load_cases, validate_case

from .conftest import PAPER_DIR, paper_data


def _write(tmp_path: Path, data, name="case.yaml") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def _drop_none(d):
    """Overrides use None for "remove this key"."""
    return {k: _drop_none(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}


def test_paper_cases_load_and_convert_units():
    cases = load_cases(PAPER_DIR / "study.yaml")
    assert len(cases) == 15
    assert {c.mode for c in cases} == {"synchronous", "nonfixed-first", "fixed-first"}
    assert sorted({c.airspeed for c in cases}) == [10, 20, 30, 40, 50]
    assert len({c.case_id for c in cases}) == 15
    J = cases[0].wing.inertia.tensor_si()
    assert np.allclose(np.diag(J), [0.26362, 0.26824, 0.005051])   # kg*mm^2 -> kg*m^2
    single = [load_case(p) for p in sorted(PAPER_DIR.glob("*_[0-9]0.yaml"))]
    assert len(single) == 15


def test_case_id_is_deterministic_and_sensitive():
    a = load_case(PAPER_DIR / "synchronous_40.yaml")
    b = load_case(PAPER_DIR / "synchronous_40.yaml")
    assert a.case_id == b.case_id
    c = a.model_copy(update={"airspeed": 40.0000001})
    assert c.case_id != a.case_id


def test_validate_prints_resolved_spec(cli):
    code, out, err = cli("validate", PAPER_DIR / "nonfixed_first_40.yaml")
    assert code == 0 and err == ""
    data = yaml.safe_load(out)
    assert data["mode"] == "nonfixed-first" and data["drive"]["axis2"]["torque"] == 8.0
    assert data["time"]["dt"] == 0.002 and data["coupling"]["scheme"] == "explicit"


BAD = [
    ({"wing": {"mass": -1.5}}, "wing.mass: must be > 0, got -1.5"),
    ({"wing": {"mass": 0}}, "wing.mass: must be > 0, got 0"),
    ({"plate": {"mass": 0.0}}, "plate.mass: must be > 0"),
    ({"wing": {"inertia": {"xx": -1.0}}}, "wing.inertia: must be positive definite"),
    ({"wing": {"inertia": {"xx": 1e5, "yy": 1e5, "zz": 5e5}}},
     "wing.inertia: principal moments violate the triangle inequality"),
    ({"wing": {"inertia": {"xx": None, "yy": None, "zz": None,
                           "matrix": [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}}},
     "wing.inertia: matrix must be symmetric"),
    ({"airspeed": float("nan")}, "airspeed: must be a finite number, got nan"),
    ({"wing": {"cg": [0.7, float("inf"), 0]}}, "wing.cg[1]: must be a finite number, got inf"),
    ({"wingspan": 3}, "wingspan: unknown key"),
    ({"wing": {"colour": "red"}}, "wing.colour: unknown key (known: "),
    ({"wing": {"planfrom": {"span": 1.0}}},
     "wing.planfrom: unknown key (did you mean 'planform'?)"),
    ({"airsped": 20}, "airsped: unknown key (did you mean 'airspeed'?)"),
    ({"backend": {"kind": "panel", "n_chrd": 6}},
     "backend.n_chrd: unknown key (did you mean 'n_chord'?)"),
    ({"backend": {"kind": "panel", "n_chord": 6.0}},
     "backend.n_chord: must be an integer, got 6.0"),
    ({"mode": "sideways"}, "mode: must be one of "
                           + " or ".join([", ".join(f"'{m}'" for m in [*SEQUENCES][:-1]),
                                          f"'{[*SEQUENCES][-1]}'"]) + ", got 'sideways'"),
    ({"airspeed": 0}, "airspeed: must be > 0, got 0"),
    ({"airspeed": -10}, "airspeed: must be > 0, got -10"),
    ({"time": {"dt": 0}}, "time.dt: must be > 0, got 0"),
    ({"time": {"dt": 2.0, "t_max": 1.0}}, "time: dt must be <= t_max (1.0), got 2.0"),
    ({"drive": {"axis1": {"law": "constant", "torque": "lots"}}},
     "drive.axis1.torque: must be a number, got 'lots'"),
    ({"joints": {"axis1": {"axis": [0, 0, 1], "deployed_deg": -10}}},
     "joints.axis1: deployed_deg must be > stowed_deg"),
    ({"plate": {"inertia": {"frame": "wing"}}},
     "plate.inertia: frame must be 'plate' (the plate's own axes), got 'wing'"),
]


@pytest.mark.parametrize("over,message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_field_gives_one_line_exit_2_no_file(tmp_path, cli, over, message):
    spec = _write(tmp_path, _drop_none(paper_data(**over)), "bad.yaml")
    out = tmp_path / "run.h5"
    code, stdout, err = cli("run", spec, "--out", out, "--backend", "vacuum")
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert message in lines[0]
    assert lines[0].startswith(f"error: {spec}: ")
    assert "Traceback" not in err and stdout == ""
    assert list(tmp_path.iterdir()) == [spec]


@pytest.mark.parametrize("text,message", [
    ("", "the file is empty"),
    ("- 1\n- 2\n", "the top level must be a mapping"),
    ("name: [unclosed\n", "invalid YAML: line 2"),
    ("name: x\nmode: !!python/object/apply:os.system ['echo pwned']\n",
     "is not accepted (only plain YAML data)"),
    ("a: &a [1, 2]\nb: *a\n", "anchors (&name) are not supported"),
])
def test_bad_yaml(tmp_path, cli, text, message):
    spec = _write(tmp_path, text)
    code, _, err = cli("validate", spec)
    assert code == 2 and len(err.strip().splitlines()) == 1 and message in err
    assert "Traceback" not in err


def test_alias_bomb_refused_fast(tmp_path, cli):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [*a{i-1}, *a{i-1}, *a{i-1}, *a{i-1}, *a{i-1}, *a{i-1}, *a{i-1}, "
              f"*a{i-1}, *a{i-1}, *a{i-1}]" for i in range(1, 12)]
    spec = _write(tmp_path, "\n".join(lines) + "\n")
    t0 = time.perf_counter()
    code, _, err = cli("validate", spec)
    assert time.perf_counter() - t0 < 2.0
    assert code == 2 and "not supported" in err


def test_oversized_file_refused_fast(tmp_path, cli):
    spec = tmp_path / "huge.yaml"
    spec.write_text("name: x\n" + "# padding\n" * 200_000)
    code, _, err = cli("validate", spec)
    assert code == 2 and "larger than" in err and len(err.strip().splitlines()) == 1


def test_missing_file(tmp_path, cli):
    code, _, err = cli("run", tmp_path / "nope.yaml", "--out", tmp_path / "x.h5")
    assert code == 2 and "no such file" in err
    assert not (tmp_path / "x.h5").exists()


def test_python_tag_never_executed(tmp_path, cli):
    marker = tmp_path / "pwned"
    spec = _write(tmp_path, f"name: !!python/object/apply:os.system ['touch {marker}']\n")
    code, _, _ = cli("validate", spec)
    assert code == 2 and not marker.exists()


def test_run_writes_complete_hdf5(tmp_path, cli):
    out = tmp_path / "run.h5"
    code, stdout, err = cli("run", PAPER_DIR / "fixed_first_10.yaml", "--out", out,
                            "--backend", "vacuum")
    assert code == 0, err
    assert "deployed in" in stdout and "Axis 1 latched" in stdout
    assert [p.name for p in tmp_path.iterdir()] == ["run.h5"]
    with h5py.File(out) as f:
        assert f.attrs["schema_version"] == "2.0"
        (g,) = f["cases"].values()
        assert g.attrs["status"] == "complete" and g.attrs["outcome"] == "deployed"
        assert g["theta"].attrs["units"] == "rad" and g["t"].attrs["units"] == "s"
        assert g["theta"].shape[1] == 2 and g["theta"].compression == "gzip"
        spec_back = yaml.safe_load(g.attrs["spec_yaml"])
        assert spec_back["name"] == "fixed_first_10"
        ev = g["events"][()]
        latches = ev[ev["kind"] == b"latch"]
        assert len(latches) == 2 and math.isclose(latches["time"].max(), g.attrs["deploy_time"])
        assert f["summary"].shape == (1,)


def test_sweep_file_refused_by_run(tmp_path, cli):
    code, _, err = cli("run", PAPER_DIR / "study.yaml", "--out", tmp_path / "x.h5")
    assert code == 2 and "sweep of 15 cases" in err


def test_base_must_stay_in_folder(tmp_path, cli):
    spec = _write(tmp_path, "base: ../etc/passwd\nname: x\n")
    code, _, err = cli("validate", spec)
    assert code == 2 and "base: must be a YAML file name in the same folder" in err


def test_public_api_runs_a_case():
    import orchestrator as fw

    res = fw.run_case(PAPER_DIR / "fixed_first_10.yaml", backend="vacuum")
    assert res.deployed and res.meta["backend"] == "vacuum"
    spec = fw.load_case(PAPER_DIR / "fixed_first_10.yaml")
    assert isinstance(spec, fw.CaseSpec) and len(fw.load_cases(PAPER_DIR / "study.yaml")) == 15
    with pytest.raises(AttributeError):
        fw.no_such_thing  # noqa: B018


@pytest.mark.slow
def test_run_error_estimate_is_richardson_from_half_step(tmp_path, cli):
    """``run --error-estimate``: the explicit estimate is 2 (t(dt) - t(dt/2)) for the deploy
    and latch times, recomputed here from two independent runs, stored and printed, with the
    order check's verdict (the run at dt/4: asymptotic here)."""
    from dataclasses import replace

    from orchestrator.cosim.loop import run
    from orchestrator.io.build import setup_of

    case = PAPER_DIR / "nonfixed_first_40.yaml"
    out = tmp_path / "run.h5"
    code, stdout, err = cli("run", case, "--out", out, "--error-estimate")
    assert code == 0, err
    setup = setup_of(load_case(case))
    assert setup.coupling.scheme == "explicit"
    t = [run(setup.integrator(), setup.backend, replace(setup.time, dt=dt), setup.coupling)
         for dt in (setup.time.dt, setup.time.dt / 2)]
    expected = 2.0 * (t[0].deploy_time - t[1].deploy_time)
    # the UDF's lag costs about 0.2 ms here (true error 0.228 ms against a reference at
    # 1/16 ms; 0.9 ms before the contact re-drive)
    assert 1e-4 < expected < 4e-4
    with h5py.File(out) as f:
        (g,) = f["cases"].values()
        assert math.isclose(g.attrs["error_deploy_time"], expected, rel_tol=1e-9)
        assert g.attrs["error_order"] == 1 and g.attrs["error_dt"] == setup.time.dt
        assert g.attrs["error_contact_kinds"] == "axis1 latch, axis2 latch"
        first = [e.time for e in t[0].events if e.kind == "latch"][0]
        first_half = [e.time for e in t[1].events if e.kind == "latch"][0]
        assert np.allclose(g.attrs["error_contact_times"],
                           [2.0 * (first - first_half), expected], rtol=1e-9)
        assert g.attrs["error_contact_theta"].shape == (2, 2)
        assert g.attrs["error_verdict"].startswith("asymptotic at this dt (observed orders ")
    assert f"deploy time {expected * 1e3:+.3g} ms" in stdout
    assert "order checked with dt/4" in stdout and "asymptotic at this dt" in stdout


@pytest.mark.slow
def test_generate_prints_the_fluent_lag_estimate(tmp_path, cli):
    # the figures below are the independence law's (the default planform law gives -2.3 ms and
    # no refused quantity on this case): the case with that law set
    import shutil

    for name in ("paper_wing.yaml", "synchronous_40.yaml"):
        shutil.copy(PAPER_DIR / name, tmp_path / name)
    spec = tmp_path / "independence.yaml"
    spec.write_text("base: synchronous_40.yaml\nname: synchronous_40\n"
                    "backend: {kind: panel, separated: independence}\n")
    code, stdout, err = cli("generate", spec, "--out", tmp_path / "fluent")
    assert code == 0, err
    line = [s for s in stdout.splitlines() if s.startswith("synchronous_40 (explicit")]
    assert len(line) == 1 and "Coupling-error estimate at dt = 2 ms (order 1" in line[0]
    # the explicit deploy-time error at the paper's dt is -8.1 ms on this case (reference at
    # 1/16 ms; the estimate -7.4 ms)
    ms = float(line[0].split("deploy time ")[1].split(" ms")[0])
    assert -9.0 < ms < -6.0, line
    # the free axis's angle at the first latch is not first order yet at 2 ms (true error
    # ratios 2.9, 2.6, 2.4 per halving): refused, with its observed and expected order
    assert "; not asymptotic at this dt: theta1 at axis2 latch: observed order " in line[0]
    assert line[0].endswith(", expected 1."), line


def test_generate_says_why_a_case_has_no_deploy_time_estimate(tmp_path, cli):
    """A case that does not deploy at its spec's torques gets 'deploy time n/a' with the
    reason: which axis got how far by t_end (fixed-first 10 m/s at 10 N*m: axis 1 stops
    short)."""
    spec = tmp_path / "fixed_first_10.yaml"
    spec.write_text(yaml.safe_dump(paper_data(
        name="fixed_first_10", mode="fixed-first", airspeed=10.0,
        drive={"axis1": {"law": "constant", "torque": 10.0},
               "axis2": {"law": "constant", "torque": 10.0}})))
    code, stdout, err = cli("generate", spec, "--out", tmp_path / "fluent")
    assert code == 0, err
    (line,) = [s for s in stdout.splitlines() if s.startswith("fixed_first_10 (explicit")]
    assert "deploy time n/a" in line
    m = re.search(r"at the spec's torques the run at dt is not deployed by t_end = 1 s: "
                  r"axis 1 reached (\d+\.\d) of 90 deg, axis 2 arrived at 0\.\d{3} s\.$", line)
    assert m and 0 < float(m.group(1)) < 90, line


@pytest.mark.slow
def test_sweep_counts_deployed_not_deployed_and_failed_and_says_why(tmp_path, cli):
    """The paper's study at the spec's torques (14 / 14 N*m): 6 of 15 deploy (nonfixed-first and
    synchronous 50 m/s; with the independence law 5, nonfixed-first only); the other 9 each get
    one line naming the axis that stopped short and how far it got, also when the
    cases were already complete."""
    for computed, skipped in ((15, 0), (0, 15)):
        code, stdout, err = cli("sweep", PAPER_DIR / "study.yaml", "--out", tmp_path / "s.h5",
                                "--workers", "1")
        assert code == 0, err
        lines = stdout.splitlines()
        assert lines[0].startswith(
            f"{tmp_path / 's.h5'}: 15 cases: 6 deployed, 9 not deployed, 0 failed "
            f"({computed} computed, {skipped} already complete), "), lines[0]
        why = [s for s in lines if ": not deployed by t_end = 1 s: axis 1 reached " in s]
        assert len(why) == 9 and all("of 90 deg, axis 2 arrived at" in s for s in why)
        assert not any("nonfixed-first" in s for s in why)
        assert "foldwing mintorque" in lines[-1]


@pytest.mark.parametrize("patch, field, allowed, inside", [
    ({"wing": {"mass": -1.5}}, "wing.mass", "(0, 1000]", {"wing": {"mass": 1000}}),
    ({"airspeed": 500}, "airspeed", "(0, 400]", {"airspeed": 400}),
    ({"joints": {"axis1": {"point": [0, 101, 0]}}}, "joints.axis1.point[1]", "[-100, 100]",
     {"joints": {"axis1": {"point": [0, -100, 0]}}}),
    ({"backend": {"kind": "panel", "n_chord": 65}}, "backend.n_chord", "[0, 64]",
     {"backend": {"kind": "panel", "n_chord": 0}}),
    ({"mode": "staggered", "stagger_fraction": 1.0}, "stagger_fraction", "(0, 1)",
     {"mode": "staggered", "stagger_fraction": 0.999}),
])
def test_a_bound_error_states_the_whole_allowed_range(patch, field, allowed, inside):
    """The range a message states is the validator's: a value at the stated closed end (or
    just inside an open one) validates."""
    base = load_case(PAPER_DIR / "synchronous_40.yaml").data()
    with pytest.raises(SpecError) as exc:
        validate_case(_merge(base, patch))
    assert f"{field}: must be " in str(exc.value)
    assert str(exc.value).endswith(f"(allowed: {allowed})"), str(exc.value)
    validate_case(_merge(base, inside))


def test_generate_openfoam_without_an_openfoam_section_is_an_error_with_a_working_hint(
        tmp_path, cli):
    """No `openfoam:` section: one line, exit 2, nothing written (the default alone would be
    the stowed pose, edge-on to the flow); the section the hint shows generates its poses."""
    code, out, err = cli("generate", PAPER_DIR / "synchronous_40.yaml", "--solver", "openfoam",
                         "--out", tmp_path / "of")
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert err.startswith("error: openfoam: required for --solver openfoam (synchronous_40 ")
    assert not (tmp_path / "of").exists()
    hint = yaml.safe_load(re.search(r"`(openfoam: .*?)`", err).group(1))
    spec = tmp_path / "s40.yaml"
    spec.write_text(yaml.safe_dump(paper_data(name="s40", mode="synchronous", airspeed=40.0,
                                              **hint)))
    code, out, err = cli("generate", spec, "--solver", "openfoam", "--out", tmp_path / "of")
    assert code == 0, err
    assert len([d for d in (tmp_path / "of" / "s40").iterdir() if d.is_dir()]) == 2


@pytest.mark.slow
def test_example_study_specs_validate_and_run(tmp_path, cli):
    """The example specs of cases/paper for openfoam:, limits: and a small uncertain: study
    validate; the OpenFOAM one generates its three poses; the design one recommends a pair
    for nonfixed-first at 10 m/s; the small study is 48 sample cases."""
    code, out, err = cli("validate", PAPER_DIR / "uncertain_small.yaml")
    assert code == 0 and "3 case(s) x 16 samples = 48 sample cases" in out, err
    code, out, err = cli("validate", PAPER_DIR / "design_limits.yaml")
    assert code == 0 and "valid design study (`foldwing design`) of 2 case(s)" in out, err
    code, out, err = cli("generate", "--solver", "openfoam", PAPER_DIR / "openfoam_poses.yaml",
                         "--out", tmp_path / "of")
    assert code == 0, err
    poses = [d for d in (tmp_path / "of" / "nonfixed_first_40_poses").iterdir() if d.is_dir()]
    assert len(poses) == 3
    code, out, err = cli("design", PAPER_DIR / "design_limits.yaml", "--out",
                         tmp_path / "d.h5")
    assert code == 0, err
    (nf,) = [line for line in out.splitlines() if line.startswith("design-nonfixed-first")]
    assert "recommended T1 = " in nf
    # none admissible in synchronous: the candidate nearest the limits, and what it misses
    (sync,) = [line for line in out.splitlines() if line.startswith("design-synchronous")]
    assert "none admissible" in sync
    assert re.search(r"; closest: T1 = [\d.]+, T2 = [\d.]+ N\*m, over latch_energy by "
                     r"[\d.]+ J\.$", sync), sync


@pytest.mark.slow
def test_generate_counts_what_deploys_at_the_spec_torques(tmp_path, cli):
    code, out, err = cli("generate", PAPER_DIR / "study.yaml", "--out", tmp_path / "fl")
    assert code == 0, err
    assert out.splitlines()[-1] == ("15 cases at the spec's torques in the built-in model: "
                                    "6 deployed, 9 not deployed, 0 failed or not estimated")
