"""The external-solver backend: a peer process over the JSON-lines coupling protocol.

References: the in-process panel backend (the Python peer serves the same solver, so the runs
must agree to round-off) and the in-process analytic backend (the C peer serves its law).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest
import yaml

from orchestrator.app.runner import run_case
from orchestrator.children import program_pid
from orchestrator.cosim.batch import MIN_LANES, Lane, run_lanes
from orchestrator.cosim.external import ExternalBackend
from orchestrator.cosim.loop import CouplingSettings, TimeSettings, run
from orchestrator.errors import SpecError
from orchestrator.io.backend_specs import ALLOW_PEER_COMMANDS
from orchestrator.io.build import setup_of
from orchestrator.io.spec import CaseSpec, load_case, validate_case

from .conftest import REPO
from .test_backend_contract import CountingBackend

PANEL_PEER = (sys.executable, "-m", "orchestrator.peers.panel")
C_PEER = REPO / "orchestrator" / "peers" / "analytic_peer.c"


@pytest.fixture(autouse=True)
def peer_commands_allowed(monkeypatch):
    """These tests start their peers: the opt-in that ``--allow-peer-command`` gives."""
    monkeypatch.setenv(ALLOW_PEER_COMMANDS, "1")


@pytest.fixture(scope="module")
def case() -> CaseSpec:
    return load_case(REPO / "cases" / "paper" / "synchronous_40.yaml")


def with_backend(case: CaseSpec, backend: dict, **changes) -> CaseSpec:
    data = case.data()
    data["backend"] = backend
    return CaseSpec.model_validate(data).replace(**changes)


def max_difference(a, b) -> float:
    assert a.arrays.keys() == b.arrays.keys()
    assert all(a.arrays[k].shape == b.arrays[k].shape for k in a.arrays)
    return max(float(np.max(np.abs(a.arrays[k] - b.arrays[k]), initial=0.0)) for k in a.arrays)


@pytest.mark.slow
@pytest.mark.parametrize("scheme, transport", [("explicit", "pipe"), ("implicit", "socket")])
def test_python_peer_equals_the_in_process_panel_run(case, scheme, transport):
    ref = run_case(with_backend(case, {"kind": "panel", "added_mass": False},
                                **{"coupling.scheme": scheme}))
    command = PANEL_PEER + (("--connect", "{address}") if transport == "socket" else ())
    ext = run_case(with_backend(case, {"kind": "external", "command": command,
                                       "transport": transport},
                                **{"coupling.scheme": scheme}))
    assert ref.outcome == ext.outcome == "deployed"
    assert len(ext.arrays["t"]) > 150   # a whole deployment: 0.35 s (~175 steps) at 18 / 2 N*m
    assert max_difference(ref, ext) <= 1e-12
    assert [(e.time, e.axis, e.kind) for e in ref.events] == \
        [(e.time, e.axis, e.kind) for e in ext.events]
    if scheme == "implicit":
        assert ext.arrays["coupling_iterations"][1:].min() >= 2   # restores were exercised


def _running(pid: int) -> bool:
    """The process exists and is not a zombie (Linux /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
def test_killed_peer_fails_the_run_cleanly_with_the_history_kept(case):
    ref_spec = with_backend(case, {"kind": "panel", "added_mass": False})
    ref = run_case(ref_spec)
    setup = setup_of(with_backend(case, {"kind": "external", "command": PANEL_PEER}))
    backend = setup.backend
    assert isinstance(backend, ExternalBackend)

    def kill_at_0_1_s(t):   # the peer program itself (not its keeper) dies by SIGKILL
        if t >= 0.1 and backend.process.poll() is None:
            pid = program_pid(backend.process)
            os.kill(pid, signal.SIGKILL)
            while _running(pid):
                time.sleep(0.001)

    r = run(setup.integrator(), backend, setup.time, setup.coupling, progress=kill_at_0_1_s)
    assert r.outcome.startswith("failed: backend 'external' raised at step 51")
    assert "closed the connection" in r.outcome and "SIGKILL" in r.outcome
    assert "\n" not in r.outcome
    rows = len(r.arrays["t"])
    assert rows == 51                            # t = 0 .. 0.1 s recorded, nothing after
    for k in r.arrays:
        np.testing.assert_array_equal(r.arrays[k], ref.arrays[k][:rows])
    assert backend.process.returncode is not None     # reaped, nothing left running
    again = run(setup.integrator(), backend, setup.time, setup.coupling)   # a new peer
    assert again.outcome == "deployed" and max_difference(again, ref) <= 1e-12
    assert backend.process.returncode == 0


BAD_PEER = textwrap.dedent('''
    import sys, time
    mode, n = sys.argv[1], 0
    for line in sys.stdin:
        if '"type":"hello"' in line:
            out = '{"type":"hello","protocol":1}'
        elif '"type":"initialize"' in line:
            out = '{"type":"ready"}'
        elif '"type":"advance"' in line:
            n += 1
            out = '{"type":"loads","moment":[0.0,0.0]}'
            if n == 3 and mode == "garbage":
                out = 'Floating point exception at cell 1234'
            if n == 3 and mode == "late":
                time.sleep(3)
            if n == 3 and mode == "error":
                out = '{"type":"error","message":"mesh quality too low"}'
            if n == 3 and mode == "ansi":   # terminal escapes in the message
                out = '{"type":"error","message":"\\\\u001b[31mmesh\\\\u001b[0m bad"}'
            if n == 3 and mode == "nomoment":
                out = '{"type":"loads","moment":"big"}'
            if n == 3 and mode == "hang":   # computing for ever: tell the test who we are
                open(sys.argv[2], "w").write(str(__import__("os").getpid()))
                time.sleep(120)
        elif '"type":"finalize"' in line:
            out = '{"type":"bye"}'
        else:
            out = '{"type":"ok"}'
        sys.stdout.write(out + "\\n")
        sys.stdout.flush()
''')


@pytest.mark.parametrize("mode, reason", [
    ("garbage", "the answer to 'advance' is not a protocol message (a JSON object with a type): "
                "'Floating point exception at cell 1234'"),
    ("late", "no answer from the peer to 'advance' within 0.5 s"),
    ("error", "the peer reported an error on 'advance': mesh quality too low"),
    ("nomoment", "the peer's loads have no moment [Q1, Q2] of two numbers: 'big'"),
    ("ansi", "the peer reported an error on 'advance': \\x1b[31mmesh\\x1b[0m bad"),
])
@pytest.mark.slow
def test_a_bad_answer_gives_a_one_line_reason(case, tmp_path, mode, reason):
    peer = tmp_path / "peer.py"
    peer.write_text(BAD_PEER)
    spec = with_backend(case, {"kind": "external", "command": (sys.executable, str(peer), mode),
                               "timeout": 0.5})
    r = run_case(spec)
    assert r.outcome.startswith("failed: backend 'external' raised at step 2 (t=0.004 s")
    assert r.outcome.endswith(": " + reason)
    assert "\n" not in r.outcome
    assert len(r.arrays["t"]) == 2                        # t = 0 and 0.002 s kept


def test_a_peer_that_cannot_start_or_speaks_another_protocol(case, tmp_path):
    r = run_case(with_backend(case, {"kind": "external",
                                     "command": (str(tmp_path / "no-such-solver"),)}))
    assert r.outcome == ("failed: backend 'external' failed to initialize: cannot start the "
                         f"peer '{tmp_path / 'no-such-solver'}': No such file or directory")
    assert len(r.arrays["t"]) == 0
    peer = tmp_path / "v3.py"
    peer.write_text("import sys\nsys.stdin.readline()\n"
                    "print('{\"type\":\"hello\",\"protocol\":3}', flush=True)\n")
    r = run_case(with_backend(case, {"kind": "external", "command": (sys.executable, str(peer))}))
    assert r.outcome == ("failed: backend 'external' failed to initialize: the peer speaks "
                         "protocol 3, this side 1 or 2")


@pytest.mark.slow
def test_the_run_command_reports_a_bad_peer_and_keeps_the_history(case, tmp_path):
    """foldwing run: exit code 1, the reason on one line, the partial history in the file (and
    an empty one when the peer never started)."""
    peer = tmp_path / "peer.py"
    peer.write_text(BAD_PEER)
    for command, rows, reason in [((sys.executable, str(peer), "garbage"), 2,
                                   "not a protocol message"),
                                  ((str(tmp_path / "missing"),), 0, "cannot start the peer")]:
        spec = with_backend(case, {"kind": "external", "timeout": 5.0, "command": command})
        spec_file = tmp_path / "case.yaml"
        spec_file.write_text(spec.to_yaml())
        out = tmp_path / f"out{rows}.h5"
        p = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(spec_file),
                            "--out", str(out)], capture_output=True, text=True, timeout=120)
        assert p.returncode == 1, p.stderr
        assert "Traceback" not in p.stderr + p.stdout
        assert reason in p.stdout and len(p.stdout.strip().splitlines()) == 1
        with h5py.File(out, "r") as f:
            assert f["cases"][spec.case_id]["t"].shape == (rows,)


