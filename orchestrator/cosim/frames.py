"""A run's histories as an xarray Dataset or a pandas DataFrame (optional extras).

``pip install 'foldwing-cosim[xarray]'`` for :func:`to_xarray`,
``pip install 'foldwing-cosim[dataframe]'`` for :func:`to_dataframe`; without them each raises
ImportError naming the extra. Units are SI, angles in radians, axis 1 the non-fixed and axis 2
the fixed joint; each variable or column carries its unit (``attrs["units"]``).
"""

from __future__ import annotations

import importlib

from .loop import CHANNELS, RunResult

_EXTRA = {"xarray": "xarray", "pandas": "dataframe"}


def _require(module: str, what: str):
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"{what} needs {module}, an optional extra: pip install "
                          f"'foldwing-cosim[{_EXTRA[module]}]'") from None


def _channels(result: RunResult) -> list[str]:
    return [name for name in CHANNELS if name in result.arrays]


def _run_attrs(result: RunResult) -> dict:
    return {"outcome": result.outcome, "deploy_time": result.deploy_time,
            "arrival1": result.arrival[0], "arrival2": result.arrival[1]}


def to_xarray(result: RunResult):
    """The histories of ``result`` as an ``xarray.Dataset``.

    Coordinates ``t`` [s] (one per coupling step boundary) and ``axis`` (1, 2); one data
    variable per channel of :data:`~orchestrator.cosim.loop.CHANNELS`, in that order, with
    dimensions ``(t,)`` or ``(t, axis)`` and ``attrs["units"]`` (``theta`` rad, ``omega``
    rad/s, ``hinge_moment_aero`` N*m, ``work_*`` J, ...). Dataset attributes: ``outcome``,
    ``deploy_time``, ``arrival1``, ``arrival2`` [s] (nan where an axis did not arrive).
    """
    xr = _require("xarray", "RunResult.to_xarray()")
    t = result.arrays["t"]
    data = {}
    for name in _channels(result):
        arr = result.arrays[name]
        dims = ("t", "axis") if arr.ndim == 2 else ("t",)
        data[name] = xr.Variable(dims, arr, attrs={"units": CHANNELS[name][1]})
    return xr.Dataset(data, coords={"t": ("t", t, {"units": "s"}),
                                    "axis": ("axis", [1, 2], {"long_name": "joint axis (1: "
                                                              "non-fixed, 2: fixed)"})},
                      attrs=_run_attrs(result))


def dataframe_columns(result: RunResult) -> list[tuple[str, str]]:
    """``(column, unit)`` of :func:`to_dataframe`, in order."""
    out = []
    for name in _channels(result):
        unit = CHANNELS[name][1]
        out += ([(f"{name}_1", unit), (f"{name}_2", unit)] if result.arrays[name].ndim == 2
                else [(name, unit)])
    return out


def to_dataframe(result: RunResult):
    """The histories of ``result`` as a ``pandas.DataFrame``, one row per coupling step
    boundary.

    Index ``t`` [s]. Columns, in the order of :data:`~orchestrator.cosim.loop.CHANNELS`:
    ``theta_1, theta_2`` [rad], ``omega_1, omega_2`` [rad/s], ``alpha_1, alpha_2`` [rad/s^2],
    ``hinge_moment_aero_1, _2``, ``torque_drive_1, _2``, ``torque_joint_1, _2``,
    ``reaction_torque_1, _2`` [N*m], ``joint_status_1, _2`` (code), ``work_drive_1, _2``,
    ``work_aero_1, _2``, ``work_joint_1, _2``, ``work_gravity_1, _2`` [J], ``energy`` [J],
    ``coupling_iterations``, ``coupling_residual`` [N*m] (``_1``: axis 1, ``_2``: axis 2).
    ``df.attrs["units"]`` maps every column (and ``t``) to its unit; ``df.attrs`` also holds
    ``outcome``, ``deploy_time``, ``arrival1``, ``arrival2`` [s].
    """
    pd = _require("pandas", "RunResult.to_dataframe()")
    columns = {}
    for name in _channels(result):
        arr = result.arrays[name]
        if arr.ndim == 2:
            columns[f"{name}_1"], columns[f"{name}_2"] = arr[:, 0], arr[:, 1]
        else:
            columns[name] = arr
    df = pd.DataFrame(columns, index=pd.Index(result.arrays["t"], name="t"))
    df.attrs.update(_run_attrs(result))
    df.attrs["units"] = {"t": "s", **dict(dataframe_columns(result))}
    return df
