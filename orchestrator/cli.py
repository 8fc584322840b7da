"""``foldwing``: the command-line interface.

Exit codes: 0 success, 1 a run or a file failed, 2 bad input (one line per problem on stderr,
naming the field and the allowed range; no traceback; nothing written), 75 the results file is
being written by another process (the line names it; retry, or pass ``--wait``), 130 Ctrl-C
(after the command ended: its own code, :func:`console`).
The command's output goes to stdout; diagnostics (``debug:``/``warning:``/``error:`` lines) to
stderr through :mod:`logging`, their level set by ``-v``/``-q`` (:mod:`orchestrator.logs`).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import functools
import logging
import math
import os
import signal
import sys
import threading
from pathlib import Path

from . import __version__, interrupts
from .cli_options import (
    add_backend_option,
    add_cap_option,
    add_max_cases,
    add_out_options,
    add_pool_options,
    add_progress_options,
    check_cap,
    out_dir,
    out_file,
    results_writer_of,
)
from .errors import BusyError, SpecError
from .io.openfoam_mesh import LEVELS as MESH_LEVELS
from .logs import configure, level_of

log = logging.getLogger(__name__)

EPILOG = """examples:
  foldwing validate cases/paper/synchronous_40.yaml
  foldwing run cases/paper/nonfixed_first_40.yaml --out run.h5
  foldwing run cases/paper/fixed_first_10.yaml --out vac.h5 --backend vacuum
  foldwing reproduce --out study
