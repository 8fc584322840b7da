"""The compiled-kernel cache follows the sources of the functions compiled into a kernel."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest

KERNEL = '''
from orchestrator.compiled import jit, refresh_cache
from . import law

_law = jit(law.drive)


@jit
def kernel(x):
    return _law(x) + 1.0
''' + "\n\nrefresh_cache(__name__, (law,){flush})\n"


def _package(tmp_path, flush: bool, factor: float):
    pkg = tmp_path / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "law.py").write_text(f"def drive(x):\n    return {factor!r} * x\n")
    (pkg / "kernels.py").write_text(KERNEL.replace("{flush}", "" if flush else "[:0]"))


def _value(tmp_path) -> float:
    code = "from pkg.kernels import kernel; print(kernel(2.0))"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True)
    return float(out.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("flush", [True, False])
def test_a_changed_dependency_recompiles_the_kernel(tmp_path, flush):
    """numba alone keeps the cached kernel of an unchanged kernel file although a function
    compiled into it changed (the case ``flush=False``: refresh_cache given no sources shows the
    stale value); with the dependency fingerprinted the kernel is recompiled."""
    _package(tmp_path, flush, 3.0)
    assert _value(tmp_path) == 7.0
    assert list((tmp_path / "pkg" / "__pycache__").glob("kernels.kernel-*.nbi"))
    (tmp_path / "pkg" / "law.py").write_text("def drive(x):\n    return 5.0 * x\n")
    assert _value(tmp_path) == (11.0 if flush else 7.0)
    assert _value(tmp_path) == (11.0 if flush else 7.0)   # and cached again


@pytest.mark.slow
def test_kernels_compile_without_a_cache_where_numba_has_no_place_for_one(tmp_path):
    """A read-only install without a writable user cache directory: numba finds no cache
    locator and raises at decoration time for ``cache=True``; the kernels are compiled uncached
    instead, give the same value, and refresh_cache has nothing to flush."""
    _package(tmp_path, True, 3.0)
    code = ("import numba.core.caching as c; c.CacheImpl._locator_classes = []\n"
            "from orchestrator.compiled import refresh_cache\n"
            "from pkg import kernels, law\n"
            "print(kernels.kernel(2.0), refresh_cache('pkg.kernels', (law,)))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["7.0", "False"]
    assert not (tmp_path / "pkg" / "__pycache__").exists() or not list(
        (tmp_path / "pkg" / "__pycache__").glob("*.nbi"))


def _run_logged(tmp_path):
    code = ("from orchestrator.logs import configure; configure(20)\n"
            "from pkg.kernels import kernel; print(kernel(2.0))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True)
    return out.stdout, out.stderr


@pytest.mark.slow
def test_a_real_compilation_is_announced_with_its_duration_and_a_cache_load_is_silent(tmp_path):
    """The first compilation says so on stderr, then how long it took (one line each); the
    next process loads the kernel from the cache and says nothing; a changed source compiles
    (and is announced) again."""
    _package(tmp_path, True, 3.0)
    stdout, stderr = _run_logged(tmp_path)
    lines = stderr.splitlines()
    assert stdout.strip() == "7.0" and len(lines) == 2, stderr
    assert lines[0].startswith("compiling the batch kernels with numba"), lines
    assert re.fullmatch(r"compiled the batch kernels in \d+\.\d s", lines[1]), lines
    assert _run_logged(tmp_path) == ("7.0\n", "")
    (tmp_path / "pkg" / "law.py").write_text("def drive(x):\n    return 5.0 * x\n")
    stdout, stderr = _run_logged(tmp_path)
    assert stdout == "11.0\n" and stderr.startswith("compiling the batch kernels"), stderr


def test_a_command_reports_only_the_compilation_it_started(caplog):
    """One process, an API call that compiled first, then a CLI command: the command's
    summary does not claim the earlier compilation (it is said at exit); a compilation the
    command started is reported when it ends."""
    import logging
    import time
    from types import SimpleNamespace

    from orchestrator import compiled

    def kernel():
        pass

    compiled._KERNELS.add(kernel)
    ev = SimpleNamespace(data={"dispatcher": SimpleNamespace(py_func=kernel)})
    try:
        notice = compiled._CompileNotice()
        caplog.set_level(logging.INFO, logger=compiled.log.name)
        notice.on_start(ev)
        notice.on_end(ev)                       # an API call compiled
        command_began = time.perf_counter()
        caplog.clear()
        notice.report(since=command_began)      # the command ends: not its compilation
        assert "compiled the batch kernels" not in caplog.text
        notice.report()                         # at exit: said once
        assert caplog.text.count("compiled the batch kernels in") == 1
        later = compiled._CompileNotice()
        command_began = time.perf_counter()
        later.on_start(ev)
        later.on_end(ev)                        # the command compiled
        caplog.clear()
        later.report(since=command_began)
        assert caplog.text.count("compiled the batch kernels in") == 1
    finally:
        compiled._KERNELS.discard(kernel)


_RUNS = """
import json, sys
import orchestrator as fw
from pathlib import Path
base = fw.load_case(Path({case!r})).replace(**{{"time.t_end": 0.5}}).with_backend("vacuum")
specs = [base, base.replace(mode="staggered", stagger_fraction=0.5),
         base.replace(**{{"coupling.scheme": "implicit"}})]
runs = [fw.run_case(specs[0]), fw.run_case(specs[2]), *fw.run_batch(specs[:2])]
print(json.dumps([[r.arrays["theta"].tolist(), r.arrays["omega"].tolist(),
                   [(e.time, e.kind, e.energy) for e in r.events], str(r.outcome)]
                  for r in runs]))
"""


def test_the_compiled_chain_step_is_its_python_source_bit_for_bit():
    """The chain step run by CPython from its source (numba's NUMBA_DISABLE_JIT=1: the
    pure-Python path, for debugging) and compiled give the same numbers to the last bit:
    scalar (explicit and implicit) and batched runs, a staggered lane among them."""
    from .conftest import REPO

    code = _RUNS.format(case=str(REPO / "cases" / "paper" / "nonfixed_first_40.yaml"))
    out = {}
    for jit_off in ("0", "1"):
        env = {**os.environ, "NUMBA_DISABLE_JIT": jit_off}
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              env=env, check=True, timeout=300)
        out[jit_off] = json.loads(done.stdout)
    assert out["0"] == out["1"]   # floats through JSON: repr, the shortest round trip
    assert len(out["0"]) == 4 and all(any(e[1] == "latch" for e in run[2]) for run in out["0"])
