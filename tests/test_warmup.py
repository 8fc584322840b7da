"""``foldwing warmup`` reaches every batch kernel the commands use: after it, a minimum-torque
study of one case per mode (the searches of ``mintorque`` and ``reproduce``, shared batches
included), batched histories of the 15 paper cases (``run``, ``sweep``), outcomes at other
torques and scalar runs (explicit, and implicit through its latch impacts) add no signature
to any kernel, so none would compile on their first use.

The signatures are read from numba's dispatchers (each compiled or cache-loaded overload is
one), so the test holds whatever the state of the on-disk cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from .conftest import REPO

#: run in a process of its own, so that no earlier test has called a kernel
CHECK = """
import importlib, json
from numba.core.dispatcher import Dispatcher
from orchestrator.app.batch import run_batch
from orchestrator.app.execution import SerialExecutor
from orchestrator.app.outcomes import deploy_outcomes
from orchestrator.app.reproduce import paper_dir
from orchestrator.app.runner import run_case
from orchestrator.app.study import run_study
from orchestrator.app.warmup import warmup
from orchestrator.io.spec import load_cases

MODULES = ("orchestrator.cosim.lane_kernels", "orchestrator.cosim.panel_kernel",
           "orchestrator.physics.aero.strip_kernel", "orchestrator.physics.aero.form_kernel")

def signatures():
    found = {}
    for name in MODULES:
        for attr, value in vars(importlib.import_module(name)).items():
            if isinstance(value, Dispatcher):
                found[name + "." + attr] = {str(sig) for sig in value.signatures}
    return found

warmup()
ready = signatures()
specs = load_cases(paper_dir() / "study.yaml")
run_study(list({s.mode: s for s in specs if s.airspeed == 40.0}.values()), SerialExecutor(),
          progress=False, groups=1)
run_batch(specs)
deploy_outcomes(specs[0], [[1.0, 2.0], [30.0, 30.0], [0.0, 0.0]])
run_case(specs[0])   # a scalar run: the chain step on one lane, explicit and implicit
run_case(specs[0].replace(**{"coupling.scheme": "implicit"}))
after = signatures()
print(json.dumps({"ready": sum(map(len, ready.values())),
                  "added": {k: sorted(v - ready.get(k, set())) for k, v in after.items()
                            if v - ready.get(k, set())}}))
"""


@pytest.mark.slow
def test_after_warmup_the_commands_compile_nothing():
    r = subprocess.run([sys.executable, "-c", CHECK], cwd=REPO, capture_output=True, text=True,
                       timeout=600, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert r.returncode == 0, r.stderr
    found = json.loads(r.stdout.strip().splitlines()[-1])
    assert found["ready"] >= 5, found   # it did reach the entry kernels
    assert not found["added"], f"compiled after the warm-up: {found['added']}"


ONE_EACH = """
import importlib, json
from numba.core.dispatcher import Dispatcher
from orchestrator.app.warmup import warmup
warmup()
out = {}
for name in ("orchestrator.cosim.lane_kernels", "orchestrator.physics.aero.strip_kernel",
             "orchestrator.cosim.panel_kernel"):
    for attr, value in vars(importlib.import_module(name)).items():
        if isinstance(value, Dispatcher):
            out[name + "." + attr] = [str(s) for s in value.signatures]
print(json.dumps(out))
"""


#: compiled once per literal flag on purpose: the table lookup's ``even`` and ``guess`` fold
#: into its three call sites in the strip blend (as runtime values, the panel's batch moments
#: took ~10 % longer, paired; the lookup itself compiles in well under a second)
SPECIALISED = {"orchestrator.physics.aero.strip_kernel._interp"}


@pytest.mark.slow
def test_a_cold_warmup_compiles_each_kernel_once(tmp_path):
    """Compiled from nothing (an empty numba cache), every kernel and every function they
    call has one signature (but those of :data:`SPECIALISED`): the scalar run's one-lane entry
    points and the batch share the step (a constant argument, typed as a literal, would
    compile it once more)."""
    r = subprocess.run([sys.executable, "-c", ONE_EACH], cwd=REPO, capture_output=True,
                       text=True, timeout=900,
                       env={**os.environ, "PYTHONPATH": str(REPO),
                            "NUMBA_CACHE_DIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    found = json.loads(r.stdout.strip().splitlines()[-1])
    compiled = {k: v for k, v in found.items() if v}
    assert len(compiled) >= 20, sorted(found)   # the inner functions were compiled here
    assert not {k: v for k, v in compiled.items() if len(v) > 1 and k not in SPECIALISED}
    assert all(len(compiled.get(k, ())) >= 2 for k in SPECIALISED)   # (still so)
