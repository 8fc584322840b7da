"""The separated-flow laws at the qualified OpenFOAM study's poses
(validation/openfoam/qualified/poses.csv) and through the spec (``backend.separated``) into the
scalar backend and its batched twin.

The CFD's classes are qualified by the flat-plate benchmarks (validation/openfoam/benchmarks):
attached and low-aspect-ratio separated plates within 10 % of data, separated plates of AR >= 2
not (+18-19 %), so the face-on pose is compared but not tuned to.
"""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.app.reproduce import default_paper_dir
from orchestrator.app.separated_laws import PLATES, POSES, pose_comparisons, read_csv
from orchestrator.cosim.panel_backend import PanelBackend
from orchestrator.cosim.panel_batch import BatchHingeMoments
from orchestrator.errors import SpecError
from orchestrator.io.build import chain_of
from orchestrator.io.spec import load_case

#: relative tolerance against the CFD at the yawed poses (C_N and Q1)
CFD_TOLERANCE = 0.15


@pytest.fixture(scope="module")
def comparisons() -> dict[str, dict[tuple[str, str], object]]:
    return {law: {(c.kind, c.case): c for c in pose_comparisons(law)}
            for law in ("independence", "planform")}


def _at(comparisons, law: str, kind: str, pose: str, speed: str = "20"):
    return comparisons[law][(kind, next(case for k, case in comparisons[law]
                                        if k == kind and pose in case
                                        and case.endswith(f" {speed} m/s")))]


def test_the_study_panel_column_is_the_default_law(comparisons):
    # the comparison evaluates the same model at the same poses as the study's collection did
    default = _spec(None).backend.separated
    rows = [r for r in read_csv(POSES) if r["mesh"] == "coarse" and r["status"] == "finished"
            and r["plate"] == "baffle"]
    assert len(rows) >= 6
    # the slab's rows (a thickness check) are not the plate the models are: never compared
    for law in comparisons:
        assert len(comparisons[law]) == 3 * len(rows)
    for r in rows:
        pose = f"{r['path']} ({r['theta1 [deg]']}, {r['theta2 [deg]']})"
        for kind, col in (("CN", "CN panel [-]"), ("Q1", "Q1 panel [N*m]")):
            c = _at(comparisons, default, kind, pose, r["airspeed [m/s]"])
            assert c.model == pytest.approx(float(r[col]), rel=2e-3, abs=1e-9)


def test_planform_law_within_15_percent_at_the_synchronous_yawed_pose(comparisons):
    # (30, 30) deg: 25.7 deg true incidence, flow 56 deg off the chord. Old law: -50 % in C_N,
    # -60 % in Q1
    for kind in ("CN", "Q1"):
        new = _at(comparisons, "planform", kind, "synchronous (30, 30)")
        old = _at(comparisons, "independence", kind, "synchronous (30, 30)")
        assert abs(new.error) <= CFD_TOLERANCE, (kind, new.reference, new.model)
        assert old.error < -0.45


def test_planform_law_gap_at_the_nonfixed_first_start(comparisons):
    # (45, 0) deg: flow along the span at 45 deg. The remaining gap, stated in the README:
    # C_N -13 % (1.16 against 1.33; within 15 %), Q1 -20 % (the CFD's load centre lies 0.36 of
    # the span from the tip, the law's 0.42); the old law: -54 % and -64 %
    cn = _at(comparisons, "planform", "CN", "nonfixed-first (45, 0)")
    q1 = _at(comparisons, "planform", "Q1", "nonfixed-first (45, 0)")
    assert abs(cn.error) <= CFD_TOLERANCE
    assert cn.error == pytest.approx(-0.13, abs=0.02)
    assert q1.error == pytest.approx(-0.20, abs=0.02)
    for kind in ("CN", "Q1", "Q2"):
        old = _at(comparisons, "independence", kind, "nonfixed-first (45, 0)")
        new = _at(comparisons, "planform", kind, "nonfixed-first (45, 0)")
        assert abs(new.error) < 0.5 * abs(old.error)


def test_planform_law_along_the_span_at_70_deg(comparisons):
    # (70, 0) deg: the nonfixed-first path past the low-AR plate's stall, flow along the span.
    # Run after the law was fixed (a blind prediction: C_N 1.19, Q1 78.3 N*m). The README names
    # the gap: C_N -15 % (just within 15 %), Q1 -21 % (the load centre, as at (45, 0) deg)
    cn = _at(comparisons, "planform", "CN", "nonfixed-first (70, 0)")
    q1 = _at(comparisons, "planform", "Q1", "nonfixed-first (70, 0)")
    assert abs(cn.error) <= CFD_TOLERANCE, (cn.reference, cn.model)
    assert q1.error == pytest.approx(-0.21, abs=0.02)
    old = _at(comparisons, "independence", "CN", "nonfixed-first (70, 0)")
    assert abs(cn.error) < abs(old.error)


