"""Benchmark: batched co-simulation against the scalar loop, in this run, on this machine.

Lanes are deployments of the paper's synchronous 40 m/s case at constant torque pairs drawn
(seeded) from T1 in [5, 30], T2 in [0, 10] N*m, about half of which deploy within 1 s (runs end
at t_max = 1 s or on deployment). For N = 1, 16, 256 and 1024 lanes the batch is timed

* ``record``: ``run_lanes`` (full histories, as ``run_batch`` returns them) and
* ``outcome``: ``deploy_outcomes`` (no histories; what a feasibility map needs),

and the scalar loop (``orchestrator.cosim.loop.run``) is timed on 32 of the same lanes. Reported:
the cost per lane-step (time / lane-steps simulated) and the time per deployment, with the
speed-up over the scalar loop (ratios of the figures measured here; times are CPU times of this
process, each the best of ``BENCH_REPEATS`` runs, default 5). The scalar loop is timed again
right before every batch run, and a row's speed-up is the median over its repeats of the ratio
of the two runs of a repeat. The repeats are rounds over all rows, so that each row is sampled
across the whole run: a shared machine's speed drifts by tens of percent in phases of seconds
to a minute, and a row timed within one phase, a reference measured once at the start, or the
best of each side taken apart would carry that drift into the ratios. Targets:
>= 10x per deployment at N >= 256 with the panel backend, >= 30x with the surrogate.

Next to each row's per-lane-step time the bench prints a floor and the fraction of the
lane-step it is (``floor``, ``of step``). The floor is what every lane-step has to compute,
timed alone on N lanes in the states of a deployment (the rows of one scalar run of the
first torque pair with their joint states, tiled to N lanes, the first and last tenth left
out): the backend's batch evaluation of the hinge moments
(``orchestrator.cosim.lane_backends.lane_backend(...).moments``; the panel: kinematics, forms,
strip blend, projection) plus the compiled chain step (``LaneIntegrator.advance``, RK4 of the
dynamics), each the best of ``BENCH_REPEATS`` calls. What the lane-step costs beyond it is the
engine around the kernels: the coupling loop's bookkeeping, contacts, recording, lanes
leaving the batch. A fraction near 1 leaves only faster kernels as a way to speed up.

Small batches (fewer than ``orchestrator.cosim.batch.min_lanes`` lanes) normally run in the
scalar loop; here every N takes the batch path, to show where it pays. BLAS threads are pinned
to one (``OPENBLAS_NUM_THREADS=1`` unless set): on a shared 2-core machine OpenBLAS's threads
spin against the other processes and slow the panel kernel ~5x.

    python bench/batch.py            # panel, then surrogate (a small grid is built first, ~1 s)
    python bench/batch.py S.h5       # surrogate from an existing file of the paper wing
    python bench/batch.py --panel    # panel only
    python bench/batch.py --surrogate S.h5    # surrogate only
    BENCH_SIZES=256,1024 python bench/batch.py    # other lane counts
    BENCH_SEPARATED=planform python bench/batch.py --panel   # the panel model's other law
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.app.outcomes import deploy_outcomes  # noqa: E402
from orchestrator.app.surfaces import with_torques  # noqa: E402
from orchestrator.cosim import batch as batch_module  # noqa: E402
from orchestrator.cosim.batch import Lane, run_lanes  # noqa: E402
from orchestrator.cosim.loop import run  # noqa: E402
from orchestrator.io.build import setup_of  # noqa: E402
from orchestrator.io.spec import CaseSpec, load_case, load_cases  # noqa: E402
from surrogate.plugin import SurrogateBackendSpec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "cases" / "paper"
SIZES = tuple(int(x) for x in os.environ.get("BENCH_SIZES", "1,16,256,1024").split(","))
N_SCALAR = 32
#: every time is the best of this many runs (the machine is shared: the other processes only
#: ever add time), every speed-up the median of as many paired ratios
REPEATS = int(os.environ.get("BENCH_REPEATS", "5"))


def clock() -> float:
    """CPU time of this process [s] (user + system): what the batch costs, which the other
    processes of a shared machine do not inflate the way they inflate wall time (BLAS is pinned
    to one thread, so CPU time is not spread over threads either)."""
    return time.process_time()


def torque_pairs(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack((rng.uniform(5.0, 30.0, n), rng.uniform(0.0, 10.0, n)))


def lanes_of(spec: CaseSpec, pairs: np.ndarray) -> list[Lane]:
    out = []
    for T1, T2 in pairs:
        s = setup_of(with_torques(spec, T1, T2))
        out.append(Lane(s.integrator(), s.backend, s.time, s.coupling))
    return out


def scalar(spec: CaseSpec, pairs: np.ndarray) -> tuple[float, float]:
    """(s per deployment, s per step) of the scalar loop over these pairs."""
    lanes = lanes_of(spec, pairs)
    steps, t0 = 0, clock()
    for la in lanes:
        r = run(la.integrator, la.backend, la.time, la.coupling)
        steps += len(r.arrays["t"]) - 1
    wall = clock() - t0
    return wall / len(lanes), wall / steps


def batch(spec: CaseSpec, pairs: np.ndarray, mode: str) -> tuple[float, float]:
    """(s per deployment, s per lane-step) of the batch over these pairs."""
    if mode == "record":
        lanes = lanes_of(spec, pairs)
        t0 = clock()
        results = list(run_lanes(lanes))
        wall = clock() - t0
        steps = sum(len(r.arrays["t"]) - 1 for r in results)
    else:
        t0 = clock()
        o = deploy_outcomes(spec, pairs)
        wall = clock() - t0
        dt = spec.time.dt
        end = np.where(o.deployed, o.deploy_time, spec.time.end)
        steps = int(np.ceil(end / dt - 1e-9).sum())
    return wall / len(pairs), wall / steps


def floor(spec: CaseSpec, pairs: np.ndarray) -> float:
    """The floor of a lane-step [s] on ``len(pairs)`` lanes (see the module docstring)."""
    from orchestrator.cosim.lane_backends import lane_backend
    from orchestrator.cosim.lanes import LaneIntegrator

    first = lanes_of(spec, pairs[:1])[0]
    rows = run(first.integrator, first.backend, first.time, first.coupling).arrays
    keep = slice(len(rows["t"]) // 10, len(rows["t"]) - len(rows["t"]) // 10)
    n = len(pairs)
    pick = np.resize(np.arange(len(rows["t"]))[keep], n)
    lanes = lanes_of(spec, pairs)
    Y = np.zeros((10, n))
    Y[:2], Y[2:4] = rows["theta"][pick].T, rows["omega"][pick].T
    S = np.ascontiguousarray(rows["joint_status"][pick].T, dtype=np.int8)
    evaluator = lane_backend([la.backend for la in lanes])
    integ = LaneIntegrator([la.integrator for la in lanes])
    ids, dt = np.arange(n), spec.time.dt
    best_q = best_step = math.inf
    for _ in range(REPEATS):
        t0 = clock()
        Q = np.array(evaluator.moments(ids, 0.5, Y, None)[0], dtype=float)
        t1 = clock()
        integ.advance(Y.copy(), S.copy(), np.full((2, n), math.nan), [[] for _ in range(n)],
                      0.5, dt, Q)
        t2 = clock()
        best_q, best_step = min(best_q, t1 - t0), min(best_step, t2 - t1)
    return (best_q + best_step) / n


def report(label: str, spec: CaseSpec) -> None:
    pairs = torque_pairs(max(SIZES))
    setup_of(spec)  # build (and cache) the backend's model outside the timings
    scalar(spec, pairs[:2])
    for mode in ("record", "outcome"):   # load (or compile) the kernels outside the timings
        batch(spec, pairs[:2], mode)
    print(f"\n{label}: the scalar loop over {N_SCALAR} lanes, timed before each batch run; "
          f"{REPEATS} rounds over all rows", flush=True)
    rows = [(n, mode) for n in SIZES for mode in ("record", "outcome")]
    runs: dict[tuple[int, str], list] = {row: [] for row in rows}
    for _ in range(REPEATS):   # rounds: a row's repeats are spread over the whole run
        for n, mode in rows:
            runs[n, mode].append((scalar(spec, pairs[:N_SCALAR]), batch(spec, pairs[:n], mode)))
    floors = {n: floor(spec, pairs[:n]) for n in SIZES}
    print(f"{'N':>6} {'mode':>8} {'us/lane-step':>13} {'floor us':>9} {'of step':>8} "
          f"{'ms/deployment':>14} {'scalar us/step':>15} {'scalar ms/dep':>14} {'speed-up':>9}")
    for (n, mode), pairs_run in runs.items():
        per_dep, per_step = min((r[0] for r in pairs_run), key=lambda r: r[0])
        d, s = min((r[1] for r in pairs_run), key=lambda r: r[0])
        ratio = float(np.median([sc[0] / ba[0] for sc, ba in pairs_run]))
        print(f"{n:>6} {mode:>8} {s * 1e6:>13.2f} {floors[n] * 1e6:>9.2f} "
              f"{floors[n] / s:>7.0%} {d * 1e3:>14.3f} {per_step * 1e6:>15.1f} "
              f"{per_dep * 1e3:>14.2f} {ratio:>8.1f}x")


def surrogate_spec(spec: CaseSpec, path: Path) -> CaseSpec:
    data = spec.model_dump(mode="json")
    data["backend"] = {"kind": "surrogate", "file": str(path)}
    return CaseSpec.model_validate(data)


def main() -> None:
    args = sys.argv[1:]
    # time the batch path at every N (small batches default to the scalar loop)
    batch_module.MIN_LANES = SurrogateBackendSpec.MIN_BATCH_LANES = 1
    print(f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}; lanes: synchronous 40 m/s, "
          "T1 ~ U(5, 30), T2 ~ U(0, 10) N*m, t_end = t_max = 1 s; times: best of "
          f"{REPEATS} runs, speed-ups: median of {REPEATS} paired ratios; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    spec = load_case(PAPER / "synchronous_40.yaml")
    law = os.environ.get("BENCH_SEPARATED")
    if law:   # backend.separated of the panel lanes
        spec = spec.replace(**{"backend.separated": law})
        print(f"panel separated-flow law: {law}")
    if "--surrogate" not in args:
        report("panel", spec)
    if "--panel" in args:
        return
    files = [a for a in args if not a.startswith("--")]
    with tempfile.TemporaryDirectory() as tmp:
        if files:
            path = Path(files[0])
        else:
            from surrogate.build import build

            path = Path(tmp) / "small.h5"
            t0 = time.perf_counter()
            build(load_cases(PAPER / "study.yaml"), counts=(9, 9, 13, 13), workers=2).save(path)
            print(f"\nbuilt a 9 x 9 x 13 x 13 surrogate in {time.perf_counter() - t0:.1f} s "
                  "(the lookup costs the same on any grid)")
        report("surrogate", surrogate_spec(spec, path))


if __name__ == "__main__":
    main()
