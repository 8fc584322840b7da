"""Options and output checks shared by the command-line modules (``cli`` and ``cli_uq``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .errors import SpecError

#: the largest torque cap a search or design accepts [N*m]
MAX_CAP = 1000.0


def add_cap_option(p: argparse.ArgumentParser, default: float, help: str) -> None:
    """``--cap`` [N*m], checked by :func:`check_cap` when the command runs."""
    p.add_argument("--cap", type=float, default=default,
                   help=f"{help}, N*m, in (0, {MAX_CAP:g}]")


def check_cap(args) -> float:
    """``args.cap`` if it is in (0, MAX_CAP], else the one-line error."""
    if not (0 < args.cap <= MAX_CAP):
        raise SpecError(f"--cap: must be in (0, {MAX_CAP:g}] N*m, got {args.cap}")
    return args.cap


def out_file(args, kind: str) -> Path:
    """``--out`` of a command that replaces its output: refused unless absent or (with
    ``--force``) a file of the same kind."""
    from .io.ownership import check_out

    check_out(args.out, kind, force=args.force)
    return Path(args.out)


def results_writer_of(args):
    """The writer session of a results ``--out`` (lock, stale temporary files, ownership)."""
    from .io.ownership import results_writer

    return results_writer(args.out, force=args.force, wait=args.wait)


def out_dir(path: str) -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise SpecError(f"--out: {path} exists and is not a folder")
    return p


def add_backend_option(p: argparse.ArgumentParser) -> None:
    from .io.backend_registry import default_kinds

    p.add_argument("--backend", choices=default_kinds(),
                   help="override the spec's backend with a kind's defaults (part of the case "
                        "identity)")


def add_out_options(p: argparse.ArgumentParser, results: bool = True) -> None:
    if results:
        p.add_argument("--force", action="store_true",
                       help="replace an existing results file instead of adding to it")
        p.add_argument("--wait", action="store_true",
                       help="wait while another process writes --out (default: refuse)")
    else:
        p.add_argument("--force", action="store_true",
                       help="replace an existing output file written by this command")


def add_max_cases(p: argparse.ArgumentParser) -> None:
    from .io.spec import DEFAULT_MAX_CASES, MAX_CASES

    p.add_argument("--max-cases", type=int, default=DEFAULT_MAX_CASES, metavar="N",
                   help=f"refuse a sweep of more than N cases (at most {MAX_CASES})")


def add_progress_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="draw a progress bar on stderr (default: only when stderr is a "
                   "terminal)")


def add_pool_options(p: argparse.ArgumentParser, workers: int = 1) -> None:
    p.add_argument("--workers", type=int, default=workers, help="local worker processes")
    p.add_argument("--scheduler", help="dask.distributed scheduler address (optional extra)")
    add_progress_options(p)
