"""Benchmark: samples per second of an uncertainty study, per-sample metric against metric, and
the wall time of the paper example (``cases/paper/uncertain.yaml``).

Measured in this run, on this machine: the same sample cases of the paper example (one per
mode at 30 m/s, the first few samples) through ``mintorque_task`` with the ray metric (the
default of ``foldwing uncertainty``) and with the full feasibility map (``--metric search``,
the baseline); the ratio is samples/s of rays over samples/s of search. ``--full`` then runs the
whole paper example with ``foldwing uncertainty --workers 2`` and prints its wall time.

    python bench/uncertainty.py            # rays vs search on 6 sample cases
    python bench/uncertainty.py --full     # + the paper example end to end (tens of minutes)
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.app.uncertainty import mintorque_task  # noqa: E402
from orchestrator.uq.design import load_design  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "cases" / "paper" / "uncertain.yaml"


def rate(cases, metric: str) -> tuple[float, list[float]]:
    t0 = time.perf_counter()
    found = []
    for c in cases:
        _, result, _ = mintorque_task(c.canonical_json(), metric=metric, cap=60.0, tol=0.25)
        found.append(float(result.meta["case_attrs"]["min_torque"]))
    return len(cases) / (time.perf_counter() - t0), found


def main() -> None:
    design = load_design(SPEC)
    picked = [row[:2] for row, b in zip(design.cases, design.bases) if b.airspeed == 30.0]
    cases = [c for row in picked for c in row]
    r_rays, T_rays = rate(cases, "rays")
    r_search, T_search = rate(cases, "search")
    print(f"{len(cases)} sample cases of the paper example (3 modes at 30 m/s x 2 samples), "
          f"1 process: rays {r_rays:.3f} samples/s, search {r_search:.3f} samples/s, "
          f"ratio {r_rays / r_search:.2f}x")
    worst = max(a - b for a, b in zip(T_rays, T_search))
    print(f"largest excess of the ray minimum over the map's minimum: {worst:+.3f} N*m "
          f"(rays: {', '.join(f'{t:.2f}' for t in T_rays)}; map: "
          f"{', '.join(f'{t:.2f}' for t in T_search)})")
    n = len(design.all_cases)
    print(f"the paper example: {n} sample cases; at the rays rate on 2 ideal workers "
          f"~{n / r_rays / 2 / 60:.1f} min")
    if "--full" not in sys.argv:
        return
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "orchestrator", "uncertainty", str(SPEC),
                        "--out", str(Path(d) / "u.h5"), "--workers", "2", "--cap", "60",
                        "--tol", "0.25", "--quiet"], check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
    print(f"foldwing uncertainty {SPEC.name} (2 workers): {wall:.0f} s wall, "
          f"{n / wall:.2f} samples/s")


if __name__ == "__main__":
    main()
