"""Protocol 2: every request carries a sequence number that its answer echoes, loads echo the
time they answer for, ``progress`` messages restart the wait, the peer may state its largest
step, and ``bye`` is checked. Peers: the reference C peer, and an independent peer in awk
written from the protocol document alone (tests/peers/analytic_peer.awk), both against the
in-process analytic backend; broken variants of the awk peer (answers twice, answers for the
wrong time, no bye) fail the run with their reason. A protocol-1 peer still couples."""

from __future__ import annotations

import math
import shutil
import sys
import textwrap
from pathlib import Path

import pytest

from orchestrator.app.runner import run_case
from orchestrator.io.backend_specs import ALLOW_PEER_COMMANDS

from .test_external_backend import c_peer, case, max_difference, with_backend  # noqa: F401

AWK_PEER = Path(__file__).parent / "peers" / "analytic_peer.awk"
K, C, N_DEG = (3.0, 2.0), (0.05, 0.02), (20.0, 30.0)
ANALYTIC = {"kind": "analytic", "stiffness": K, "damping": C, "neutral_deg": N_DEG}


@pytest.fixture(autouse=True)
def peer_commands_allowed(monkeypatch):
    monkeypatch.setenv(ALLOW_PEER_COMMANDS, "1")


def awk_peer(**options) -> tuple[str, ...]:
    awk = shutil.which("awk")
    if awk is None:
        pytest.skip("awk not installed")
    law = dict(zip(("k1", "k2", "c1", "c2", "n1", "n2"),
                   (*K, *C, *(math.radians(x) for x in N_DEG))))
    args = [a for k, v in {**law, **options}.items() for a in ("-v", f"{k}={v!r}")]
    return (awk, *_line_by_line(awk), *args, "-f", str(AWK_PEER))


def _line_by_line(awk: str) -> tuple[str, ...]:
    """mawk reads a pipe in blocks unless told to read line by line; gawk always does."""
    import subprocess

    version = subprocess.run([awk, "-W", "version"], capture_output=True, text=True)
    return ("-W", "interactive") if "mawk" in version.stdout + version.stderr else ()


def external(case, command, **changes):  # noqa: F811
    return run_case(with_backend(case, {"kind": "external", "command": command,
                                        "timeout": 10.0}, **changes))


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_the_awk_peer_couples_like_the_analytic_backend(case, scheme):  # noqa: F811
    ref = run_case(with_backend(case, ANALYTIC, **{"coupling.scheme": scheme}))
    ext = external(case, awk_peer(progress=2), **{"coupling.scheme": scheme})
    assert ref.outcome == ext.outcome == "deployed"
    assert max_difference(ref, ext) <= 1e-12


def test_the_c_peer_speaks_protocol_2(case, c_peer):  # noqa: F811
    from orchestrator.cosim.external import ExternalBackend
    from orchestrator.io.build import setup_of

    args = [repr(v) for v in (*K, *C, *(math.radians(x) for x in N_DEG))]
    setup = setup_of(with_backend(case, {"kind": "external", "command": (str(c_peer), *args)}))
    backend = setup.backend
    assert isinstance(backend, ExternalBackend)
    from orchestrator.cosim.loop import run

    r = run(setup.integrator(), backend, setup.time, setup.coupling)
    assert r.outcome == "deployed" and backend.protocol == 2


@pytest.mark.parametrize("options, reason", [
    # both copies in one read, or the copy read as the next answer: either way it is caught
    ({"twice": 1}, ("the peer sent more than one answer to 'advance'",
                    "carries seq 3: a duplicate, stale or out-of-order answer")),
    ({"skew": 0.002}, "the peer's loads are for t=0.002 s, the request was for t=0.0 s"),
    ({"nobye": 1}, "failed to finalize: at finalize: the peer answered 'finalize' with 'ok' "
                   "(expected 'bye')"),
    ({"max_dt": 0.001}, "the coupling step 0.002 s is longer than the peer's largest step, "
                        "max_dt = 0.001 s"),
    ({"dupkey": 1}, "the answer to 'advance' gives the key 'moment' twice"),
    ({"badprogress": 1}, "the peer's progress message carries seq 2 while request #3 "
                         "('advance') is open"),
    ({"helloseq": 99}, "the peer's answer to 'hello' #1 carries seq 99"),
    ({"flood": 1}, "no answer to 'advance' within answer_timeout = 2 s (progress messages "
                   "only)"),
])
@pytest.mark.slow
def test_a_broken_peer_fails_the_run_with_its_reason(case, options, reason):  # noqa: F811
    r = run_case(with_backend(case, {"kind": "external", "command": awk_peer(**options),
                                     "timeout": 10.0, "answer_timeout": 2.0},
                              **{"time.t_end": 0.1}))
    reasons = reason if isinstance(reason, tuple) else (reason,)
    assert r.outcome.failed and any(x in r.outcome.reason for x in reasons), r.outcome
    assert "\n" not in r.outcome


def test_a_duplicate_answer_that_arrives_late_is_caught_by_its_seq(case, tmp_path):  # noqa: F811
    """A peer that answers the second advance twice, the copy after a pause (so it arrives
    alone): what foldwing reads as the answer to the next request is the stale copy."""
    peer = tmp_path / "late.py"
    peer.write_text(textwrap.dedent('''
        import json, sys, time
        n = 0
        for line in sys.stdin:
            m = json.loads(line)
            r = {"type": {"hello": "hello", "initialize": "ready", "advance": "loads",
                          "finalize": "bye"}.get(m["type"], "ok"), "seq": m["seq"]}
            if m["type"] == "hello":
                r["protocol"] = 2
            if m["type"] == "advance":
                r.update(t=m["t"], moment=[0.0, 0.0])
            print(json.dumps(r), flush=True)
            if m["type"] == "advance" and n == 1:
                time.sleep(0.2)
                print(json.dumps(r), flush=True)
                time.sleep(0.3)   # the copy arrives alone, before the next answer
            n += m["type"] == "advance"
    '''))
    r = external(case, (sys.executable, str(peer)), **{"time.t_end": 0.1})
    assert r.outcome.failed
    assert "the peer's answer to 'advance' #5 carries seq 4: a duplicate, stale or " \
           "out-of-order answer" in r.outcome.reason, r.outcome


def test_a_protocol_1_peer_still_couples(case, tmp_path):  # noqa: F811
    """A peer that answers hello with protocol 1 and never sends seq or t."""
    peer = tmp_path / "v1.py"
    peer.write_text(textwrap.dedent('''
        import json, sys
        for line in sys.stdin:
            m = json.loads(line)
            t = m["type"]
            r = {"type": {"hello": "hello", "initialize": "ready", "advance": "loads",
                          "finalize": "bye"}.get(t, "ok")}
            if t == "hello":
                r["protocol"] = 1
            if t == "advance":
                r["moment"] = [0.0, 0.0]
            print(json.dumps(r), flush=True)
            if t == "finalize":
                break
    '''))
    r = external(case, (sys.executable, str(peer)), **{"time.t_end": 0.1})
    assert not r.outcome.failed, r.outcome


def test_a_nan_literal_is_named_as_such():
    from orchestrator.cosim.protocol import PeerError, decode

    with pytest.raises(PeerError, match=r"the answer to 'advance' holds the non-finite number "
                                        r"NaN \(JSON has no NaN or Infinity"):
        decode(b'{"type":"loads","seq":3,"t":0.0,"moment":[NaN,0]}', "advance")
    with pytest.raises(PeerError, match="is not a protocol message"):
        decode(b'{"type":"loads",', "advance")
