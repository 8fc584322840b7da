"""Block layout of the OpenFOAM mesh: a graded box around the wing plate, in wing axes W.

The wing is a zero-thickness rectangular plate in the W plane y = 0 (x toward the LE, z span
toward the tip, origin at the axis-1 point P1), from ``x_te`` to ``x_le`` and ``z_root`` to
``z_tip`` [m]. The box is cut by the plate's edge planes into 3 x 2 x 3 hex blocks (x, y, z):
the plate's faces are faces of the mesh, so ``topoSet`` picks them with a thin box and
``createBaffles`` turns them into the two wall patches of the wing.

Grading (every size at the ``fine`` level; :data:`LEVELS`):

* on the plate, cells of ``chord / EDGE_CELLS_PER_CHORD`` at all four edges, growing toward
  mid-chord (``chord / MID_CHORD_CELLS``) and mid-span (``MID_SPAN_CHORDS * chord``);
* normal to the plate, a first cell sized for the wall-function target ``WALL_Y_PLUS``
  (:func:`first_cell_height`), growing by ``LAYER_GROWTH`` through a layer of
  ``LAYER_CHORDS`` chords, then by at most ``GROWTH``;
* beyond the plate, cells grow by at most ``GROWTH`` from the edge size to the far field,
  ``FAR_SPANS`` times the plate's larger side away in every direction.

Refinement is one true ratio for the whole mesh: a level multiplies the cell count of every
graded section (growth blocks included) by ``REFINEMENT_RATIO ** power`` and divides its
smallest cell by the same factor (:meth:`Section.refined`), so every cell shrinks by about
that ratio; the cell-to-cell growth of a coarser level is about ``growth ** (ratio ** -power)``
(1.3 on fine is 1.56 on coarse). A pose is set by the freestream
direction (one mesh serves every pose), which is why the box is symmetric about the plate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import SpecError

#: one refinement ratio, applied to every section of the mesh per level (Celik et al. 2008
#: recommend > 1.3 for a grid convergence index)
REFINEMENT_RATIO = 1.3
#: mesh levels as powers of REFINEMENT_RATIO from fine, coarsest first (tiny: smoke tests
#: only; xxcoarse and xcoarse: the two levels below coarse of its grid convergence index)
LEVELS = {"tiny": -5, "xxcoarse": -4, "xcoarse": -3, "coarse": -2, "medium": -1, "fine": 0}
EDGE_CELLS_PER_CHORD = 24.0
MID_CHORD_CELLS = 8.0
MID_SPAN_CHORDS = 0.5
#: y+ of the first cell centre at the trailing edge at the design airspeed, fine level: in the
#: log layer of the wall functions, 30-100, from fine at 20 m/s up to coarse at 40 m/s
#: (y+ ~ V^0.9 / R^k; toward the leading edge it grows as x^-0.1: 123 at 0.1 chord on coarse
#: at 40 m/s)
WALL_Y_PLUS = 31.0
LAYER_CHORDS = 0.1
LAYER_GROWTH = 1.15
GROWTH = 1.3
FAR_SPANS = 10.0
#: half thickness of the box that selects the plate's faces [m] (far below any cell size)
SELECT_HALF_WIDTH = 1e-6


def skin_friction(reynolds: float) -> float:
    """Local turbulent flat-plate skin friction C_f at ``reynolds`` = V x / nu (Schlichting's
    power law 0.0592 Re_x^-0.2, Schlichting & Gersten, Boundary-Layer Theory, eq. 21.12)."""
    return 0.0592 * reynolds ** -0.2


def friction_velocity(airspeed: float, x: float, nu: float) -> float:
    """u_tau [m/s] of a turbulent flat-plate boundary layer ``x`` [m] from its leading edge."""
    return airspeed * math.sqrt(0.5 * skin_friction(airspeed * x / nu))


def first_cell_height(y_plus: float, airspeed: float, chord: float, nu: float) -> float:
    """Height [m] of a wall cell whose centre sits at ``y_plus`` at the trailing edge (x =
    chord) of a turbulent flat plate in ``airspeed`` [m/s], kinematic viscosity ``nu``."""
    return 2.0 * y_plus * nu / friction_velocity(airspeed, chord, nu)


@dataclass(frozen=True)
class Section:
    """A run of ``cells`` cells over ``length`` [m] growing geometrically from the first cell
    to the last (``expansion`` = last / first, in the section's own direction)."""

    length: float
    cells: int
    expansion: float

    @property
    def growth(self) -> float:
        """Cell-to-cell size ratio."""
        return self.expansion ** (1.0 / (self.cells - 1)) if self.cells > 1 else 1.0

    @property
    def first(self) -> float:
        """First cell size [m]."""
        g = self.growth
        return self.length / self.cells if g == 1.0 else self.length * (g - 1.0) / (
            g ** self.cells - 1.0)

    @property
    def last(self) -> float:
        """Last cell size [m]."""
        return self.first * self.expansion

    def reversed(self) -> Section:
        return Section(self.length, self.cells, 1.0 / self.expansion)

    def refined(self, factor: float) -> Section:
        """The section with ``factor`` times the cells and its smallest cell ``factor`` times
        smaller (the growth solved to fill the length): every cell shrinks by about the same
        ratio, so the cell-to-cell growth becomes about ``growth ** (1 / factor)``."""
        n = max(1, round(self.cells * factor))
        if self.expansion < 1.0:
            return self.reversed().refined(factor).reversed()
        return _exact(self.length, self.first / factor, n)


def _exact(length: float, first: float, cells: int) -> Section:
    """``cells`` cells over ``length`` whose first one is ``first`` (growth solved)."""
    if cells == 1 or abs(cells * first - length) <= 1e-12 * length:
        return Section(length, cells, 1.0)
    f = lambda g: first * (g ** cells - 1.0) / (g - 1.0) - length  # noqa: E731
    lo, hi = (1.0 + 1e-12, 2.0) if cells * first < length else (1e-3, 1.0 - 1e-12)
    while f(hi) * f(lo) > 0 and hi < 1e3:
        hi *= 2.0
    from scipy.optimize import brentq  # here: the CLI reads LEVELS at start-up

    g = brentq(f, lo, hi, xtol=1e-14, rtol=1e-14)
    return Section(length, cells, g ** (cells - 1))


def growing(length: float, first: float, growth: float) -> Section:
    """From a first cell of size ``first`` [m], growing by at most ``growth`` over
    ``length`` [m] (the fewest cells; the first cell exact)."""
    n = max(1, math.ceil(math.log(1.0 + length * (growth - 1.0) / first) / math.log(growth)))
    return _exact(length, first, n)


def blending(length: float, first: float, last: float) -> Section:
    """From ``first`` to about ``last`` [m] over ``length`` [m], geometrically (the first
    cell exact; the count from the log-mean size of the progression)."""
    mean = first if math.isclose(first, last) else (last - first) / math.log(last / first)
    return _exact(length, first, max(1, math.ceil(length / mean)))


@dataclass(frozen=True)
class Segment:
    """One block edge: its sections in the axis' positive direction."""

    sections: tuple[Section, ...]

    @property
    def cells(self) -> int:
        return sum(s.cells for s in self.sections)

    def refined(self, factor: float) -> Segment:
        return Segment(tuple(s.refined(factor) for s in self.sections))

    def reversed(self) -> Segment:
        return Segment(tuple(s.reversed() for s in reversed(self.sections)))


@dataclass(frozen=True)
class BlockLayout:
    """Breakpoints [m] and segments along x, y, z (W axes) of the block mesh: 3 x 2 x 3
    blocks around a zero-thickness plate (``y`` has 3 breakpoints), or 3 x 3 x 3 less the
    slab's own block for a plate of thickness ``y[2] - y[1]`` (``y`` has 4)."""

    x: tuple[float, float, float, float]
    y: tuple[float, ...]
    z: tuple[float, float, float, float]
    sx: tuple[Segment, Segment, Segment]
    sy: tuple[Segment, ...]
    sz: tuple[Segment, Segment, Segment]
    plate_min: tuple[float, float, float]
    plate_max: tuple[float, float, float]
    ratio: float = 1.0

    @property
    def slab(self) -> bool:
        """True for a plate of finite thickness (the hole of the middle block is the wing)."""
        return len(self.y) == 4

    @property
    def cells(self) -> int:
        """Total cell count of the mesh."""
        total = (sum(s.cells for s in self.sx) * sum(s.cells for s in self.sy)
                 * sum(s.cells for s in self.sz))
        return total - (self.sx[1].cells * self.sy[1].cells * self.sz[1].cells if self.slab
                        else 0)

    @property
    def plate_faces(self) -> int:
        """Cell faces on the wing: one side of the baffle, or every face of the slab."""
        nx, nz = self.sx[1].cells, self.sz[1].cells
        if not self.slab:
            return nx * nz
        ny = self.sy[1].cells
        return 2 * (nx * nz + ny * nz + nx * ny)

    @property
    def first_cell(self) -> float:
        """Height [m] of the cells on the plate's faces, normal to them."""
        return self.sy[-1].sections[0].first

    @property
    def edge_cell(self) -> float:
        """Chordwise size [m] of the cells at the plate's leading and trailing edges."""
        return self.sx[1].sections[0].first

    def vertices(self) -> list[tuple[float, float, float]]:
        """Block vertices, x fastest, then y, then z (blockMesh order of ``vertex_index``)."""
        return [(x, y, z) for z in self.z for y in self.y for x in self.x]

    def vertex_index(self, i: int, j: int, k: int) -> int:
        return i + 4 * j + 4 * len(self.y) * k

    def blocks(self) -> list[tuple[tuple[int, ...], tuple[int, int, int],
                                   tuple[Segment, Segment, Segment]]]:
        """(8 vertex indices, cell counts, segments) of every block (blockMesh hex order)."""
        out = []
        v = self.vertex_index
        for k in range(3):
            for j in range(len(self.sy)):
                for i in range(3):
                    if self.slab and (i, j, k) == (1, 1, 1):
                        continue
                    hexa = (v(i, j, k), v(i + 1, j, k), v(i + 1, j + 1, k), v(i, j + 1, k),
                            v(i, j, k + 1), v(i + 1, j, k + 1), v(i + 1, j + 1, k + 1),
                            v(i, j + 1, k + 1))
                    seg = (self.sx[i], self.sy[j], self.sz[k])
                    out.append((hexa, tuple(s.cells for s in seg), seg))
        return out


    def slab_faces(self) -> list[tuple[int, int, int, int]]:
        """The 6 faces of the slab's hole (vertex indices, each normal pointing into the
        slab, out of the air); empty for a zero-thickness plate."""
        if not self.slab:
            return []
        v = self.vertex_index
        out = []
        for axis in range(3):
            # the face's other two axes in cyclic order, so (a x b) is +axis
            a, b = (axis + 1) % 3, (axis + 2) % 3
            for side, sign in ((1, 1), (2, -1)):
                corners = [(1, 1), (2, 1), (2, 2), (1, 2)]
                if sign < 0:
                    corners.reverse()
                face = []
                for ca, cb in corners:
                    ijk = [0, 0, 0]
                    ijk[axis], ijk[a], ijk[b] = side, ca, cb
                    face.append(v(*ijk))
                out.append(tuple(face))
        return out


def _plate_segment(length: float, edge: float, middle: float) -> Segment:
    """Across the plate: from ``edge`` at both ends to about ``middle`` at its centre."""
    half = blending(0.5 * length, edge, max(edge, middle))
    return Segment((half, half.reversed()))


def block_layout(x_te: float, x_le: float, z_root: float, z_tip: float, *,
                 first_cell: float, power: int = 0, thickness: float = 0.0) -> BlockLayout:
    """The mesh blocks around the plate [x_te, x_le] x [-t/2, t/2] x [z_root, z_tip] (W axes,
    m; ``thickness`` t = 0: a zero-thickness baffle at y = 0, else a slab with square edges)
    with wall cells ``first_cell`` [m] high at the fine level, at level ``power`` (cells x
    ``REFINEMENT_RATIO ** power`` per direction)."""
    chord = x_le - x_te
    span = z_tip - z_root
    if not (chord > 0 and span > 0):
        raise SpecError(f"openfoam mesh: the plate needs a positive chord and span, got chord "
                        f"{chord!r} m, span {span!r} m")
    if not (math.isfinite(first_cell) and first_cell > 0):
        raise SpecError(f"openfoam mesh: the wall cell height must be a positive finite "
                        f"number, got {first_cell!r} m")
    edge = chord / EDGE_CELLS_PER_CHORD
    far = FAR_SPANS * max(chord, span)
    layer = LAYER_CHORDS * chord
    if first_cell >= layer:
        raise SpecError(f"openfoam mesh: the wall cell ({first_cell:.3g} m) must be thinner "
                        f"than the wall layer ({layer:.3g} m); lower the y+ target or the "
                        "viscosity")
    if not (math.isfinite(thickness) and 0.0 <= thickness <= 0.5 * chord):
        raise SpecError(f"wing.planform.thickness: a slab (openfoam.plate: slab) must be at "
                        f"most half the chord ({0.5 * chord:.3g} m) thick, got {thickness!r} m")
    h = 0.5 * thickness
    outward = Segment((growing(far, edge, GROWTH),))
    inner = growing(layer, first_cell, LAYER_GROWTH)
    normal = Segment((inner, growing(far - layer - h, inner.last * LAYER_GROWTH, GROWTH)))
    factor = REFINEMENT_RATIO ** power

    def r(s: Segment) -> Segment:
        return s.refined(factor)

    if thickness > 0.0:
        # across the edge faces: from wall cells at both corners toward mid-thickness
        across = growing(h, first_cell, LAYER_GROWTH)
        y = (-far, -h, h, far)
        sy = (r(normal.reversed()), r(Segment((across, across.reversed()))), r(normal))
    else:
        y, sy = (-far, 0.0, far), (r(normal.reversed()), r(normal))
    return BlockLayout(
        x=(x_te - far, x_te, x_le, x_le + far),
        y=y,
        z=(z_root - far, z_root, z_tip, z_tip + far),
        sx=(r(outward.reversed()), r(_plate_segment(chord, edge, chord / MID_CHORD_CELLS)),
            r(outward)),
        sy=sy,
        sz=(r(outward.reversed()),
            r(_plate_segment(span, edge, min(MID_SPAN_CHORDS * chord, 0.25 * span))),
            r(outward)),
        plate_min=(x_te - SELECT_HALF_WIDTH, -SELECT_HALF_WIDTH, z_root - SELECT_HALF_WIDTH),
        plate_max=(x_le + SELECT_HALF_WIDTH, SELECT_HALF_WIDTH, z_tip + SELECT_HALF_WIDTH),
        ratio=factor,
    )


def wall_y_plus(layout: BlockLayout, airspeed: float, chord: float, nu: float,
                x: float | None = None) -> float:
    """Estimated y+ of the wall cells' centres ``x`` [m] (default: the chord) behind the
    leading edge in ``airspeed`` [m/s] (turbulent flat plate, :func:`friction_velocity`)."""
    return 0.5 * layout.first_cell * friction_velocity(airspeed, x or chord, nu) / nu
