"""Hostile results files of schema 2.0 given to ``foldwing report``: a crafted /feasibility
map, /uncertainty study or /design group is refused with one line naming the file and the HDF5
path, exit 2, bounded work, and no report file written."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
import yaml

from .helpers import PAPER_WING, REPO, assert_refused


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    """A results file holding a feasibility map, an uncertainty study and a design."""
    from orchestrator.app.design import Limits, design_case, write_design
    from orchestrator.cli import main
    from orchestrator.io.hdf5 import atomic_h5

    from ..conftest import vacuum_case

    d = tmp_path_factory.mktemp("study")
    (d / "paper_wing.yaml").write_text(PAPER_WING)
    (d / "u.yaml").write_text(yaml.safe_dump({
        "base": "paper_wing.yaml", "name": "vq", "backend": {"kind": "vacuum"}, "gravity": 0.0,
        "time": {"t_max": 0.5}, "sweep": {"mode": ["nonfixed-first", "fixed-first"]},
        "uncertain": {"samples": 2, "seed": 4, "inputs": {
            "wing.cg.0": {"dist": "uniform", "low": 0.6, "high": 0.8}}}}))
    out = d / "s.h5"
    assert main(["uncertainty", str(d / "u.yaml"), "--out", str(out), "--metric", "none",
                 "-q"]) == 0
    assert main(["mintorque", str(REPO / "cases/paper/synchronous_40.yaml"), "--backend",
                 "vacuum", "--grid", "5", "--out", str(out), "-q"]) == 0
    limits = Limits(latch_energy=30.0)
    res = design_case(vacuum_case("nonfixed-first", 1.0, 1.0, gravity=0.0,
                                  time={"t_max": 0.5}), limits, cap=24.0, grid=4)
    with atomic_h5(out, update=True) as f:
        write_design(f, res, limits)
    return out


def _map(f):
    return next(iter(f["feasibility"].values()))


def _design(f):
    return next(iter(f["design"].values()))


def _replace(group_of, name, **dataset):
    def change(f):
        g = group_of(f)
        del g[name]
        g.create_dataset(name, **dataset)
    return change


def _link(group_of, name, link):
    def change(f):
        g = group_of(f)
        del g[name]
        g[name] = link
    return change


def _attr(group_of, key, value):
    return lambda f: group_of(f).attrs.__setitem__(key, value)


def _uq(f):
    return f["uncertainty"]


DEEP = "[" * 1000 + "]" * 1000
# id -> (change, fragment)
CRAFTED = {
    "map-no-samples": (lambda f: _map(f).__delitem__("samples"), "/samples: missing"),
    "map-no-cap": (lambda f: _map(f).attrs.__delitem__("cap"), "attribute 'cap': missing"),
    "map-boundary-key": (lambda f: _map(f)["boundary"].create_dataset("x", data=np.zeros(
        (2, 2))), "boundary: member names must be line numbers, got 'x'"),
    "map-1e11-rows": (_replace(_map, "samples", shape=(10 ** 11, 5), dtype="f8",
                               chunks=(1000, 5)), "values, more than 50000000"),
    "map-external-link": (_link(_map, "region", h5py.ExternalLink("/etc/passwd", "/x")),
                          "region: is a ExternalLink"),
    "map-4000-region": (_replace(_map, "region", data=np.zeros((4000, 4000), np.uint8),
                                 compression="gzip"), "must be a square of 2 to 2561 cells"),
    "map-unit-zero": (_attr(_map, "unit", 0.0), "attribute 'unit': must be a finite number"),
    "uq-deep-paths": (_attr(_uq, "paths", DEEP), "JSON nested deeper than 8 levels"),
    "uq-paths-not-list": (_attr(_uq, "paths", '{"a": 1}'), "must be a JSON list"),
    "uq-1e12-values": (_replace(lambda f: f["uncertainty/outputs"], "min_torque",
                                shape=(10 ** 6, 10 ** 6), dtype="f8", chunks=(100, 100)),
                       "values, more than 50000000"),
    "uq-softlink-loop": (_link(_uq, "outputs", h5py.SoftLink("/uncertainty/outputs")),
                         "/uncertainty/outputs: is a SoftLink"),
    "uq-label-900-kB": (_attr(_uq, "paths", json.dumps(["x" * 900_000])),
                        "attribute 'paths': 900004 characters, more than 64000"),
    "uq-mode-label-900-kB": (_replace(lambda f: f["uncertainty/mode_choice"], "modes",
                                      data=np.array([b"x" * 900_000, b"y"])),
                             "modes: must hold texts of at most 200 characters"),
    "uq-no-mode-choice": (lambda f: _uq(f).__delitem__("mode_choice"),
                          "/uncertainty/mode_choice: missing"),
    "design-deep-limits": (_attr(_design, "limits", DEEP), "JSON nested deeper than 8"),
    "design-recommended": (_attr(_design, "recommended", 10 ** 6),
                           "attribute 'recommended': must be an index in -1.."),
    "design-no-costs": (lambda f: _design(f).__delitem__("costs"), "/costs: missing"),
}


@pytest.mark.slow
@pytest.mark.parametrize("key", list(CRAFTED))
def test_crafted_study_file_is_refused_before_writing(key, study_file, tmp_path, capsys):
    change, fragment = CRAFTED[key]
    f = tmp_path / "in.h5"
    f.write_bytes(study_file.read_bytes())
    with h5py.File(f, "a") as h:
        change(h)
    err = assert_refused(capsys, tmp_path, ["report", f, "--out", tmp_path / "rep"], fragment,
                         seconds=3.0)
    assert str(f) in err


@pytest.mark.slow
def test_the_study_file_itself_reports(study_file, tmp_path, capsys):
    from .helpers import run_cli

    code, _, err, _ = run_cli(capsys, "report", study_file, "--out", tmp_path / "rep")
    assert code == 0, err
    names = {p.name for p in (tmp_path / "rep").iterdir()}
    assert "index.html" in names and any(n.startswith("map_") for n in names)
    assert any(n.startswith("uq_pareto_") for n in names)


TERM_IN_CALLBACK = """
import os, signal, sys, weakref
from orchestrator import cli

