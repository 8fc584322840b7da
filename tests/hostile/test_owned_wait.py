"""Waiting for an owned program survives an interrupt at any point: CPython's ``Popen.poll``
and timed ``Popen.wait`` take the process's wait lock before the ``try`` that releases it,
so a Ctrl-C landing right after that acquire leaves it held for ever (``poll`` then reports
the program running and ``wait`` blocks without limit). ``children.wait_owned`` and ``stop``
never take that lock."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from orchestrator.children import start_owned, stop, wait_owned

from .test_process_ownership import alive, gone_within


def _exit_codes(program: list[str]) -> tuple[int, int | None]:
    """The code Popen reports for ``program`` and the one wait_owned reports for it owned."""
    plain = subprocess.run(program).returncode
    owned = start_owned(program)
    return plain, wait_owned(owned, 30)


@pytest.mark.parametrize("program", [
    [sys.executable, "-c", "pass"],
    [sys.executable, "-c", "import sys; sys.exit(3)"],
    [sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"],
])
def test_wait_owned_reports_the_code_popen_reports(program):
    plain, owned = _exit_codes(program)
    assert owned == plain


def test_wait_owned_returns_none_while_the_program_runs_and_honours_its_timeout():
    p = start_owned(["sleep", "30"])
    try:
        began = time.monotonic()
        assert wait_owned(p, 0.3) is None
        assert 0.3 <= time.monotonic() - began < 2.0
        assert wait_owned(p, 0) is None and p.returncode is None
    finally:
        stop(p)
    assert p.returncode is not None


@pytest.mark.slow
def test_stop_ends_the_tree_although_an_interrupt_left_popens_wait_lock_held(tmp_path):
    word = f"lock-{tmp_path.name}-{time.monotonic_ns()}"
    p = start_owned(["bash", "-c", f"exec -a {word} sleep 60"])
    deadline = time.monotonic() + 10
    while not alive(word):
        assert time.monotonic() < deadline, "the program did not start"
        time.sleep(0.02)
    p._waitpid_lock.acquire()   # what the interrupt leaves behind (the lock is never released)
    assert p.poll() is None     # Popen itself can no longer tell
    t = threading.Thread(target=stop, args=(p,), daemon=True)
    t.start()
    t.join(20)
    assert not t.is_alive(), "stop blocked on the leaked lock"
    assert p.returncode is not None
    assert gone_within(word), alive(word)
