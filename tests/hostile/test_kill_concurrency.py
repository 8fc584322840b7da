"""SIGKILL and Ctrl-C of sweeps, and two writers on one file (subprocesses, vacuum backend)."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest
import yaml

from orchestrator.app.sweep import parts_dir

from .helpers import PAPER_WING, REPO

pytestmark = pytest.mark.slow


def _spec(folder: Path, torques, t_end=6.0, name="k") -> Path:
    (folder / "paper_wing.yaml").write_text(PAPER_WING)
    p = folder / f"{name}.yaml"
    p.write_text(yaml.safe_dump({
        "base": "paper_wing.yaml", "name": name, "mode": "fixed-first",
        "backend": {"kind": "vacuum"}, "time": {"t_end": t_end, "substeps": 2},
        "sweep": {"drive.axis1.torque": torques, "mode": ["synchronous", "fixed-first"]}}))
    return p


def _start(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "orchestrator", *map(str, args)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _cases(out: Path) -> dict[str, float]:
    with h5py.File(out, "r") as f:
        return {cid: float(g.attrs["computed_at"]) for cid, g in f["cases"].items()}


def test_sigkill_five_times_loses_and_recomputes_nothing(tmp_path):
    spec = _spec(tmp_path, [float(x) for x in range(1, 9)])
    out = tmp_path / "res.h5"
    rng = random.Random(14)
    stamps: dict[str, float] = {}
    for _ in range(5):
        proc = _start("sweep", spec, "--out", out, "--workers", "2", "--quiet")
        time.sleep(rng.uniform(0.8, 2.5))
        workers = _children(proc.pid)
        proc.kill()
        proc.wait()
        deadline = time.time() + 5
        while time.time() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
            time.sleep(0.1)
        assert not [w for w in workers if Path(f"/proc/{w}").exists()], "a worker survived"
        done = dict(_cases(out)) if out.exists() else {}
        pdir = parts_dir(out)
        for p in pdir.glob("*.h5") if pdir.is_dir() else []:
            with h5py.File(p, "r") as f:
                done.update({c: float(g.attrs["computed_at"]) for c, g in f["cases"].items()})
        for cid, t in stamps.items():  # nothing finished is lost or recomputed
            assert done[cid] == t
        stamps = done
    proc = _start("sweep", spec, "--out", out, "--workers", "2", "--quiet")
    assert proc.wait(timeout=120) == 0, proc.stderr.read()
    final = _cases(out)
    assert len(final) == 16
    assert all(final[c] == t for c, t in stamps.items())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.yaml", "paper_wing.yaml",
                                                          "res.h5"]  # no temp file, no lock


@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_exits_within_2_s_and_keeps_finished_cases(workers, tmp_path):
    spec = _spec(tmp_path, [float(x) for x in range(1, 9)], t_end=30.0)
    out = tmp_path / "res.h5"
    proc = _start("sweep", spec, "--out", out, "--workers", workers, "--quiet")
    pdir = parts_dir(out)
    deadline = time.time() + 60
    while time.time() < deadline and not (pdir.is_dir() and list(pdir.glob("*.h5"))):
        time.sleep(0.02)
    finished = {p.stem for p in pdir.glob("*.h5")}
    workers_pids = _children(proc.pid)
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    code = proc.wait(timeout=10)
    took = time.time() - t0
    assert code == 130 and took < 2.0, (code, took)
    assert "finished results are kept" in proc.stderr.read()
    assert finished <= set(_cases(out))  # the case that had just finished is in the file
    time.sleep(0.5)
    assert not [w for w in workers_pids if Path(f"/proc/{w}").exists()]


def test_second_ctrl_c_exits_at_once(tmp_path):
    """Two Ctrl-C while the sweep is demonstrably running (a case has landed and others are
    computing): exit code 130 at once, whichever of the two the process sees first."""
    spec = _spec(tmp_path, [float(x) for x in range(1, 9)], t_end=30.0)
    out = tmp_path / "r.h5"
    proc = _start("sweep", spec, "--out", out, "--workers", "2", "--quiet")
    pdir = parts_dir(out)
    deadline = time.time() + 60
    while time.time() < deadline and not (pdir.is_dir() and list(pdir.glob("*.h5"))):
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=5) == 130, proc.stderr.read()


def _holds_lock(out: Path, pid: int) -> bool:
    from orchestrator.io.lock import lock_path

    try:
        return f'"pid": {pid},' in lock_path(out).read_text()
    except OSError:
        return False


@pytest.mark.parametrize("disjoint", [False, True])
def test_two_sweeps_on_one_file(disjoint, tmp_path):
    """While one sweep writes a file, a second is refused (exit 75, the holder named in one
    line) and a third with --wait waits, then adds its cases. The first is held still
    (SIGSTOP once it holds the lock) while the others arrive, so the test does not depend on
    how fast the machine computes."""
    a = _spec(tmp_path, [1.0, 2.0, 3.0], name="a")
    b = _spec(tmp_path, [4.0, 5.0, 6.0] if disjoint else [1.0, 2.0, 3.0],
              name="b" if disjoint else "a2")
    if not disjoint:
        b.write_text(a.read_text())
    out = tmp_path / "r.h5"
    first = _start("sweep", a, "--out", out, "--quiet")
    started = [first]
    try:
        deadline = time.time() + 60
        while not _holds_lock(out, first.pid) and first.poll() is None:
            assert time.time() < deadline, "the first sweep never took the lock"
            time.sleep(0.005)
        os.kill(first.pid, signal.SIGSTOP)
        assert first.poll() is None, "the first sweep ended before it could be held"
        refused = _start("sweep", b, "--out", out, "--quiet")
        started.append(refused)
        assert refused.wait(timeout=60) == 75
        err = refused.stderr.read()
        assert "being written by pid" in err and f"pid {first.pid} on host" in err \
            and "sweep" in err and len(err.strip().splitlines()) == 1
        waiting = _start("sweep", b, "--out", out, "--wait")   # -q would hide the notice
        started.append(waiting)
        time.sleep(1.0)
        assert waiting.poll() is None, "the waiting sweep must wait for the first"
        os.kill(first.pid, signal.SIGCONT)
        assert first.wait(timeout=120) == 0 and waiting.wait(timeout=120) == 0
        assert "waiting for" in waiting.stderr.read()
    finally:   # a failed check leaves no sweep behind (a stopped one is resumed to die)
        for proc in started:
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGCONT)
                proc.kill()
                proc.wait()
    with h5py.File(out, "r") as f:
        names = [f["cases"][c].attrs["name"] for c in f["cases"]]
        assert len(names) == len(set(names)) == (12 if disjoint else 6)
        assert len(f["summary"]) == len(names)


def test_two_ingests_on_one_file(tmp_path):
    from orchestrator.io.spec import load_cases

    spec = _spec(tmp_path, [1.0, 2.0, 3.0])
    root = tmp_path / "fluent"
    root.mkdir()
    for c in load_cases(spec):
        (root / c.name).mkdir()
        (root / c.name / "case.yaml").write_text(c.to_yaml())
    out = tmp_path / "f.h5"
    from orchestrator.io.lock import writer_lock

    with writer_lock(out, command="test holder"):
        refused = _start("ingest", root, "--out", out)
        assert refused.wait(timeout=60) == 75
        assert f"pid {os.getpid()}" in refused.stderr.read()
        waiting = _start("ingest", root, "--out", out, "--wait")
        time.sleep(1.5)
        assert waiting.poll() is None  # still waiting
    # the folders hold no Fluent output: each ingest writes its file, warns and exits 1
    assert waiting.wait(timeout=60) == 1 and out.exists()
    assert "nothing usable was ingested" in waiting.stderr.read()
    again = _start("ingest", root, "--out", out)
    assert again.wait(timeout=60) == 1
    with h5py.File(out, "r") as f:
        assert len(f["cases"]) == 6


@pytest.mark.parametrize("unbuffered", [False, True])
@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_after_the_end_exits_with_the_commands_code(workers, unbuffered, tmp_path):
    """Ctrl-C the moment the summary is printed: in the process's teardown it exits with the
    command's own code (0) and one line, not a traceback or death by SIGINT (which it was, rc
    -2); if it lands before the command has returned (between its last print and its return),
    as an interrupt (130, 'finished results are kept'). Either way the results file is
    whole."""
    out = tmp_path / "m.h5"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:   # the summary line arrives as it is printed, not at the final flush
        env["PYTHONUNBUFFERED"] = "1"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator", "mintorque",
         str(REPO / "cases" / "paper" / "synchronous_40.yaml"), "--backend", "vacuum", "--grid",
         "5", "--out", str(out), "--workers", str(workers), "--no-progress"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in proc.stdout:
        if line.startswith("written to"):
            proc.send_signal(signal.SIGINT)
            break
    stdout, stderr = proc.communicate(timeout=60)
    assert "Traceback" not in stderr
    lines = [ln for ln in stderr.strip().splitlines()   # a cold kernel cache says so, fine
             if not ln.startswith(("compiling the batch kernels", "compiled the batch kernels"))]
    assert (proc.returncode, lines) in (
        (0, ["interrupted after the command ended (exit code 0)"]),
        (0, []),   # it had exited before the signal came
        (130, ["warning: interrupted: finished results are kept"])), (proc.returncode, stderr)
    with h5py.File(out, "r") as f:   # whole: it opens and holds its search
        assert len(f["mintorque"]) == 1
