"""``backend: {kind: external}``: the flow side of a partitioned coupling is another process.

This backend is the dynamics side of the JSON-lines protocol of docs/coupling-protocol.md; the
lifecycle calls map one to one onto requests, each answered by exactly one reply::

    initialize       start the peer, hello -> hello (protocol version), initialize -> ready
    advance          advance {t, dt, q, qd, qdd} -> loads {moment: [Q1, Q2]}   (N*m, SI)
    write_checkpoint checkpoint -> ok
    read_checkpoint  restore -> ok
    finalize         finalize -> bye, then the peer is waited for (killed if it lingers)

The peer runs under a keeper in a process group of its own (:mod:`orchestrator.children`):
whatever it starts (a wrapper's children, MPI ranks) ends with it, on every path, foldwing's
own death by SIGKILL included.

Angles [rad], rates [rad/s], accelerations [rad/s^2], times [s]; moments positive when they
assist positive joint motion (virtual work). The peer answers ``error {message}`` when it
cannot; that, a peer that dies, a reply that is not a protocol message and a reply later than
``timeout`` all raise :class:`~orchestrator.cosim.protocol.PeerError` with a one-line reason,
which fails the run with its history kept (``orchestrator.cosim.loop``). Only loopback
addresses are used; nothing leaves this machine.
"""

from __future__ import annotations

import contextlib
import hmac
import logging
import os
import secrets
import select
import signal
import socket
import subprocess
import tempfile
import time

from .. import __version__
from ..children import start_owned, stop, wait_owned
from ..errors import one_line
from .backends import HingeLoads
from .lifecycle import BackendSetup, LoadState
from .protocol import (
    MAX_AUTH_LINE,
    PROTOCOL_VERSION,
    PROTOCOLS,
    TOKEN_ENV,
    Channel,
    PeerError,
    decode,
    private_folder,
    split_address,
    token_file,
)

log = logging.getLogger(__name__)
FINALIZE_WAIT = 5.0        # [s] for the peer's bye and its exit after finalize
STDERR_LINES = 20          # of the peer's stderr, logged at debug level when it is finalized
AUTH_WAIT = 5.0            # [s] for a socket connection's first line, the run's token


def _is_seq(value: object, seq: int) -> bool:
    """``value`` is the integer ``seq`` (not 5.0, not True)."""
    return type(value) is int and value == seq


