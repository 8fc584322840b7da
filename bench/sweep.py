"""Benchmark: sweep throughput on 1 and 2 workers, and the wall time of ``foldwing reproduce``.

Both measured in this run, on this machine; the scaling ratio is cases/s on 2 workers over
cases/s on 1 worker (ideal 2.0 on 2 cores).

    python bench/sweep.py            # sweep throughput + reproduce
    python bench/sweep.py --quick    # sweep throughput only
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.app.execution import executor  # noqa: E402
from orchestrator.app.sweep import run_sweep  # noqa: E402
from orchestrator.io.spec import load_cases  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def throughput(workers: int, cases) -> float:
    with tempfile.TemporaryDirectory() as d, executor(workers) as pool:
        t0 = time.perf_counter()
        stats = run_sweep(cases, Path(d) / "s.h5", pool, progress=False)
        dt = time.perf_counter() - t0
    assert stats.computed == len(cases)
    return len(cases) / dt


def main() -> None:
    cases = load_cases(ROOT / "cases" / "paper" / "study.yaml")  # 15 panel-backend cases
    cases = cases + [c.model_copy(update={"name": c.name + "-b"}) for c in cases]
    r1 = throughput(1, cases)
    r2 = throughput(2, cases)
    print(f"sweep of {len(cases)} panel cases (15 paper cases x 2): "
          f"1 worker {r1:.2f} cases/s, 2 workers {r2:.2f} cases/s, scaling {r2 / r1:.2f}x")
    if "--quick" in sys.argv:
        return
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "orchestrator", "reproduce", "--out",
                        str(Path(d) / "study"), "--quiet"], check=True,
                       stdout=subprocess.DEVNULL)
        print(f"foldwing reproduce (2 workers): {time.perf_counter() - t0:.1f} s wall")


if __name__ == "__main__":
    main()
