"""The graded OpenFOAM mesh against what it promises: wall cells sized for the y+ target,
edge cells, one refinement ratio for the whole mesh, the far field; and the grading law
(:class:`Section`) against a direct sum of its cells."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.errors import SpecError
from orchestrator.io.openfoam import design_airspeed, mesh_of
from orchestrator.io.openfoam_mesh import (
    EDGE_CELLS_PER_CHORD,
    FAR_SPANS,
    GROWTH,
    LEVELS,
    REFINEMENT_RATIO,
    WALL_Y_PLUS,
    Section,
    blending,
    growing,
    skin_friction,
    wall_y_plus,
)

from ..fluent.fluent_helpers import paper_case

NU = 2.593e-5 / 1.205   # the paper's air (Table 2)


def _paper(airspeed=20.0):
    return paper_case("synchronous_40").replace(airspeed=airspeed)


def _cells(section: Section) -> np.ndarray:
    """The cell sizes of a section, summed from its first cell and growth (no closed form)."""
    return section.first * section.growth ** np.arange(section.cells)


@pytest.mark.parametrize("length, first, growth", [(14.2, 1.6e-3, 1.3), (0.025, 1.6e-3, 1.15),
                                                   (1.0, 0.3, 1.2), (0.5, 0.5, 1.3)])
def test_growing_section_sums_to_its_length_with_the_first_cell_exact(length, first, growth):
    s = growing(length, first, growth)
    sizes = _cells(s)
    assert sizes.sum() == pytest.approx(length, rel=1e-10)
    assert sizes[0] == pytest.approx(first, rel=1e-10)
    assert s.growth <= growth + 1e-12               # never faster than asked
    assert s.cells == 1 or growing(length, first, growth).cells - 1 < math.log(
        1 + length * (growth - 1) / first) / math.log(growth)   # the fewest cells
    assert s.reversed().first == pytest.approx(sizes[-1], rel=1e-10)


def test_blending_section_goes_from_edge_to_middle_size():
    s = blending(0.125, 0.25 / 24, 0.25 / 8)
    sizes = _cells(s)
    assert sizes.sum() == pytest.approx(0.125, rel=1e-10)
    assert sizes[0] == pytest.approx(0.25 / 24, rel=1e-10)
    assert sizes[-1] == pytest.approx(0.25 / 8, rel=0.25)


def test_skin_friction_is_schlichtings_power_law_and_near_prandtls():
    # Prandtl's 1/7-power law for the local C_f, 0.0576 Re^-0.2, within 3 %
    for re in (1e5, 3e5, 1e6):
        assert skin_friction(re) == pytest.approx(0.0576 * re ** -0.2, rel=0.03)


def test_wall_cells_meet_the_y_plus_target_at_the_design_airspeed():
    spec = _paper(20.0)
    m = mesh_of(spec, "fine")
    assert design_airspeed(spec) == 20.0
    # y+ = (h/2) u_tau / nu with u_tau from C_f typed here: 0.0592 Re^-0.2 at x = chord
    re = 20.0 * 0.25 / NU
    u_tau = 20.0 * math.sqrt(0.5 * 0.0592 * re ** -0.2)
    assert 0.5 * m.first_cell * u_tau / NU == pytest.approx(WALL_Y_PLUS, rel=1e-9)
    assert wall_y_plus(m, 20.0, 0.25, NU) == pytest.approx(WALL_Y_PLUS, rel=1e-9)


@pytest.mark.parametrize("level, airspeed", [
    *[(lv, v) for lv in ("coarse", "medium", "fine") for v in (20.0, 40.0)],
    ("xcoarse", 20.0), ("xxcoarse", 20.0)])
def test_study_levels_stay_in_the_wall_function_band(level, airspeed):
    """The study's meshes (designed at 20 m/s) keep y+ in the log layer, 30-100, on every
    level at the airspeeds it runs: 20 and 40 m/s from coarse up, 20 m/s below (the grid
    convergence levels)."""
    m = mesh_of(_paper(20.0), level)
    assert 30.0 <= wall_y_plus(m, airspeed, 0.25, NU) <= 100.0


def test_one_refinement_ratio_for_the_whole_mesh():
    spec = _paper(20.0)
    order = ("xxcoarse", "xcoarse", "coarse", "medium", "fine")
    assert [LEVELS[lv] for lv in order] == list(range(-4, 1))
    meshes = {lvl: mesh_of(spec, lvl) for lvl in order}
    for a, b in zip(order, order[1:]):
        ma, mb = meshes[a], meshes[b]
        # every segment of every direction, growth blocks included, refined by the ratio
        for sa, sb in zip((*ma.sx, *ma.sy, *ma.sz), (*mb.sx, *mb.sy, *mb.sz)):
            for ca, cb in zip(sa.sections, sb.sections):
                assert cb.cells / ca.cells == pytest.approx(REFINEMENT_RATIO, abs=1.2 / ca.cells)
                # the smallest cell of every section shrinks by the ratio exactly
                small_a = min(ca.first, ca.last)
                small_b = min(cb.first, cb.last)
                assert small_a / small_b == pytest.approx(REFINEMENT_RATIO, rel=1e-9)
                assert sum(_cells(cb)) == pytest.approx(cb.length, rel=1e-10)
        assert (mb.cells / ma.cells) ** (1 / 3) == pytest.approx(REFINEMENT_RATIO, rel=0.03)
        assert ma.first_cell / mb.first_cell == pytest.approx(REFINEMENT_RATIO, rel=1e-9)
        assert ma.edge_cell / mb.edge_cell == pytest.approx(REFINEMENT_RATIO, rel=1e-9)
    # the fine level grows by at most the stated rates
    fine = meshes["fine"]
    for seg in (*fine.sx, *fine.sy, *fine.sz):
        for sec in seg.sections:
            assert sec.growth <= GROWTH + 1e-9 and 1 / sec.growth <= GROWTH + 1e-9


def test_edge_cells_and_far_field():
    m = mesh_of(_paper(20.0), "fine")
    assert m.edge_cell == pytest.approx(0.25 / EDGE_CELLS_PER_CHORD, rel=1e-10)
    # the last plate cell at the other edge is an edge cell too (two-sided grading)
    assert m.sx[1].sections[-1].last == pytest.approx(m.edge_cell, rel=1e-10)
    assert m.sz[1].sections[0].first == pytest.approx(m.edge_cell, rel=1e-10)
    span = 1.423
    assert min(m.x[1] - m.x[0], m.x[3] - m.x[2], m.y[2] - m.y[1], m.y[1] - m.y[0],
               m.z[1] - m.z[0], m.z[3] - m.z[2]) >= FAR_SPANS * span - 1e-9
    # coarser levels: the edge cells grow by the ratio per level
    assert mesh_of(_paper(20.0), "coarse").edge_cell == pytest.approx(
        m.edge_cell * REFINEMENT_RATIO ** 2, rel=0.1)


def test_manifest_states_the_wall_cells(tmp_path):
    import csv

    from orchestrator.io.openfoam import generate

    spec = _paper(20.0).replace(name="m", openfoam={"mesh": "medium", "poses": [
        {"theta1_deg": 45.0, "theta2_deg": 0.0}, {"theta1_deg": 45.0, "theta2_deg": 0.0,
                                                 "airspeed": 40.0}]})
    rows = list(csv.DictReader((generate([spec], tmp_path / "o")).open()))
    m = mesh_of(spec)
    assert [float(r["first cell [m]"]) for r in rows] == [m.first_cell] * 2
    assert float(rows[0]["refinement [-]"]) == pytest.approx(REFINEMENT_RATIO ** LEVELS[
        "medium"])
    y20, y40 = (float(r["y+ min [-]"]) for r in rows)
    assert y20 == pytest.approx(WALL_Y_PLUS * REFINEMENT_RATIO, rel=0.06)
    assert y40 / y20 == pytest.approx(2.0 ** 0.9, rel=1e-3)    # u_tau ~ V Re^-0.1
    assert float(rows[0]["y+ max [-]"]) / y20 == pytest.approx(10 ** 0.1, rel=1e-3)


def _slab(level="coarse"):
    spec = _paper(20.0)
    return spec, mesh_of(spec.replace(openfoam={"mesh": level, "plate": "slab"}))


def test_slab_is_a_hole_of_the_planform_thickness_with_closed_inward_faces():
    """The slab: the middle block removed, its six faces wall faces whose normals (right-hand
    rule on the vertex order) point into the hole; the faces close (their area vectors sum
    to zero) and their areas are the box's: 2 (c b + c t + b t)."""
    spec, m = _slab()
    p = spec.wing.planform
    t, c, b = p.thickness, p.root_chord, p.span
    assert m.slab and m.y[2] - m.y[1] == pytest.approx(t, rel=1e-12)
    assert m.y[1] == pytest.approx(-m.y[2], rel=1e-12)
    assert len(m.blocks()) == 26
    nx, ny, nz = m.sx[1].cells, m.sy[1].cells, m.sz[1].cells
    full = sum(s.cells for s in m.sx) * sum(s.cells for s in m.sy) * sum(s.cells for s in m.sz)
    assert m.cells == full - nx * ny * nz == sum(np.prod(n) for _, n, _ in m.blocks())
    assert m.plate_faces == 2 * (nx * nz + ny * nz + nx * ny)
    pts = np.array(m.vertices())
    centre = np.array([(m.x[1] + m.x[2]) / 2, 0.0, (m.z[1] + m.z[2]) / 2])
    total, area = np.zeros(3), 0.0
    for face in m.slab_faces():
        a, bb, cc, d = pts[list(face)]
        normal = 0.5 * np.cross(cc - a, d - bb)          # area vector of a planar quad
        assert normal @ (centre - a) > 0                 # into the slab
        total += normal
        area += np.linalg.norm(normal)
    assert np.allclose(total, 0.0, atol=1e-12)
    assert area == pytest.approx(2 * (c * b + c * t + b * t), rel=1e-12)
    # the wall cells on every slab face are the baffle's; the grading across the edge faces
    # starts from the same wall cell at both corners
    _, baffle = spec, mesh_of(spec)
    assert m.first_cell == pytest.approx(baffle.first_cell, rel=1e-12)
    across = m.sy[1].sections
    assert across[0].first == pytest.approx(m.first_cell, rel=1e-9)
    assert across[-1].last == pytest.approx(m.first_cell, rel=1e-9)
    # the far field stays where it was
    assert m.y[3] == pytest.approx(baffle.y[2], rel=1e-12)


def test_baffle_mesh_unchanged_by_the_slab_option():
    spec = _paper(20.0)
    m = mesh_of(spec)
    assert not m.slab and m.slab_faces() == [] and len(m.blocks()) == 18
    assert m.cells == 69552                     # the committed study's coarse mesh


def test_a_slab_thicker_than_half_the_chord_is_refused():
    spec = _paper(20.0)
    data = spec.data()
    data["wing"]["planform"]["thickness"] = 0.2
    data["openfoam"] = {"plate": "slab"}
    from orchestrator.io.spec import validate_case
    with pytest.raises(SpecError, match=r"wing.planform.thickness: a slab .* at most half the "
                       r"chord \(0.125 m\) thick, got 0.2 m"):
        mesh_of(validate_case(data, "t"))
