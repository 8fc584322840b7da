"""Benchmark: one hinge-moment call of the surrogate backend vs the panel backend.

Both are timed in this run, on this machine, through the same protocol call
``backend.hinge_moments(t, q, qd, qdd)`` over the same states: every recorded state of the 15
paper cases co-simulated with the panel backend (theta, omega as the loop passes them: tuples of
floats). Each backend is built once (from its spec, as ``foldwing run`` does) outside the timed
loop; the timed loop is nothing but the calls. Repeats alternate between the two backends and
the best repeat of each is reported (the least disturbed by other processes), with the median.
Also printed: the wall time of the 15 co-simulations with each backend (dynamics included).

    python bench/surrogate.py            # builds the default surrogate grid first (~30 s)
    python bench/surrogate.py S.h5       # uses an existing surrogate file of the paper wing
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.cosim.loop import run  # noqa: E402
from orchestrator.io.build import setup_of  # noqa: E402
from orchestrator.io.spec import CaseSpec, load_case, load_cases  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "cases" / "paper"
REPEATS = 7


def surrogate_spec(spec: CaseSpec, path: Path) -> CaseSpec:
    data = spec.model_dump(mode="json")
    data["backend"] = {"kind": "surrogate", "file": str(path)}
    return CaseSpec.model_validate(data)


def per_call_us(backend, states) -> float:
    hm = backend.hinge_moments
    acc = (0.0, 0.0)
    t0 = time.perf_counter()
    for q, qd in states:
        hm(0.0, q, qd, acc)
    return (time.perf_counter() - t0) / len(states) * 1e6


def main() -> None:
    tmp = None
    if len(sys.argv) > 1:
        path = Path(sys.argv[1])
    else:
        from surrogate.build import build

        tmp = tempfile.TemporaryDirectory()
        path = Path(tmp.name) / "paper.h5"
        t0 = time.perf_counter()
        build(load_cases(PAPER / "study.yaml"), workers=2).save(path)
        print(f"built the default surrogate ({path.stat().st_size / 1e6:.0f} MB) in "
              f"{time.perf_counter() - t0:.1f} s (2 workers)")
    files = sorted(p for p in PAPER.glob("*_[0-9]*.yaml"))
    specs = [load_case(p) for p in files]
    states, t_panel, t_sur = [], 0.0, 0.0
    for spec in specs:
        s = setup_of(spec)
        t0 = time.perf_counter()
        r = run(s.integrator(), s.backend, s.time, s.coupling)
        t_panel += time.perf_counter() - t0
        states += [(tuple(a), tuple(b)) for a, b in zip(r.arrays["theta"].tolist(),
                                                        r.arrays["omega"].tolist())]
        ss = setup_of(surrogate_spec(spec, path))
        t0 = time.perf_counter()
        run(ss.integrator(), ss.backend, ss.time, ss.coupling)
        t_sur += time.perf_counter() - t0
    spec = specs[0]
    panel = setup_of(spec).backend
    sur = setup_of(surrogate_spec(spec, path)).backend
    print(f"{len(states)} states (the panel runs' recorded states of {len(specs)} paper cases); "
          f"{REPEATS} alternating repeats")
    tp, ts = [], []
    per_call_us(panel, states[:200])  # warm-up
    per_call_us(sur, states[:200])
    for _ in range(REPEATS):
        tp.append(per_call_us(panel, states))
        ts.append(per_call_us(sur, states))
    bp, bs = min(tp), min(ts)
    mp, ms = statistics.median(tp), statistics.median(ts)
    print(f"panel backend     hinge_moments: {bp:7.2f} us per call (median {mp:.2f})")
    print(f"surrogate backend hinge_moments: {bs:7.2f} us per call (median {ms:.2f})")
    print(f"speed ratio panel / surrogate: {bp / bs:.1f}x best, {mp / ms:.1f}x median "
          "(target >= 10x)")
    print(f"15 co-simulations (dynamics included): panel {t_panel:.2f} s, surrogate "
          f"{t_sur:.2f} s ({t_panel / t_sur:.1f}x)")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
