"""The staggered mode: axis 2 starts when axis 1 has done ``stagger_fraction`` of its travel.

References: the closed form of a single axis under a constant torque in vacuum (no gravity, axis
2 held: M11 theta1'' = T1 with M11 constant), an independent adaptive integration (scipy DOP853
with event location) under gravity, the energy balance, and the scalar run for the batch path.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import orchestrator as fw
from orchestrator.app.summary import energy_balance_residual
from orchestrator.app.surfaces import with_torques
from orchestrator.cosim.backends import VacuumBackend
from orchestrator.cosim.joints import JointStatus, Mode
from orchestrator.cosim.loop import CouplingSettings, run
from orchestrator.io.build import integrator_of, time_of

from .conftest import PAPER_DIR, paper_data, vacuum_case
from .test_batch import assert_same_run, every_batch_batched  # noqa: F401 (fixture)


def _run(spec, coupling=None):
    ig = integrator_of(spec)
    return ig, run(ig, VacuumBackend(), time_of(spec), coupling or CouplingSettings())


def _start(res):
    """The release event of axis 2."""
    (ev,) = [e for e in res.events if e.kind == "release" and e.axis == 1]
    return ev


@pytest.mark.parametrize("fraction", [0.1, 0.4, 0.85])
def test_axis2_starts_at_the_fraction_of_axis1_travel_closed_form(fraction):
    """No gravity, constant T1: theta1 = stowed + T1 t^2 / (2 M11) until axis 2 starts, so it
    starts at t* = sqrt(2 f (deployed - stowed) M11 / T1)."""
    T1 = 12.0
    spec = vacuum_case("staggered", T1, 6.0, gravity=0.0, stagger_fraction=fraction)
    ig, res = _run(spec)
    j1, j2 = ig.joints
    M11 = ig.dynamics.terms(j1.stowed, j2.stowed, 0.0, 0.0)[0]
    target = j1.stowed + fraction * (j1.deployed - j1.stowed)
    t_star = math.sqrt(2.0 * (target - j1.stowed) * M11 / T1)
    ev = _start(res)
    assert abs(ev.time - t_star) <= 1e-12
    assert abs(ev.theta[0] - target) <= 1e-13 and ev.theta[1] == j2.stowed
    # axis 2 held (status HELD, at its stowed angle) before t*, driven and moving after
    t, th, status = res.arrays["t"], res.arrays["theta"], res.arrays["joint_status"]
    before, after = t < t_star, t > t_star + 0.01
    assert (status[before, 1] == JointStatus.HELD).all() and (th[before, 1] == j2.stowed).all()
    assert (status[after, 1] != JointStatus.HELD).all() and (th[after, 1] > j2.stowed).all()
    assert res.outcome == "deployed"
    # the release is no impact: no kinetic energy lost there, the rates are continuous
    assert ev.energy == 0.0
    assert [e.kind for e in res.events if e.kind != "release"] == ["latch", "latch"]


def test_axis2_start_under_gravity_against_an_independent_integration():
    """With gravity axis 1 works against G1(theta1, theta2 = stowed): the start time from scipy's
    DOP853 (rtol 1e-12, event on theta1 = target) on M11 theta1'' = T1 - b1."""
    fraction, T1 = 0.3, 16.0
    spec = vacuum_case("staggered", T1, 6.0, stagger_fraction=fraction)
    ig, res = _run(spec)
    j1, j2 = ig.joints
    target = j1.stowed + fraction * (j1.deployed - j1.stowed)

    def rhs(_, y):
        M11, _, _, b1, _ = ig.dynamics.terms(y[0], j2.stowed, y[1], 0.0)
        return [y[1], (T1 - b1) / M11]

    def crossing(_, y):
        return y[0] - target

    crossing.terminal = True
    ref = solve_ivp(rhs, (0.0, 1.0), [j1.stowed, 0.0], method="DOP853", rtol=1e-12,
                    atol=1e-14, events=crossing)
    (t_ref,) = ref.t_events[0]
    # the RK4 run (dt = 2 ms) against the adaptive one: its truncation error, ~1e-10 s
    assert abs(_start(res).time - t_ref) <= 1e-9


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_energy_audit_of_a_staggered_run(scheme):
    """Drive work = change of mechanical energy (kinetic + gravity) + latch losses."""
    spec = vacuum_case("staggered", 25.0, 15.0, stagger_fraction=0.5)
    _, res = _run(spec, CouplingSettings(scheme=scheme))
    work = res.arrays["work_drive"][-1].sum()
    assert res.outcome == "deployed" and sum(e.energy for e in res.events) > 1.0
    assert abs(energy_balance_residual(res)) <= 1e-6 * work


def test_the_batch_path_is_the_scalar_path_bit_for_bit():
    """Staggered lanes (fractions, torques, backends) mixed with the other modes in one batch:
    every number equals the scalar run's."""
    base = fw.load_case(PAPER_DIR / "nonfixed_first_40.yaml")
    specs = [with_torques(base.replace(mode="staggered", stagger_fraction=f).with_backend(b),
                             T1, T2)
             for f in (0.2, 0.7) for b in ("vacuum", "analytic") for T1, T2 in ((9.0, 4.0),
                                                                                  (20.0, 9.0))]
    specs.append(base.with_backend("vacuum"))
    got = fw.run_batch(specs)
    for spec, g in zip(specs, got):
        assert_same_run(fw.run_case(spec), g, exact=True)
    assert sum(any(e.kind == "release" and e.axis == 1 and e.time > 0 for e in g.events)
               for g in got) >= len(specs) - 1


