"""``foldwing reproduce``: the paper's whole study end to end."""

from __future__ import annotations

import math

import h5py
import pytest

from orchestrator.app.report import TABLE3_COLUMNS, csv_header

from .conftest import read_csv_with_units


@pytest.mark.slow
def test_reproduce_produces_the_study(tmp_path, cli):
    out = tmp_path / "study"
    code, stdout, err = cli("reproduce", "--out", out, "--quiet")
    assert code == 0, err
    for name in ("results.h5", "table3.csv", "table3.md", "index.html", "fig26_modes_40.png",
                 "modes_vs_airspeed.png"):
        assert (out / name).stat().st_size > 0, name
    rows = read_csv_with_units(out / "table3.csv")
    assert list(rows[0]) == [csv_header(k) for k in TABLE3_COLUMNS] and len(rows) == 15
    assert {(r["mode"], float(r["airspeed [m/s]"])) for r in rows} == {
        (m, v) for m in ("synchronous", "nonfixed-first", "fixed-first")
        for v in (10.0, 20.0, 30.0, 40.0, 50.0)}
    nf40 = next(r for r in rows if r["mode"] == "nonfixed-first" and r["airspeed [m/s]"] == "40")
    assert (float(nf40["paper_T1 [N*m]"]), float(nf40["paper_T2 [N*m]"])) == (15.0, 8.0)
    with h5py.File(out / "results.h5", "r") as f:
        assert len(f["mintorque"]) == 15 and len(f["feasibility"]) == 15
        for name, m in f["mintorque"].items():
            t_d = m.attrs["deploy_time"]
            assert m.attrs["status"].startswith("cannot") or t_d <= 1.0 + 1e-9, name
            assert math.isnan(t_d) or t_d > 0
            # never a bare 'ok': a certificate, a hazard statement or 'cannot deploy'
            status = str(m.attrs["status"])
            assert status.startswith(("ok (certified to", "non-monotone:", "cannot deploy")), \
                status
            if not status.startswith("cannot"):
                assert "certified to" in status and m.attrs["certificate_spacing"] > 0
    for row in rows:
        assert row["status"].startswith(("ok (certified to", "non-monotone:", "cannot deploy"))
    assert len(list(out.glob("map_*.png"))) == 15
    assert len(list((out / "fluent").glob("*/motion.c"))) == 15
    assert (out / "fluent" / "submit.sh").exists()
    assert "optimal at 40 m/s" in stdout
