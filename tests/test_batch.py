"""Batched co-simulation against the scalar loop (the validated reference), lane by lane.

Every lane of a batch must be the scalar run of the same case: histories to 1e-12 rad, event
times to 1e-12 s, the same events and outcome; with the vacuum and analytic backends (no aero
kernel round-off) bit for bit. A lane that fails must leave its neighbours bit-identical to a
batch without it. The energy audit and latch event checks of test_dynamics / test_coupling are
repeated on lanes of one batch, and the chunking is checked for its memory bound.
"""

from __future__ import annotations

import math
import tracemalloc
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest

import orchestrator as fw
from orchestrator.app.surfaces import with_torques
from orchestrator.cosim.backends import AnalyticBackend, VacuumBackend
from orchestrator.cosim.batch import LANE_BYTES, Lane, lane_outcomes, lanes_per_chunk, run_lanes
from orchestrator.cosim.integrator import ChainIntegrator, ChainState
from orchestrator.cosim.joints import DriveLaw, Joint, JointStatus, Mode
from orchestrator.cosim.loop import CHANNELS, CouplingSettings, RunResult, TimeSettings, run
from orchestrator.errors import SpecError
from orchestrator.io.build import chain_of, integrator_of, setup_of, time_of
from orchestrator.io.hdf5 import write_run
from orchestrator.io.spec import validate_case
from orchestrator.physics.dynamics import FullDynamics

from .conftest import PAPER_DIR, paper_data, paper_spec, vacuum_case
from .test_coupling import _Failing

PAPER_CASES = sorted(PAPER_DIR.glob("*_[0-9]*.yaml"))


@pytest.fixture(autouse=True)
def every_batch_batched(monkeypatch):
    """Small batches take the batch path too (by default they run in the scalar loop)."""
    monkeypatch.setattr("orchestrator.cosim.batch.MIN_LANES", 1)


@pytest.fixture(params=["compiled", "log grows"])
def contacts(request, monkeypatch):
    """The steps that contain crossings are finished by the compiled event code
    (``lane_events``); with "log grows" its event log starts with room for one row, so that
    every such step runs out of room and is done again with more (batch lanes and scalar runs
    alike); the fixture checks that it was."""
    from orchestrator.cosim import integrator, lane_events, lane_kernels

    short = []
    if request.param == "log grows":
        monkeypatch.setattr(lane_events, "ROWS_PER_LANE", 1)
        monkeypatch.setattr(integrator, "_LOG_ROWS", 1)
        finish = lane_kernels.finish_contacts

        def counted(*args):
            done, n = finish(*args)
            short.append(done < len(args[11]))
            return done, n

        monkeypatch.setattr(lane_kernels, "finish_contacts", counted)
    yield request.param
    if request.param == "log grows":
        assert any(short)


def scalar_run(spec) -> RunResult:
    return fw.run_case(spec)


