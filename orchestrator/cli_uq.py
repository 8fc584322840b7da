"""The ``foldwing uncertainty`` and ``foldwing design`` sub-commands (registered by
:func:`register` from :func:`orchestrator.cli.build_parser`)."""

from __future__ import annotations

import argparse
import json
import logging
import math
from pathlib import Path

import h5py
import numpy as np

from .cli_options import add_cap_option, check_cap, results_writer_of
from .errors import SpecError

log = logging.getLogger(__name__)


def _check_metric_of_file(out: Path, ids: set[str], metric: str | None, cap: float,
                          tol: float) -> None:
    """Refuse to resume into a file whose cases of this study (``ids``: the samples'
    case_ids) were computed another way (another metric, cap or tol)."""
    if not out.exists():
        return
    with h5py.File(out, "r") as f:
        for cid, g in f.get("cases", {}).items():
            if str(g.attrs.get("request_id", cid)) not in ids:
                continue
            have = str(g.attrs.get("metric", ""))
            same = have == (metric or "") and (metric is None or (
                math.isclose(_number(g.attrs, "metric_cap"), cap)
                and math.isclose(_number(g.attrs, "metric_tol"), tol)))
            if not same:
                raise SpecError(f"--metric: {out} holds samples of this study computed with "
                                f"metric {have or 'none'} (cap {g.attrs.get('metric_cap')}, "
                                f"tol {g.attrs.get('metric_tol')}); use the same options, "
                                "--force to start afresh, or another --out")


def _check_study_of_file(out: Path, design) -> None:
    """Refuse to write a study's analysis over another study's in ``out`` (other uncertain
    inputs, seed, method or base cases; more samples of the same study are fine)."""
    from .app.uncertainty_io import stored_study, study_of

    if not out.exists():
        return
    with h5py.File(out, "r") as f:
        g = f.get("uncertainty")
        if not isinstance(g, h5py.Group):
            return
        have = stored_study(g)
        if have == study_of(design):
            return
        what = "an unreadable /uncertainty" if have is None else (
            f"the study of {_names(have['paths'])} over {len(have['bases'])} base cases")
    raise SpecError(f"--out: {out} holds {what}, not this one; writing this study there "
                    "would replace its analysis: use another --out, or --force to start "
                    "afresh")


def _names(paths_json: str) -> str:
    """The uncertain inputs of a stored ``paths`` attribute, for a message (a file's own)."""
    try:
        return ", ".join(str(p)[:80] for p in json.loads(paths_json))[:300]
    except (TypeError, ValueError):
        return "unreadable inputs"


def _number(attrs: h5py.AttributeManager, key: str) -> float:
    """The attribute ``key`` as a number; nan when it is missing or not a number."""
    try:
        return float(attrs.get(key, math.nan))
    except (TypeError, ValueError):
        return math.nan


def cmd_uncertainty(args) -> int:
    from .app.execution import executor
    from .app.uncertainty import read_outputs, run_design
    from .app.uncertainty_io import write_uncertainty
    from .io.hdf5 import atomic_h5
    from .uq.design import load_design

    metric = None if args.metric == "none" else args.metric
    check_cap(args)
    if not (0 < args.tol <= args.cap / 16):
        raise SpecError(f"--tol: must be in (0, --cap / 16 = {args.cap / 16:g}] N*m, "
                        f"got {args.tol}")
    design = load_design(args.spec, max_cases=args.max_cases, samples=args.samples)
    out = Path(args.out)
    with results_writer_of(args):
        if not args.force:
            _check_study_of_file(out, design)
            _check_metric_of_file(out, {c.case_id for c in design.all_cases}, metric,
                                  args.cap, args.tol)
        with executor(args.workers, args.scheduler, design.all_cases) as pool:
            stats = run_design(design, out, pool, progress=args.progress,
                               replace=args.force, metric=metric, cap=args.cap, tol=args.tol)
        outputs = read_outputs(design, out)
        with atomic_h5(out, update=True) as f:
            write_uncertainty(f, design, outputs, metric, args.tol if metric else 0.0)
    print(f"{out}: {stats.total} sample cases ({len(design.bases)} cases x "
          f"{len(design.unit)} samples), {stats.computed} computed, {stats.skipped} already "
          f"complete, {stats.failed} failed, {stats.seconds:.1f} s")
    for line in summary_lines(out):
        print(line)
    warning = small_study_warning(out)
    if warning:
        log.warning("%s", warning)
    return 1 if stats.failed else 0


def small_study_warning(path: Path) -> str:
    """:func:`~orchestrator.app.uncertainty_io.sobol_warning` of the study in ``path``."""
    from .app.uncertainty_io import sobol_warning

    with h5py.File(path, "r") as f:
        return sobol_warning(f["uncertainty"])