"""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Appends the parser's real default to every option's help (``(default: X)``), so that
    ``--help`` cannot disagree with the code; flags and options without a default get none."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if ("%(default)" not in text and action.option_strings
                and action.default is not None and action.default is not False
                and action.default != argparse.SUPPRESS):
            text += " (default: %(default)s)"
        return text


def show_progress(args: argparse.Namespace, stream=None) -> bool:
    """Whether to draw progress bars: ``--progress``/``--no-progress`` when given, none with
    ``-q``/``--quiet``, else only when ``stream`` (default stderr, where tqdm writes) is a
    terminal."""
    if getattr(args, "quiet", 0):
        return False
    forced = getattr(args, "progress", None)
    if forced is not None:
        return bool(forced)
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or replaced stream
        return False


def warn(message: str) -> None:
    """One warning line on stderr (``warning: ...``; silenced by ``-qq``)."""
    log.warning(message)


REPRODUCE_WORKERS = 2  # the paper's study is 15 independent cases: use both cores of a laptop
MAX_LINE = 300  # error lines are cut to this length (a hostile value is never echoed whole)


def cmd_validate(args) -> int:
    from .io.spec import load_cases, read_spec_file

    data = read_spec_file(args.spec)
    if isinstance(data, dict) and ("uncertain" in data or "limits" in data):
        return validate_study(args, data)
    cases = load_cases(args.spec, max_cases=args.max_cases)
    if len(cases) == 1:
        print(f"# case_id: {cases[0].case_id}")
        print("# resolved: every default explicit; SI units (inertia kg*m^2), angles in degrees "
              "(*_deg)")
        print(cases[0].resolved_yaml(), end="")
    else:
        print(f"# {args.spec}: valid sweep of {len(cases)} cases")
        for c in cases:
            print(f"{c.case_id}  {c.name}")
    return 0


def validate_study(args, data: dict) -> int:
    """``validate`` of a study file: its ``uncertain:`` section (sampled as ``foldwing
    uncertainty`` would, every sample validated) and / or its ``limits:`` (``foldwing
    design``), then the cases it runs on."""
    cases = None
    if "uncertain" in data:
        from .uq.design import load_design

        design = load_design(args.spec, max_cases=args.max_cases)
        u, cases = design.uncertain, design.bases
        per_case = (f"N = {u.samples} base samples x (d + 2) = {u.n_cases} samples a case"
                    if u.method == "sobol" else f"{u.n_cases} samples a case")
        print(f"# {args.spec}: valid uncertainty study (`foldwing uncertainty`): "
              f"{len(cases)} case(s) x {u.n_cases} samples = {len(cases) * u.n_cases} "
              f"sample cases; {u.method}, {per_case}, seed {u.seed}")
        print(f"# uncertain inputs (d = {len(u.inputs)}): {', '.join(u.inputs)}")
    if "limits" in data:
        from .app.design import load_limits_spec

        cases, limits = load_limits_spec(args.spec, max_cases=args.max_cases)
        shown = ", ".join(f"{k} {v}" for k, v in limits.model_dump().items() if v is not None)
        print(f"# {args.spec}: valid design study (`foldwing design`) of {len(cases)} "
              f"case(s); limits: {shown}")
    for c in cases:
        print(f"{c.case_id}  {c.name}")
    return 0


def cmd_run(args) -> int:
    from .app.runner import run_case
    from .app.summary import summary_text
    from .io.hdf5 import write_run
    from .io.spec import load_case

    spec = load_case(args.case).with_backend(args.backend)
    out = Path(args.out)
    from .app.execution import kept_result

    def keep(kept) -> None:   # what an interrupted run did, written before it stops
        write_run(out, spec, kept, backend=kept.meta["backend"], update=update)
        log.warning("%s: %d rows to t=%.6g s written to %s (%s)", spec.name,
                    len(kept.arrays["t"]), kept.arrays["t"][-1] if len(kept.arrays["t"]) else 0.0,
                    out, "status incomplete" if kept.meta.get("interrupted") else
                    "the run had finished" + ("" if "error_estimate" in kept.meta
                                              else "; no error estimate"))

    with results_writer_of(args) as update:
        result = None
        try:
            with _flow_time_bar(args, spec.time.end) as progress:
                result = run_case(spec, error_estimate=args.error_estimate,
                                  progress=progress)
            write_run(out, spec, result, backend=result.meta["backend"], update=update)
        except KeyboardInterrupt as exc:
            interrupts.holding = True   # a further one is only noted (_on_interrupt)
            # the rows so far, or the finished run if the interrupt came after it (and
            # perhaps stopped its write: atomic, so written again)
            kept = result if result is not None else kept_result(exc)
            if kept is not None:
                keep(kept)
            raise
    print(summary_text(spec, result, result.meta["backend"], str(out)))
    return 1 if result.outcome.failed else 0


def cmd_sweep(args) -> int:
    from .app.execution import executor
    from .app.summary import outcome_counts
    from .app.sweep import run_sweep
    from .io.spec import load_cases

    cases = [c.with_backend(args.backend)
             for c in load_cases(args.spec, max_cases=args.max_cases)]
    out = Path(args.out)
    with results_writer_of(args), executor(args.workers, args.scheduler, cases) as pool:
        stats = run_sweep(cases, out, pool, progress=args.progress, replace=args.force)
    counts = outcome_counts(out, cases)
    print(f"{out}: {stats.total} cases: {counts.text()} ({stats.computed} computed, "
          f"{stats.skipped} already complete), {stats.seconds:.1f} s")
    for line in counts.detail():
        print(line)
    if counts.not_deployed:
        print("  (each case runs at its spec's drive torques; `foldwing mintorque SPEC` finds "
              "the smallest that deploy)")
    return 1 if stats.failed else 0


def cmd_mintorque(args) -> int:
    from .app.execution import executor
    from .app.study import run_study, write_study
    from .io.hdf5 import atomic_h5
    from .io.spec import load_cases

    cases = [c.with_backend(args.backend)
             for c in load_cases(args.spec, max_cases=args.max_cases)]
    out = Path(args.out)
    check_cap(args)
    if not (3 <= args.grid <= 201):
        raise SpecError(f"--grid: must be 3..201 coarse samples per axis, got {args.grid}")
    coarse = args.cap / (args.grid - 1)
    if not (0 < args.tol <= coarse):
        raise SpecError(f"--tol: must be in (0, --cap / (--grid - 1) = {coarse:g}] N*m, "
                        f"got {args.tol}")
    if not (args.tol <= args.topology <= args.cap):
        raise SpecError(f"--topology: must be in [--tol = {args.tol:g}, --cap = {args.cap:g}] "
                        f"N*m, got {args.topology}")
    if args.surface == 1 or args.surface < 0 or args.surface > 50:
        raise SpecError(f"--surface: must be 0 (none) or 2..50 grid points, got {args.surface}")
    with results_writer_of(args) as update:
        try:
            with executor(args.workers, args.scheduler, cases) as pool:
                studies = run_study(cases, pool, cap=args.cap, tol=args.tol,
                                    map_grid=args.grid, topology=args.topology,
                                    grid=args.surface, progress=args.progress,
                                    desc="mintorque",
                                    groups=None if args.scheduler else args.workers)
        except BaseException as exc:  # Ctrl-C or a failure: keep every finished search
            partial = getattr(exc, "partial", None)
            if partial and any(s.search for s in partial.values()):
                with atomic_h5(out, update=update) as f:
                    write_study(f, partial)
            raise
        with atomic_h5(out, update=update) as f:
            write_study(f, studies)
    for st in studies.values():
        print(describe_search(st.search))
    print(f"written to {out}; `foldwing report {out} --out DIR` for the maps and figures")
    return 0


def describe_search(r) -> str:
    """The summary paragraph of one case's search (torques N*m, times s)."""
    head = f"{r.name} ({r.mode}, {r.airspeed:g} m/s): "
    if not r.found:
        return head + r.status
    lines = [head + f"min max(T1, T2) = {r.T_minmax:.3f} N*m at (T1, T2) = ({r.pair[0]:.3f}, "
             f"{r.pair[1]:.3f}) N*m, deploys in {r.deploy_time:.3f} s",
             f"  status: {r.status}",
             f"  min T1 + T2 = {r.T_minsum:.3f} N*m at ({r.pair_sum[0]:.3f}, "
             f"{r.pair_sum[1]:.3f}); resolution {r.tol:.3g} N*m; {r.evaluations} runs"]
    if r.margins is not None:
        lines.append(f"  margins of the minimum (fall/rise, other held): {r.margins.describe()}")
    if r.robust_margins is not None:
        lines.append(f"  most robust pair within 10 %: ({r.robust_pair[0]:.3f}, "
                     f"{r.robust_pair[1]:.3f}) N*m, margins {r.robust_margins.describe()}")
    if not math.isnan(r.T1_given_T2) or not math.isnan(r.T2_given_T1):
        lines.append(f"  smallest T1 with the spec's T2 = {r.given[1]:g}: {r.T1_given_T2:.3f}; "
                     f"smallest T2 with its T1 = {r.given[0]:g}: {r.T2_given_T1:.3f} N*m")
    return "\n".join(lines)


