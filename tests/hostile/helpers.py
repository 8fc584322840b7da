"""Shared checks of the hostile suite: a folder snapshot, an in-process CLI run with its time."""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path

from orchestrator.cli import main

REPO = Path(__file__).resolve().parents[2]
PAPER_WING = (REPO / "cases" / "paper" / "paper_wing.yaml").read_text()
REFUSE_S = 1.0   # the acceptance bound for a refusal, in CPU seconds of the refusing process


def snapshot(folder: Path) -> dict[str, tuple]:
    """Every entry under ``folder`` (hidden ones too): kind, size, mtime and content hash."""
    out = {}
    for root, dirs, files in os.walk(folder, followlinks=False):
        for name in dirs + files:
            p = Path(root) / name
            st = p.lstat()
            digest = ""
            if p.is_file() and not p.is_symlink():
                digest = hashlib.sha1(p.read_bytes()).hexdigest()
            out[str(p.relative_to(folder))] = (st.st_mode, st.st_size, st.st_mtime_ns, digest)
    return out


def run_cli(capsys, *args) -> tuple[int, str, str, float]:
    """``foldwing ARGS`` in-process: exit code, stdout, stderr, CPU seconds of this process
    (the work the command did: on an idle machine its wall time, and unlike wall time not
    inflated when other processes load the machine)."""
    capsys.readouterr()
    t0 = time.process_time()
    code = main([str(a) for a in args])
    seconds = time.process_time() - t0
    out = capsys.readouterr()
    return code, out.out, out.err, seconds


def assert_refused(capsys, folder: Path, args, fragment: str, code: int = 2,
                   seconds: float = REFUSE_S) -> str:
    """The command exits ``code`` with one-line errors containing ``fragment``, in under
    ``seconds``, without a traceback, and nothing under ``folder`` is written or changed."""
    before = snapshot(folder)
    got, _, err, took = run_cli(capsys, *args)
    assert got == code, err
    lines = err.strip().splitlines()
    assert lines and all(ln.startswith("error: ") for ln in lines), err
    assert all(len(ln) <= 310 for ln in lines), "an error line is not cut"
    assert fragment in err, err
    assert "Traceback" not in err
    assert snapshot(folder) == before, "a file was written or changed"
    assert took < seconds, f"refused in {took:.2f} s"
    return err
