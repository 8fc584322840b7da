"""The shipped Fluent sample (``cases/samples/fluent``): what today's code makes, and a known
answer for the calibration (the panel model made the data, so the fit must return it)."""

from __future__ import annotations

import numpy as np
import pytest
from fluent_helpers import GCC, read_csv
from sample_history import CASES, SAMPLE, write_sample

from orchestrator.app.ingest import ingest
from orchestrator.results import open_results
from surrogate.calibrate import NOMINAL, calibrate, read_fluent_cases

NUMERIC = ("hinge_history.csv",)


def _files(root):
    return sorted(p.relative_to(root) for p in root.rglob("*") if p.is_file())


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_the_shipped_fluent_sample_is_what_the_harness_makes_today(tmp_path):
    """Every file of the sample is remade: the generated case files byte for byte, the
    histories to 1e-9 of each column's range (the panel model's last bits may differ between
    CPUs). A changed template or model fails here: remake the sample with
    ``python tests/fluent/sample_history.py cases/samples/fluent`` (after removing it)."""
    made = tmp_path / "sample"
    write_sample(made)
    assert _files(made) == _files(SAMPLE)
    for rel in _files(SAMPLE):
        if rel.name in NUMERIC:
            head_a, a = read_csv(SAMPLE / rel)
            head_b, b = read_csv(made / rel)
            assert head_a == head_b and a.shape == b.shape, rel
            scale = np.maximum(np.ptp(a, axis=0), 1e-300)
            assert np.all(np.abs(a - b) <= 1e-9 * scale + 1e-12), rel
        elif rel.name == "fw-loads.out":   # Fluent's report file: numbers after 3 header lines
            la, lb = ((d / rel).read_text().splitlines() for d in (SAMPLE, made))
            assert la[:3] == lb[:3] and len(la) == len(lb), rel
            a = np.array([[float(x) for x in r.split()] for r in la[3:]])
            b = np.array([[float(x) for x in r.split()] for r in lb[3:]])
            scale = np.maximum(np.ptp(a, axis=0), 1e-300)
            assert np.all(np.abs(a - b) <= 1e-9 * scale + 1e-12), rel
        else:
            assert (made / rel).read_bytes() == (SAMPLE / rel).read_bytes(), rel


def test_the_sample_ingests_and_calibration_recovers_the_model_that_made_it(tmp_path):
    """Ingest: three complete cases whose Fluent report files agree with the UDF's history.
    Calibrate (all three corrections, every third case held out): the panel model made the
    histories, so the fit must return the nominal corrections, and it does to within the
    explicit coupling's lag (measured: 3e-5 on the C_D90 scale)."""
    out = tmp_path / "fluent.h5"
    ingest(SAMPLE, out)
    with open_results(out) as r:
        cases = r.cases(source="fluent")
        assert sorted(c.name for c in cases) == sorted(CASES)
        assert all(c.status == "complete" for c in cases)
        for c in cases:
            assert r.f["cases"][c.case_id].attrs["report_check"] == "ok"
    result = calibrate(read_fluent_cases(out))
    for name, nominal in NOMINAL.items():
        assert abs(result.params[name] - nominal) < 1e-4, (name, result.params)
    held_out = result.errors["held-out cases"]
    assert np.all(np.asarray(held_out["after"]) <= np.asarray(held_out["before"]) * 1.01)
