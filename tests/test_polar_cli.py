"""``foldwing polar``: the static polar of the spec's wing with its hinge moments."""

from __future__ import annotations

import pytest

from orchestrator.app.polar import COLUMNS
from orchestrator.io.spec import load_case

from .conftest import PAPER_DIR, read_csv_with_units


def test_polar_csv(tmp_path, cli):
    out = tmp_path / "polar.csv"
    code, stdout, err = cli("polar", PAPER_DIR / "synchronous_40.yaml", "--alpha", "0:180:15",
                            "--out", out)
    assert code == 0, err
    rows = read_csv_with_units(out)
    assert list(rows[0]) == [h for _, h in COLUMNS] and len(rows) == 13
    assert list(rows[0])[:2] == ["alpha [deg]", "CL [-]"]
    at = {float(r["alpha [deg]"]): r for r in rows}
    # face-on: C_N ~ 1.2 (finite-AR flat plate), centre of pressure at mid-chord; the hinge
    # moment about axis 1 is ~ q S C_N (distance to mid-span) (docs/paper-model.md 7.3: ~305 N*m)
    assert float(at[90.0]["CN [-]"]) == pytest.approx(1.2, abs=0.05)
    assert float(at[90.0]["x_cp_over_c [-]"]) == pytest.approx(0.5, abs=0.03)
    q, S = 0.5 * 1.205 * 40.0 ** 2, 1.423 * 0.25
    assert abs(float(at[90.0]["hinge_moment_1 [N*m]"])) == pytest.approx(q * S * 1.2 * 0.7415,
                                                                          rel=0.1)
    assert abs(float(at[0.0]["CL [-]"])) < 1e-9 and abs(float(at[180.0]["CL [-]"])) < 1e-6


@pytest.mark.parametrize("args,msg", [
    (["--alpha", "0:90"], "--alpha: must be START:STOP:STEP"),
    (["--alpha", "0:90:-5"], "STEP > 0"),
    (["--alpha", "0:90:5", "--rate", "fast"], "--rate: must be OMEGA[:AXIS]"),
    (["--alpha", "0:90:5", "--rate", "2:3"], "AXIS 1 or 2"),
])
def test_polar_bad_arguments(tmp_path, cli, args, msg):
    code, _, err = cli("polar", PAPER_DIR / "synchronous_40.yaml", *args, "--out",
                       tmp_path / "p.csv")
    assert code == 2 and msg in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p.csv").exists()


def test_steady_roll_rate_about_axis_1_is_damped(tmp_path, cli):
    """At 5 deg incidence a steady positive rate about axis 1 adds a hinge moment that opposes
    it (roll damping of the deployed wing)."""
    base, rolled = tmp_path / "a.csv", tmp_path / "b.csv"
    spec = PAPER_DIR / "synchronous_40.yaml"
    assert cli("polar", spec, "--alpha", "5:5:1", "--out", base)[0] == 0
    assert cli("polar", spec, "--alpha", "5:5:1", "--rate", "2:1", "--out", rolled)[0] == 0
    h0, h1 = (float(read_csv_with_units(p)[0]["hinge_moment_1 [N*m]"]) for p in (base, rolled))
    assert h1 < h0


def test_polar_of_a_spec_with_another_backend_is_the_panel_models(tmp_path, cli):
    """A vacuum (or analytic, external...) spec: the panel model with its defaults, the same
    numbers as the panel spec, and one warning line saying so."""
    panel, other = tmp_path / "panel.csv", tmp_path / "other.csv"
    spec = PAPER_DIR / "synchronous_40.yaml"
    assert cli("polar", spec, "--alpha", "0:90:45", "--out", panel)[0] == 0
    vacuum = tmp_path / "vacuum.yaml"
    vacuum.write_text(load_case(spec).with_backend("vacuum").to_yaml())
    code, _, err = cli("polar", vacuum, "--alpha", "0:90:45", "--out", other)
    assert code == 0 and "Traceback" not in err
    assert err.startswith("warning: polar: the polar is the panel model's; backend kind "
                          "'vacuum'") and len(err.strip().splitlines()) == 1
    assert read_csv_with_units(other) == read_csv_with_units(panel)