@pytest.mark.parametrize("address, message", [
    ("10.0.0.1:5000", "backend.address: host must be a loopback address"),
    ("example.org:5000", "backend.address: host must be a loopback address"),
    ("127.0.0.1:99999", "port in [0, 65535]"),
    ("127.0.0.1:0", "port 0 (any free port) needs a command"),
])
def test_only_loopback_addresses(case, address, message):
    data = case.data()
    data["backend"] = {"kind": "external", "transport": "socket", "address": address}
    with pytest.raises(SpecError) as err:
        validate_case(data)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.fixture(scope="module")
def c_peer(tmp_path_factory):
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not installed")
    exe = tmp_path_factory.mktemp("cpeer") / "analytic_peer"
    p = subprocess.run([gcc, "-std=c11", "-Wall", "-Werror", "-O2", "-ffp-contract=off",
                        "-o", str(exe), str(C_PEER)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return exe


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_c_peer_completes_a_coupled_run_like_the_analytic_backend(case, c_peer, scheme):
    k, c, n_deg = (3.0, 2.0), (0.05, 0.02), (20.0, 30.0)
    analytic = {"kind": "analytic", "stiffness": k, "damping": c, "neutral_deg": n_deg}
    ref = run_case(with_backend(case, analytic, **{"coupling.scheme": scheme}))
    args = [repr(v) for v in (*k, *c, *(math.radians(x) for x in n_deg))]
    ext = run_case(with_backend(case, {"kind": "external", "command": (str(c_peer), *args)},
                                **{"coupling.scheme": scheme}))
    assert ref.outcome == ext.outcome == "deployed"
    assert max_difference(ref, ext) <= 1e-12
    # a template stays small (protocol 2: the seq and time echo took it from 70 to 86 lines)
    assert os.path.getsize(C_PEER) < 4000 and len(C_PEER.read_text().splitlines()) <= 90


STATEFUL_PEER = textwrap.dedent('''
    import json, sys
    sys.path.insert(0, sys.argv[2])
    from orchestrator.peers.serve import channel_from_args, serve
    from tests.test_backend_contract import CountingBackend

    class Solver(CountingBackend):
        def finalize(self):
            super().finalize()
            with open(sys.argv[1], "w") as f:
                json.dump({**self.counts, "time_errors": self.time_errors}, f)

    channel, _ = channel_from_args(None)
    serve(channel, lambda case: Solver(), "stateful")
''')


@pytest.mark.slow
def test_a_stateful_peer_sees_the_same_lifecycle_as_an_in_process_backend(case, tmp_path):
    """Implicit coupling through the protocol: the peer's checkpoint, restore and advance
    counts equal those of the same solver (a flow time that advance moves and restore puts
    back) in process, its flow time matches every request's (t, dt), and the runs are equal."""
    peer, counts = tmp_path / "peer.py", tmp_path / "counts.json"
    peer.write_text(STATEFUL_PEER)
    setup = setup_of(with_backend(case, {"kind": "external", "timeout": 10.0,
                                         "command": (sys.executable, str(peer), str(counts),
                                                     str(REPO))}))
    time = TimeSettings(dt=0.002, t_max=0.05, t_end=0.05)
    coupling = CouplingSettings(scheme="implicit", rtol=1e-12, atol=1e-12)
    r = run(setup.integrator(), setup.backend, time, coupling)
    local = CountingBackend()
    ref = run(setup.integrator(), local, time, coupling)
    assert json.loads(counts.read_text()) == {**local.counts, "time_errors": []}
    assert local.counts["read"] > 0
    assert max_difference(r, ref) == 0.0


@pytest.mark.slow
def test_a_peer_started_by_hand_connects_to_a_fixed_loopback_port(case):
    """transport: socket without a command: foldwing listens on the given port and the peer,
    started first, connects once it does; the run equals the in-process one."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    peer = subprocess.Popen([*PANEL_PEER, "--connect", f"127.0.0.1:{port}"])
    try:
        ext = run_case(with_backend(case, {"kind": "external", "transport": "socket",
                                           "address": f"127.0.0.1:{port}"},
                                    **{"time.t_end": 0.1}))
        assert peer.wait(30) == 0
    finally:
        if peer.poll() is None:
            peer.kill()
    ref = run_case(with_backend(case, {"kind": "panel", "added_mass": False},
                                **{"time.t_end": 0.1}))
    assert ext.outcome == ref.outcome and len(ext.arrays["t"]) == 51
    assert max_difference(ref, ext) <= 1e-12


@pytest.mark.slow
def test_external_lanes_of_a_batch_run_one_by_one(case, c_peer):
    """A batch of explicit lanes whose backend has a flow state of its own goes through the
    scalar loop, lane by lane (each lane its own peer): every lane equals its analytic run."""
    lanes, refs = [], []
    n = max(MIN_LANES, 4)
    for i in range(n):
        k = (1.0 + i, 2.0)
        spec = with_backend(case, {"kind": "external", "command": (
            str(c_peer), repr(k[0]), repr(k[1]), "0.01", "0.01", "0.0", "0.0")},
            **{"time.t_end": 0.04})
        s = setup_of(spec)
        lanes.append(Lane(s.integrator(), s.backend, s.time, s.coupling))
        refs.append(run_case(with_backend(case, {"kind": "analytic", "stiffness": k,
                                                 "damping": (0.01, 0.01)},
                                          **{"time.t_end": 0.04})))
    results = list(run_lanes(lanes))
    assert len(results) == n
    for r, ref in zip(results, refs):
        assert r.outcome == ref.outcome and len(r.arrays["t"]) == 21
        assert max_difference(r, ref) <= 1e-12


@pytest.mark.slow
def test_a_bad_external_spec_is_one_line_and_exit_code_2(case, tmp_path):
    spec = case.data()
    spec["backend"] = {"kind": "external", "transport": "socket", "address": "192.168.1.7:4000",
                       "command": ["peer"]}
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(spec))
    p = subprocess.run([sys.executable, "-m", "orchestrator", "validate", str(f)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        f"error: {f}: backend.address: host must be a loopback address (127.0.0.0/8, ::1 or "
        "localhost), got '192.168.1.7'"]


@pytest.mark.slow
def test_a_spec_starts_a_peer_program_only_when_allowed(case, tmp_path, monkeypatch):
    """Reading or validating a spec never starts a program: without ``--allow-peer-command``
    (or its environment switch) the spec validates, but building its backend is a one-line
    spec error, and ``foldwing run`` exits 2 with nothing written; with it, given before or
    after the command name, the run goes ahead."""
    spec = with_backend(case, {"kind": "external", "command": PANEL_PEER})
    spec_file = tmp_path / "case.yaml"
    spec_file.write_text(spec.to_yaml())
    monkeypatch.delenv(ALLOW_PEER_COMMANDS)
    validate_case(spec.data())
    with pytest.raises(SpecError, match=r"backend\.command: this spec starts a program"):
        setup_of(spec)
    base = [sys.executable, "-m", "orchestrator"]
    out = tmp_path / "out.h5"
    p = subprocess.run(base + ["run", str(spec_file), "--out", str(out)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and not out.exists() and not list(tmp_path.glob("*.tmp*"))
    assert "--allow-peer-command" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "Traceback" not in p.stderr
    for flags in (["--allow-peer-command", "run"], ["run", "--allow-peer-command"]):
        out.unlink(missing_ok=True)
        p = subprocess.run(base + flags + [str(spec_file), "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        with h5py.File(out, "r") as f:
            assert f["cases"][spec.case_id].attrs["outcome"] == "deployed"


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupted_run_reaps_its_peer_at_once(case, tmp_path, sig, code):
    """SIGTERM (kill, scancel) or Ctrl-C sent to foldwing alone while the peer computes: exit
    143 / 130 within a few seconds (no waiting for a bye that cannot come), the peer killed, no
    lock file left behind, no results file half-written."""
    peer, pid_file = tmp_path / "peer.py", tmp_path / "peer.pid"
    peer.write_text(BAD_PEER)
    spec = with_backend(case, {"kind": "external", "command": (
        sys.executable, str(peer), "hang", str(pid_file))})
    spec_file, out = tmp_path / "case.yaml", tmp_path / "out.h5"
    spec_file.write_text(spec.to_yaml())
    p = subprocess.Popen([sys.executable, "-m", "orchestrator", "run", str(spec_file), "--out",
                          str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not pid_file.exists() or not pid_file.read_text():
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.05)
    peer_pid = int(pid_file.read_text())
    t0 = time.monotonic()
    p.send_signal(sig)
    _, err = p.communicate(timeout=30)
    assert p.returncode == code and time.monotonic() - t0 < 3.0, err
    assert "Traceback" not in err and "finished results are kept" in err
    with pytest.raises(ProcessLookupError):
        os.kill(peer_pid, 0)
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".out.h5")], \
        list(tmp_path.iterdir())


@pytest.mark.parametrize("args, text", [
    (["--connect", "10.0.0.1:5"], "--connect: loopback address: host must be a loopback"),
    (["--connect", "nonsense"], "--connect: loopback address: address must be host:port"),
    (["--n-chord", "-5"], "--n-chord: panels: must be in [0, 64], got -5"),
    (["--cd90", "nan"], "--cd90: C_D90: must be in (0, 3], got nan"),
])
@pytest.mark.slow
def test_the_reference_peer_refuses_bad_arguments_with_a_usage_line(args, text):
    p = subprocess.run([*PANEL_PEER, *args], capture_output=True, text=True, timeout=60,
                       stdin=subprocess.DEVNULL)
    assert p.returncode == 2 and text in p.stderr and "Traceback" not in p.stderr


@pytest.mark.slow
def test_a_resumed_sweep_retries_the_external_runs_that_failed(case, tmp_path):
    """A peer that fails its first start (a port taken, a licence, a crash) fails that case;
    rerunning the sweep computes it again instead of counting it as done."""
    peer = tmp_path / "peer.py"
    peer.write_text("import os, sys\nmarker = sys.argv[1]\nif not os.path.exists(marker):\n"
                    "    open(marker, 'w').close()\n    sys.exit(3)\n"
                    + BAD_PEER.replace("mode, n = sys.argv[1], 0", "mode, n = 'ok', 0"))
    spec = with_backend(case, {"kind": "external", "command": (
        sys.executable, str(peer), str(tmp_path / "started-once"))})
    data = spec.data()
    data["sweep"] = {"airspeed": [40.0]}
    spec_file, out = tmp_path / "sweep.yaml", tmp_path / "sweep.h5"
    spec_file.write_text(yaml.safe_dump(data))
    argv = [sys.executable, "-m", "orchestrator", "sweep", str(spec_file), "--out", str(out)]
    outcomes = []
    for _ in range(2):
        p = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        assert p.returncode in (0, 1), p.stderr
        with h5py.File(out, "r") as f:
            (g,) = f["cases"].values()
            outcomes.append(str(g.attrs["outcome"]))
    assert outcomes[0].startswith("failed:") and "exit" in outcomes[0], outcomes
    assert outcomes[1] == "deployed", outcomes


@pytest.mark.slow
def test_a_fixed_socket_port_is_refused_for_runs_in_parallel(case, tmp_path):
    """Two workers would both listen on one fixed port, and the second run would fail on a
    port in use: a sweep with --workers 2 is refused up front (one line, exit 2, nothing
    written); port 0 and --workers 1 are accepted."""
    from orchestrator.app.execution import executor

    fixed = with_backend(case, {"kind": "external", "transport": "socket",
                                "address": "127.0.0.1:47123",
                                "command": [*PANEL_PEER, "--connect", "{address}"]})
    data = fixed.data()
    data["sweep"] = {"airspeed": [30.0, 40.0]}
    spec_file, out = tmp_path / "sweep.yaml", tmp_path / "sweep.h5"
    spec_file.write_text(yaml.safe_dump(data))
    p = subprocess.run([sys.executable, "-m", "orchestrator", "sweep", str(spec_file), "--out",
                        str(out), "--workers", "2"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    (line,) = p.stderr.strip().splitlines()
    assert "backend.address: the fixed port of 127.0.0.1:47123 serves one run at a time" in line
    assert "--workers 2" in line and sorted(x.name for x in tmp_path.iterdir()) == ["sweep.yaml"]
    free = with_backend(case, {"kind": "external", "transport": "socket",
                               "command": [*PANEL_PEER, "--connect", "{address}"]})
    with executor(2, None, [free, free]):
        pass
    with executor(1, None, [fixed, fixed]):
        pass


def test_the_peers_stderr_is_logged_at_debug_level_when_it_is_finalized(case, tmp_path,
                                                                         caplog):
    """What a solver writes to its stderr (its log) is shown with ``foldwing -v``: the last
    lines, control characters escaped, once the peer is finalized, also after a good run."""
    import logging

    peer = tmp_path / "peer.py"
    peer.write_text("import sys\n"
                    "for k in range(30):\n"
                    "    print(f'solver log line {k}', file=sys.stderr)\n"
                    "print('\\x1b[31mred\\x1b[0m', file=sys.stderr, flush=True)\n"
                    + BAD_PEER.replace("mode, n = sys.argv[1], 0", "mode, n = 'ok', 0"))
    spec = with_backend(case, {"kind": "external", "command": (sys.executable, str(peer))})
    with caplog.at_level(logging.DEBUG, logger="orchestrator.cosim.external"):
        r = run_case(spec)
    assert r.outcome == "deployed"   # zero moments (vacuum), the paper's torques
    said = [rec.getMessage() for rec in caplog.records
            if rec.getMessage().startswith("external peer stderr: ")]
    assert said == [f"external peer stderr: solver log line {k}" for k in range(11, 30)] + [
        "external peer stderr: \\x1b[31mred\\x1b[0m"]


def test_reproduce_refuses_a_fixed_socket_port_with_its_two_workers(tmp_path):
    """``reproduce`` runs its searches on two workers by default: a study whose backend is an
    external solver on a fixed port is refused before anything is written."""
    from orchestrator.app.reproduce import reproduce

    cases = tmp_path / "cases"
    shutil.copytree(REPO / "cases" / "paper", cases)
    study = yaml.safe_load((cases / "study.yaml").read_text())
    study["backend"] = {"kind": "external", "transport": "socket", "address": "127.0.0.1:47124",
                        "command": [*PANEL_PEER, "--connect", "{address}"]}
    (cases / "study.yaml").write_text(yaml.safe_dump(study))
    with pytest.raises(SpecError, match="serves one run at a time, not runs in parallel "
                                        r"\(--workers 2\)"):
        reproduce(tmp_path / "out", workers=2, cases_dir=str(cases), progress=False)
    assert not (tmp_path / "out").exists()
