"""Case groups carry dimension scales: netCDF readers see ``t`` and ``axis`` as coordinates."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from .conftest import PAPER_DIR


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    from orchestrator.cli import main

    out = tmp_path_factory.mktemp("x") / "vac.h5"
    assert main(["run", str(PAPER_DIR / "fixed_first_10.yaml"), "--out", str(out),
                 "--backend", "vacuum"]) == 0
    with h5py.File(out, "r") as f:
        (cid,) = f["cases"]
    return out, cid


def test_channels_have_t_and_axis_scales(run_file):
    out, cid = run_file
    with h5py.File(out, "r") as f:
        g = f["cases"][cid]
        assert g["t"].is_scale and g["axis"].is_scale and list(g["axis"][()]) == [1, 2]
        theta = g["theta"]
        assert theta.dims[0][0] == g["t"] and theta.dims[1][0] == g["axis"]
        assert g["energy"].dims[0][0] == g["t"]


def test_xarray_reads_t_as_a_coordinate(run_file):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    out, cid = run_file
    with xr.open_dataset(out, group=f"cases/{cid}", engine="h5netcdf",
                         phony_dims="sort") as ds:
        assert "t" in ds.coords and "axis" in ds.coords
        assert ds["theta"].dims == ("t", "axis")
        assert ds["theta"].attrs["units"] == "rad"
        last = ds["theta"].sel(axis=2).isel(t=-1).item()
        with h5py.File(out, "r") as f:
            assert last == f["cases"][cid]["theta"][-1, 1]
            assert np.array_equal(ds["t"].values, f["cases"][cid]["t"][()])


def _scales_resolve(path) -> int:
    n = 0
    with h5py.File(path, "r") as f:
        for g in f["cases"].values():
            theta = g["theta"]
            assert theta.dims[0][0].name == g["t"].name and theta.dims[1][0].name == g["axis"].name
            n += 1
    return n


def test_sweep_merges_keep_the_scales(tmp_path, cli):
    """Sweep parts are copied into the results file (and kept cases into its replacement):
    the scales must point into the new file, not the part that was deleted."""
    import shutil

    shutil.copy(PAPER_DIR / "paper_wing.yaml", tmp_path / "paper_wing.yaml")
    spec = tmp_path / "s.yaml"
    out = tmp_path / "o.h5"
    for speeds in ("[10.0, 20.0]", "[10.0, 20.0, 30.0]"):
        spec.write_text("base: paper_wing.yaml\nname: s\nbackend: {kind: vacuum}\n"
                        f"time: {{t_max: 0.2}}\nsweep:\n  airspeed: {speeds}\n")
        code, _, err = cli("sweep", spec, "--out", out, "--workers", "2", "--no-progress")
        assert code == 0, err
    assert _scales_resolve(out) == 3