class Figure:
    pass

def report(args):   # the signal handled inside a weakref callback (as in matplotlib's)
    def callback(ref):
        os.kill(os.getpid(), getattr(signal, sys.argv[1]))
        for _ in range(10 ** 6):
            pass
    fig = Figure()
    ref = weakref.ref(fig, callback)
    del fig
    print("finished")
    return 0

cli.cmd_report = report
sys.exit(cli.main(["report", "x.h5", "--out", "rep"]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, word", [("SIGTERM", 143, "terminated"),
                                             ("SIGINT", 130, "interrupted")])
def test_a_signal_in_a_weakref_callback_still_stops_the_command(tmp_path, sig, code, word):
    """SIGTERM or Ctrl-C handled inside a finalizer or weakref callback cannot raise there: it
    is delivered again in the command's code, exit 143 / 130, no "Exception ignored"
    traceback."""
    r = subprocess.run([sys.executable, "-c", TERM_IN_CALLBACK, sig], cwd=tmp_path, text=True,
                       capture_output=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(REPO)})
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Exception ignored" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert f"{word}: finished results are kept" in r.stderr


TERM_IN_SAVEFIG = """
import os, signal, sys
from matplotlib.figure import Figure
from orchestrator import cli

saves, real = [], Figure.savefig

def savefig(fig, path, **kw):   # SIGTERM in the middle of the third figure
    saves.append(path)
    if len(saves) == 3:
        with open(path, "wb") as fh:
            fh.write(b"PNG half")
        os.kill(os.getpid(), signal.SIGTERM)
    return real(fig, path, **kw)

Figure.savefig = savefig
sys.exit(cli.main(["report", sys.argv[1], "--out", "rep"]))
"""


@pytest.mark.slow
def test_report_terminated_while_saving_leaves_no_half_written_file(study_file, tmp_path):
    r = subprocess.run([sys.executable, "-c", TERM_IN_SAVEFIG, str(study_file)], cwd=tmp_path,
                       text=True, capture_output=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(REPO)})
    assert r.returncode == 143 and "Traceback" not in r.stderr, r.stderr
    names = sorted(p.name for p in (tmp_path / "rep").iterdir())
    assert len(names) >= 2 and not any(".tmp-" in n for n in names), names
    assert "index.html" not in names
    for p in (tmp_path / "rep").glob("*.png"):
        assert p.read_bytes() != b"PNG half"


def test_map_that_cannot_be_drawn_is_one_line(study_file, tmp_path, capsys):
    """Deployed samples all on one line pass the checks but cannot be contoured."""
    from .helpers import run_cli

    f = tmp_path / "in.h5"
    f.write_bytes(study_file.read_bytes())
    with h5py.File(f, "a") as h:
        s = _map(h)["samples"]
        rows = s[()]
        rows[:, 1], rows[:, 2], rows[:, 3] = rows[:, 0], 1.0, 0.5
        s[...] = rows
    code, _, err, _ = run_cli(capsys, "report", f, "--out", tmp_path / "rep")
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "cannot be drawn" in err
