"""Panel-count convergence of the built-in panel solver on the paper's wing.

Run ``python bench/aero_convergence.py`` (a few seconds). For chordwise x spanwise cosine meshes it
prints a markdown table of

- C_L_alpha [1/rad] (attached lattice, +-0.5 deg) and its error against the Richardson limit
  2 C(ns) - C(ns/2) of the two finest spanwise meshes (horseshoe VLM converges ~1/ns, aero.md 3.1),
- x_cp/c at 5 deg, the roll-damping moment about axis 1 at p b / 2V = 0.02 (20 m/s),
- the hinge moment about axis 1 (the W x axis) face-on and at 45 deg, 40 m/s,
- the one-off build time and the evaluation time,

from which ``DEFAULT_N_CHORD`` x ``DEFAULT_N_SPAN`` is chosen (README.md of the aero package).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aero import AXIS1 as X  # noqa: E402  (bench/aero.py: the paper wing and its air)
from aero import AXIS1_POINT as O  # noqa: E402
from aero import MU, PAPER_WING, RHO  # noqa: E402

from orchestrator.physics.aero import (  # noqa: E402
    DEFAULT_N_CHORD,
    DEFAULT_N_SPAN,
    PanelModel,
    hinge_moment,
    static_polar,
)

MESHES = [(2, 10), (4, 10), (4, 20), (2, 40), (4, 40), (6, 20), (6, 40), (8, 40), (6, 60),
          (6, 80), (12, 80), (6, 160)]


def measure(nc: int, ns: int) -> dict[str, float]:
    t0 = time.perf_counter()
    m = PanelModel(PAPER_WING, nc, ns)
    build = time.perf_counter() - t0
    p = static_polar(m, [-0.5, 0.5, 5.0], 20.0, RHO, MU)
    cla = (p["CL"][1] - p["CL"][0]) / math.radians(1.0)
    V = 20.0
    w = 0.02 * 2 * V / PAPER_WING.span
    roll = hinge_moment(m.evaluate([-V, 0, 0], [w, 0, 0], RHO, MU), None, O, X)
    face = hinge_moment(m.evaluate([0, -40.0, 0], [0, 0, 0], RHO, MU), None, O, X)
    a = math.radians(45.0)
    h45 = hinge_moment(m.evaluate([-40 * math.cos(a), -40 * math.sin(a), 0], [0, 0, 0], RHO, MU),
                       None, O, X)
    v, om = np.array([-25.0, 10.0, -3.0]), np.array([1.0, 0.5, 2.0])
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        m.evaluate(v, om, RHO, MU)
    ev = (time.perf_counter() - t0) / n
    return {"cla": cla, "xcp5": p["x_cp_over_c"][2], "roll": roll, "face": face, "h45": h45,
            "build_ms": build * 1e3, "eval_us": ev * 1e6}


def main() -> None:
    rows = {mesh: measure(*mesh) for mesh in MESHES}
    # Richardson limit from the finest pair at 6 chordwise panels (spanwise 80 -> 160)
    c_inf = 2.0 * rows[(6, 160)]["cla"] - rows[(6, 80)]["cla"]
    print(f"Paper wing b = {PAPER_WING.span} m, c = {PAPER_WING.root_chord} m (b/c = "
          f"{PAPER_WING.aspect_ratio:.2f}), rho = {RHO}, mu = {MU}.")
    print(f"Richardson limit of C_L_alpha (6 x 80 -> 6 x 160): {c_inf:.4f} /rad")
    print()
    print("| mesh (chord x span) | panels | C_L_alpha [1/rad] | error vs limit | x_cp/c at 5 deg "
          "| roll damping about axis 1, pb/2V = 0.02, 20 m/s [N*m] | hinge moment axis 1, face-on "
          "40 m/s [N*m] | same at 45 deg [N*m] | build [ms] | evaluate [us] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (nc, ns), r in rows.items():
        tag = " (default)" if (nc, ns) == (DEFAULT_N_CHORD, DEFAULT_N_SPAN) else ""
        print(f"| {nc} x {ns}{tag} | {nc * ns} | {r['cla']:.4f} | "
              f"{100 * (r['cla'] / c_inf - 1):+.2f} % | {r['xcp5']:.4f} | {r['roll']:.3f} | "
              f"{r['face']:.2f} | {r['h45']:.2f} | {r['build_ms']:.0f} | {r['eval_us']:.0f} |")


if __name__ == "__main__":
    main()
