"""CSV headers carry units (``name [unit]``), and the readers of the tool take them."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.app.ingest import HISTORY_COLUMNS, LEGACY_HISTORY_COLUMNS, read_history
from orchestrator.io.csv_columns import column, split_column

from .conftest import PAPER_DIR, read_csv_with_units


@pytest.mark.parametrize(("header", "parts"), [
    ("alpha [deg]", ("alpha", "deg")), ("hinge_moment_1 [N*m]", ("hinge_moment_1", "N*m")),
    ("CL [-]", ("CL", "-")), ("omega1 [rad/s]", ("omega1", "rad/s")), ("mode", ("mode", None))])
def test_headers_split_into_name_and_unit(header, parts):
    assert split_column(header) == parts
    assert column(*parts) == header


def test_the_udf_writes_the_header_ingest_reads(tmp_path):
    from orchestrator.io.fluent import generate
    from orchestrator.io.spec import load_case

    spec = load_case(PAPER_DIR / "synchronous_40.yaml")
    generate([spec], tmp_path / "fl")
    udf = (tmp_path / "fl" / spec.name / "motion.c").read_text()
    body = udf.split("static void fw_history_header(void)", 1)[1].split("fclose", 1)[0]
    written = "".join(body.split("fprintf(f, ", 1)[1].split('"')[1::2])
    assert written == ",".join(HISTORY_COLUMNS) + "\\n"
    assert [split_column(h)[1] for h in HISTORY_COLUMNS] == [
        "s", "rad", "rad", "rad/s", "rad/s", "N*m", "N*m", "N*m", "N*m", "-", "-"]


def test_history_of_an_older_udf_without_units_reads_the_same(tmp_path):
    rows = "0,0.1,0.2,1,2,3,4,5,6,0,0\n0.002,0.11,0.21,1,2,3,4,5,6,0,1\n"
    new, old = tmp_path / "new.csv", tmp_path / "old.csv"
    new.write_text(",".join(HISTORY_COLUMNS) + "\n" + rows)
    old.write_text(",".join(LEGACY_HISTORY_COLUMNS) + "\n" + rows)
    (a, pa), (b, pb) = read_history(new), read_history(old)
    assert pa is pb is None and np.array_equal(a, b) and a.shape == (2, 11)
    assert a[1, 2] == 0.21 and a[1, 10] == 1.0


def test_every_csv_of_a_generated_batch_and_a_polar_has_units(tmp_path, cli):
    from orchestrator.io.fluent import generate
    from orchestrator.io.spec import load_cases

    rows = read_csv_with_units(generate(load_cases(PAPER_DIR / "study.yaml"), tmp_path / "fl"))
    assert len(rows) == 15 and {"airspeed [m/s]", "torque_1 [N*m]", "task [-]"} <= set(rows[0])
    code, _, err = cli("polar", PAPER_DIR / "synchronous_40.yaml", "--alpha", "0:90:45",
                       "--out", tmp_path / "p.csv")
    assert code == 0, err
    assert all(split_column(h)[1] for h in read_csv_with_units(tmp_path / "p.csv")[0])


def test_a_polar_csv_of_the_old_header_is_still_ours_to_replace(tmp_path, cli):
    out = tmp_path / "p.csv"
    out.write_text("alpha_deg,CL,CD,CN,CM,x_cp_over_c,hinge_moment_1,hinge_moment_2\n"
                   "0,0,0,0,0,0,0,0\n")
    args = ("polar", PAPER_DIR / "synchronous_40.yaml", "--alpha", "0:90:45", "--out", out)
    code, _, err = cli(*args)
    assert code == 2 and "a foldwing polar CSV); pass --force" in err
    assert cli(*args, "--force")[0] == 0
    assert len(read_csv_with_units(out)) == 3
