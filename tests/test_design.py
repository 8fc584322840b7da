"""Multi-criteria design on the vacuum two-stage swing (no gravity), where the latch energies
and the deployment time of every candidate are known in closed form.

Nonfixed-first from rest: each latch absorbs all the kinetic energy its torque gave, T_i pi/2,
and the deployment takes sqrt(pi I1 / T1) + sqrt(pi I2 / T2) (I1, I2 as in the uq tests).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import yaml

from orchestrator.app.design import Limits, Motor, admissible_mask, design_case, pareto_mask

from .conftest import PAPER_DIR, vacuum_case
from .uq.test_ray_minimum import inertias


def brute_pareto(costs):
    n = len(costs)
    keep = np.isfinite(costs).all(axis=1)
    for i, j in itertools.product(range(n), range(n)):
        if keep[i] and np.isfinite(costs[j]).all() and np.all(costs[j] <= costs[i]) \
                and np.any(costs[j] < costs[i]):
            keep[i] = False
    return keep


def test_pareto_mask_equals_brute_force():
    rng = np.random.default_rng(1)
    costs = rng.integers(0, 5, size=(60, 3)).astype(float)   # many ties
    costs[::7, 1] = np.nan
    assert np.array_equal(pareto_mask(costs), brute_pareto(costs))


def test_motor_limit_is_the_motor_line():
    pairs = np.array([[10.0, 10.0], [10.0, 10.0], [30.0, 5.0]])
    costs = np.ones((3, 4))
    omega = np.array([[4.9, 1.0], [5.1, 1.0], [0.0, 0.0]])
    ok = admissible_mask(pairs, costs, omega, Limits(motor=Motor(stall_torque=20, free_speed=10)))
    # at 10 N*m of a 20 N*m stall line the motor still delivers it up to 5 rad/s; 30 > stall
    assert ok.tolist() == [True, False, False]


@pytest.mark.slow
def test_design_of_the_vacuum_swing(tmp_path):
    spec = vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0)
    I1, I2 = inertias(spec)
    limit = 9.0
    res = design_case(spec, Limits(latch_energy=limit), cap=12.0, grid=13)
    T1, T2 = res.pairs.T
    with np.errstate(divide="ignore"):
        t = np.sqrt(math.pi * I1 / T1) + np.sqrt(math.pi * I2 / T2)
    deploys = t <= 1.0
    assert np.array_equal(np.isfinite(res.costs).all(axis=1), deploys)
    c = res.costs[deploys]
    np.testing.assert_allclose(c[:, 0], np.maximum(T1, T2)[deploys], rtol=0, atol=0)
    np.testing.assert_allclose(c[:, 1], math.pi / 2 * np.maximum(T1, T2)[deploys], rtol=1e-6)
    np.testing.assert_allclose(c[:, 3], t[deploys], rtol=1e-5)
    assert np.array_equal(res.pareto, brute_pareto(res.costs))
    # the recommendation: the smallest max torque whose latch energy is within the limit
    # (then the shortest deployment)
    ok = deploys & (math.pi / 2 * np.maximum(T1, T2) <= limit)
    best = min(np.flatnonzero(ok), key=lambda i: (max(res.pairs[i]), t[i]))
    assert res.recommended == best
    assert res.margins["latch_energy"] == limit - res.costs[best, 1] > 0


@pytest.mark.slow
@pytest.mark.parametrize("device, what", [("damping", "a damper"), ("friction", "a brake")])
def test_only_a_damper_meets_a_low_energy_limit(tmp_path, cli, device, what):
    """Every deploying candidate takes more than 5 J: a damper on the latch that takes the
    most is sized, and its run meets the limit."""
    spec = {"base": "paper_wing.yaml", "name": "dz", "mode": "nonfixed-first", "gravity": 0.0,
            "backend": {"kind": "vacuum"}, "time": {"t_max": 1.0, "t_end": 2.0},
            "limits": {"latch_energy": 6.0}}
    (tmp_path / "paper_wing.yaml").write_text((PAPER_DIR / "paper_wing.yaml").read_text())
    p = tmp_path / "d.yaml"
    p.write_text(yaml.safe_dump(spec))
    out = tmp_path / "d.h5"
    code, stdout, err = cli("design", p, "--out", out, "--cap", "12", "--grid", "7",
                            "--device", device, "--c-max", "10")
    assert code == 0, err
    assert "none admissible" in stdout and f"{what} on axis" in stdout
    import h5py

    with h5py.File(out, "r") as f:
        g = f["design/dz"]
        assert g.attrs["recommended"] == -1
        assert g.attrs["damper_energy"] <= 6.0 and g.attrs["damper_device"] == device
        assert g["costs"].shape == (49, 4)
        # the line says what the stored sizing does: its value, energy against the limit and
        # deployment, then how the sizing went
        c, E = g.attrs["damper_c"], g.attrs["damper_energy"]
        unit = "N*m*s/rad" if device == "damping" else "N*m"
        t = g.attrs["damper_deploy_time"]
        does = f"deploys in {t:.3g} s" if t <= 1.0 else f"deploys too late ({t:.3g} s)"
        said = f"{device} {c:.3g} {unit}: latch energy {E:.3g} J (limit 6 J), {does}; sizing: "
        assert said in stdout, stdout


@pytest.mark.parametrize("limits, message", [
    ({"latch_energy": -1.0}, "limits.latch_energy: must be > 0, got -1"),
    ({}, "limits: name at least one of latch_energy, lock_torque, motor"),
])
def test_bad_limits_are_one_line_exit_2(tmp_path, cli, limits, message):
    spec = {"base": "paper_wing.yaml", "name": "dz", "mode": "nonfixed-first",
            "limits": limits}
    (tmp_path / "paper_wing.yaml").write_text((PAPER_DIR / "paper_wing.yaml").read_text())
    p = tmp_path / "d.yaml"
    p.write_text(yaml.safe_dump(spec))
    code, _, err = cli("design", p, "--out", tmp_path / "x.h5")
    assert code == 2 and message in err, err
    assert len(err.splitlines()) == 1 and not (tmp_path / "x.h5").exists()