class ExternalBackend:
    """The external solver behind the lifecycle (see the module docstring)."""

    name = "external"

    def __init__(self, command: tuple[str, ...], *, transport: str = "pipe",
                 address: str = "127.0.0.1:0", timeout: float = 60.0,
                 startup_timeout: float = 60.0, answer_timeout: float = 3600.0,
                 case: dict | None = None):
        self.command = tuple(command)
        self.transport = transport
        self.address = address
        self.timeout = float(timeout)
        self.startup_timeout = float(startup_timeout)
        self.answer_timeout = float(answer_timeout)
        self.case = case or {}
        self.process: subprocess.Popen | None = None
        self.peer: dict = {}            # the peer's hello
        self._channel: Channel | None = None
        self._closers: list = []
        self._stderr = None
        self._broken = False
        self._seq = 0                   # the last request's sequence number
        self.protocol = PROTOCOL_VERSION   # the version the peer answered with

    @classmethod
    def from_spec(cls, spec) -> ExternalBackend:
        b = spec.backend
        return cls(b.command, transport=b.transport, address=b.address, timeout=b.timeout,
                   startup_timeout=b.startup_timeout, answer_timeout=b.answer_timeout,
                   case=spec.data())

    # -- lifecycle ------------------------------------------------------------------------
    def initialize(self, setup: BackendSetup) -> None:
        self.process, self.peer, self._broken = None, {}, False   # a new peer for every run
        self._seq, self.protocol = 0, PROTOCOL_VERSION
        if self.transport == "pipe":
            self._start_pipe()
        else:
            self._start_socket()
        hello = self._request({"type": "hello", "protocol": PROTOCOL_VERSION,
                               "software": f"foldwing-cosim {__version__}"}, "hello",
                              self.startup_timeout)
        if hello.get("protocol") not in PROTOCOLS:
            raise PeerError(f"the peer speaks protocol {one_line(repr(hello.get('protocol')), 20)}"
                            f", this side {' or '.join(map(str, PROTOCOLS))}")
        self.protocol, self.peer = hello["protocol"], hello
        max_dt = hello.get("max_dt") if self.protocol >= 2 else None
        if max_dt is not None:
            if not (isinstance(max_dt, (int, float)) and not isinstance(max_dt, bool)
                    and max_dt > 0):
                raise PeerError(f"the peer's max_dt must be a positive number of seconds, got "
                                f"{one_line(repr(max_dt), 40)}")
            if setup.dt > max_dt * (1 + 1e-12):
                raise PeerError(f"the coupling step {setup.dt:g} s is longer than the peer's "
                                f"largest step, max_dt = {max_dt:g} s")
        self._request({"type": "initialize", "dt": setup.dt, "t_end": setup.t_end,
                       "scheme": setup.scheme, "q0": list(setup.q0), "case": self.case},
                      "ready", self.startup_timeout)

    def advance(self, t: float, dt: float, state: LoadState) -> HingeLoads:
        reply = self._request({"type": "advance", "t": t, "dt": dt, "q": list(state.q),
                               "qd": list(state.qd), "qdd": list(state.qdd)}, "loads")
        moment = reply.get("moment")
        if not (isinstance(moment, list) and len(moment) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                        for v in moment)):
            raise PeerError(f"the peer's loads have no moment [Q1, Q2] of two numbers: "
                            f"{one_line(repr(moment), 80)}")
        if self.protocol >= 2:
            t_peer = reply.get("t")
            if not (isinstance(t_peer, (int, float)) and not isinstance(t_peer, bool)
                    and abs(t_peer - t) <= 1e-12 * max(1.0, abs(t))):
                raise PeerError(f"the peer's loads are for t={one_line(repr(t_peer), 30)} s, "
                                f"the request was for t={t!r} s")
        return HingeLoads(float(moment[0]), float(moment[1]))

    def write_checkpoint(self) -> None:
        self._request({"type": "checkpoint"}, "ok")

    def read_checkpoint(self) -> None:
        self._request({"type": "restore"}, "ok")

    def finalize(self) -> None:
        """Say goodbye if the peer still listens, close everything, reap the process: killed at
        once if it is out of step (failed to answer, or the run was interrupted while it was
        computing) or does not say bye within :data:`FINALIZE_WAIT` s, else after that long.
        Never raises (but an interrupt); the process is killed on every path, a second Ctrl-C
        included. Safe to call on a half-started peer."""
        channel, self._channel = self._channel, None
        problem = None
        try:
            if channel is not None and not self._broken:
                try:
                    self._channel = channel
                    self._request({"type": "finalize"}, "bye", FINALIZE_WAIT)
                except PeerError as exc:
                    self._broken, problem = True, exc
                    log.warning("external peer: no bye after finalize (%s); killed", exc)
                finally:
                    self._channel = None
            for close in reversed(self._closers):
                with contextlib.suppress(OSError):
                    close()
            self._closers = []
            if self.process is not None:
                if self._broken:
                    stop(self.process)
                if wait_owned(self.process, FINALIZE_WAIT) is None:
                    log.warning("external peer: still running %g s after bye; killed",
                                FINALIZE_WAIT)
        finally:
            stop(self.process)   # the peer and everything it started, on every path
            if self._stderr is not None:
                # what the peer said, for ``foldwing -v`` (read only then)
                tail = self._stderr_lines(STDERR_LINES) if log.isEnabledFor(logging.DEBUG) else []
                for line in tail:
                    log.debug("external peer stderr: %s", one_line(line, 300))
                self._stderr.close()
                self._stderr = None
        if problem is not None:   # the run's own answers were fine, but the peer is out of step
            raise PeerError(f"at finalize: {problem}")

    # -- transport ------------------------------------------------------------------------
    def _request(self, message: dict, expect: str, timeout: float | None = None) -> dict:
        """Send one request and take its one answer. Protocol 2: the request carries the next
        ``seq``; ``progress`` messages of that ``seq`` restart the wait; the answer must echo
        it. Either version: an answer followed at once by more bytes (a second answer) is
        refused. Any failure marks the peer out of step (finalize then does not wait)."""
        if self._channel is None:
            raise PeerError("the peer is not started (initialize first)")
        what = message["type"]
        self._seq += 1
        seq = self._seq
        wait = self.timeout if timeout is None else timeout
        try:
            self._channel.send({"type": what, "seq": seq, **message}, wait)
            deadline = time.monotonic() + max(wait, self.answer_timeout)
            while True:
                reply = self._channel.receive(wait, what)
                if not (self.protocol >= 2 and reply["type"] == "progress"):
                    break
                if not _is_seq(reply.get("seq"), seq):
                    raise PeerError(f"the peer's progress message carries seq "
                                    f"{one_line(repr(reply.get('seq')), 20)} while request "
                                    f"#{seq} ('{what}') is open")
                if time.monotonic() > deadline:
                    raise PeerError(f"no answer to '{what}' within answer_timeout = "
                                    f"{self.answer_timeout:g} s (progress messages only)")
            if self._channel.buffered:
                raise PeerError(f"the peer sent more than one answer to '{what}'")
            gone = self._keeper_gone()
            if gone:
                raise PeerError(gone)
            v2 = self.protocol >= 2 and (what != "hello" or reply.get("protocol") == 2)
            if v2 and not _is_seq(reply.get("seq"), seq):
                raise PeerError(f"the peer's answer to '{what}' #{seq} carries seq "
                                f"{one_line(repr(reply.get('seq')), 20)}: a duplicate, stale "
                                f"or out-of-order answer")
        except BaseException:   # PeerError, or an interrupt while the peer computes
            self._broken = True       # out of step (or gone): finalize does not wait for it
            raise
        if reply["type"] == "error":   # an answer all the same: the peer is in step
            raise PeerError(f"the peer reported an error on '{what}': "
                            f"{one_line(reply.get('message', ''), 200)}")
        if reply["type"] != expect:
            self._broken = True
            raise PeerError(f"the peer answered '{what}' with '{one_line(reply['type'], 40)}' "
                            f"(expected '{expect}')")
        return reply

    def _spawn(self, argv: list[str], **pipes) -> None:
        # kept open across the lifecycle, closed by finalize
        self._stderr = tempfile.TemporaryFile()  # noqa: SIM115
        try:
            self.process = start_owned(argv, stderr=self._stderr, **pipes)
        except OSError as exc:
            raise PeerError(f"cannot start the peer {argv[0]!r}: {exc.strerror}") from None

    def _start_pipe(self) -> None:
        self._spawn(list(self.command), stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        p = self.process
        self._closers += [p.stdin.close, p.stdout.close]
        self._channel = Channel(p.stdout.fileno(), p.stdin.fileno(), self._exit_reason,
                                watch=self._keeper_gone)

    def _start_socket(self) -> None:
        """Listen on the loopback address, start the peer (its token in :data:`TOKEN_ENV`)
        or, with no command, leave the token in :func:`token_file` for a peer started by hand,
        and take the first connection whose first line is the token (:meth:`_accept`)."""
        host, port = split_address(self.address)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        listener = socket.create_server((host, port), family=family, backlog=8)
        self._closers.append(listener.close)
        bound = listener.getsockname()[1]
        where = f"[{host}]:{bound}" if family == socket.AF_INET6 else f"{host}:{bound}"
        token = secrets.token_hex(16)
        if self.command:
            self._spawn([a.replace("{address}", where) for a in self.command],
                        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                        env={**os.environ, TOKEN_ENV: token})
        else:
            self._leave_token(bound, token)
        conn, received = self._accept(listener, token, where)
        self._closers.append(conn.close)
        self._channel = Channel(conn.fileno(), conn.fileno(), self._exit_reason, received,
                                watch=self._keeper_gone)

    def _leave_token(self, port: int, token: str) -> None:
        """The token file of ``port``, written atomically (mode 0600) and removed at
        finalize."""
        path = token_file(port)
        try:
            private_folder(path.parent)
            tmp = path.with_name(f".{path.name}.{os.getpid()}")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
            with os.fdopen(fd, "w") as fh:
                fh.write(token + "\n")
            os.replace(tmp, path)
        except OSError as exc:
            raise PeerError(f"cannot leave the coupling token for a peer started by hand: "
                            f"{exc}") from None
        self._closers.append(lambda: path.unlink(missing_ok=True))

    def _accept(self, listener: socket.socket, token: str, where: str
                ) -> tuple[socket.socket, bytes]:
        """The first connection that presents ``token`` as its first line (an ``auth``
        message), with the bytes it sent after it. Any other connection (another line, none
        within :data:`AUTH_WAIT` s, too long) is closed and logged; connections are read side
        by side, so a silent one delays nobody."""
        deadline = time.monotonic() + self.startup_timeout
        pending: dict[socket.socket, tuple[bytearray, float, str]] = {}
        try:
            while True:
                now = time.monotonic()
                for conn, (_, until, who) in list(pending.items()):
                    if now > until:
                        self._refuse(pending, conn, who, f"no token within {AUTH_WAIT:g} s")
                if self.process is not None and wait_owned(self.process, 0) is not None:
                    raise PeerError(f"the peer exited before connecting to {where}"
                                    f"{self._exit_reason()}")
                if now > deadline:
                    raise PeerError(f"no peer connected to {where} with the run's token "
                                    f"within {self.startup_timeout:g} s")
                ready, _, _ = select.select([listener, *pending], [], [], 0.2)
                for s in ready:
                    if s is listener:
                        conn, peer = listener.accept()
                        conn.setblocking(False)
                        pending[conn] = (bytearray(), time.monotonic() + AUTH_WAIT,
                                         one_line(str(peer[:2]), 60))
                        continue
                    buf, _, who = pending[s]
                    try:
                        chunk = s.recv(MAX_AUTH_LINE)
                    except OSError:
                        chunk = b""
                    if not chunk:
                        self._refuse(pending, s, who, "closed before sending the token")
                        continue
                    buf += chunk
                    line, newline, rest = bytes(buf).partition(b"\n")
                    if not newline:
                        if len(buf) > MAX_AUTH_LINE:
                            self._refuse(pending, s, who, "a first line too long")
                        continue
                    try:
                        message = decode(line, "auth")
                    except PeerError:
                        message = {}
                    if message.get("type") == "auth" and isinstance(message.get("token"), str) \
                            and hmac.compare_digest(message["token"], token):
                        del pending[s]
                        s.setblocking(True)
                        return s, rest
                    self._refuse(pending, s, who, "a wrong or missing token")
        finally:
            for conn, (_, _, who) in list(pending.items()):
                self._refuse(pending, conn, who, "no token before the peer's")

    @staticmethod
    def _refuse(pending: dict, conn: socket.socket, who: str, why: str) -> None:
        del pending[conn]
        conn.close()
        log.warning("external peer: refused a connection from %s (%s)", who, why)

    def _keeper_gone(self) -> str:
        """Why the run must stop when the peer's keeper has exited (killed by someone else,
        or the program ended) while the channel is still open, else ''."""
        if self.process is None or wait_owned(self.process, 0) is None:
            return ""
        return (f"the peer's keeper is gone{self._exit_reason()}: a peer that is no longer "
                f"owned is not coupled (it is stopped)")

    def _exit_reason(self) -> str:
        """' (peer exited with code N: last stderr line)' once the process is gone."""
        p = self.process
        if p is None:
            return ""
        code = wait_owned(p, 1.0)
        if code is None:
            return ""
        if code < 0:
            try:
                how = f"killed by {signal.Signals(-code).name}"
            except ValueError:
                how = f"killed by signal {-code}"
        else:
            how = f"exited with code {code}"
        return f" (peer {how}{self._stderr_tail()})"

    def _stderr_tail(self) -> str:
        lines = self._stderr_lines(1)
        return f": {one_line(lines[-1], 160)}" if lines else ""

    def _stderr_lines(self, n: int) -> list[str]:
        """The last ``n`` non-blank lines the peer wrote to its stderr (from its last 16 kB)."""
        if self._stderr is None:
            return []
        self._stderr.seek(max(0, os.fstat(self._stderr.fileno()).st_size - 16384))
        lines = [ln for ln in self._stderr.read().decode("utf-8", "replace").splitlines()
                 if ln.strip()]
        return lines[-n:]
