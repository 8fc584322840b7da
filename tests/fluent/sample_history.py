"""The shipped Fluent sample, ``cases/samples/fluent``: how it is made, so a test can remake it.

Fluent is not available here, so the sample is what the C harness (``harness.c``: a fake
Fluent that calls the generated UDF the way Fluent does) writes when the hinge moments of the
flow come from the built-in panel model instead of a CFD solution:

1. ``foldwing generate`` writes the Fluent case folders of three cases of the paper's study
   (``cases/paper/study.yaml``, the spec's own torques);
2. each folder's ``motion.c`` is compiled with gcc against the Fluent stub, in the harness;
3. the harness runs the case's time steps; at every load query it sends the mesh's
   (theta1, theta2) and the UDF's (omega1, omega2) to this process, which answers with the
   panel model's quasi-steady hinge moments at that state (``PanelBackend.hinge_moments``,
   without the added-mass part, which the panel backend puts into the mass matrix and the UDF
   does not have);
4. the UDF writes ``hinge_history.csv``, the harness Fluent's report file ``fw-loads.out``;
   ``status.txt`` is written as ``run.sh`` would.

So the sample's numbers are the panel model's, coupled explicitly (one-step lag) by the UDF:
``ingest``, ``report --compare`` and ``calibrate`` can be tried on it, and calibrating the
panel model against it must return the nominal corrections (a known answer). It is not CFD.

Remake it (from the repository root, gcc needed)::

    python tests/fluent/sample_history.py cases/samples/fluent
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from fluent_helpers import ROOT, build_harness, harness_config

from orchestrator.cosim.panel_backend import PanelBackend
from orchestrator.io.build import chain_of
from orchestrator.io.fluent import generate
from orchestrator.io.spec import CaseSpec, load_cases

STUDY = ROOT / "cases" / "paper" / "study.yaml"
SAMPLE = ROOT / "cases" / "samples" / "fluent"
CASES = ("paper-nonfixed-first-v20", "paper-nonfixed-first-v40", "paper-synchronous-v40")
KEPT = ("hinge_history.csv", "fw-loads.out")   # what Fluent's run leaves that ingest reads
README = """\
# A sample of Fluent results, made without Fluent

Three cases of the paper's study (`cases/paper/study.yaml`, the spec's torques of 14 N*m),
as `foldwing generate` writes them, with what a Fluent run of them leaves for `foldwing
ingest`: the UDF's `hinge_history.csv`, Fluent's report file `fw-loads.out` and `status.txt`.

**These are not CFD results.** Fluent is not available to this project. The generated
`motion.c` of each case was compiled with gcc against a stub of Fluent's UDF headers and run
by a C harness that calls it the way Fluent does (mesh motion, end of step, the force
integrals over the wall faces). The flow's hinge moments came from the built-in quasi-steady
panel model at the state the UDF reported (angles and rates), without added mass. So the
histories are the panel model coupled explicitly, with the UDF's one-step lag:

* `foldwing ingest` and `foldwing report --compare` can be tried on them; beside the tool's
  own runs of the same cases they differ by the lag and by the added mass (which the built-in
  runs put into the mass matrix);
* `foldwing calibrate` fitted to them must return the nominal corrections (C_D90 scale 1,
  cp shift 0, damping scale 1): the fit recovers the model that made the data.

```bash
foldwing sweep cases/paper/study.yaml --out study.h5
foldwing ingest cases/samples/fluent --out fluent.h5
foldwing report fluent.h5 --compare study.h5 --out cmp
foldwing calibrate fluent.h5 --out calibrated.yaml
```

Remade by `python tests/fluent/sample_history.py cases/samples/fluent` (a test remakes it
and compares).
"""


def sample_cases() -> list[CaseSpec]:
    """The study's cases of the sample, in :data:`CASES` order."""
    by_name = {s.name: s for s in load_cases(STUDY)}
    return [by_name[name] for name in CASES]


def _serve_loads(reply_fd: int, query_fd: int, backend: PanelBackend) -> None:
    """Answer the harness's load queries until it closes its end."""
    with os.fdopen(query_fd, "r") as queries, os.fdopen(reply_fd, "w") as replies:
        for line in queries:
            th1, th2, w1, w2 = (float.fromhex(x) for x in line.split())
            loads = backend.hinge_moments(0.0, np.array([th1, th2]), np.array([w1, w2]), None)
            replies.write(f"{loads.moment1.hex()} {loads.moment2.hex()}\n")
            replies.flush()


def run_case(spec: CaseSpec, case_dir: Path, work: Path) -> None:
    """Run one generated case folder through the harness with the panel model's loads."""
    exe = build_harness(case_dir, work / "harness")
    cfg = harness_config(spec, case_dir, work / "harness.cfg", calls=1, dup_every=0, report=1)
    backend = PanelBackend.from_spec(spec, chain_of(spec))
    to_harness = os.pipe()     # replies: this process -> harness
    from_harness = os.pipe()   # queries: harness -> this process
    env = dict(os.environ, FW_LOADS_FDS=f"{to_harness[0]},{from_harness[1]}")
    proc = subprocess.Popen([str(exe), str(cfg)], cwd=work, env=env,
                            pass_fds=(to_harness[0], from_harness[1]),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    os.close(to_harness[0])
    os.close(from_harness[1])
    try:
        _serve_loads(to_harness[1], from_harness[0], backend)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if proc.returncode != 0:
        raise RuntimeError(f"the harness failed on {spec.name}: {err.strip()}")
    for name in KEPT:
        shutil.move(work / name, case_dir / name)
    n_steps = int(round(spec.time.end / spec.time.dt))
    (case_dir / "status.txt").write_text(
        f"complete: the C harness with the panel model's loads (not Fluent), {n_steps} steps\n")


def write_sample(out: Path) -> list[Path]:
    """Write the sample into the new folder ``out``; returns its case folders."""
    specs = sample_cases()
    generate(specs, out)
    (out / "README.md").write_text(README)
    folders = []
    for spec in specs:
        case_dir = out / spec.name
        with tempfile.TemporaryDirectory() as tmp:
            run_case(spec, case_dir, Path(tmp))
        folders.append(case_dir)
    return folders


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else SAMPLE
    if target.exists():
        sys.exit(f"{target} exists: remove it first")
    for folder in write_sample(target):
        print(folder)
