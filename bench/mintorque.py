"""Benchmark: the feasibility map of a case against a brute-force grid at the same resolution.

For each case: the runs the map needed and its wall time, and the runs a brute-force grid at the
map's lattice unit over [0, cap]^2 would need. The brute force's cost is not run (1.6 million
runs); its per-run cost is measured in this run on a random sample of the same case's pairs, so
the quoted time ratio compares like with like (the brute force batched 256 lanes wide).

    python bench/mintorque.py            # synchronous 40 and 50, nonfixed-first 40, fixed-first 50
    python bench/mintorque.py --all      # the 15 paper cases
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.app.mintorque import _Evaluator, search  # noqa: E402
from orchestrator.io.spec import load_case  # noqa: E402

PAPER = Path(__file__).resolve().parents[1] / "cases" / "paper"
DEFAULT = ["synchronous_40", "synchronous_50", "nonfixed_first_40", "fixed_first_50"]


def per_run_cost(spec, cap: float, n: int = 256, seed: int = 1) -> float:
    """Mean wall time [s] of one run at uniformly random pairs in [0, cap]^2, as one batch of
    ``n`` lanes (what a brute-force grid, batched as widely, would pay per point)."""
    ev = _Evaluator(spec)
    pairs = np.random.default_rng(seed).uniform(0.0, cap, size=(n, 2))
    t0 = time.perf_counter()
    ev.batch(pairs)
    return (time.perf_counter() - t0) / n


def main() -> None:
    names = sorted(p.stem for p in PAPER.glob("*_[0-9]*.yaml")) if "--all" in sys.argv \
        else DEFAULT
    print(f"{'case':20s} {'runs':>6s} {'wall s':>7s} {'s/run':>7s} {'unit':>6s} "
          f"{'brute runs':>11s} {'brute h':>8s} {'runs ratio':>10s} {'time ratio':>10s}")
    tot_runs = tot_wall = 0.0
    for name in names:
        spec = load_case(PAPER / f"{name}.yaml")
        t0 = time.perf_counter()
        res = search(spec)
        wall = time.perf_counter() - t0
        cost = per_run_cost(spec, res.cap)
        brute = (round(res.cap / res.tol) + 1) ** 2
        print(f"{name:20s} {res.evaluations:6d} {wall:7.1f} {wall / res.evaluations:7.4f} "
              f"{res.tol:6.3f} {brute:11d} {brute * cost / 3600:8.1f} "
              f"{brute / res.evaluations:10.0f} {brute * cost / wall:10.0f}")
        tot_runs += res.evaluations
        tot_wall += wall
    print(f"mean per case: {tot_runs / len(names):.0f} runs, {tot_wall / len(names):.1f} s "
          "(one core)")


if __name__ == "__main__":
    main()