def assert_same_run(ref: RunResult, got: RunResult, exact: bool = False) -> None:
    """``got`` is the scalar run ``ref``: angles to 1e-12 rad, events to 1e-12 s, every other
    channel to 1e-9 relative (aero kernel round-off); ``exact``: every number equal."""
    assert got.outcome == ref.outcome
    assert [(e.axis, e.kind) for e in got.events] == [(e.axis, e.kind) for e in ref.events]
    for a, b in zip(ref.events, got.events):
        assert abs(a.time - b.time) <= 1e-12, (a, b)
        assert b.omega == pytest.approx(a.omega, rel=1e-9, abs=1e-12)
        assert b.energy == pytest.approx(a.energy, rel=1e-9, abs=1e-12)
    for a, b in zip(ref.arrival, got.arrival):
        assert (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-12
    assert set(got.arrays) == set(ref.arrays) == {"t", *CHANNELS}
    for name, x in ref.arrays.items():
        y = got.arrays[name]
        assert y.shape == x.shape and y.dtype == x.dtype and y.flags.c_contiguous, name
        if exact:
            assert np.array_equal(x, y, equal_nan=True), name
        elif name == "theta":
            assert np.abs(x - y).max(initial=0.0) <= 1e-12
        else:
            scale = np.abs(x).max(initial=0.0)
            assert np.allclose(y, x, rtol=1e-9, atol=1e-9 * scale, equal_nan=True), name
    if exact:
        assert [vars(e) for e in got.events] == [vars(e) for e in ref.events]


def _pairs(spec):
    """Three torque pairs around the case's own (Table 3) torques: some deploy, some do not."""
    T1, T2 = spec.drive.axis1.torque, spec.drive.axis2.torque
    return [(T1, T2), (0.6 * T1, 0.6 * T2), (T1 + 6.0, T2 + 6.0)]


@pytest.mark.slow
def test_paper_cases_at_several_torque_pairs_equal_the_scalar_runs(contacts):
    """The 15 paper cases x 3 torque pairs: one batch (one wing) mixing modes and airspeeds."""
    specs = [with_torques(fw.load_case(p), T1, T2) for p in PAPER_CASES
             for T1, T2 in _pairs(fw.load_case(p))]
    got = fw.run_batch(specs)
    outcomes = set()
    for spec, g in zip(specs, got):
        assert_same_run(scalar_run(spec), g)
        assert g.meta["backend"] == "panel"
        outcomes.add(g.outcome)
    assert outcomes == {"deployed", "not deployed by t_end"}


def _random_spec(rng, i: int):
    mode = ["synchronous", "nonfixed-first", "fixed-first"][i % 3]
    drive = {}
    for axis in ("axis1", "axis2"):
        if rng.random() < 0.3:
            drive[axis] = {"law": "dc_motor", "stall_torque": float(rng.uniform(15, 40)),
                           "free_speed": float(rng.uniform(5, 20))}
        else:
            drive[axis] = {"law": "constant", "torque": float(rng.uniform(2, 30))}
    joints = {a: {"axis": ax, "damping": float(rng.choice([0.0, rng.uniform(0, 0.5)])),
                  "friction": float(rng.choice([0.0, rng.uniform(0, 1.0)]))}
              for a, ax in (("axis1", [0.0, 0.0, 1.0]), ("axis2", [0.0, 1.0, 0.0]))}
    air = [{"density": 1.205, "viscosity": 2.593e-5}, {"density": 0.9, "viscosity": 1.9e-5}]
    return with_drive(paper_data(name=f"lane{i}", mode=mode, airspeed=float(rng.uniform(10, 50)),
                                 joints=joints, air=air[i % 2],
                                 gravity=float(rng.choice([9.80665, 0.0])),
                                 time={"t_end": float(rng.choice([0.6, 1.0]))}), drive)


def with_drive(data: dict, drive: dict):
    """The spec of ``data`` with its drive replaced (not merged: the laws have other keys)."""
    return validate_case({**data, "drive": drive}, "test")


@pytest.mark.slow
def test_random_lanes_mixing_modes_airspeeds_air_losses_and_motors_equal_the_scalar_runs(contacts):
    rng = np.random.default_rng(12)
    specs = [_random_spec(rng, i) for i in range(18)]
    got = fw.run_batch(specs)
    for spec, g in zip(specs, got):
        assert_same_run(scalar_run(spec), g)
    assert len({g.outcome for g in got}) >= 2


@pytest.mark.slow
def test_vacuum_and_analytic_lanes_are_the_scalar_runs_bit_for_bit(contacts):
    """No aero kernel: the batch does the scalar arithmetic in another layout, so every number
    (histories, events, energy) is equal, not just close."""
    rng = np.random.default_rng(3)
    specs = [with_torques(fw.load_case(p).with_backend("vacuum"), T1, T2)
             for p in PAPER_CASES for T1, T2 in _pairs(fw.load_case(p))[:2]]
    specs += [with_drive(paper_data(
        name=f"spring{i}", mode=m,
        joints={"axis1": {"axis": [0, 0, 1], "friction": 0.3},
                "axis2": {"axis": [0, 1, 0], "damping": 0.2}},
        backend={"kind": "analytic", "stiffness": [float(rng.uniform(0, 20)), 2.0],
                 "damping": [0.3, float(rng.uniform(0, 1))], "neutral_deg": [30.0, 10.0]}),
        {"axis1": {"law": "constant", "torque": float(rng.uniform(5, 25))},
         "axis2": {"law": "dc_motor", "stall_torque": 30.0, "free_speed": 8.0}})
        for i, m in enumerate(["synchronous", "nonfixed-first", "fixed-first"] * 2)]
    for spec, g in zip(specs, fw.run_batch(specs)):
        assert_same_run(scalar_run(spec), g, exact=True)


def test_unilateral_stops_and_falls_back_are_the_scalar_runs_bit_for_bit(contacts):
    """A non-latching deployed stop (``latch: false``) on axis 1 and a spring backend swinging
    it about 55 deg under a weak drive: the lanes hit, rest on and leave both of its stops (and
    axis 2, released after it, falls back on its stowed stop); every number equals the scalar
    run's."""
    rng = np.random.default_rng(8)
    specs = [with_drive(paper_data(
        name=f"stops{i}", mode=m,
        joints={"axis1": {"axis": [0, 0, 1], "latch": False, "damping": float(0.02 * (i % 2))},
                "axis2": {"axis": [0, 1, 0]}},
        backend={"kind": "analytic", "stiffness": [float(rng.uniform(18, 24)), 0.0],
                 "damping": [0.0, 0.0], "neutral_deg": [55.0, 0.0]},
        time={"t_end": 0.6}),
        {"axis1": {"law": "constant", "torque": 2.0},
         "axis2": {"law": "dc_motor", "stall_torque": float(rng.uniform(50, 70)),
                   "free_speed": 6.0}})
        for i, m in enumerate(["nonfixed-first", "nonfixed-first", "synchronous"] * 3)]
    kinds = set()
    for spec, g in zip(specs, fw.run_batch(specs)):
        assert_same_run(scalar_run(spec), g, exact=True)
        kinds |= {e.kind for e in g.events}
    assert {"stop_high", "stop_low", "latch", "release"} <= kinds, kinds


def lanes_of(specs) -> list[Lane]:
    """The batch lanes of these cases (what run_case would run)."""
    out = []
    for spec in specs:
        s = setup_of(spec)
        out.append(Lane(s.integrator(), s.backend, s.time, s.coupling))
    return out


class _Pressing:
    """A backend pressing axis 2 down with a constant moment [N*m] (positive: towards
    deployment)."""

    name = "pressing"

    def __init__(self, q2: float):
        self.q2 = q2

    def hinge_moments(self, t, theta, omega, acc):
        return (0.0, self.q2)


def test_an_axis_chattering_on_its_stop_fails_its_run_instead_of_hanging(contacts):
    """1e7 N*m on axis 2 (below MAX_HINGE_MOMENT) presses axis 1 onto its stowed stop through
    the inertial coupling so hard that the stop's release test and the acceleration disagree at
    round-off level: the axis would touch the stop ~1e18 times a step. The scalar run fails
    with the chatter reason within one step; the batch lane fails with the same words and
    events, its neighbours (a moderate moment) are their scalar runs."""
    from orchestrator.cosim.integrator import MAX_CONTACTS_PER_STEP
    from orchestrator.cosim.loop import run

    good, bad = lanes_of([vacuum_case("synchronous", 14.0, 9.0)] * 2)
    chatter = Lane(bad.integrator, _Pressing(1e7), bad.time)
    calm = Lane(good.integrator, _Pressing(1e3), good.time)
    ref = run(chatter.integrator, chatter.backend, chatter.time)
    assert ref.outcome.startswith("failed: axis 1 chatters on its stop low: more than 1000 "
                                  "contacts in the step from t="), ref.outcome
    assert len(ref.events) > MAX_CONTACTS_PER_STEP
    got = list(run_lanes([calm, chatter, calm]))
    assert_same_run(ref, got[1], exact=True)
    alone = run(calm.integrator, calm.backend, calm.time)
    assert_same_run(alone, got[0], exact=True)
    assert_same_run(alone, got[2], exact=True)


def test_a_failing_lane_fails_alone_and_its_neighbours_are_bit_identical():
    """A panel lane whose airspeed is nan (which a spec refuses) in the batch kernel's call:
    non-finite moments at step 0, as in the scalar loop; the panel lanes around it are
    bit-identical to the batch without it."""
    from orchestrator.cosim.panel_backend import PanelBackend

    specs = [fw.load_case(p) for p in PAPER_CASES[::3]]
    good = lanes_of(specs)
    base = good[-1]
    pb = base.backend
    nan_air = PanelBackend(pb.chain, pb.model, math.nan, pb.rho, pb.mu)
    bad_integ = base.integrator
    bad = Lane(bad_integ, nan_air, base.time)
    with_bad = list(run_lanes(good[:2] + [bad] + good[2:]))
    without = list(run_lanes(good))
    failed = with_bad.pop(2)
    ref = run(bad_integ, nan_air, base.time)
    assert ref.outcome.startswith("failed: backend 'panel' returned non-finite hinge moments")
    assert failed.outcome == ref.outcome
    assert_same_run(ref, failed, exact=True)
    for a, b in zip(without, with_bad):
        assert_same_run(a, b, exact=True)
    assert len(without) == 5


@pytest.mark.parametrize("how", ["raise", "nan", "huge"])
def test_a_custom_backend_that_fails_fails_its_lane_only(how):
    """Backends the batch does not know are called lane by lane (their own hinge_moments)."""
    specs = [vacuum_case(m, 14.0, 9.0) for m in ("synchronous", "nonfixed-first")]
    lanes = lanes_of(specs)
    flaky = Lane(lanes[0].integrator, _Failing(10, how), lanes[0].time)
    got = list(run_lanes([lanes[0], flaky, lanes[1]]))
    ref = run(lanes[0].integrator, _Failing(10, how), lanes[0].time)
    assert ref.outcome.startswith("failed: backend 'flaky'")
    assert_same_run(ref, got[1], exact=True)
    for lane, g in zip(lanes, (got[0], got[2])):
        assert_same_run(run(lane.integrator, lane.backend, lane.time), g, exact=True)


def test_energy_balance_of_latching_lanes_in_one_batch():
    """test_dynamics' audit on batch lanes: drive work = change of mechanical energy + latch
    losses, for each mode, to the integrator accuracy."""
    specs = [vacuum_case("synchronous", 13.0, 8.0), vacuum_case("nonfixed-first", 15.0, 15.0),
             vacuum_case("fixed-first", 15.0, 15.0, time={"t_end": 1.5})]
    for r in fw.run_batch(specs):
        a = r.arrays
        lost = sum(e.energy for e in r.events)
        work = a["work_drive"][-1].sum()
        assert r.deployed and lost > 1.0
        assert a["energy"][-1] - a["energy"][0] - work + lost == pytest.approx(0.0,
                                                                              abs=1e-6 * work)


def test_energy_audit_damper_dissipation_on_batchlanes_of():
    """test_coupling's audit: dampers only, gravity on, from a pose at rest with both joints
    free: -(work of the hinge moments) = E(0) - E(end) to 1e-6; explicit lanes are batched,
    the implicit lane runs in the scalar loop inside the same call."""
    dyn = FullDynamics.from_chain(chain_of(paper_spec(gravity=9.81)))
    wide = Joint(stowed=-3.0, deployed=3.0)
    integ = ChainIntegrator(dyn, (wide, wide), (DriveLaw("constant"), DriveLaw("constant")),
                            Mode.SYNCHRONOUS)
    start = ChainState(y=(0.5, 0.8, 0.0, 0.0) + (0.0,) * 6,
                       status=[JointStatus.FREE, JointStatus.FREE])
    lanes = [Lane(integ, AnalyticBackend(damping=c), TimeSettings(dt=0.002, t_end=1.0),
                  CouplingSettings(scheme=scheme), initial=start)
             for c, scheme in (((0.4, 0.05), "explicit"), ((0.2, 0.1), "explicit"),
                               ((0.4, 0.05), "implicit"))]
    results = list(run_lanes(lanes))
    for r in results:
        a = r.arrays
        dissipated = -a["work_aero"][-1].sum()
        lost = a["energy"][0] - a["energy"][-1]
        assert dissipated > 0.1
        assert abs(dissipated - lost) / lost < 1e-6
    assert start.y == (0.5, 0.8, 0.0, 0.0) + (0.0,) * 6 and not start.events  # not mutated
    for lane, r in zip(lanes, results):
        assert_same_run(run(lane.integrator, lane.backend, lane.time, lane.coupling,
                            initial=replace(start, status=list(start.status), events=[])),
                        r, exact=True)


def test_latch_events_on_batchlanes_of():
    """test_dynamics' latch checks in one batch: the NF-F first latch at the analytic time
    sqrt(2 I theta / T) (no gravity), and the second axis released at the first latch."""
    exact = vacuum_case("nonfixed-first", T1=6.0, T2=0.0, gravity=0.0,
                        time={"dt": 0.002, "t_max": 1.0, "t_end": 0.8})
    stepwise = [vacuum_case(m, 15.0, 15.0, time={"t_end": 1.5})
                for m in ("nonfixed-first", "fixed-first")]
    r0, *rs = fw.run_batch([exact, *stepwise])
    I_axis = chain_of(exact).mass_matrix(np.zeros(2))[0, 0]
    t_latch = math.sqrt(2 * I_axis * (math.pi / 2) / 6.0)
    latch = [e for e in r0.events if e.kind == "latch" and e.axis == 0][0]
    assert latch.time == pytest.approx(t_latch, abs=1e-9)
    assert latch.omega == pytest.approx(6.0 * t_latch / I_axis, rel=1e-9)
    for r, (first, second) in zip(rs, ((0, 1), (1, 0))):
        latch = [e for e in r.events if e.kind == "latch" and e.axis == first][0]
        release = [e for e in r.events if e.kind == "release" and e.axis == second][0]
        assert release.time == latch.time
        held = r.arrays["t"] <= latch.time
        assert np.all(r.arrays["theta"][held, second] == 0.0)
        assert np.all(r.arrays["joint_status"][held, second] == JointStatus.HELD)
        assert r.deployed


@pytest.mark.slow
def test_deploy_outcomes_are_the_scalar_runs_outcomes():
    """What the min-torque search needs, against scalar runs to t_max at the same torques."""
    pairs = [(18.0, 2.0), (10.0, 2.0), (30.0, 30.0), (5.0, 20.0), (0.0, 0.0), (25.0, 6.0)]
    for name in ("synchronous_40", "nonfixed_first_30"):
        spec = fw.load_case(PAPER_DIR / f"{name}.yaml")
        o = fw.deploy_outcomes(spec, pairs, t_end=spec.time.t_max)
        assert isinstance(o, fw.Outcomes) and len(o) == len(pairs) and o.deployed.dtype == bool
        setup = setup_of(spec)
        time = replace(setup.time, t_end=spec.time.t_max)
        for k, (T1, T2) in enumerate(pairs):
            r = run(setup.integrator(with_torques(spec, T1, T2)), setup.backend, time)
            assert o.outcome[k] == r.outcome and o.deployed[k] == r.deployed
            assert not o.failed[k]
            for a, b in zip(r.arrival, o.arrival[k]):
                assert (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-12
            assert (math.isnan(r.deploy_time) and math.isnan(o.deploy_time[k])) or \
                abs(r.deploy_time - o.deploy_time[k]) <= 1e-12
            furthest = np.degrees(np.nanmax(r.arrays["theta"], axis=0))
            assert np.abs(o.furthest_deg[k] - furthest).max() <= 1e-9
        assert 0 < o.deployed.sum() < len(pairs)
    # t_end cuts the runs: nothing deploys within 0.1 s
    short = fw.deploy_outcomes(spec, pairs, t_end=0.1)
    assert not short.deployed.any() and np.isnan(short.deploy_time).all()
    with pytest.raises(ValueError, match="finite"):
        fw.deploy_outcomes(spec, [(math.nan, 1.0)])


@pytest.mark.slow
def test_run_batch_keeps_the_order_groups_by_wing_and_writes_the_same_hdf5(tmp_path):
    """Panel, vacuum, analytic and implicit cases interleaved, and a spec file: one result per
    spec in order, each the scalar run's; the HDF5 files of both are the same."""
    implicit = paper_spec(name="imp", backend={"kind": "analytic", "damping": [0.3, 0.1]},
                          coupling={"scheme": "implicit"})
    specs = [fw.load_case(PAPER_CASES[0]), vacuum_case("synchronous", 13.0, 8.0), implicit,
             paper_spec(name="spring", backend={"kind": "analytic", "stiffness": [5.0, 1.0]}),
             PAPER_CASES[7]]
    got = fw.run_batch(specs)
    assert len(got) == len(specs)
    for i, (spec, g) in enumerate(zip(specs, got)):
        spec = fw.load_case(spec) if isinstance(spec, Path) else spec
        ref = scalar_run(spec)
        assert_same_run(ref, g, exact=spec.backend.kind != "panel")
        assert g.meta == ref.meta
        write_run(tmp_path / f"s{i}.h5", spec, ref, backend=spec.backend.kind)
        write_run(tmp_path / f"b{i}.h5", spec, g, backend=spec.backend.kind)
        with h5py.File(tmp_path / f"s{i}.h5") as fs, h5py.File(tmp_path / f"b{i}.h5") as fb:
            (gs,), (gb,) = fs["cases"].values(), fb["cases"].values()
            assert sorted(gs) == sorted(gb) and sorted(gs.attrs) == sorted(gb.attrs)
            for k in gs:
                assert gs[k].shape == gb[k].shape and gs[k].dtype == gb[k].dtype, k
                assert _plain_attrs(gs[k]) == _plain_attrs(gb[k]), k
                assert _scales(gs[k]) == _scales(gb[k]), k



def test_panel_lanes_of_different_wings_share_a_batch_and_are_the_scalar_runs(contacts):
    """Panel cases whose chords, masses and modes differ have one batch key (the lattice, not
    the planform, is shared) and run as one batch of several wing models; each lane is its
    scalar run. A surrogate case keeps its planform in the key (its table is one wing's)."""
    from orchestrator.app.batch import batch_key
    from orchestrator.cosim.lane_backends import lane_backend

    specs = []
    for i, (chord, mode) in enumerate([(0.2, "synchronous"), (0.25, "nonfixed-first"),
                                       (0.2, "fixed-first"), (0.225, "synchronous")]):
        specs.append(paper_spec(name=f"w{i}", mode=mode, airspeed=20.0 + 10 * i,
                                wing={"planform": {"root_chord": chord, "tip_chord": chord}},
                                plate={"mass": 0.3 + 0.1 * i}))
    assert len({batch_key(s) for s in specs}) == 1
    evaluator = lane_backend([lane.backend for lane in lanes_of(specs)])
    assert len(evaluator.kernels) == 3       # the two 0.2 m wings share their model
    for spec, got in zip(specs, fw.run_batch(specs)):
        assert_same_run(scalar_run(spec), got)
    surrogate = [paper_spec(backend={"kind": "surrogate", "file": "table.h5"},
                            wing={"planform": {"root_chord": c, "tip_chord": c}})
                 for c in (0.2, 0.25)]
    assert batch_key(surrogate[0]) != batch_key(surrogate[1])


_SCALE_ATTRS = {"DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME"}


def _plain_attrs(d: h5py.Dataset) -> dict:
    """A dataset's attributes without the dimension-scale bookkeeping (object references,
    which differ from file to file)."""
    return {k: v for k, v in d.attrs.items() if k not in _SCALE_ATTRS}


def _scales(d: h5py.Dataset) -> list[list[str]]:
    """The names of the dimension scales attached to each dimension of ``d``."""
    return [[s.name for s in dim.values()] for dim in d.dims]


def test_chunks_are_sized_from_the_memory_limit_and_do_not_change_the_results():
    """Chunks of 1, 2 or all lanes give the same numbers; lanes are consumed one chunk at a
    time (a generator of lanes is never held whole)."""
    specs = [vacuum_case(m, 14.0 + i, 9.0) for i, m in
             enumerate(["synchronous", "nonfixed-first", "fixed-first", "synchronous"])]
    lanes = lanes_of(specs)
    rows = round(lanes[0].time.t_end / lanes[0].time.dt) + 1
    one = lanes_per_chunk(lanes[0], 1)
    assert one == 1 and lanes_per_chunk(lanes[0], 10 ** 12) == 4096
    # lane objects, vacuum, history: per row the 14 floats of the state, the joint states and
    # the hinge moments (the rest of a row is computed when the results are taken)
    per_lane = LANE_BYTES + 2000 + rows * 14 * 8
    assert lanes_per_chunk(lanes[0], 2 * 10 ** 6) == 2 * 10 ** 6 // per_lane == 28
    assert lanes_per_chunk(lanes[0], 2 * 10 ** 6, record=False) == 142  # no history buffer
    panel = lanes_of([fw.load_case(PAPER_CASES[0])])[0]   # 40 strips: the kernel's 16 kB
    assert lanes_per_chunk(panel, 2 * 10 ** 6) == 2 * 10 ** 6 // (per_lane + 16_000)
    reference = list(run_lanes(lanes))
    pulled = []

    def generate():
        for lane in lanes:
            pulled.append(lane)
            yield lane

    two = 2 * per_lane + 10
    it = run_lanes(generate(), memory_limit=two)
    first = next(it)
    assert len(pulled) == 2  # one chunk of two lanes, not the four
    results = [first, *it]
    for a, b in zip(reference, results):
        assert_same_run(a, b, exact=True)
    for a, b in zip(reference, run_lanes(lanes, memory_limit=1)):
        assert_same_run(a, b, exact=True)


@pytest.mark.slow
def test_a_25000_lane_request_stays_within_the_memory_limit():
    """deploy_outcomes of 25,000 torque pairs (vacuum, 5 steps) with a 1 MB working-memory
    limit: the peak traced allocation stays below the limit plus the outputs (~100 B/lane).
    Measured after a first small call: the first call in a process loads the kernels and the
    modules it needs (~15 MB, kept, once), which is no part of a chunk's working memory."""
    n, limit = 25_000, 2 ** 20
    spec = vacuum_case("synchronous", 10.0, 5.0)
    pairs = np.column_stack((np.linspace(0.0, 40.0, n), np.full(n, 5.0)))
    fw.deploy_outcomes(spec, pairs[:50], t_end=0.01, memory_limit=limit)
    tracemalloc.start()
    try:
        o = fw.deploy_outcomes(spec, pairs, t_end=0.01, memory_limit=limit)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < limit + 100 * n, peak
    assert len(o) == n and not o.deployed.any()
    for k in (0, n // 2, n - 1):   # lanes from the first, a middle and the last chunk
        s = setup_of(with_torques(spec, *pairs[k]))
        r = run(s.integrator(), s.backend, replace(s.time, t_end=0.01))
        assert o.outcome[k] == r.outcome
        assert np.array_equal(o.furthest_deg[k], np.degrees(r.arrays["theta"].max(axis=0)))


def test_lanes_need_one_dt():
    a, b = lanes_of([vacuum_case("synchronous", 14.0, 9.0),
                   vacuum_case("synchronous", 14.0, 9.0, time={"dt": 0.001})])
    with pytest.raises(ValueError, match="same dt"):
        list(run_lanes([a, b]))


def test_integrator_of_matches_lane_integrator_built_by_deploy_outcomes():
    """deploy_outcomes builds its integrators without re-validating specs: the same drives,
    joints and mode as integrator_of(with_torques(spec, T1, T2))."""
    spec = fw.load_case(PAPER_CASES[3])
    a = integrator_of(with_torques(spec, 12.5, 3.25))
    assert a.drives == (DriveLaw("constant", 12.5), DriveLaw("constant", 3.25))
    assert a.joints == integrator_of(spec).joints and a.mode == Mode(spec.mode)
    assert time_of(spec).t_end == spec.time.end


def test_outcomes_of_nolanes_of():
    o = lane_outcomes([])
    assert len(o) == 0 and o.arrival.shape == (0, 2) and o.furthest_deg.shape == (0, 2)
    assert VacuumBackend().name == "vacuum"


@pytest.mark.slow
def test_small_batches_run_in_the_scalar_loop(monkeypatch):
    """Below MIN_LANES explicit lanes a chunk is run lane by lane: the scalar results exactly,
    panel lanes included (a batch would differ by the kernels' round-off)."""
    monkeypatch.setattr("orchestrator.cosim.batch.MIN_LANES", 4)
    specs = [fw.load_case(p) for p in PAPER_CASES[:3]]
    for spec, g in zip(specs, fw.run_batch(specs)):
        assert_same_run(scalar_run(spec), g, exact=True)


def test_lanes_of_the_papers_printed_equations_equal_the_scalar_runs():
    """``dynamics: paper`` (the printed Eqs. (13), stepwise modes): lanes with other gravity
    stack the model's coefficients per lane; the vacuum lanes are exact."""
    specs = [paper_spec(name=f"p{i}", dynamics="paper", mode=m, gravity=g,
                        backend={"kind": "vacuum"})
             for i, (m, g) in enumerate([("nonfixed-first", 9.80665), ("nonfixed-first", 3.0),
                                         ("fixed-first", 9.80665), ("fixed-first", 0.0)])]
    got = fw.run_batch(specs)
    for spec, g in zip(specs, got):
        assert_same_run(scalar_run(spec), g, exact=True)


def test_lanes_from_initial_states_equal_the_scalar_runs_from_them():
    """``Lane(initial=...)``: a lane that starts deployed (both arrivals set) takes its first
    step as the scalar loop does (it leaves after it, or at once if it has no step), and lanes
    started moving, near or past a latch are the scalar runs from the same states."""
    deg = math.pi / 180
    rest = (0.0,) * 6
    starts = [
        ChainState(y=(90 * deg, 90 * deg, 0.0, 0.0, *rest),
                   status=[JointStatus.LATCHED, JointStatus.LATCHED], arrival=[0.1, 0.2]),
        ChainState(y=(45 * deg, 10 * deg, 2.0, 1.0, *rest),
                   status=[JointStatus.FREE, JointStatus.FREE]),
        ChainState(y=(89.99 * deg, 0.0, 5.0, 0.0, *rest),
                   status=[JointStatus.FREE, JointStatus.HELD]),
        ChainState(y=(95 * deg, 0.0, 1.0, 0.0, *rest), status=[JointStatus.FREE, JointStatus.HELD]),
    ]
    lane = lanes_of([vacuum_case("nonfixed-first", 14.0, 9.0)])[0]
    one_step = replace(lane.time, t_end=lane.time.dt)
    no_step = replace(lane.time, t_end=0.4 * lane.time.dt)
    lanes = [Lane(lane.integrator, lane.backend, time, initial=st)
             for st in starts for time in (lane.time, one_step)]
    lanes.append(Lane(lane.integrator, lane.backend, no_step, initial=starts[0]))

    def fresh(st):
        return ChainState(y=st.y, status=list(st.status), arrival=list(st.arrival))

    got = list(run_lanes(lanes))
    outcomes = lane_outcomes(lanes)
    for k, (la, g) in enumerate(zip(lanes, got)):
        ref = run(la.integrator, la.backend, la.time, initial=fresh(la.initial))
        assert_same_run(ref, g, exact=True)
        assert outcomes.outcome[k] == ref.outcome
    assert len(got[0].arrays["t"]) == 2 and got[0].deployed
    assert len(got[-1].arrays["t"]) == 1 and got[-1].deployed


def test_the_printed_equations_with_the_plate_cg_on_axis_2_are_refused_not_divided_by_zero():
    """``dynamics: paper`` with H2 = 0 has M22 = 0 (stepwise modes): the scalar loop raised
    ZeroDivisionError when axis 2 was released while a batch lane diverged to nan; both refuse
    the case now, with one reason."""
    spec = paper_spec(mode="nonfixed-first", dynamics="paper", plate={"cg": [0.0, 0.0, 0.0]},
                      backend={"kind": "vacuum"})
    for go in (fw.run_case, lambda s: fw.run_batch([s, s])):
        with pytest.raises(SpecError, match="plate CG off axis 2"):
            go(spec)