def _dash(x: float, width: int, digits: int) -> str:
    return f"{'-':>{width}s}" if math.isnan(x) else f"{x:{width}.{digits}f}"


def table3_lines(rows: list[dict]) -> list[str]:
    """Table 3 for the terminal: ours beside the paper's with units in the header, a dash for
    a missing value (no deploying pair, or no value in the paper), then the optimal modes."""
    from .app.report import optimal_modes

    lines = [f"{'mode':16s} {'V':>5s} {'t_d':>6s} {'T1':>7s} {'T2':>7s}   paper: {'t_d':>5s} "
             f"{'T1':>4s} {'T2':>4s}   status",
             f"{'':16s} {'(m/s)':>5s} {'(s)':>6s} {'(N*m)':>7s} {'(N*m)':>7s}   {'':6s} "
             f"{'(s)':>5s} {'(N*m)':>4s} {'(N*m)':>4s}"]
    for row in rows:
        lines.append(
            f"{row['mode']:16s} {row['airspeed']:5g} {_dash(row['deploy_time_s'], 6, 3)} "
            f"{_dash(row['T1_Nm'], 7, 3)} {_dash(row['T2_Nm'], 7, 3)}   paper: "
            f"{_dash(row['paper_deploy_time_s'], 5, 2)} {_dash(row['paper_T1_Nm'], 4, 0)} "
            f"{_dash(row['paper_T2_Nm'], 4, 0)}   {row['status'].split(':')[0].split(' (')[0]}")
    for o in optimal_modes(rows):
        ours = (f"{o['mode']} (max T {o['T_max']:.2f} N*m)" if math.isfinite(o["T_max"])
                else "none deploys")
        paper = (f"{o['paper_mode']} ({o['paper_T_max']:.0f} N*m)"
                 if math.isfinite(o["paper_T_max"]) else "-")
        lines.append(f"optimal at {o['airspeed']:g} m/s: {ours}; paper: {paper}")
    return lines


def cmd_reproduce(args) -> int:
    from .app.report import mintorque_rows
    from .app.reproduce import reproduce
    from .results import Results

    out = out_dir(args.out)
    info = reproduce(out, workers=args.workers, scheduler=args.scheduler, cases_dir=args.cases,
                     grid=args.surface, progress=args.progress)
    with Results(info["results"]) as r:
        rows = mintorque_rows(r)
    for line in table3_lines(rows):
        print(line)
    print(f"{len(info['files'])} report files, results and Fluent cases in {out}/ "
          f"({info['seconds']:.0f} s); open {out}/index.html")
    return 0


def cmd_warmup(args) -> int:
    from .app.warmup import warmup

    seconds = warmup()
    print(f"batch kernels ready ({seconds:.1f} s)")
    return 0


def cmd_generate(args) -> int:
    from .io.fluent import generate
    from .io.spec import load_cases

    cases = load_cases(args.spec, max_cases=args.max_cases)
    if args.solver == "openfoam":
        return generate_openfoam(args, cases)
    manifest = generate(cases, Path(args.out), cores=args.cores,
                        licenses=args.licenses, throttle=args.throttle)
    print(f"Fluent cases written; manifest: {manifest}")
    from .app.summary import fluent_lag_lines

    for line in fluent_lag_lines(cases, max_reason=MAX_LINE):
        print(line)
    return 0


def generate_openfoam(args, cases) -> int:
    from .io.openfoam import generate

    given = [f"--{k}" for k in ("cores", "licenses", "throttle") if getattr(args, k) is not None]
    if given:
        raise SpecError(f"{given[0]}: a Fluent setting; OpenFOAM cases take openfoam.ranks "
                        "from the spec (or `foldwing cfd run --ranks N`)")
    bare = [c.name for c in cases if c.openfoam is None]
    if bare:
        raise SpecError(f"openfoam: required for --solver openfoam ({bare[0]} has none; "
                        "without it the only pose would be the stowed one, (0, 0) deg, where "
                        "the flow lies in the plate): add e.g. `openfoam: {poses: "
                        "[{theta1_deg: 45, theta2_deg: 0}, {theta1_deg: 90, theta2_deg: 0}]}`, "
                        "see docs/openfoam.md")
    manifest = generate(cases, Path(args.out))
    print(f"OpenFOAM cases written; manifest: {manifest}")
    print(f"run them: foldwing cfd run {args.out}   (or sbatch {args.out}/submit.sh)")
    return 0


@contextlib.contextmanager
def _flow_time_bar(args, t_end: float):
    """A progress callback ``(t)`` over the flow time [s] of one run, drawing one bar (None
    when no bar is wanted); the bar is closed on every exit."""
    if not show_progress(args):
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=t_end, unit="s", desc="flow time", leave=True,
               bar_format="{l_bar}{bar}| {n:.4f}/{total:.4g} s [{elapsed}<{remaining}]")

    def progress(t: float) -> None:
        bar.n = min(t, t_end)
        bar.refresh()

    try:
        yield progress
    finally:
        bar.close()