def test_a_fraction_near_one_starts_axis2_at_axis1s_arrival():
    """As the fraction tends to 1 the start of axis 2 tends to axis 1's arrival at its latch, the
    start of nonfixed-first (whose axis 2, still held at that impact, gets no momentum from it:
    the runs differ after it)."""
    nf = vacuum_case("nonfixed-first", 14.0, 8.0)
    st = vacuum_case("staggered", 14.0, 8.0, stagger_fraction=1.0 - 1e-9)
    _, a = _run(nf)
    _, b = _run(st)
    assert 0.0 < a.arrival[0] - _start(b).time <= 1e-6
    assert abs(b.arrival[0] - a.arrival[0]) <= 1e-12


@pytest.mark.parametrize("over,message", [
    ({"mode": "staggered"}, "stagger_fraction: required for mode staggered, a number in (0, 1)"),
    ({"mode": "staggered", "stagger_fraction": 0.0},
     "stagger_fraction: must be > 0, got 0 (allowed: (0, 1))"),
    ({"mode": "staggered", "stagger_fraction": 1.0},
     "stagger_fraction: must be < 1, got 1 (allowed: (0, 1))"),
    ({"mode": "staggered", "stagger_fraction": "half"},
     "stagger_fraction: must be a number, got 'half'"),
    ({"mode": "synchronous", "stagger_fraction": 0.5},
     "stagger_fraction: only for mode staggered, not synchronous"),
])
def test_bad_stagger_fraction_is_one_line_exit_2(tmp_path, cli, over, message):
    import yaml

    spec = tmp_path / "bad.yaml"
    data = paper_data(**over, drive={"axis1": {"law": "constant", "torque": 10.0},
                                     "axis2": {"law": "constant", "torque": 5.0}})
    spec.write_text(yaml.safe_dump({k: v for k, v in data.items() if v is not None}))
    code, out, err = cli("validate", spec)
    assert code == 2 and out == "" and "Traceback" not in err
    (line,) = err.strip().splitlines()
    assert line == f"error: {spec}: {message}"


def test_the_fraction_is_part_of_the_case_and_absent_elsewhere():
    a = vacuum_case("staggered", 14.0, 8.0, stagger_fraction=0.5)
    b = vacuum_case("staggered", 14.0, 8.0, stagger_fraction=0.6)
    assert a.case_id != b.case_id and a.data()["stagger_fraction"] == 0.5
    assert "stagger_fraction" not in vacuum_case("nonfixed-first", 14.0, 8.0).data()
    with pytest.raises(ValueError, match="mode staggered needs stagger_fraction"):
        ig = integrator_of(a)
        type(ig)(ig.dynamics, ig.joints, ig.drives, Mode.STAGGERED)
    # the paper's printed equations: both axes move at once, so the coupled (synchronous) form
    assert integrator_of(a.replace(dynamics="paper")).dynamics.synchronous
    assert np.isfinite(integrator_of(a).travel_angles[0])


