"""A second Ctrl-C placed exactly: ``foldwing run`` (a slow external peer) gets a real SIGINT
after the peer's 10th answer, and a second one at the n-th line executed inside a named
function of the unwinding (gathering the rows, the peer's finalize and stop, the waits on its
keeper, finding the rows in the interrupt, the write itself, the command's last words). On
every placement the rows are written (status ``incomplete``), the exit code is 130, no
traceback is printed and no process is left behind.

The placement uses a trace function started by the first interrupt (so the run itself is not
traced); it raises the signal with ``signal.raise_signal``, which Python handles at its next
check, as it handles a Ctrl-C from the terminal. Once the rows are being gathered the second is
noted (a one-line notice), not raised: raised, it could land in the first instruction of any
handler; before that it is raised, and the run's own handler catches it."""

from __future__ import annotations

import os
import subprocess
import sys
import uuid

import h5py
import pytest

from orchestrator.io.backend_specs import ALLOW_PEER_COMMANDS

from ..conftest import REPO
from .test_process_ownership import alive, gone_within, spec_file, wrapped_peer

SECOND_CTRL_C = """
import os, signal, sys, threading, time
spec, target, nth = sys.argv[1], sys.argv[2], int(sys.argv[3])
seen = {"n": 0, "armed": False}

def tracer(frame, event, arg):
    if event == "line" and frame.f_code.co_name == target and seen["n"] < nth:
        seen["n"] += 1
        if seen["n"] == nth:
            os.write(2, f"second Ctrl-C at {frame.f_code.co_filename}:{frame.f_lineno}\\n".encode())
            signal.raise_signal(signal.SIGINT)
    return tracer

from orchestrator import cli
on_interrupt = cli._on_interrupt

def first(signum, frame, main_pid):   # the first Ctrl-C: from here on every frame is traced
    if not seen["armed"]:
        seen["armed"] = True
        f = frame
        while f is not None:
            f.f_trace, f.f_trace_lines = tracer, True
            f = f.f_back
        sys.settrace(tracer)
    return on_interrupt(signum, frame, main_pid)

cli._on_interrupt = first
steps = os.environ["PEER_STEPS_FILE"]

def ctrl_c_after_ten_answers():
    while not (os.path.exists(steps) and len(open(steps).read().splitlines()) >= 10):
        time.sleep(0.005)
    os.kill(os.getpid(), signal.SIGINT)

threading.Thread(target=ctrl_c_after_ten_answers, daemon=True).start()
sys.argv = ["foldwing", "run", spec, "--out", "r.h5"]
cli.console()
"""

#: (function, n-th line executed in it after the first Ctrl-C, whether the second is only
#: noted there: it is from the moment the rows are gathered, and raised before, while the
#: peer is stopped, where the run's own handler still catches it)
PLACES = [("finalize", 1, False), ("finalize", 6, False), ("stop", 2, False),
          ("wait_owned", 3, False), ("end_session", 1, False), ("_interrupted", 1, True),
          ("kept_result", 1, True), ("keep", 1, True), ("write_run", 3, True),
          ("atomic_h5", 2, True), ("_command", 4, True), ("_leave_after_interrupt", 1, True)]


@pytest.mark.slow
@pytest.mark.parametrize("target, nth, noted", PLACES)
def test_a_second_ctrl_c_anywhere_in_the_unwinding_keeps_the_rows(tmp_path, target, nth,
                                                                  noted):
    word = f"again-{uuid.uuid4().hex}"
    command = wrapped_peer(tmp_path, word, delay=0.0)
    spec = spec_file(tmp_path, command, backend={"kind": "external", "timeout": 60.0,
                                                 "command": command})
    env = {**os.environ, ALLOW_PEER_COMMANDS: "1", "PEER_STEPS_FILE": str(tmp_path / "steps"),
           "PYTHONPATH": str(REPO)}
    r = subprocess.run([sys.executable, "-c", SECOND_CTRL_C, str(spec), target, str(nth)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert "second Ctrl-C at" in r.stderr, f"{target} did not run {nth} lines: {r.stderr}"
    assert r.returncode == 130, r.stderr
    assert ("interrupted again: finishing what is being written" in r.stderr) == noted, \
        r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr
    with h5py.File(tmp_path / "r.h5", "r") as f:
        (g,) = f["cases"].values()
        assert g.attrs["status"] == "incomplete" and len(g["t"]) >= 8, r.stderr
    assert gone_within(word), alive(word)
    assert not list(tmp_path.glob(".r.h5*"))