@contextlib.contextmanager
def _openfoam_bar(args):
    """A progress callback ``(done, total, label)`` over the iterations of OpenFOAM runs
    drawing one bar (None when no bar is wanted); the bar is closed on every exit."""
    if not show_progress(args):
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=1, unit="it", desc="OpenFOAM", leave=True)

    def progress(done: int, total: int, label: str) -> None:
        bar.total, bar.n = total, done
        bar.set_postfix_str(label, refresh=False)
        bar.refresh()

    try:
        yield progress
    finally:
        bar.close()


def cmd_cfd_run(args) -> int:
    from .app.cfd import run_folder

    out = Path(args.folder)
    if args.slurm:
        from .io.untrusted import read_regular_text

        print(read_regular_text(out / "submit.sh", 1 << 20), end="")
        return 0
    with _openfoam_bar(args) as progress:
        lines = run_folder(out, ranks=args.ranks, progress=progress)
    for line in lines:
        print(line)
    return 0 if all(": finished" in line for line in lines) else 1


def cmd_validate_aero(args) -> int:
    from .app.benchmarks import benchmark_table, run_benchmarks
    from .app.cfd_study import run_study, study_table
    from .app.validate_aero import any_table

    if args.table:
        print(any_table(Path(args.table)), end="")
        return 0
    with _openfoam_bar(args) as progress:
        if args.benchmarks:
            csv_path = run_benchmarks(Path(args.out or "validation/openfoam/benchmarks"),
                                      ranks=args.ranks, level=args.level, progress=progress,
                                      run=not args.collect)
            print(benchmark_table(csv_path), end="")
        else:
            csv_path = run_study(Path(args.out or "validation/openfoam/qualified"),
                                 ranks=args.ranks, progress=progress, run=not args.collect)
            print(study_table(csv_path), end="")
    print(f"written: {csv_path} (the table: foldwing validate-aero --table {csv_path})")
    return 0


def cmd_polar(args) -> int:
    import numpy as np

    from .app.polar import parse_range, polar, write_polar_csv
    from .io.spec import load_case

    spec = load_case(args.spec)
    alphas = parse_range(args.alpha)
    rate, axis = 0.0, 1
    if args.rate:
        head, _, tail = args.rate.partition(":")
        try:
            rate, axis = float(head), int(tail or 1)
        except ValueError:
            raise SpecError(f"--rate: must be OMEGA[:AXIS] (rad/s, axis 1 or 2), "
                            f"got {args.rate!r}") from None
        if axis not in (1, 2) or not abs(rate) < 1e4:
            raise SpecError(f"--rate: OMEGA finite below 1e4 rad/s, AXIS 1 or 2, got {args.rate!r}")
    out = out_file(args, "polar")
    p = polar(spec, alphas, rate, axis)
    write_polar_csv(p, out)
    i90 = int(np.argmin(np.abs(alphas - 90.0)))
    print(f"{len(alphas)} angles written to {out}; at alpha = {alphas[i90]:g} deg: "
          f"CN = {p['CN'][i90]:.3f}, x_cp/c = {p['x_cp_over_c'][i90]:.3f}, hinge moments "
          f"{p['hinge_moment_1'][i90]:.4g} / {p['hinge_moment_2'][i90]:.4g} N*m")
    return 0


def cmd_report(args) -> int:
    from .app.report import build_report, check_all, compare_rows
    from .results import Results

    if args.workers < 1:
        raise SpecError(f"--workers: must be >= 1, got {args.workers}")
    for path in (args.results, args.compare):  # refuse a bad file before writing anything
        if path is not None:
            with Results(path) as r:
                check_all(r)
    common = 1
    if args.compare is not None:
        with Results(args.results) as a, Results(args.compare) as b:
            common = len(compare_rows(a, b))
    out = out_dir(args.out)
    files = build_report(Path(args.results), out, compare=args.compare,
                         workers=args.workers)
    print(f"{len(files)} files written to {out}/; open {out}/index.html")
    if not common:
        warn(f"--compare: no complete case of {args.results} has a complete case of the same "
             f"name in {args.compare}; the comparison is empty")
        return 1
    return 0


def cmd_ingest(args) -> int:
    from .app.ingest import ingest, is_complete

    out = Path(args.out)
    if (Path(args.fluent_dir) / "manifest.csv").is_file() and \
            _is_openfoam_tree(Path(args.fluent_dir)):
        return ingest_openfoam(args, out)
    with results_writer_of(args) as update:
        lines = ingest(Path(args.fluent_dir), out, update=update)
    for line in lines:
        print(line)
    print(f"written to {out}")
    if not any(is_complete(line) for line in lines):
        warn(f"{args.fluent_dir}: none of the {len(lines)} case folders holds a complete "
             "Fluent history (run the cases first: bash CASE/run.sh or submit.sh); nothing "
             "usable was ingested")
        return 1
    return 0


def _is_openfoam_tree(folder: Path) -> bool:
    from .io.untrusted import read_regular_text

    header = read_regular_text(folder / "manifest.csv", 1 << 22).partition("\n")[0]
    return "pose" in header.split(",")


