"""``foldwing warmup``: compile the batch kernels once per install, into numba's cache.

Numba compiles a kernel at its first call in a process for the argument types of that call,
and keeps the machine code in a cache beside the kernel's module (``orchestrator.compiled``).
Without this step the first batched command after an install compiles them itself (about
40 s on a 2-core machine, announced), and so does every pool worker started before the cache
exists. This step deploys each of the paper's three modes at 40 m/s on the panel backend
along the paths the commands use: histories of two lanes (``run_batch``: ``run``, ``sweep``;
lanes leave the batch as they arrive, latch impacts included), outcomes only at two torque
pairs (``deploy_outcomes``: ``mintorque``, ``reproduce``, ``uncertainty``), a few steps of
the scalar loop (``run_case``, which takes the compiled chain step on one lane) and an
implicit vacuum deployment through its latch impacts. The surrogate's lane kernels compile on
its first use (announced).
"""

from __future__ import annotations

import time

#: coupling steps of the scalar run
WARMUP_STEPS = 10


def warmup() -> float:
    """Run the paths of the batch kernels once, compiling (or loading) them; wall time [s].

    Returns
    -------
    float
        Seconds taken: the kernels' compilation on a fresh install, ~1 s once cached.
    """
    from ..io.spec import load_cases
    from .batch import run_batch
    from .outcomes import deploy_outcomes
    from .reproduce import paper_dir
    from .runner import run_case
    from .surfaces import with_torques

    began = time.perf_counter()
    specs = [s for s in load_cases(paper_dir() / "study.yaml") if s.airspeed == 40.0]
    for spec in {s.mode: s for s in specs}.values():
        slower = spec.replace(**{"drive.axis1.torque": 0.5 * spec.drive.axis1.torque})
        run_batch([spec, slower])
        deploy_outcomes(spec, [[5.0, 5.0], [20.0, 20.0]])
    run_case(specs[0].replace(**{"time.t_end": WARMUP_STEPS * specs[0].time.dt}))
    # a scalar run takes the compiled chain step too: an implicit one through its latch
    # impacts (the contact windows), in vacuum
    run_case(with_torques(specs[0].with_backend("vacuum"), 60.0, 60.0).replace(
        **{"coupling.scheme": "implicit"}))
    return time.perf_counter() - began