def summary_lines(path: Path) -> list[str]:
    """Probability of each mode being the best per airspeed, and the inputs that matter most
    (largest total Sobol index) for each output, from ``/uncertainty``."""
    lines = []
    with h5py.File(path, "r") as f:
        g = f["uncertainty"]
        mc = g["mode_choice"]
        modes = [m.decode() for m in mc["modes"][()]]
        n = len(g["unit"])
        lines.append(f"best mode by {mc.attrs['metric']} ({n} samples of "
                     f"{', '.join(json_paths(g))}):")
        res = float(mc.attrs.get("resolution", 0.0))
        for v, p, tie, none in zip(mc["airspeeds"][()], mc["probability"][()], mc["tie"][()],
                                   mc["none"][()]):
            parts = [f"{m} {x:.0%}" for m, x in zip(modes, p)]
            if tie:
                parts.append(f"tie (within {res:g} N*m) {tie:.0%}")
            if none:
                parts.append(f"none deploys {none:.0%}")
            lines.append(f"  {v:g} m/s: " + ", ".join(parts))
        if "sobol" in g:
            paths = json_paths(g)
            for name, h in g["sobol"].items():
                ST = h["ST"][()]
                if not np.isfinite(ST).any():
                    continue
                mean = np.nanmean(ST, axis=0)
                j = int(np.nanargmax(mean))
                conf = np.nanmean(h["ST_conf"][()], axis=0)[j]
                lines.append(f"  {name}: most sensitive to {paths[j]} (mean total index "
                             f"{mean[j]:.2f} +- {conf:.2f} over the cases)")
    return lines


def json_paths(g) -> list[str]:
    return json.loads(g.attrs["paths"])


def register(sub, add_out_options, add_max_cases, add_pool_options) -> None:
    """Add ``uncertainty`` and ``design`` to the sub-command parsers ``sub``."""
    from .app.ray_minimum import RAYS, SEARCH_SLOWDOWN

    p = sub.add_parser("uncertainty", help="sample the spec's uncertain: inputs, run every "
                       "sample (resumable), mode choice, distributions, Sobol indices")
    p.add_argument("spec", help="spec with an uncertain: section (and optionally a sweep)")
    p.add_argument("--out", required=True, help="results file (.h5); reused to resume")
    p.add_argument("--metric", choices=["rays", "search", "none"], default="rays",
                   help=f"minimum torque per sample: rays ({len(RAYS)} torque directions, "
                   f"batched), search (the full feasibility map, ~{SEARCH_SLOWDOWN:g}x slower), "
                   "none (the spec's drives)")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="base samples N instead of the spec's uncertain.samples (sobol: a "
                   "power of 2, N (d + 2) cases per case; lhs: N); the first samples of a "
                   "larger N are those of a smaller one, so a larger study resumes a smaller")
    add_cap_option(p, 100.0, "torque cap of the search")
    p.add_argument("--tol", type=float, default=0.2, help="resolution of the minimum, N*m")
    add_out_options(p)
    add_max_cases(p)
    add_pool_options(p)
    p.set_defaults(func=cmd_uncertainty)
    register_design(sub, add_out_options, add_max_cases, add_pool_options)


def cmd_design(args) -> int:
    from .app.design import describe, design_task, load_limits_spec, write_design
    from .app.execution import completed, executor, interruptible
    from .io.hdf5 import atomic_h5

    check_cap(args)
    if not (3 <= args.grid <= 41):
        raise SpecError(f"--grid: must be 3..41 torques per axis, got {args.grid}")
    if not (0 < args.c_max <= 1e4):
        raise SpecError(f"--c-max: must be in (0, 1e4], got {args.c_max}")
    cases, limits = load_limits_spec(args.spec, max_cases=args.max_cases)
    out = Path(args.out)
    done = []
    with results_writer_of(args) as update:
        try:
            with executor(args.workers, args.scheduler, cases) as pool, interruptible():
                futs = [pool.submit(design_task, c.canonical_json(), limits.model_dump_json(),
                                    args.cap, args.grid, args.damper, args.c_max, args.device)
                        for c in cases]
                for fut in completed(futs):
                    done.append(fut.result())
        finally:  # keep every finished case, also after Ctrl-C
            if done:
                with atomic_h5(out, update=update) as f:
                    for res in done:
                        write_design(f, res, limits)
    order = {c.name: i for i, c in enumerate(cases)}
    for res in sorted(done, key=lambda r: order[r.name]):
        print(describe(res))
    return 0


def register_design(sub, add_out_options, add_max_cases, add_pool_options) -> None:
    p = sub.add_parser("design", help="Pareto designs (drive torque, latch energy, lock "
                       "torque, deploy time) per case and a recommendation under limits:")
    p.add_argument("spec", help="spec with a limits: section (and optionally a sweep)")
    p.add_argument("--out", required=True, help="results file (.h5): /design/<case>")
    add_cap_option(p, 60.0, "largest candidate torque")
    p.add_argument("--grid", type=int, default=13, help="candidate torques per axis")
    p.add_argument("--damper", action=argparse.BooleanOptionalAction, default=True,
                   help="size a damper when only the latch-energy limit excludes designs")
    p.add_argument("--device", choices=["damping", "friction"], default="damping",
                   help="what --damper sizes: a rotary damper (joints.axisN.damping) or a "
                   "friction brake (joints.axisN.friction)")
    p.add_argument("--c-max", type=float, default=50.0,
                   help="largest damping coefficient (N*m*s/rad) or brake torque (N*m) tried")
    add_out_options(p)
    add_max_cases(p)
    add_pool_options(p)
    p.set_defaults(func=cmd_design)
