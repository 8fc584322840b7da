"""Benchmark: a 1-s vacuum deployment run (500 coupling steps of 0.002 s).

Prints the median wall time of one run and the cost per step (the coupling loop in Python, each
step compiled: ``ChainIntegrator`` runs the batch lanes' step on one lane), and, in the same
process, the cost of one evaluation of the dynamics terms M(q), h and G: our exact
trigonometric coefficients against a baseline that forms them from the general Jacobians at
every call (what a straightforward numpy implementation does; an RK4 step takes four).
Target: <= 10 ms per 1-s run.

    python bench/dynamics.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.cosim.backends import VacuumBackend  # noqa: E402
from orchestrator.cosim.loop import TimeSettings, run  # noqa: E402
from orchestrator.io.build import chain_of, integrator_of  # noqa: E402
from orchestrator.io.spec import load_case  # noqa: E402

CASE = Path(__file__).resolve().parents[1] / "cases" / "paper" / "fixed_first_10.yaml"


class JacobianDynamics:
    """Baseline: M from Chain.mass_matrix, M' and G by central differences, every call."""

    def __init__(self, chain, eps=1e-6):
        self.chain, self.eps = chain, eps

    def terms(self, t1, t2, w1, w2):
        c, e = self.chain, self.eps
        q = np.array([t1, t2])
        M = c.mass_matrix(q)
        dM = (c.mass_matrix(q + [e, 0]) - c.mass_matrix(q - [e, 0])) / (2 * e)
        G1 = (c.potential_energy(q + [e, 0]) - c.potential_energy(q - [e, 0])) / (2 * e)
        G2 = (c.potential_energy(q + [0, e]) - c.potential_energy(q - [0, e])) / (2 * e)
        b1 = -0.5 * dM[1, 1] * w2 * w2 + G1
        b2 = dM[0, 1] * w1 * w1 + dM[1, 1] * w1 * w2 + G2
        return M[0, 0], M[0, 1], M[1, 1], b1, b2

    def energy_and_gravity(self, t1, t2, w1, w2):
        q = np.array([t1, t2])
        w = np.array([w1, w2])
        _, _, _, G1, G2 = self.terms(t1, t2, 0.0, 0.0)
        return 0.5 * w @ self.chain.mass_matrix(q) @ w + self.chain.potential_energy(q), G1, G2


def median_run_time(integ, repeats: int) -> tuple[float, int]:
    times, steps = [], 0
    ts = TimeSettings(dt=0.002, t_max=1.0, t_end=1.0)
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = run(integ, VacuumBackend(), ts)
        times.append(time.perf_counter() - t0)
        steps = len(res.arrays["t"]) - 1
    return statistics.median(times), steps


def median_call_time(dynamics, states: np.ndarray, repeats: int) -> float:
    """Median over ``repeats`` of the mean time [s] of one ``terms`` call over ``states``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for t1, t2, w1, w2 in states:
            dynamics.terms(t1, t2, w1, w2)
        times.append((time.perf_counter() - t0) / len(states))
    return statistics.median(times)


def main() -> None:
    # a 1-s run that does not latch early: small torques, fixed-first (both steps exercised)
    spec = load_case(CASE)
    spec = spec.model_validate({**spec.model_dump(), "drive": {
        "axis1": {"law": "constant", "torque": 9.0}, "axis2": {"law": "constant", "torque": 0.0}}})
    ours = integrator_of(spec)
    run(ours, VacuumBackend(), TimeSettings(dt=0.002, t_max=1.0, t_end=0.01))   # compiled
    t_ours, n = median_run_time(ours, 41)
    states = np.random.default_rng(1).uniform(-1.5, 1.5, size=(400, 4)).tolist()
    call_ours = median_call_time(ours.dynamics, states, 9)
    call_base = median_call_time(JacobianDynamics(chain_of(spec)), states, 3)
    print(f"case: {CASE.name} (fixed-first, vacuum, T = 9 / 0 N*m), {n} steps of 0.002 s")
    print(f"one run: median {t_ours * 1e3:7.2f} ms, {t_ours / n * 1e6:6.1f} us per step")
    print(f"one dynamics-terms call: ours (trig coefficients) {call_ours * 1e6:7.2f} us, "
          f"baseline (Jacobians every call) {call_base * 1e6:7.1f} us: "
          f"{call_base / call_ours:.0f}x")
    print(f"target <= 10 ms per 1-s run: {'met' if t_ours <= 0.010 else 'NOT met'}")


if __name__ == "__main__":
    main()
