"""A new backend kind costs one module and one registry entry: the test plugin
``tests/data/plugin/torsion_plugin.py`` (a spec model, a scalar backend and its batch lanes)
and its entry point. With them on the path, a spec names the kind, runs alone and in a batch
(through the plugin's own lane evaluator), and the two give the same numbers."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from .conftest import REPO

PLUGIN = REPO / "tests" / "data" / "plugin"

_SCRIPT = """
import json, sys
import orchestrator as fw
from orchestrator.app.surfaces import with_torques
import torsion_plugin
base = fw.load_case(sys.argv[1]).with_backend("torsion-test")
specs = [with_torques(base, T1, T2) for T1, T2 in ((14.0, 14.0), (9.0, 4.0), (30.0, 20.0))]
alone = [fw.run_case(s) for s in specs]
together = fw.run_batch(specs)
print(json.dumps({
    "kind": specs[0].backend.kind, "stiffness": specs[0].backend.stiffness,
    "same": all(a.arrays["theta"].tobytes() == b.arrays["theta"].tobytes()
                and a.arrays["hinge_moment_aero"].tobytes()
                == b.arrays["hinge_moment_aero"].tobytes()
                and a.outcome == b.outcome for a, b in zip(alone, together)),
    "moment": alone[0].arrays["hinge_moment_aero"][-1].tolist(),
    "theta": alone[0].arrays["theta"][-1].tolist(),
    "lane_calls": torsion_plugin.TorsionLanes.calls,
    "outcomes": [str(a.outcome) for a in alone]}))
"""


def test_a_plugin_kind_runs_alone_and_batched_through_its_own_lane_evaluator():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(PLUGIN), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", _SCRIPT,
                           str(REPO / "cases" / "paper" / "synchronous_40.yaml")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    got = json.loads(done.stdout)
    assert got["kind"] == "torsion-test" and got["stiffness"] == 2.0
    assert got["same"] and got["lane_calls"] > 0
    # the moments are the plugin's law: Q = -K theta at the last row
    assert got["moment"] == [-2.0 * th for th in got["theta"]]
    assert all(o.startswith(("deployed", "not deployed")) for o in got["outcomes"])
