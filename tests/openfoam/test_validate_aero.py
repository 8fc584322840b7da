"""The legacy validation table (the first study's committed poses.csv)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from orchestrator.app.validate_aero import COLUMNS, LEVELS, error_table
from orchestrator.errors import SpecError

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "validation" / "openfoam" / "poses.csv"



def _write(tmp_path, rows):
    path = tmp_path / "poses.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return path


def test_error_table_reports_convergence(tmp_path):
    base = {c: "1" for c in COLUMNS}
    rows = []
    # cells 20^3, 30^3, 45^3: grid ratios 1.5 and 1.5
    for level, q, n in zip(LEVELS, (10.0, 11.0, 11.4), (8000, 27000, 91125)):
        rows.append({**base, "mesh": level, "airspeed [m/s]": "40", "theta1 [deg]": "80",
                     "status": "finished", "cells [-]": str(n),
                     "theta2 [deg]": "80", "Q1 cfd [N*m]": str(q)})
    table = error_table(_write(tmp_path, rows))
    p = math.log(1.0 / 0.4) / math.log(1.5)
    assert f"order {p:.2f}, fine-mesh error {-0.4 / (1.5**p - 1):.3g} N*m" in table
    with pytest.raises(SpecError, match="not a validate-aero poses.csv"):
        bad = tmp_path / "bad.csv"
        bad.write_text("a,b\n1,2\n")
        error_table(bad)


def test_the_first_study_stays_printable_and_is_no_longer_in_the_readme():
    table = error_table(COMMITTED)
    assert "| nonfixed-first | 45, 0 | 45.0 | 20 |" in table
    for doc in ("README.md", "docs/aero-validation.md"):
        assert table.splitlines()[2] not in (ROOT / doc).read_text()


def test_readme_tables_are_generated_from_the_committed_qualified_results():
    """The benchmark and wing tables of docs/aero-validation.md are those the committed
    CSVs print."""
    from orchestrator.app.benchmarks import benchmark_table
    from orchestrator.app.cfd_study import study_table

    readme = (ROOT / "docs" / "aero-validation.md").read_text()
    assert benchmark_table(ROOT / "validation/openfoam/benchmarks/benchmarks.csv") in readme
    assert study_table(ROOT / "validation/openfoam/qualified/poses.csv") in readme


def test_the_committed_benchmarks_panel_columns_are_todays_laws():
    """The panel columns of benchmarks.csv (``CN panel``: independence, ``CN panel planform``)
    are the model's at each plate's pose today, so a change of a law shows up here."""
    import pytest

    from orchestrator.app.benchmarks import BENCHMARKS, benchmark_spec, panel_normal
    from orchestrator.io.untrusted import read_csv_rows

    by_name = {b.name: b for b in BENCHMARKS}
    rows = read_csv_rows(ROOT / "validation/openfoam/benchmarks/benchmarks.csv", 1 << 20)
    assert {r["benchmark"] for r in rows} == set(by_name)
    for r in rows:
        b = by_name[r["benchmark"]]
        spec = benchmark_spec(b, r["mesh"], 2)
        for law, col in (("independence", "CN panel [-]"), ("planform", "CN panel planform [-]")):
            assert panel_normal(b, spec, law) == pytest.approx(float(r[col]), rel=1e-3), (b, law)
