"""Block layout of the OpenFOAM mesh: a box around the wing plate, in wing axes W.

The wing is a zero-thickness rectangular plate in the W plane y = 0 (x toward the LE, z span
toward the tip, origin at the axis-1 point P1), from ``x_te`` to ``x_le`` and ``z_root`` to
``z_tip`` [m]. The box is cut by the plate's edge planes into 3 x 2 x 3 hex blocks (x, y, z):
the plate's faces are faces of the mesh, so ``topoSet`` picks them with a thin box and
``createBaffles`` turns them into the two wall patches of the wing. Cells have the size
``chord / cells_per_chord`` on the plate and grow geometrically (ratio ``GROWTH``) toward the
far field, ``UPSTREAM_CHORDS`` chords away in x and y and ``SPANWISE_CHORDS`` beyond the plate's
ends in z. A pose is set by the freestream direction (one mesh serves every pose), which is
why the box is symmetric about the plate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import SpecError

#: cells per chord on the plate of each mesh level (1.5x per level above coarse)
CELLS_PER_CHORD = {"tiny": 4, "coarse": 8, "medium": 12, "fine": 18}
GROWTH = 1.2
UPSTREAM_CHORDS = 8.0
SPANWISE_CHORDS = 4.0
#: half thickness of the box that selects the plate's faces [m] (far below any cell size)
SELECT_HALF_WIDTH = 1e-6


@dataclass(frozen=True)
class Segment:
    """One block edge along an axis: cell count and blockMesh expansion ratio (last / first
    cell size, in the axis' direction)."""

    cells: int
    grading: float


@dataclass(frozen=True)
class BlockLayout:
    """Breakpoints [m] and segments along x, y, z (W axes) of the 18-block mesh."""

    x: tuple[float, float, float, float]
    y: tuple[float, float, float]
    z: tuple[float, float, float, float]
    sx: tuple[Segment, Segment, Segment]
    sy: tuple[Segment, Segment]
    sz: tuple[Segment, Segment, Segment]
    plate_min: tuple[float, float, float]
    plate_max: tuple[float, float, float]

    @property
    def cells(self) -> int:
        """Total cell count of the mesh."""
        return (sum(s.cells for s in self.sx) * sum(s.cells for s in self.sy)
                * sum(s.cells for s in self.sz))

    @property
    def plate_faces(self) -> int:
        """Cell faces on the plate (one side)."""
        return self.sx[1].cells * self.sz[1].cells

    def vertices(self) -> list[tuple[float, float, float]]:
        """Block vertices, x fastest, then y, then z (blockMesh order of ``vertex_index``)."""
        return [(x, y, z) for z in self.z for y in self.y for x in self.x]

    def vertex_index(self, i: int, j: int, k: int) -> int:
        return i + 4 * j + 12 * k

    def blocks(self) -> list[tuple[tuple[int, ...], tuple[int, int, int], tuple[float, ...]]]:
        """(8 vertex indices, cell counts, gradings) of every block (blockMesh hex order)."""
        out = []
        v = self.vertex_index
        for k in range(3):
            for j in range(2):
                for i in range(3):
                    hexa = (v(i, j, k), v(i + 1, j, k), v(i + 1, j + 1, k), v(i, j + 1, k),
                            v(i, j, k + 1), v(i + 1, j, k + 1), v(i + 1, j + 1, k + 1),
                            v(i, j + 1, k + 1))
                    seg = (self.sx[i], self.sy[j], self.sz[k])
                    out.append((hexa, tuple(s.cells for s in seg), tuple(s.grading for s in seg)))
        return out


def _growing(length: float, h: float, toward_plate: bool) -> Segment:
    """Cells from size ``h`` at the plate growing by ``GROWTH`` over ``length``."""
    n = max(1, math.ceil(math.log(1.0 + length * (GROWTH - 1.0) / h) / math.log(GROWTH)))
    ratio = GROWTH ** (n - 1)
    return Segment(n, 1.0 / ratio if toward_plate else ratio)


def block_layout(x_te: float, x_le: float, z_root: float, z_tip: float,
                 cells_per_chord: int) -> BlockLayout:
    """The mesh blocks around the plate [x_te, x_le] x {0} x [z_root, z_tip] (W axes, m)."""
    chord = x_le - x_te
    span = z_tip - z_root
    if not (chord > 0 and span > 0 and cells_per_chord >= 1):
        raise SpecError(f"openfoam mesh: the plate needs a positive chord and span, got chord "
                        f"{chord!r} m, span {span!r} m")
    h = chord / cells_per_chord
    n_span = max(1, round(span / h))
    far = UPSTREAM_CHORDS * chord
    side = SPANWISE_CHORDS * chord
    return BlockLayout(
        x=(x_te - far, x_te, x_le, x_le + far),
        y=(-far, 0.0, far),
        z=(z_root - side, z_root, z_tip, z_tip + side),
        sx=(_growing(far, h, True), Segment(cells_per_chord, 1.0), _growing(far, h, False)),
        sy=(_growing(far, h, True), _growing(far, h, False)),
        sz=(_growing(side, h, True), Segment(n_span, 1.0), _growing(side, h, False)),
        plate_min=(x_te - SELECT_HALF_WIDTH, -SELECT_HALF_WIDTH, z_root - SELECT_HALF_WIDTH),
        plate_max=(x_le + SELECT_HALF_WIDTH, SELECT_HALF_WIDTH, z_tip + SELECT_HALF_WIDTH),
    )
