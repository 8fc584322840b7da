"""The peer's side of the protocol, for any solver with the backend lifecycle.

:func:`serve` answers one dynamics side (foldwing) until ``finalize`` or the end of the
connection: ``hello`` -> ``hello``, ``initialize`` -> ``ready`` (the solver is built from the
case then and initialized), ``advance`` -> ``loads``, ``checkpoint`` / ``restore`` -> ``ok``
(the solver's ``write_checkpoint`` / ``read_checkpoint``), ``finalize`` -> ``bye``; a request
it cannot answer -> ``error`` with the reason (and the loop goes on). Every reply echoes the
request's ``seq`` (protocol 2), and ``loads`` the time it answers for; the peer speaks the
version foldwing asks for (1 or 2). The solver is what ``build(case)`` returns: a lifecycle
backend (:mod:`orchestrator.cosim.lifecycle`; a time-stepping solver marches its flow from
t - dt to t in ``advance``) or a pure function backend (``hinge_moments``), whose checkpoints
are no-ops.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from collections.abc import Callable

from .. import __version__
from ..cosim.lifecycle import BackendSetup, LoadState, coupled
from ..cosim.protocol import PROTOCOL_VERSION, PROTOCOLS, Channel, PeerError
from ..errors import one_line

SolverFactory = Callable[[dict], object]    # case (spec data) -> a backend
CONNECT_WAIT = 60.0                         # [s] for foldwing to listen


def _echo(request: dict, reply: dict) -> dict:
    """``reply`` with the request's ``seq`` after its type (protocol 2; none in protocol 1)."""
    if "seq" not in request:
        return reply
    return {"type": reply["type"], "seq": request["seq"],
            **{k: v for k, v in reply.items() if k != "type"}}


def serve(channel: Channel, build: SolverFactory, name: str) -> None:
    """Answer requests on ``channel`` until ``finalize`` (or the other side goes away)."""
    solver = None
    try:
        while True:
            try:
                msg = channel.receive(None, "the next request")
            except PeerError:
                return                               # the dynamics side is gone: nothing to do
            kind = msg["type"]
            try:
                if kind == "finalize":
                    channel.send(_echo(msg, {"type": "bye"}), 10.0)
                    return
                if kind != "hello" and kind != "initialize" and solver is None:
                    raise ValueError(f"{kind} before initialize")
                reply = {"type": "ok"}
                if kind == "hello":   # the newest version both sides speak
                    asked = msg.get("protocol")
                    version = asked if asked in PROTOCOLS else PROTOCOL_VERSION
                    reply = {"type": "hello", "protocol": version, "peer": name,
                             "software": f"foldwing-cosim {__version__}"}
                elif kind == "initialize":
                    solver = coupled(build(msg["case"]))
                    solver.initialize(BackendSetup(dt=msg["dt"], t_end=msg["t_end"],
                                                   scheme=msg["scheme"], q0=tuple(msg["q0"])))
                    reply = {"type": "ready"}
                elif kind == "advance":
                    loads = solver.advance(msg["t"], msg["dt"], LoadState(
                        tuple(msg["q"]), tuple(msg["qd"]), tuple(msg["qdd"])))
                    reply = {"type": "loads", "t": msg["t"],
                             "moment": [float(loads[0]), float(loads[1])]}
                elif kind == "checkpoint":
                    solver.write_checkpoint()
                elif kind == "restore":
                    solver.read_checkpoint()
                else:
                    raise ValueError(f"unknown request type {kind!r}")
            except Exception as exc:  # the reason goes back to the dynamics side
                reply = {"type": "error", "message": one_line(f"{type(exc).__name__}: {exc}")}
            try:
                channel.send(_echo(msg, reply), None)
            except PeerError:
                return                               # the dynamics side is gone
    finally:
        if solver is not None:
            solver.finalize()


def channel_from_args(connect: str | None) -> tuple[Channel, object]:
    """The channel of a peer process: stdin/stdout (``connect`` None) or a TCP connection to
    the loopback ``host:port`` foldwing listens on (retried for :data:`CONNECT_WAIT` s while
    nobody listens yet). Returns (channel, what to keep open)."""
    if connect is None:
        # protocol on the real stdout; anything the solver prints goes to stderr
        out = os.dup(1)
        os.dup2(2, 1)
        sys.stdout = sys.stderr
        return Channel(0, out), None
    from ..cosim.protocol import auth_message, read_token, split_address

    host, port = split_address(connect)
    deadline = time.monotonic() + CONNECT_WAIT
    while True:                      # the peer may be started before foldwing listens
        try:
            sock = socket.create_connection((host, port), timeout=CONNECT_WAIT)
            break
        except ConnectionRefusedError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
    sock.settimeout(None)
    channel = Channel(sock.fileno(), sock.fileno())
    channel.send(auth_message(read_token(port)), CONNECT_WAIT)   # first, before any hello
    return channel, sock
