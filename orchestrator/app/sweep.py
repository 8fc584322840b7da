"""Batch sweeps that resume: every finished case is kept, none is computed twice.

Each finished case is written at once, by the parent process, into its own small HDF5 file in
``.<results>.parts/`` (temporary file + rename, so a part is whole or absent). When the sweep
ends, is interrupted or fails, the parts are merged into the results file, which is itself
replaced atomically. A rerun skips every case_id that is complete in the results file or in a
part, so a sweep killed with SIGKILL resumes where it stopped.

Cases that share a batch key (:func:`orchestrator.app.batch.batch_key`: the same wing, backend,
dt, ...) run together through the batched engine, in tasks of ``batch_lanes`` to twice as many
cases (a group of fewer than ``batch_lanes`` cases runs case by case): the same results
and HDF5 output as case by case (bit for bit with the vacuum and analytic backends, to the aero
kernels' round-off, ~1e-15 relative, with the panel and surrogate ones). A case of a batch task
is finished, and kept, when its task is.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..cosim.loop import RunResult
from ..cosim.outcome import Outcome
from ..io.backend_registry import min_batch_lanes, retries_failed_runs
from ..io.hdf5 import atomic_h5, copy_case, write_attrs, write_case, write_summary
from ..io.spec import CaseSpec
from .batch import batch_key, run_batch
from .execution import abandon, completed, interruptible
from .runner import run_case

#: fewest cases per batch task of a sweep (a batch pays from a few dozen lanes; a task's cases
#: are kept when the whole task finishes, so this is also the granularity of a resumed sweep)
BATCH_LANES = 32


def simulate(spec_json: str) -> tuple[str, RunResult, str]:
    """Worker task: one case from its canonical JSON; returns (case_id, result, backend)."""
    spec = CaseSpec.model_validate_json(spec_json)
    result = run_case(spec)
    return spec.case_id, result, result.meta["backend"]


def simulate_batch(spec_jsons: list[str]) -> list[tuple[str, RunResult, str]]:
    """Worker task: cases of one batch key as one batch; (case_id, result, backend) each."""
    specs = [CaseSpec.model_validate_json(j) for j in spec_jsons]
    return [(s.case_id, r, r.meta["backend"]) for s, r in zip(specs, run_batch(specs))]


def sweep_tasks(specs: list[CaseSpec], batch_lanes: int | None = BATCH_LANES
                ) -> list[list[CaseSpec]]:
    """The cases of each task: the cases of one batch key (explicit coupling), if there are at
    least ``batch_lanes`` of them, cut into ``n // batch_lanes`` batches of near-equal size
    (in their order); every other case alone (a smaller group keeps the case-by-case
    granularity of progress and resumption). ``batch_lanes`` None or 0: all alone."""
    if not batch_lanes:
        return [[s] for s in specs]
    groups: dict[str, list[CaseSpec]] = {}
    for s in specs:
        key = batch_key(s) if s.coupling.scheme != "implicit" else f"alone:{s.case_id}"
        groups.setdefault(key, []).append(s)
    alone, batches = [], []
    for same in groups.values():
        size = max(int(batch_lanes), min_batch_lanes(same[0].backend.kind))
        k = len(same) // size
        if k == 0:
            alone += [[s] for s in same]
        else:
            cuts = np.linspace(0, len(same), k + 1).round().astype(int)
            batches += [same[a:b] for a, b in zip(cuts[:-1], cuts[1:])]
    return alone + batches


def parts_dir(out: Path) -> Path:
    return out.parent / f".{out.name}.parts"


def _finished(g: h5py.Group) -> bool:
    """A stored case a resumed sweep keeps: complete, unless it is a failed run of a backend
    kind whose failures are retried (``retries_failed_runs``: an external solver's port,
    start-up or crash may fail where the case would not)."""
    if g.attrs.get("status") != "complete":
        return False
    if not retries_failed_runs(str(g.attrs.get("backend", ""))):
        return True
    return not Outcome.parse(str(g.attrs.get("outcome", ""))).failed


def _complete_ids(path: Path) -> set[str]:
    """Ids of the complete cases, and of the tasks they answer (``request_id``: a task that
    stored a derived case, see :func:`run_sweep`)."""
    with h5py.File(path, "r") as f:
        done = {(cid, str(g.attrs.get("request_id", cid)))
                for cid, g in f.get("cases", {}).items() if _finished(g)}
    return {i for pair in done for i in pair}


def completed_case_ids(out: Path, include_out: bool = True) -> set[str]:
    """Case ids already complete in ``out`` (unless not ``include_out``) or in its parts
    folder."""
    done: set[str] = set()
    if include_out and out.exists():
        from ..results import Results

        Results(out).close()  # refuses (SpecError) a file that is not a readable results file
        done |= _complete_ids(out)
    pdir = parts_dir(out)
    if pdir.is_dir():
        for p in pdir.glob("*.h5"):
            try:
                done |= _complete_ids(p)
            except OSError:  # a part that is not a whole HDF5 file is not a result
                p.unlink()
    return done


def merge_parts(out: Path, keep_existing: bool = True, progress: bool = False) -> int:
    """Fold the parts into ``out`` (atomic replace); returns the number of parts merged.
    ``progress``: a bar over the parts (a study of a thousand cases takes a minute to merge).

    With ``keep_existing`` the merge starts from a copy of the whole existing file, so every
    group and root attribute a sweep does not own (``/feasibility``, ``/design``,
    ``/openfoam``, ``/uncertainty``, ``reference_yaml``, ...) is kept as it was; only the
    cases of the parts replace the cases of the same id, and ``/summary`` is rewritten.
    Without it the file is replaced by the parts alone (``--replace``)."""
    pdir = parts_dir(out)
    parts = sorted(pdir.glob("*.h5")) if pdir.is_dir() else []
    if not parts:
        return 0
    from tqdm import tqdm

    with atomic_h5(out, update=keep_existing) as new:
        cases = new.require_group("cases")
        for p in tqdm(parts, unit="case", desc="merge", disable=not progress or len(parts) < 2,
                      dynamic_ncols=True):
            with h5py.File(p, "r") as part:
                for cid in part["cases"]:
                    if cid in cases:
                        del cases[cid]
                    copy_case(part["cases"][cid], cases, cid)
        write_summary(new)
    for p in parts:
        p.unlink()
    for stale in pdir.glob(".*.tmp-*"):  # left by a killed writer (we hold the lock)
        stale.unlink()
    pdir.rmdir()
    return len(parts)


@dataclass
class SweepStats:
    total: int
    skipped: int
    computed: int = 0
    failed: int = 0
    seconds: float = 0.0


def run_sweep(specs: Iterable[CaseSpec], out: Path, pool: Executor, *,
              progress: bool = True, replace: bool = False,
              batch_lanes: int | None = BATCH_LANES, task=simulate,
              group_task=None) -> SweepStats:
    """Run every case not yet complete in ``out``; keep each one as soon as it finishes.
    ``replace``: start afresh (the existing file is replaced once the sweep is merged).
    ``batch_lanes``: cases per batch task (:func:`sweep_tasks`; None or 0: case by case).
    ``task``: the worker function, ``task(spec_json) -> (case_id, RunResult, backend)``
    (default :func:`simulate`, whose cases are batched by :func:`simulate_batch`; another
    task runs case by case unless ``group_task``, ``group_task(spec_jsons) -> [(case_id,
    RunResult, backend)]``, runs its groups of ``batch_lanes`` cases); a
    task that ran a derived case (e.g. the spec at the torques it searched for) returns it as
    ``result.meta['run_spec']`` (canonical JSON): that case is stored, with the attribute
    ``request_id`` = the submitted case_id (so a rerun skips the task) and the attributes in
    ``result.meta['case_attrs']``.
    Call it with the writer lock of ``out`` held (:func:`~orchestrator.io.ownership.
    results_writer`)."""
    from tqdm import tqdm

    specs = list(specs)
    if replace and parts_dir(out).is_dir():
        for p in parts_dir(out).glob("*.h5"):
            p.unlink()
    done = completed_case_ids(out, include_out=not replace)
    todo = {s.case_id: s for s in specs if s.case_id not in done}
    stats = SweepStats(total=len(specs), skipped=len(specs) - len(todo))
    pdir = parts_dir(out)
    pdir.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    bar = tqdm(total=len(todo), unit="case", disable=not progress, desc="sweep",
               dynamic_ncols=True)
    futures = []
    with interruptible():  # a second Ctrl-C, even during the merge, exits at once
        try:
            if task is simulate:
                group_task = simulate_batch
            lanes = batch_lanes if group_task is not None else None
            for group in sweep_tasks(list(todo.values()), lanes):
                if len(group) == 1:
                    futures.append(pool.submit(task, group[0].canonical_json()))
                else:
                    futures.append(pool.submit(group_task,
                                               [s.canonical_json() for s in group]))
            for fut in completed(futures):
                done = fut.result()
                for cid, result, backend in [done] if isinstance(done, tuple) else done:
                    ran = result.meta.get("run_spec")
                    spec = todo[cid] if ran is None else CaseSpec.model_validate_json(ran)
                    with atomic_h5(pdir / f"{cid}.h5") as f:
                        g = write_case(f["cases"], spec, result, backend=backend)
                        extra = {"request_id": cid} if ran is not None else {}
                        write_attrs(g, {**extra, **result.meta.get("case_attrs", {}),
                                        "computed_at": time.time()})
                    stats.computed += 1
                    stats.failed += result.outcome.failed
                    bar.update(1)
        except BaseException:
            abandon(pool, futures)  # stop computing before the merge: nothing is pending
            raise
        finally:
            bar.close()
            stats.seconds = time.perf_counter() - t0
            merge_parts(out, keep_existing=not replace, progress=progress)
            if pdir.is_dir() and not any(pdir.iterdir()):
                pdir.rmdir()
    return stats
