"""Static and steady-rotation polars of a spec's wing with its hinge moments (``foldwing polar``).

The wing sits in uniform flow at incidence alpha (``orchestrator.physics.aero.static_polar``:
flow from the LE, positive alpha lifts toward +y_w). The hinge moments are about the two joint
axes at the deployed pose theta1 = deployed_deg (axis 1 through P1, axis 2 through P2), by the
sign convention of the co-simulation (positive assists positive joint motion), in N*m.
"""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..io.build import chain_of, joints_of
from ..io.csv_columns import column
from ..io.spec import CaseSpec
from ..physics.aero import hinge_moment, static_polar
from ..physics.kinematics import rotation

COLUMNS = [("alpha_deg", column("alpha", "deg")), ("CL", column("CL", "-")),
           ("CD", column("CD", "-")), ("CN", column("CN", "-")), ("CM", column("CM", "-")),
           ("x_cp_over_c", column("x_cp_over_c", "-")),
           ("hinge_moment_1", column("hinge_moment_1", "N*m")),
           ("hinge_moment_2", column("hinge_moment_2", "N*m"))]   # (key of polar(), header)


log = logging.getLogger(__name__)

def parse_range(text: str) -> np.ndarray:
    """'START:STOP:STEP' in degrees, STOP included when it lies on the grid."""
    try:
        start, stop, step = (float(x) for x in text.split(":"))
    except ValueError:
        raise SpecError(f"--alpha: must be START:STOP:STEP in degrees, got {text!r}") from None
    if not all(math.isfinite(x) for x in (start, stop, step)) or step <= 0 or stop < start:
        raise SpecError(f"--alpha: need finite START <= STOP and STEP > 0, got {text!r}")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 100000:
        raise SpecError(f"--alpha: at most 100000 angles, got {n}")
    return start + step * np.arange(n)


def axes_in_wing_frame(spec: CaseSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a1_w, a2_w, P2_w) at theta1 = deployed: unit axes and the axis-2 point in W axes."""
    chain = chain_of(spec)
    R_J = rotation(chain.a1_p, joints_of(spec)[0].deployed)
    to_w = (R_J @ chain.R0).T        # plate axes -> W (theta2 drops out: it rotates about a2)
    return chain.R0.T @ chain.a1_p, to_w @ chain.a2_b, -to_w @ chain.d_p


def polar(spec: CaseSpec, alpha_deg: np.ndarray, rate: float = 0.0, rate_axis: int = 1):
    """The panel model's static polar of the spec's wing (a spec with another backend kind:
    the panel model with its defaults, said in a warning)."""
    from ..cosim.panel_backend import PanelBackend

    if spec.backend.kind != "panel":
        log.warning("polar: the polar is the panel model's; backend kind %r replaced by "
                    "panel with its defaults", spec.backend.kind)
        spec = spec.with_backend("panel")
    model = PanelBackend.from_spec(spec, chain_of(spec)).model
    a1, a2, P2 = axes_in_wing_frame(spec)
    if rate and rate_axis == 2 and np.linalg.norm(P2) > 1e-12:
        raise SpecError("--rate: a steady rotation about axis 2 needs axes that intersect "
                        "(joints.axis1.point = 0)")
    rate_w = rate * (a1 if rate_axis == 1 else a2)
    p = static_polar(model, alpha_deg, spec.airspeed, spec.air.density, spec.air.viscosity,
                     rate_w=rate_w)
    p["hinge_moment_1"] = hinge_moment(p["moment_w"], p["force_w"], np.zeros(3), a1)
    p["hinge_moment_2"] = hinge_moment(p["moment_w"], p["force_w"], P2, a2)
    return p


def write_polar_csv(p: dict, path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([header for _, header in COLUMNS])
        for i in range(len(p["alpha_deg"])):
            w.writerow([f"{float(p[key][i]):.10g}" for key, _ in COLUMNS])
