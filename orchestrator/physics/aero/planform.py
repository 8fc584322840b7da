"""Wing planform in the wing frame W.

Frame W (the wing's CAD frame, right-handed, origin = the axis-1 hinge point P1):

- ``x_w``: chordwise, toward the leading edge (LE);
- ``y_w``: thickness direction (the plate normal);
- ``z_w``: spanwise, toward the tip.

The leading edge is unswept: it lies at ``x_w = root_le[0]`` along the whole span and the chord runs
from the LE toward ``-x_w`` (linear taper). The wing is a flat plate in the plane ``y_w =
root_le[1]``
covering ``z_w`` in ``[root_le[2], root_le[2] + span]``. All lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Planform:
    """Rigid, flat, unswept-LE, linearly tapered wing panel (SI units, wing frame W)."""

    span: float  # m, extent along +z_w
    root_chord: float  # m
    tip_chord: float  # m (linear taper)
    thickness: float  # m, max section thickness (form factor of skin friction only)
    root_le: tuple[float, float, float]  # root leading-edge point in W, m

    def __post_init__(self) -> None:
        le = tuple(float(v) for v in self.root_le)
        if len(le) != 3 or not all(math.isfinite(v) for v in le):
            raise ValueError(f"root_le must be three finite numbers, got {self.root_le!r}")
        object.__setattr__(self, "root_le", le)
        for name in ("span", "root_chord", "tip_chord"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a positive finite length, got {v!r}")
            object.__setattr__(self, name, v)
        t = float(self.thickness)
        if not (math.isfinite(t) and t >= 0.0):
            raise ValueError(f"thickness must be >= 0, got {t!r}")
        object.__setattr__(self, "thickness", t)

    @property
    def taper(self) -> float:
        """Tip chord / root chord."""
        return self.tip_chord / self.root_chord

    @property
    def area(self) -> float:
        """Planform area S [m^2]."""
        return 0.5 * self.span * (self.root_chord + self.tip_chord)

    @property
    def mean_aero_chord(self) -> float:
        """Mean aerodynamic chord of a linear taper [m]."""
        lam = self.taper
        return 2.0 / 3.0 * self.root_chord * (1.0 + lam + lam * lam) / (1.0 + lam)

    @property
    def aspect_ratio(self) -> float:
        """Panel aspect ratio b^2/S (= b/c for a rectangular panel; no mirror image)."""
        return self.span**2 / self.area

    @property
    def thickness_ratio(self) -> float:
        """t / mean aerodynamic chord."""
        return self.thickness / self.mean_aero_chord

    def chord_at(self, z_w: np.ndarray | float) -> np.ndarray:
        """Local chord [m] at spanwise coordinate(s) ``z_w`` (W frame)."""
        eta = (np.asarray(z_w, dtype=float) - self.root_le[2]) / self.span
        return self.root_chord + (self.tip_chord - self.root_chord) * eta