def test_cfd_hinge_moments_scale_with_the_dynamic_pressure():
    # sharp-edged plates: separation fixed at the edges, so Q1 ~ V^2 and C_N independent of the
    # Reynolds number (2x airspeed: 4x Q1), at the attached and the yawed reference pose
    rows = {(r["theta1 [deg]"], r["theta2 [deg]"], r["airspeed [m/s]"]): r
            for r in read_csv(POSES) if r["mesh"] == "coarse" and r["status"] == "finished"
            and r["plate"] == "baffle"}
    pairs = [k[:2] for k in rows if k[2] == "40"]
    assert len(pairs) == 2
    for pose in pairs:
        fast, slow = rows[(*pose, "40")], rows[(*pose, "20")]
        ratio = float(fast["Q1 cfd [N*m]"]) / float(slow["Q1 cfd [N*m]"])
        assert ratio == pytest.approx(4.0, rel=0.02), pose
        assert float(fast["CN cfd [-]"]) == pytest.approx(float(slow["CN cfd [-]"]), rel=0.02)


def test_no_pose_class_is_farther_from_the_cfd_with_the_planform_law(comparisons):
    # the rule for the default: in every class with CFD, the planform law's largest |error| in
    # C_N and Q1 is no larger than the independence law's, to 0.5 points (the laws are equal
    # without yaw; the attached (80, 80) pose has 1.8 deg of it: +15.07 % against +15.05 %)
    worst = {}
    for law in ("independence", "planform"):
        for c in comparisons[law].values():
            if c.kind in ("CN", "Q1") and abs(c.reference) > 1e-3:
                key = (law, c.case.split(" ", 1)[0])
                worst[key] = max(worst.get(key, 0.0), abs(c.error))
    classes = {cls for _, cls in worst}
    assert {"attached", "yawed", "face-on", "stall"} <= classes
    for cls in classes:
        assert worst[("planform", cls)] <= worst[("independence", cls)] + 0.005, cls


def test_cfd_face_on_against_the_plates_and_the_benchmark():
    # face-on (90, 0) the qualified CFD gives C_N 1.37; the plates of AR 3.6-9 measured
    # 1.16-1.18: +16-18 %, as on the AR 6 face-on benchmark (+18.5 %), which is why the
    # separated class of AR >= 2 is not a reference
    cfd = [float(r["CN cfd [-]"]) for r in read_csv(POSES)
           if (r["theta1 [deg]"], r["theta2 [deg]"], r["status"]) == ("90", "0", "finished")]
    plates = [float(r["CN90 [-]"]) for r in read_csv(PLATES / "face_on.csv")
              if 3.0 <= float(r["aspect_ratio [-]"]) < 20.0]
    assert len(cfd) >= 1 and len(plates) == 3
    assert 1.1 * max(plates) < min(cfd) < 1.25 * min(plates)


def _spec(law: str | None):
    spec = load_case(default_paper_dir() / "synchronous_40.yaml")
    return spec if law is None else spec.replace(**{"backend.separated": law})


def test_spec_selects_the_law_and_refuses_others():
    assert _spec(None).backend.separated == "planform"
    for law in ("independence", "planform"):
        spec = _spec(law)
        assert PanelBackend.from_spec(spec, chain_of(spec)).model.params.law == law
    with pytest.raises(SpecError, match="separated"):
        _spec("cross-flow")


def test_batched_twin_equals_the_scalar_backend_with_the_planform_law():
    spec = _spec("planform")
    backend = PanelBackend.from_spec(spec, chain_of(spec))
    rng = np.random.default_rng(4)
    q = rng.uniform(0.0, np.radians(90.0), size=(40, 2))
    qd = rng.normal(size=(40, 2)) * 3.0
    batch = BatchHingeMoments(backend)(q, qd)
    for k in range(len(q)):
        h = backend.hinge_moments(0.0, q[k], qd[k], None)
        assert batch[k] == pytest.approx([h.moment1, h.moment2], rel=1e-9, abs=1e-9)


def test_the_validation_page_holds_the_error_table():
    from pathlib import Path

    from orchestrator.app.separated_laws import ROOT, error_table

    assert error_table() in Path(ROOT / "docs" / "aero-validation.md").read_text()
