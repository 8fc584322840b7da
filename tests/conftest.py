"""Shared fixtures: the paper's wing spec with overrides, and a CLI runner."""

from __future__ import annotations

import math
import signal
from pathlib import Path

import pytest

from orchestrator.io.spec import CaseSpec, _merge, _read_with_base, validate_case

REPO = Path(__file__).resolve().parents[1]
PAPER_DIR = REPO / "cases" / "paper"


def pytest_configure(config):
    """Under pytest-xdist the workers ignore SIGINT, and a child inherits an ignored signal:
    the Ctrl-C tests' processes would never see theirs. A handler (reset to the default in a
    child) restores what a terminal gives them."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


#: the files that take longest (measured, ``--durations``), handed out first: the workers take
#: whole files in collection order, so a long file collected last would run alone at the end
HEAVY_FIRST = ("tests/test_packaging.py", "tests/test_order_latches.py",
               "tests/test_feasibility.py", "tests/surrogate/", "tests/test_batch.py",
               "tests/openfoam/test_openfoam_coupled_kill.py", "tests/test_table3_laws.py",
               "tests/hostile/test_kill_concurrency.py", "tests/test_shared_batches.py",
               "tests/openfoam/test_openfoam_windowing.py", "tests/aero/test_plate_data.py",
               "tests/test_sweep.py", "tests/uq/test_uncertainty_cli.py")


def _heaviness(item) -> int:
    path = item.nodeid.split("::", 1)[0]
    return next((k for k, p in enumerate(HEAVY_FIRST) if path.startswith(p)), len(HEAVY_FIRST))


def pytest_collection_modifyitems(config, items):
    """Workers (``make test``: pytest-xdist, ``--dist loadgroup``) take whole files, so a
    module's fixtures are built once; the surrogate tests share one session fixture (the
    default grid, about a minute to build) and go to one worker together. The heaviest files
    go first (a stable sort: the order within a file is kept)."""
    items.sort(key=_heaviness)
    for item in items:
        path = item.nodeid.split("::", 1)[0]
        group = "surrogate" if path.startswith("tests/surrogate/") else path
        item.add_marker(pytest.mark.xdist_group(group))


def paper_data(**over) -> dict:
    """The paper wing's base mapping, with nested overrides merged in."""
    return _merge(_read_with_base(PAPER_DIR / "paper_wing.yaml"), over)


def paper_spec(**over) -> CaseSpec:
    return validate_case(paper_data(**over), "test")


def vacuum_case(mode: str, T1: float, T2: float, gravity: float = 9.80665, **over) -> CaseSpec:
    return paper_spec(mode=mode, gravity=gravity, backend={"kind": "vacuum"},
                      drive={"axis1": {"law": "constant", "torque": T1},
                             "axis2": {"law": "constant", "torque": T2}}, **over)


@pytest.fixture
def cli(capsys):
    """Run ``foldwing`` in-process: returns (exit code, stdout, stderr)."""
    from orchestrator.cli import main

    def _run(*args: str):
        code = main([str(a) for a in args])
        out = capsys.readouterr()
        return code, out.out, out.err

    return _run


DEG = math.pi / 180


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_csv_with_units(path) -> list[dict]:
    """Rows of a CSV file the tool wrote, keyed by header, after checking the header convention
    ``name [unit]``: every column whose values are all numbers has a unit; a bare name is a text
    column (some value is not a number)."""
    import csv

    from orchestrator.io.csv_columns import split_column

    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows, f"{path}: no rows"
    for header in rows[0]:
        name, unit = split_column(header)
        values = [r[header] for r in rows if r[header] != ""]
        if unit is None:
            assert not all(_is_float(v) for v in values), f"{path}: {header!r} has no unit"
        else:
            assert name and all(_is_float(v) for v in values), f"{path}: {header!r}"
    return rows