def test_the_example_case_deploys_with_axis2_started_at_half_of_axis1_travel():
    """``cases/paper/staggered_half.yaml`` (panel backend, 40 m/s): axis 2's release is located
    where theta1 crosses stowed + 0.5 (deployed - stowed), both axes latch within t_max, and the
    energy balance closes to the RK4 truncation: -1.35e-2 J at dt = 2 ms, of the ~137 J the latches
    absorb (measured falling 16.6-16.9x per halving of dt, fourth order)."""
    spec = fw.load_case(PAPER_DIR / "staggered_half.yaml")
    res, ig = fw.run_case(spec), integrator_of(spec)
    j1 = ig.joints[0]
    ev = _start(res)
    assert abs(ev.theta[0] - (j1.stowed + 0.5 * (j1.deployed - j1.stowed))) <= 1e-12
    assert res.outcome == "deployed" and res.deploy_time < 1.0
    assert {(e.kind, e.axis) for e in res.events} >= {("latch", 0), ("latch", 1)}
    assert sum(e.energy for e in res.events) > 100.0
    assert abs(energy_balance_residual(res)) <= 0.05


def test_a_sweep_over_modes_can_include_staggered(tmp_path):
    """``sweep: {mode: [...]}`` with a top-level ``stagger_fraction``: the staggered case keeps
    it, every other case drops it (same case as without it); outside a mode sweep the
    parameter of another mode is still refused."""
    import shutil

    from orchestrator.errors import SpecError
    from orchestrator.io.spec import load_case, load_cases

    shutil.copy(PAPER_DIR / "paper_wing.yaml", tmp_path)
    body = ("base: paper_wing.yaml\nname: cmp\nmode: synchronous\nstagger_fraction: 0.3\n"
            "airspeed: 40.0\n")
    (tmp_path / "sweep.yaml").write_text(body + "sweep:\n  mode: [synchronous, staggered]\n")
    sync, stag = load_cases(tmp_path / "sweep.yaml")
    assert (stag.mode, stag.stagger_fraction) == ("staggered", 0.3)
    assert sync.stagger_fraction is None
    (tmp_path / "plain.yaml").write_text(body.replace("stagger_fraction: 0.3\n", "")
                                         .replace("name: cmp", "name: cmp-synchronous"))
    assert sync.case_id == load_case(tmp_path / "plain.yaml").case_id
    (tmp_path / "bad.yaml").write_text(body)
    with pytest.raises(SpecError, match="stagger_fraction: only for mode staggered"):
        load_case(tmp_path / "bad.yaml")


@pytest.mark.parametrize("mode, fraction, shown", [
    ("staggered", 0.35, "(staggered, stagger_fraction 0.35, "),
    ("synchronous", None, "(synchronous, "),
])
def test_the_run_summary_names_the_mode_with_its_parameters(tmp_path, cli, mode, fraction,
                                                             shown):
    """``foldwing run`` names the mode with its sequence parameters (two staggered runs that
    differ only in the fraction must not read alike), and a mode without any alone."""
    import yaml

    spec = tmp_path / "s.yaml"
    data = paper_data(mode=mode, stagger_fraction=fraction, backend={"kind": "vacuum"},
                      drive={"axis1": {"law": "constant", "torque": 10.0},
                             "axis2": {"law": "constant", "torque": 5.0}})
    spec.write_text(yaml.safe_dump({k: v for k, v in data.items() if v is not None}))
    code, out, err = cli("run", spec, "--out", tmp_path / "r.h5")
    assert code == 0, err
    assert shown in out, out
    assert ("stagger_fraction" in out) == (fraction is not None)
