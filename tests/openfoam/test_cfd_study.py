"""The qualified OpenFOAM study and the flat-plate benchmarks: what they run (poses, levels,
one mesh per case), and their tables on synthetic results with known answers (the grid
convergence index of a power-law series, the V^2 ratio, flat-plate friction)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from orchestrator.app.benchmarks import BENCHMARKS, TOLERANCE, benchmark_spec, benchmark_table
from orchestrator.app.benchmarks import COLUMNS as BENCH_COLUMNS
from orchestrator.app.cfd_study import (
    COLUMNS,
    CONVERGENCE_POSES,
    FRICTION_POSES,
    LEVELS,
    PATH_POSES,
    SCALING_POSES,
    SLAB_POSES,
    TRIPLETS,
    friction_estimate,
    study_specs,
    study_table,
)
from orchestrator.errors import SpecError
from orchestrator.io.openfoam import design_airspeed, mesh_of, pose_flow
from orchestrator.io.openfoam_mesh import LEVELS as MESH_LEVELS
from orchestrator.io.openfoam_regime import incidence_deg


def test_study_runs_the_issue_poses_on_one_mesh_per_case():
    specs = study_specs(2)
    coarse = specs[0]
    poses = [(p.theta1_deg, p.theta2_deg, p.airspeed) for p in coarse.openfoam.poses]
    at20 = {(t1, t2) for t1, t2, v in poses if v is None}
    assert len(at20) >= 12
    assert {(45, 0), (30, 30), (20, 0), (70, 0), (30, 60), (60, 30), (90, 45)} <= at20
    assert {(t1, t2) for t1, t2, v in poses if v == 40.0} == set(SCALING_POSES)
    # one case, one mesh: the wall cells sized at the lowest airspeed, 20 m/s
    assert coarse.airspeed == 20.0 and design_airspeed(coarse) == 20.0
    levels = [s.openfoam.mesh for s in specs if s.openfoam.plate == "baffle"]
    assert levels == list(LEVELS)
    # cheapest first: the levels below the study mesh run before the slab and the finer ones
    assert [s.openfoam.mesh for s in specs[1:3]] == ["xcoarse", "xxcoarse"]
    for s in specs[1:]:
        poses = [(p.theta1_deg, p.theta2_deg) for p in s.openfoam.poses]
        if s.openfoam.plate == "slab":
            assert s.openfoam.mesh == "coarse" and poses == list(SLAB_POSES)
            assert s.openfoam.regime == "transient"      # blunt edges shed at every pose
        else:
            assert poses == list(CONVERGENCE_POSES)
        assert design_airspeed(s) == 20.0
    assert sum(s.openfoam.plate == "slab" for s in specs) == 1
    assert len({s.name for s in specs}) == len(specs)
    for t1, t2 in FRICTION_POSES:
        assert incidence_deg(pose_flow(coarse, t1, t2).U_w) == pytest.approx(0.0, abs=1e-9)
    for mode, path in PATH_POSES.items():
        for t1, t2 in path:
            if mode == "synchronous":
                assert t1 == t2
            elif mode == "nonfixed-first":  # axis 1 first: theta2 stays 0 until it ends
                assert t2 == 0.0 or t1 == 90.0
            elif mode == "fixed-first":
                assert t1 == 0.0 or t2 == 90.0


def test_friction_estimate_is_blasius_and_the_power_law_on_the_run_length():
    spec = study_specs(1)[0]
    flow = pose_flow(spec, 60.0, 90.0, 20.0)           # air along the chord
    lam, turb = friction_estimate(spec, flow)
    nu = spec.air.viscosity / spec.air.density
    re = 20.0 * 0.25 / nu                               # run = the chord
    q2s = 0.5 * spec.air.density * 400.0 * 2 * 0.25 * 1.423
    assert lam == pytest.approx(q2s * 1.328 / math.sqrt(re), rel=1e-12)
    assert turb == pytest.approx(q2s * 0.074 / re ** 0.2, rel=1e-12)
    # air along the span: the run is the span
    lam_span, _ = friction_estimate(spec, pose_flow(spec, 0.0, 0.0, 20.0))
    assert lam_span == pytest.approx(lam * math.sqrt(0.25 / 1.423), rel=1e-9)


def _row(**kw):
    r = {c: "" for c in COLUMNS}
    r.update({"mesh": "coarse", "plate": "baffle", "cells [-]": "1000", "airspeed [m/s]": "20",
              "path": "synchronous", "theta1 [deg]": "80", "theta2 [deg]": "80",
              "incidence [deg]": "9.8", "solver": "simpleFoam", "status": "finished",
              "steps [-]": "100", "Q1 cfd [N*m]": "1", "Q1 panel [N*m]": "1",
              "Q2 cfd [N*m]": "0", "Q2 panel [N*m]": "0", "CN cfd [-]": "1",
              "CN panel [-]": "1", "wall [s]": "10"})
    r.update(kw)
    return r


def _write(path, rows, columns=COLUMNS):
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return path


def test_study_table_gci_of_a_power_law_series_and_the_v2_ratio(tmp_path):
    """f(h) = f0 + C h^2 with h = r^-power (r = 1.3) on every study level, cell counts
    scaled by r^3 per level: each three-level set's order is 2.00, its extrapolation f0, and
    GCI = 1.25 |f1 - f2| / f1 / (r^p - 1) for its finest level f1."""
    f0, C, r = 0.62, 0.3, 1.3
    power = {lv: MESH_LEVELS[lv] for lv in LEVELS}
    f = {lv: f0 + C * r ** (-2 * k) for lv, k in power.items()}
    cells = {lv: 1000.0 * r ** (3 * (k + 4)) for lv, k in power.items()}
    rows = [_row(mesh=lv, **{"cells [-]": f"{cells[lv]:.10g}", "CN cfd [-]": f"{f[lv]:.12g}",
                             "Q1 cfd [N*m]": f"{10 * f[lv]:.12g}"}) for lv in LEVELS]
    rows.append(_row(**{"airspeed [m/s]": "40", "Q1 cfd [N*m]": "4.1", "CN cfd [-]": "1.02"}))
    text = study_table(_write(tmp_path / "poses.csv", rows))
    assert {lv for t in TRIPLETS for lv in t} == set(LEVELS)
    for levels in TRIPLETS:      # one ratio per set: consecutive levels, finest first
        assert [power[lv] for lv in levels] == list(range(power[levels[0]],
                                                          power[levels[0]] - 3, -1))
    for levels in TRIPLETS:
        a, b, c = (f[lv] for lv in levels)
        gci = 1.25 * abs(b - a) / a / (r ** 2 - 1)
        head = f"| 80, 80 | CN | {' / '.join(levels)} | {a:.12g} / {b:.12g} / {c:.12g} |"
        line = next(x for x in text.splitlines() if x.startswith(head))
        assert line.endswith(f"| 2.00 | {f0:.4g} | {100 * gci:.1f} % |")
    assert f"| 80, 80 | {4.1 / (10 * f['coarse']):.3f} | {1.02 / f['coarse']:.3f} |" in text
    assert "| 45, 0 | CN | coarse / xcoarse / xxcoarse | - / - / - |" in text
    assert "needs all three levels" in text


def test_study_table_sets_the_slab_beside_the_baffle(tmp_path):
    """The slab rows stay out of the baffle's tables and appear, with their ratio to the
    baffle, in their own; a pose without a finished slab run says not run."""
    rows = [_row(), _row(plate="slab", **{"CN cfd [-]": "1.25", "Q1 cfd [N*m]": "0.8",
                                          "Q2 cfd [N*m]": "0.5"}),
            _row(plate="slab", status="failed", **{"theta1 [deg]": "45", "theta2 [deg]": "0"})]
    text = study_table(_write(tmp_path / "poses.csv", rows))
    assert "| 80, 80 | CN | 1 | 1.25 | 1.250 |" in text
    assert "| 80, 80 | Q1 | 1 | 0.8 | 0.800 |" in text
    assert "| 80, 80 | Q2 | 0 | 0.5 | - |" in text               # no ratio to a zero
    assert "| 45, 0 | CN | not run | not run | - |" in text
    # the pose table holds the baffle row only
    pose_rows = [x for x in text.splitlines() if x.startswith("| synchronous | 80, 80 |")]
    assert len(pose_rows) == 1 and "| 1 / 1 |" in pose_rows[0]
    bad = _write(tmp_path / "bad.csv", [_row(plate="thick")])
    with pytest.raises(SpecError, match=r"line 2: plate must be one of baffle, slab"):
        study_table(bad)


def test_study_table_refuses_a_foreign_csv(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(SpecError, match="not a validate-aero poses.csv"):
        study_table(bad)
    rows = [_row(**{"CN cfd [-]": "1; rm -rf /"})]
    with pytest.raises(SpecError, match=r"line 2: CN cfd \[-\] must be a number"):
        study_table(_write(tmp_path / "poses.csv", rows))


@pytest.mark.parametrize("b", BENCHMARKS, ids=lambda b: b.name)
def test_benchmark_plates_meet_the_air_at_their_incidence_and_reynolds(b):
    spec = benchmark_spec(b, "coarse", 2)
    p = spec.wing.planform
    assert p.span / p.root_chord == pytest.approx(b.aspect_ratio, rel=1e-12)
    flow = pose_flow(spec, *[(q.theta1_deg, q.theta2_deg) for q in spec.openfoam.poses][0])
    assert incidence_deg(flow.U_w) == pytest.approx(b.alpha, abs=1e-9)
    assert flow.U_w[2] == pytest.approx(0.0, abs=1e-9)         # no sideslip
    nu = spec.air.viscosity / spec.air.density
    assert flow.airspeed * p.root_chord / nu == pytest.approx(b.reynolds, rel=1e-9)
    m = mesh_of(spec)
    assert min(m.x[1] - m.x[0], m.z[1] - m.z[0]) >= 10 * max(p.span, p.root_chord) - 1e-9


def test_benchmark_table_states_data_cfd_panel_and_source(tmp_path):
    rows = []
    for b, cn in zip(BENCHMARKS[:2], (BENCHMARKS[0].cn * 1.05, BENCHMARKS[1].cn * 1.2)):
        err = 100 * (cn / b.cn - 1)
        rows.append({c: "" for c in BENCH_COLUMNS} | {
            "benchmark": b.name, "class": "attached", "aspect ratio [-]": f"{b.aspect_ratio:g}",
            "alpha [deg]": f"{b.alpha:g}", "reynolds [-]": f"{b.reynolds:g}",
            "CN data [-]": f"{b.cn:.4g}", "source": b.source, "CN cfd [-]": f"{cn:.4g}",
            "CN panel [-]": "0.5", "cfd error [%]": f"{err:+.1f}", "panel error [%]": "-1",
            "verdict": "pass" if abs(err) <= 100 * TOLERANCE else "fail"})
    text = benchmark_table(_write(tmp_path / "b.csv", rows, BENCH_COLUMNS))
    assert f"| +5.0 % | pass | 0.5 / - | -1 / - % | - | {BENCHMARKS[0].source} |" in text
    assert f"| +20.0 % | fail | 0.5 / - | -1 / - % | - | {BENCHMARKS[1].source} |" in text
    assert np.isclose(TOLERANCE, 0.10)


def test_benchmark_table_refuses_a_non_number(tmp_path):
    row = {c: "" for c in BENCH_COLUMNS} | {"benchmark": "x", "class": "attached",
                                             "CN data [-]": "1", "CN cfd [-]": "$(reboot)",
                                             "CN panel [-]": "1", "source": "s"}
    with pytest.raises(SpecError, match=r"line 2: CN cfd \[-\] must be a number"):
        benchmark_table(_write(tmp_path / "b.csv", [row], BENCH_COLUMNS))
