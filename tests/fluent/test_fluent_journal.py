"""run.jou: every required setting with the case's values; one journal pinned as a golden file
(tests/fluent/golden/run.jou, the paper's nonfixed-first case at 40 m/s)."""

from __future__ import annotations

import os
import re
from pathlib import Path

from fluent_helpers import PAPER, journal_cg, paper_case

from orchestrator import __version__
from orchestrator.io.fluent import UDF_NAMES, generate, zone_reference_points
from orchestrator.io.spec import load_case

GOLDEN = Path(__file__).parent / "golden" / "run.jou"


def _journal(spec, tmp_path) -> str:
    generate([spec], tmp_path / "g")
    return (tmp_path / "g" / spec.name / "run.jou").read_text()


def _line(journal: str, pattern: str) -> str:
    hits = [ln for ln in journal.splitlines() if re.fullmatch(pattern, ln)]
    assert len(hits) == 1, f"{pattern!r}: {len(hits)} matching lines"
    return hits[0]


def test_required_settings_with_the_case_values(tmp_path):
    spec = paper_case("fixed_first_30", airspeed=37.5, **{
        "time.dt": 0.001, "time.t_max": 0.75, "air.density": 1.1, "air.viscosity": 1.9e-5,
        "fluent.turbulence_model": "k-omega-sst", "fluent.iterations_per_step": 30,
        "fluent.wing_zone": "wing_wall", "fluent.plate_zone": "plate-wall",
        "fluent.inlet_zone": "far_in", "fluent.outlet_zone": "far_out",
        "fluent.wall_zones": ["cyl_side"], "fluent.case_file": "mesh_v2.msh",
        "fluent.release": "2024R1", "fluent.autosave_every": 25,
        "joints.axis1.point": [0.02, 0.0, 0.01], "joints.axis2.point": [0.0, 0.1, 0.0]})
    j = _journal(spec, tmp_path)
    _line(j, r'/file/set-tui-version "24\.1"')
    assert "Written for Ansys Fluent 2024R1" in j
    _line(j, r'/file/read-case "mesh_v2\.msh"')
    _line(j, r"/define/materials/change-create air air yes constant 1\.1 no no yes constant "
             r"1\.9e-05 no no no")
    _line(j, r"/define/models/viscous/kw-sst yes")
    _line(j, r"/define/models/unsteady-1st-order\? yes")
    _line(j, r"/define/boundary-conditions/set/velocity-inlet far_in \(\) vmag no 37\.5 quit")
    _line(j, r"/define/boundary-conditions/set/pressure-outlet far_out \(\) gauge-pressure no 0 "
             r"quit")
    _line(j, r"/define/boundary-conditions/set/wall wing_wall plate-wall cyl_side \(\) "
             r"shear-bc no-slip quit")
    _line(j, r"/define/dynamic-mesh/dynamic-mesh\? yes no no no no")
    _line(j, r"/define/dynamic-mesh/controls/smoothing\? yes")
    _line(j, r"/define/dynamic-mesh/controls/remeshing\? yes")
    _line(j, r'/define/user-defined/compiled-functions compile "libudf" yes "motion\.c" "" ""')
    _line(j, r'/define/user-defined/compiled-functions load "libudf"')
    _line(j, r'\(rpsetvar \'foldwing/wing-zone-id \(thread-name->id "wing_wall"\)\)')
    _line(j, r'\(rpsetvar \'foldwing/plate-zone-id \(thread-name->id "plate-wall"\)\)')
    for hook, udf in (("initialization", "init"), ("execute-at-end", "step"),
                      ("read-data", "read_state"), ("write-data", "write_state")):
        _line(j, rf'/define/user-defined/function-hooks/{hook} "{UDF_NAMES[udf]}::libudf" ""')
    _line(j, rf'/define/dynamic-mesh/zones/create wing_wall rigid-body '
             rf'"{UDF_NAMES["wing_motion"]}::libudf" no .*')
    _line(j, rf'/define/dynamic-mesh/zones/create plate-wall rigid-body '
             rf'"{UDF_NAMES["plate_motion"]}::libudf" no .*')
    _line(j, r"/solve/set/transient-controls/time-step-size 0\.001")
    _line(j, r"/solve/set/transient-controls/number-of-time-steps 750")
    _line(j, r"/solve/set/transient-controls/max-iterations-per-time-step 30")
    _line(j, r"/solve/dual-time-iterate 750 30")
    _line(j, r"/file/auto-save/data-frequency 25")
    _line(j, r'/file/start-transcript "transcript\.txt"')
    assert j.rstrip().endswith("/exit yes")
    # the CG locations are the hinge points: P2 for the plate, P1 (moved by R_P d_p) for the wing
    ref = zone_reference_points(spec)
    assert journal_cg(j, "plate-wall") == list(ref["plate"]) == [0.0, 0.1, 0.0]
    assert journal_cg(j, "wing_wall") == list(ref["wing"])
    assert ref["wing"].tolist() == [0.02, 0.1, 0.01]   # stowed: R_P = I
    # order: UDF loaded before its functions are hooked and zones use it; init before iterate
    order = [j.index(s) for s in ("compiled-functions load", "function-hooks/initialization",
                                  "zones/create", "initialize-flow", "dual-time-iterate")]
    assert order == sorted(order)


def test_default_model_is_k_epsilon_and_table_2_air(tmp_path):
    j = _journal(load_case(PAPER / "synchronous_10.yaml"), tmp_path)
    _line(j, r"/define/models/viscous/ke-standard yes")
    _line(j, r"/define/materials/change-create air air yes constant 1\.205 no no yes constant "
             r"2\.593e-05 no no no")
    _line(j, r"/solve/set/transient-controls/time-step-size 0\.002")
    _line(j, r"/solve/dual-time-iterate 500 20")


def _unstamped(text: str, case_id: str) -> str:
    return text.replace(case_id, "<case_id>").replace(f"foldwing-cosim {__version__}",
                                                       "foldwing-cosim <version>")


def test_golden_journal(tmp_path):
    spec = load_case(PAPER / "nonfixed_first_40.yaml")
    text = _unstamped(_journal(spec, tmp_path), spec.case_id)
    if os.environ.get("FOLDWING_UPDATE_GOLDEN") == "1":
        GOLDEN.write_text(text)
    assert text == GOLDEN.read_text(), ("run.jou changed; review the diff and rerun with "
                                        "FOLDWING_UPDATE_GOLDEN=1 to accept it")
