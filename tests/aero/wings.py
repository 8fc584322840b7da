"""Wings and air of the panel-solver tests."""

from __future__ import annotations

from orchestrator.physics.aero import Planform

#: The paper's wing: span 1.423 m, chord 0.25 m (rectangular), root LE at
#: W = (0.0625, 0, 0.03); axis 1 is the W x axis through the origin.
PAPER_WING = Planform(span=1.423, root_chord=0.25, tip_chord=0.25, thickness=0.012,
                      root_le=(0.0625, 0.0, 0.03))
#: Air of the paper's Table 2 (aero.md section 0).
RHO = 1.205
MU = 2.593e-5


def rectangular(aspect_ratio: float, chord: float = 1.0) -> Planform:
    """Flat rectangular plate of the given panel aspect ratio b/c, root LE at the origin."""
    return Planform(span=aspect_ratio * chord, root_chord=chord, tip_chord=chord, thickness=0.0,
                    root_le=(0.0, 0.0, 0.0))
