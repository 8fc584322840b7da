"""The peer's side of the protocol for a solver given as a pure function of the chain state.

:func:`serve` answers one dynamics side (foldwing) until ``finalize`` or the end of the
connection: ``hello`` -> ``hello``, ``initialize`` -> ``ready`` (the solver is built from the
case then), ``advance`` -> ``loads``, ``checkpoint`` / ``restore`` -> ``ok`` (a pure function
has no flow state to save), ``finalize`` -> ``bye``; a request it cannot answer -> ``error``
with the reason (and the loop goes on). A time-stepping solver would save and restore its
fields on ``checkpoint`` / ``restore`` and march its flow from t - dt to t on ``advance``.
"""

from __future__ import annotations

import os
import socket
import sys
from collections.abc import Callable

from .. import __version__
from .protocol import PROTOCOL_VERSION, Channel, PeerError, one_line

SolverFactory = Callable[[dict], Callable]   # case (spec data) -> hinge_moments(t, q, qd, qdd)


def serve(channel: Channel, build: SolverFactory, name: str) -> None:
    """Answer requests on ``channel`` until ``finalize`` (or the other side goes away)."""
    hinge_moments = None
    while True:
        try:
            msg = channel.receive(None, "the next request")
        except PeerError:
            return                                   # the dynamics side is gone: nothing to do
        kind = msg["type"]
        try:
            if kind == "hello":
                reply = {"type": "hello", "protocol": PROTOCOL_VERSION, "peer": name,
                         "software": f"foldwing-cosim {__version__}"}
            elif kind == "initialize":
                hinge_moments = build(msg["case"])
                reply = {"type": "ready"}
            elif kind == "advance":
                if hinge_moments is None:
                    raise ValueError("advance before initialize")
                loads = hinge_moments(msg["t"], tuple(msg["q"]), tuple(msg["qd"]),
                                      tuple(msg["qdd"]))
                reply = {"type": "loads", "t": msg["t"],
                         "moment": [float(loads[0]), float(loads[1])]}
            elif kind in ("checkpoint", "restore"):
                reply = {"type": "ok"}
            elif kind == "finalize":
                channel.send({"type": "bye"}, 10.0)
                return
            else:
                raise ValueError(f"unknown request type {kind!r}")
        except Exception as exc:  # the reason goes back to the dynamics side
            reply = {"type": "error", "message": one_line(f"{type(exc).__name__}: {exc}")}
        channel.send(reply, None)


def channel_from_args(connect: str | None) -> tuple[Channel, object]:
    """The channel of a peer process: stdin/stdout (``connect`` None) or a TCP connection to
    the loopback ``host:port`` foldwing listens on. Returns (channel, what to keep open)."""
    if connect is None:
        # protocol on the real stdout; anything the solver prints goes to stderr
        out = os.dup(1)
        os.dup2(2, 1)
        sys.stdout = sys.stderr
        return Channel(0, out), None
    from ..io.backend_specs import split_address

    host, port = split_address(connect)
    sock = socket.create_connection((host, port), timeout=60)
    sock.settimeout(None)
    return Channel(sock.fileno(), sock.fileno()), sock
