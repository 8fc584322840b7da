"""RunResult.to_dataframe() / to_xarray() (optional extras) and their missing-extra errors."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from orchestrator.app.runner import run_case
from orchestrator.cosim.frames import dataframe_columns
from orchestrator.cosim.loop import CHANNELS

from .conftest import vacuum_case


@pytest.fixture(scope="module")
def result():
    r = run_case(vacuum_case("fixed-first", 20.0, 5.0))
    assert r.outcome == "deployed"
    return r


@pytest.mark.parametrize(("method", "module", "extra"), [
    ("to_dataframe", "pandas", "dataframe"), ("to_xarray", "xarray", "xarray")])
def test_a_missing_extra_is_named_in_one_line(result, monkeypatch, method, module, extra):
    monkeypatch.setitem(sys.modules, module, None)   # `import module` now fails
    with pytest.raises(ImportError) as err:
        getattr(result, method)()
    assert str(err.value) == (f"RunResult.{method}() needs {module}, an optional extra: "
                              f"pip install 'foldwing-cosim[{extra}]'")


def test_dataframe_columns_units_and_values(result):
    pd = pytest.importorskip("pandas", reason="optional extra [dataframe] not installed")
    df = result.to_dataframe()
    cols = dataframe_columns(result)
    assert list(df.columns) == [c for c, _ in cols]
    assert list(df.columns[:4]) == ["theta_1", "theta_2", "omega_1", "omega_2"]
    assert len(cols) == sum(n for n, _ in CHANNELS.values())
    assert df.attrs["units"]["theta_1"] == "rad" and df.attrs["units"]["t"] == "s"
    assert df.attrs["units"]["hinge_moment_aero_2"] == "N*m"
    assert df.index.name == "t" and isinstance(df.index, pd.Index)
    assert np.array_equal(df.index.to_numpy(), result.arrays["t"])
    assert np.array_equal(df["omega_2"].to_numpy(), result.arrays["omega"][:, 1])
    # at the arrival time of axis 1 (a separate output) axis 1 sits at its deployed 90 deg
    row = df.loc[df.index >= result.arrival[0]].iloc[0]
    assert math.isclose(math.degrees(row["theta_1"]), 90.0, abs_tol=1e-6)
    assert df.attrs["deploy_time"] == result.deploy_time


def test_xarray_dataset_equals_the_stored_file_read_by_xarray(result, tmp_path):
    xr = pytest.importorskip("xarray", reason="optional extra [xarray] not installed")
    pytest.importorskip("h5netcdf", reason="optional extra [xarray] not installed")
    from orchestrator.io.hdf5 import write_run

    spec = vacuum_case("fixed-first", 20.0, 5.0)
    path = tmp_path / "run.h5"
    write_run(path, spec, result)
    ds = result.to_xarray()
    assert ds["theta"].dims == ("t", "axis") and ds["energy"].dims == ("t",)
    assert ds["t"].attrs["units"] == "s" and ds["omega"].attrs["units"] == "rad/s"
    with xr.open_dataset(path, group=f"cases/{spec.case_id}", engine="h5netcdf",
                         phony_dims="sort") as stored:   # the dimension scales of the file
        for name in ("theta", "hinge_moment_aero", "energy"):
            assert np.array_equal(stored[name].values, ds[name].values), name
        assert np.array_equal(stored["t"].values, ds["t"].values)
        assert stored["axis"].values.tolist() == ds["axis"].values.tolist() == [1, 2]
    assert math.isclose(float(ds["theta"].sel(axis=1).isel(t=-1)), math.radians(90),
                        abs_tol=1e-6)
    assert ds.attrs["outcome"] == "deployed"
