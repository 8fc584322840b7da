"""``Results.uncertainty()`` and ``Results.designs()``: the study groups read back typed, as
their writers stored them, and refused in one line when someone else's file is malformed."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from orchestrator.app.design import Limits, design_case, write_design
from orchestrator.errors import SpecError
from orchestrator.io.hdf5 import atomic_h5
from orchestrator.results import open_results

from ..conftest import vacuum_case
from .test_uncertainty_cli import vacuum_study


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    """A vacuum study (N = 2, one input, two modes: 6 samples per base case) and a design."""
    from orchestrator.cli import main

    tmp = tmp_path_factory.mktemp("readers")
    out = tmp / "u.h5"
    assert main(["-qq", "uncertainty", str(vacuum_study(tmp)), "--out", str(out),
                 "--cap", "80", "--tol", "0.25"]) == 0
    case = vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0, time={"t_max": 0.5})
    limits = Limits(latch_energy=30.0)
    res = design_case(case, limits, cap=24.0, grid=4)
    with atomic_h5(out, update=True) as f:
        write_design(f, res, limits)
    return out, res


def test_the_uncertainty_group_reads_back_as_stored(study_file):
    out, _ = study_file
    with open_results(out) as r:
        u = r.uncertainty()
    with h5py.File(out, "r") as f:
        g = f["uncertainty"]
        assert np.array_equal(u.values, g["values"][()]) and np.array_equal(u.unit, g["unit"][()])
        for name, d in g["outputs"].items():
            assert np.array_equal(u.outputs[name], d[()], equal_nan=True)
            assert u.outputs[name].units == d.attrs["units"]
        for name, h in g["sobol"].items():
            for key in ("S1", "ST", "S1_conf", "ST_conf"):
                assert np.array_equal(u.sobol[name][key], h[key][()], equal_nan=True)
    assert (u.method, u.samples, u.seed, u.paths) == ("sobol", 2, 4, ("wing.cg.0",))
    assert u.values.shape == (6, 1) and 0.6 <= u.values.min() and u.values.max() <= 0.8
    assert [b[1] for b in u.bases] == ["nonfixed-first", "fixed-first"]
    assert all(isinstance(b[0], str) and isinstance(b[1], str) for b in u.bases)
    assert u.outputs["min_torque"].units == "N*m" and u.outputs["min_torque"].shape == (2, 6)
    mc = u.mode_choice
    assert mc.modes == ("nonfixed-first", "fixed-first") and all(isinstance(m, str)
                                                                 for m in mc.modes)
    # every sample is counted once: a mode, a tie or none
    np.testing.assert_allclose(mc.probability.sum(axis=1) + mc.tie + mc.none, 1.0)
    assert u.inputs["wing.cg.0"]["dist"] == "uniform"


def test_the_design_groups_read_back_as_computed(study_file):
    out, res = study_file
    with open_results(out) as r:
        (d,) = r.designs()
    assert d.name == res.name and d.mode == "nonfixed-first" and isinstance(d.note, str)
    assert d.recommended == res.recommended
    for key in ("pairs", "costs", "peak_omega", "pareto", "admissible"):
        assert np.array_equal(getattr(d, key), getattr(res, key), equal_nan=True), key
    assert d.pareto.dtype == bool and d.limits["latch_energy"] == 30.0
    assert d.margins == pytest.approx(res.margins)
    assert "drive_torque [N*m]" in d.cost_names


def test_files_without_the_groups_give_none_and_empty(tmp_path):
    from orchestrator.cli import main

    from ..conftest import REPO

    out = tmp_path / "r.h5"
    assert main(["-qq", "run", str(REPO / "cases" / "paper" / "fixed_first_10.yaml"),
                 "--backend", "vacuum", "--out", str(out)]) == 0
    with open_results(out) as r:
        assert r.uncertainty() is None and r.designs() == [] and r.openfoam() == []


@pytest.mark.parametrize("damage, where", [
    (lambda f: f["uncertainty/outputs/min_torque"].attrs.create("units", 3), "units"),
    (lambda f: (f["uncertainty"].pop("values"),
                f["uncertainty"].create_dataset("values", data=np.zeros((5, 1)))), "values"),
    (lambda f: f["uncertainty"].attrs.modify("paths", "not json"), "paths"),
    (lambda f: f["uncertainty"].attrs.modify("paths", "[" * 5000 + "]" * 5000), "paths"),
    (lambda f: f["design"][next(iter(f["design"]))].attrs.modify("recommended", 999),
     "recommended"),
    (lambda f: f["design"][next(iter(f["design"]))].attrs.create("recommended", np.nan),
     "recommended"),
    (lambda f: f["uncertainty"].attrs.create("samples", np.inf), "samples"),
    (lambda f: (f["uncertainty"].pop("bases"), f["uncertainty"].create_dataset(
        "bases", data=np.array([(b"a", b"b", b"fast")], dtype=[("name", "S4"), ("mode", "S4"),
                                                               ("airspeed", "S4")]))), "bases"),
    (lambda f: (f["design"][next(iter(f["design"]))].pop("pareto"),
                f["design"][next(iter(f["design"]))].create_dataset("pareto", data=[True])),
     "pareto"),
])
def test_a_malformed_study_group_is_refused_in_one_line(study_file, tmp_path, damage, where):
    import shutil

    out, _ = study_file
    bad = tmp_path / "bad.h5"
    shutil.copy(out, bad)
    with h5py.File(bad, "r+") as f:
        damage(f)
    with open_results(bad) as r, pytest.raises(SpecError) as err:
        r.uncertainty()
        r.designs()
    text = str(err.value)
    assert where in text and "\n" not in text and str(bad) in text