def ingest_openfoam(args, out: Path) -> int:
    from .app.cfd import ingest_poses
    from .io.hdf5 import atomic_h5

    with results_writer_of(args) as update, atomic_h5(out, update=update) as f:
        lines = ingest_poses(Path(args.fluent_dir), f)
    for line in lines:
        print(line)
    print(f"written to {out}")
    if not any(": complete" in line for line in lines):
        warn(f"{args.fluent_dir}: none of the {len(lines)} OpenFOAM poses has finished (run "
             "them first: foldwing cfd run FOLDER)")
        return 1
    return 0


def cmd_surrogate(args) -> int:
    from surrogate import commands

    if args.surrogate_command == "build":
        args.out_path = out_file(args, "surrogate")
        return commands.build_command(args)
    return commands.check_command(args)


def cmd_calibrate(args) -> int:
    from surrogate import commands

    args.out_path = out_file(args, "calibrated")
    beside = args.out_path.with_suffix(".h5")  # the calibrated surrogate, when one is needed
    if beside.exists():
        out_file(argparse.Namespace(out=beside, force=args.force), "surrogate")
    return commands.calibrate_command(args)


def _add_verbosity_options(p: argparse.ArgumentParser, default=0) -> None:
    """``-v``/``-q``, before or after the command (``default``: SUPPRESS in sub-commands, so
    that a flag given before the command is kept)."""
    p.add_argument("-v", "--verbose", action="count", default=default,
                   help="more diagnostics on stderr (-v: debug lines)")
    p.add_argument("-q", "--quiet", action="count", default=default,
                   help="fewer diagnostics on stderr and no progress bar (-q: warnings and "
                   "errors only, -qq: errors only)")
    p.add_argument("--allow-peer-command", action="store_true",
                   default=default if default is argparse.SUPPRESS else False,
                   help="let an external backend's spec start its peer program (backend."
                   "command); refused otherwise")


class _SubParser(argparse.ArgumentParser):
    """Sub-command parsers share the help formatter and the ``-v``/``-q`` of the main one."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        _add_verbosity_options(self, argparse.SUPPRESS)


def _add_validate(sub) -> None:
    """``foldwing validate``."""
    p = sub.add_parser("validate", help="check a spec and print it resolved (or its errors)")
    p.add_argument("spec", help="case or sweep spec (.yaml)")
    add_max_cases(p)
    p.set_defaults(func=cmd_validate)


def _add_run(sub) -> None:
    """``foldwing run``."""
    p = sub.add_parser("run", help="co-simulate one case and write it to HDF5")
    p.add_argument("case", help="case spec (.yaml), one case")
    p.add_argument("--out", required=True, help="results file (.h5); an existing one gets the "
                   "case added")
    p.add_argument("--error-estimate", action="store_true",
                   help="also run the case at dt/2 and report the coupling-error estimate "
                        "(Richardson) of deploy time and angles at the latches")
    add_out_options(p)
    add_backend_option(p)
    add_progress_options(p)
    p.set_defaults(func=cmd_run)


def _add_sweep(sub) -> None:
    """``foldwing sweep``."""
    p = sub.add_parser("sweep", help="run every case of a sweep spec; resumes after a stop")
    p.add_argument("spec", help="case or sweep spec (.yaml)")
    p.add_argument("--out", required=True, help="results file (.h5); reused to resume")
    add_out_options(p)
    add_max_cases(p)
    add_backend_option(p)
    add_pool_options(p)
    p.set_defaults(func=cmd_sweep)


def _add_mintorque(sub) -> None:
    """``foldwing mintorque``."""
    p = sub.add_parser("mintorque", help="minimum constant drive torques for deployment "
                       "within t_max (per case of the spec)")
    p.add_argument("spec", help="case or sweep spec (.yaml)")
    p.add_argument("--out", required=True, help="results file (.h5)")
    add_cap_option(p, 100.0, "torque cap")
    p.add_argument("--tol", type=float, default=0.1,
                   help="resolution of the boundary and the minima, N*m")
    p.add_argument("--grid", type=int, default=11,
                   help="coarse samples per axis of the feasibility map")
    p.add_argument("--topology", type=float, default=5.0,
                   help="smallest quadtree cell of the map, N*m")
    p.add_argument("--surface", type=int, default=0,
                   help="also the deployment-time surface on an N x N torque grid (0: none)")
    add_out_options(p)
    add_max_cases(p)
    add_backend_option(p)
    add_pool_options(p)
    p.set_defaults(func=cmd_mintorque)


def _add_reproduce(sub) -> None:
    """``foldwing reproduce``."""
    p = sub.add_parser("reproduce", help="the paper's whole study: min torques, Table 3, "
                       "surfaces, figures, Fluent cases")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--cases", help="folder with the paper's study.yaml and reference.yaml")
    p.add_argument("--surface", type=int, default=0,
                   help="also regular deployment-time surfaces, N x N (0: none, the "
                        "feasibility maps carry the deployment times)")
    add_pool_options(p, workers=REPRODUCE_WORKERS)
    p.set_defaults(func=cmd_reproduce)


def _add_generate(sub) -> None:
    """``foldwing generate``."""
    p = sub.add_parser("generate", help="Fluent case folders (journal, motion UDF, scripts) "
                       "or, with --solver openfoam, OpenFOAM case folders (one per pose)")
    p.add_argument("spec", help="case or sweep spec (.yaml)")
    p.add_argument("--out", required=True, help="new (or empty) output folder")
    p.add_argument("--cores", type=int, help="cores per case (overrides the spec)")
    p.add_argument("--licenses", type=int, help="licences per case (overrides the spec)")
    p.add_argument("--throttle", type=int, help="max. concurrent array tasks")
    p.add_argument("--solver", choices=("fluent", "openfoam"), default="fluent",
                   help="Fluent journals and UDFs, or OpenFOAM static-pose cases")
    add_max_cases(p)
    p.set_defaults(func=cmd_generate)


def _add_validate_aero(sub) -> None:
    """``foldwing validate-aero``."""
    p = sub.add_parser("validate-aero", help="the panel model against OpenFOAM at static poses "
                       "of the paper wing (needs OpenFOAM; hours on 2 cores)")
    p.add_argument("--out", help="study folder (resumable: finished poses are not rerun; "
                   "default validation/openfoam/qualified, with --benchmarks "
                   "validation/openfoam/benchmarks)")
    p.add_argument("--ranks", type=int, default=2, help="MPI processes per run")
    p.add_argument("--benchmarks", action="store_true",
                   help="the flat-plate benchmarks against published data instead of the "
                   "wing study")
    p.add_argument("--level", choices=tuple(MESH_LEVELS), default="coarse",
                   help="mesh level of the benchmarks")
    p.add_argument("--table", metavar="CSV",
                   help="only print the tables of a study's poses.csv or a benchmarks.csv")
    p.add_argument("--collect", action="store_true",
                   help="do not run: tabulate the runs that have finished so far")
    add_progress_options(p)
    p.set_defaults(func=cmd_validate_aero)


def _add_cfd(sub) -> None:
    """``foldwing cfd``."""
    p = sub.add_parser("cfd", help="run generated OpenFOAM cases")
    csub = p.add_subparsers(dest="cfd_command", required=True, metavar="SUBCOMMAND")
    c = csub.add_parser("run", help="run every pose folder (finished ones are skipped, "
                        "interrupted ones continue)")
    c.add_argument("folder", help="folder written by `foldwing generate --solver openfoam`")
    c.add_argument("--ranks", type=int, help="MPI processes per run (default: the spec's "
                   "openfoam.ranks)")
    c.add_argument("--slurm", action="store_true",
                   help="print the SLURM array script instead of running")
    add_progress_options(c)
    c.set_defaults(func=cmd_cfd_run)


def _add_polar(sub) -> None:
    """``foldwing polar``."""
    p = sub.add_parser("polar", help="static (or steady-rotation) polar of the spec's wing")
    p.add_argument("spec", help="case or sweep spec (.yaml)")
    p.add_argument("--alpha", required=True, help="START:STOP:STEP in degrees")
    p.add_argument("--rate", help="steady rotation OMEGA[:AXIS], rad/s about axis 1 or 2")
    p.add_argument("--out", required=True, help="CSV file")
    add_out_options(p, results=False)
    p.set_defaults(func=cmd_polar)


def _add_report(sub) -> None:
    """``foldwing report``."""
    p = sub.add_parser("report", help="tables, figures and index.html from a results file")
    p.add_argument("results", help="results file (.h5)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--compare", help="a second results file to overlay (same cases)")
    p.add_argument("--workers", type=int, default=REPRODUCE_WORKERS,
                   help="local processes drawing the figures")
    p.set_defaults(func=cmd_report)


def _add_ingest(sub) -> None:
    """``foldwing ingest``."""
    p = sub.add_parser("ingest", help="Fluent case folders (hinge_history.csv, *.out) or "
                       "OpenFOAM pose folders (postProcessing/forces) -> HDF5")
    p.add_argument("fluent_dir", help="folder of Fluent or OpenFOAM case folders (as written "
                   "by `foldwing generate`, after the runs)")
    p.add_argument("--out", required=True, help="results file (.h5), created or updated")
    add_out_options(p)
    p.set_defaults(func=cmd_ingest)


def _add_surrogate(sub) -> None:
    """``foldwing surrogate``."""
    p = sub.add_parser("surrogate", help="fast hinge-moment surrogate of the panel model "
                       "(backend: {kind: surrogate, file: S.h5})")
    ssub = p.add_subparsers(dest="surrogate_command", required=True, metavar="SUBCOMMAND")
    q = ssub.add_parser("build", help="sample the spec's panel model and write S.h5")
    q.add_argument("spec", help="spec (.yaml) of the wing to tabulate")
    q.add_argument("--out", required=True, help="surrogate file (.h5)")
    add_out_options(q, results=False)
    q.add_argument("--grid", help="points N1,N2,N3,N4 in theta1, theta2, phi, chi (odd; "
                   "default 25,25,49,49)")
    q.add_argument("--validation", type=int, default=4000, help="held-out states")
    q.add_argument("--seed", type=int, default=0, help="seed of the held-out states")
    q.add_argument("--workers", type=int, default=REPRODUCE_WORKERS,
                   help="local worker processes")
    add_progress_options(q)
    q.set_defaults(func=cmd_surrogate)
    q = ssub.add_parser("check", help="show a surrogate file and recheck it against the panel "
                        "model")
    q.add_argument("file", help="surrogate file (.h5)")
    q.set_defaults(func=cmd_surrogate)


def _add_calibrate(sub) -> None:
    """``foldwing calibrate``."""
    p = sub.add_parser("calibrate", help="fit panel-model corrections to ingested Fluent "
                       "histories; write a runnable calibrated spec")
    p.add_argument("results", help="results file (.h5) with ingested Fluent cases")
    p.add_argument("--out", required=True, help="calibrated spec (.yaml); a calibrated "
                   "surrogate (.h5) is written beside it when needed")
    add_out_options(p, results=False)
    p.add_argument("--holdout", help="comma-separated case names kept out of the fit "
                   "(default: every third case)")
    p.add_argument("--params", help="comma-separated subset of cd90_scale,cp_shift,"
                   "damping_scale (default: all three)")
    p.add_argument("--grid", help="grid of the calibrated surrogate (see surrogate build)")
    p.add_argument("--benchmarks", metavar="CSV", help="OpenFOAM results: the flat-plate "
                   "benchmarks (validate-aero --benchmarks); only the pose classes that "
                   "passed them are fitted")
    p.add_argument("--workers", type=int, default=1, help="local worker processes")
    add_progress_options(p)
    p.set_defaults(func=cmd_calibrate)


def _add_warmup(sub) -> None:
    """``foldwing warmup``."""
    p = sub.add_parser("warmup", help="compile the batch kernels into numba's cache once "
                       "after installing (make does it), so that no command waits for them")
    p.set_defaults(func=cmd_warmup)


#: the commands in the order of ``foldwing --help``: each adds its parser and options
COMMANDS = (_add_validate, _add_run, _add_sweep, _add_mintorque, _add_reproduce, _add_generate,
            _add_validate_aero, _add_cfd, _add_polar, _add_report, _add_ingest, _add_surrogate,
            _add_calibrate, _add_warmup)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="foldwing", description="Co-simulation of orthogonal biaxial folding-wing "
        "deployment: Fluent case generation, built-in panel co-simulation, HDF5 reports.",
        epilog=EPILOG, formatter_class=HelpFormatter)
    ap.add_argument("--version", action="version", version=f"foldwing {__version__}")
    _add_verbosity_options(ap)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND",
                         parser_class=_SubParser)
    for add in COMMANDS:
        add(sub)
    from .cli_uq import register  # uncertainty and design studies
    register(sub, add_out_options, add_max_cases, add_pool_options)
    return ap


def _print_error(exc: Exception) -> None:
    """Each line of the error, cut to MAX_LINE, control characters (a terminal escape in a
    file's text) shown escaped."""
    from .errors import one_line

    for line in str(exc).splitlines() or [type(exc).__name__]:
        log.error(one_line(line, MAX_LINE))


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, SLURM's ``scancel``): unwinds like Ctrl-C, so that result files are
    closed, locks released and peer processes reaped."""


#: the interrupts (SIGINT, SIGTERM) the running command has received, in order
_received: list[int] = []
#: those of them only noted (while an interrupted run writes its rows)
_noted: list[int] = []


def _on_interrupt(signum, frame, main_pid: int) -> None:
    """Ctrl-C and SIGTERM raise (KeyboardInterrupt, :class:`Terminated`) and the command
    unwinds: it stops its peers and writes what it did. Once an interrupted run is gathering
    and writing its rows (:data:`orchestrator.interrupts.holding`), a further one is only
    noted, with a one-line notice: raised, it could land in the first instruction of a handler
    and lose that write. The next one after that exits at once (exit 130 or 143; finished
    results are written atomically, so they are kept)."""
    if os.getpid() != main_pid:   # a forked worker: die as before, its parent cleans up
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    _received.append(signum)
    if not interrupts.holding:
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()
    _noted.append(signum)
    if len(_noted) == 1:
        os.write(2, b"interrupted again: finishing what is being written "
                    b"(once more exits now)\n")
        return
    os.write(2, b"interrupted again: exiting now; finished results are kept\n")
    os._exit(143 if _received[0] == signal.SIGTERM else 130)


def _on_unraisable(info, previous) -> None:
    """An interrupt raised in a finalizer or a weakref callback (matplotlib's), where Python
    cannot raise it, is not printed as "Exception ignored" and lost: its signal is sent again a
    moment later from another thread, to land in the command's own code (and the command
    exits 130 / 143 even if it ends first). Anything else goes to the ``previous`` hook."""
    global _swallowed
    if isinstance(info.exc_value, KeyboardInterrupt):
        _swallowed = signal.SIGTERM if isinstance(info.exc_value, Terminated) else signal.SIGINT
        threading.Timer(0.01, os.kill, (os.getpid(), _swallowed)).start()
        return
    previous(info)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage errors exit 2, --help exits 0
        return int(exc.code or 0)
    configure(level_of(args.verbose, args.quiet))
    args.progress = show_progress(args)  # one decision, read by every command
    if args.allow_peer_command and args.command not in PEER_COMMANDS:
        _print_error(SpecError(f"--allow-peer-command: only for {', '.join(PEER_COMMANDS)}; "
                               f"{args.command} never starts a program named in a file"))
        return 2
    if args.allow_peer_command:   # read where specs are validated, in workers too
        from .io.backend_specs import ALLOW_PEER_COMMANDS

        os.environ[ALLOW_PEER_COMMANDS] = "1"
    log.debug("foldwing %s (Python %s): %s", __version__, sys.version.split()[0],
              " ".join(argv if argv is not None else sys.argv[1:]))
    if threading.current_thread() is not threading.main_thread():   # no signals there
        return _dispatch_and_report(args)
    _received.clear()
    _noted.clear()
    interrupts.holding = False
    on_interrupt = functools.partial(_on_interrupt, main_pid=os.getpid())
    previous = {sig: signal.signal(sig, on_interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    hook = sys.unraisablehook
    sys.unraisablehook = functools.partial(_on_unraisable, previous=hook)
    try:
        return _dispatch_and_report(args)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        sys.unraisablehook = hook


def _dispatch_and_report(args) -> int:
    """:func:`_dispatch`, then the duration of the kernels' first compilation if this command
    compiled them (``compiled the batch kernels in N s``, stderr)."""
    import time

    began = time.perf_counter()
    try:
        return _dispatch(args)
    finally:
        if "orchestrator.compiled" in sys.modules:
            sys.modules["orchestrator.compiled"].report_compilation(since=began)


#: the exit code of the command that ended in this process (None while it runs)
_finished: int | None = None
#: the signal of an interrupt raised where Python could not propagate it (_on_unraisable)
_swallowed: int | None = None


def console() -> None:
    """The ``foldwing`` program: :func:`main`, then exit with its code.

    A Ctrl-C after the command ended (its results written and closed, its summary printed)
    interrupts only the process's teardown: it exits at once with the command's own code and a
    one-line notice, never with a traceback or as killed by SIGINT.
    """
    global _finished
    _finished = None
    # the last exit handler (atexit runs them last registered first): Ctrl-C is ignored from
    # there on, as Python's own finalization resets a Python-level handler to the default
    # (death by SIGINT) before the process ends
    atexit.register(signal.signal, signal.SIGINT, signal.SIG_IGN)
    try:
        code = _finished = main()
        # the interpreter's own teardown (thread joins, exit handlers) follows
        signal.signal(signal.SIGINT, lambda signum, frame: _after_the_end(_finished))
        sys.stdout.flush()   # the summary reaches a pipe now, not in that teardown
    except KeyboardInterrupt:   # it landed between the command's end and the lines above
        _after_the_end(_finished)
    sys.exit(code)


def _after_the_end(code: int | None) -> None:
    """Exit now: with ``code`` if the command had ended, else as interrupted (130)."""
    # stdout may be a closed pipe, or in the middle of the flush this signal interrupted
    # (RuntimeError: reentrant call)
    with contextlib.suppress(OSError, ValueError, RuntimeError):
        sys.stdout.flush()
    with contextlib.suppress(OSError):
        os.write(2, b"interrupted: finished results are kept\n" if code is None else
                 f"interrupted after the command ended (exit code {code})\n".encode())
    os._exit(130 if code is None else code)


#: the commands that may start an external backend's peer program (with the user's
#: permission); every other command reads, generates or reports and never starts one
PEER_COMMANDS = ("run", "sweep", "mintorque", "uncertainty", "design")


def _dispatch(args) -> int:
    """Run the command; map its errors to one line and an exit code."""
    global _finished
    if args.command in PEER_COMMANDS:
        _finished = _command(args)
        return _finished
    from .io.backend_specs import ALLOW_PEER_COMMANDS, no_peer_commands

    os.environ.pop(ALLOW_PEER_COMMANDS, None)   # nor in the programs this command starts
    with no_peer_commands(f"foldwing {args.command}"):
        _finished = _command(args)
    return _finished


def _command(args) -> int:
    global _swallowed
    _swallowed = None
    try:
        code = args.func(args)
        if _swallowed is not None:   # the command ended before the signal was sent again
            raise Terminated() if _swallowed == signal.SIGTERM else KeyboardInterrupt()
        return code
    except SpecError as exc:
        _print_error(exc)
        return 2
    except BusyError as exc:
        _print_error(exc)
        return 75
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except KeyboardInterrupt as exc:
        log.warning("%s: finished results are kept",
                    "terminated" if isinstance(exc, Terminated) else "interrupted")
        code = 143 if isinstance(exc, Terminated) else 130
        _leave_after_interrupt(code)
        return code


def _leave_after_interrupt(code: int = 130) -> None:
    """Exit 130 now if threads of an abandoned process pool are still alive: at interpreter exit
    ``concurrent.futures`` joins its manager thread without a timeout, and after its workers
    were terminated that join can hang for ever. Every result file was closed while the
    interrupt unwound, so nothing is lost by skipping the exit handlers."""
    if threading.active_count() > 1:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


if __name__ == "__main__":
    console()
