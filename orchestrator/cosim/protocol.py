"""The coupling protocol's framing: JSON lines (one UTF-8 JSON object per line, ``\\n``
terminated) over a pipe pair or a loopback socket, every read and write bounded by a timeout.

Messages are written compactly (no spaces, keys in a fixed order) so that a minimal adapter can
scan them with ``strstr``/``strtod`` (see ``analytic_peer.c``); numbers are written with 17
significant digits or Python's shortest round-trip form, so a float crosses unchanged. Every
failure is a :class:`PeerError` with a one-line reason.
"""

from __future__ import annotations

import contextlib
import ipaddress
import json
import os
import select
import stat
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from ..errors import one_line

PROTOCOL_VERSION = 2
#: the versions this side speaks: 2 (sequence numbers, echoed times, progress messages, the
#: peer's largest step) and 1 (the same requests without them, for older peers)
PROTOCOLS = (1, 2)
MAX_LINE = 1 << 20          # [bytes] the longest message accepted
SHOWN = 60                  # characters of a bad message quoted in a reason
#: the environment variable that hands a peer started by foldwing its one-time socket token
TOKEN_ENV = "FOLDWING_PEER_TOKEN"
MAX_AUTH_LINE = 256         # [bytes] the longest first line of a socket connection


class PeerError(RuntimeError):
    """The peer failed: died, timed out, answered garbage or reported an error (one line)."""


def encode(message: dict) -> bytes:
    """One message as a compact JSON line; a non-finite number is refused (ValueError)."""
    return (json.dumps(message, separators=(",", ":"), allow_nan=False) + "\n").encode()


class _NonFiniteError(ValueError):
    pass


def _finite_only(token: str):
    raise _NonFiniteError(token)


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    keys = [k for k, _ in pairs]
    if len(set(keys)) != len(keys):
        raise _DuplicateKeyError(next(k for k in keys if keys.count(k) > 1))
    return dict(pairs)


class _DuplicateKeyError(ValueError):
    pass


def decode(line: bytes, request: str) -> dict:
    """The JSON object of one line, or a :class:`PeerError` quoting its start (and naming a
    NaN or Infinity literal, which JSON does not have, or a key given twice, whose meaning
    JSON leaves open)."""
    try:
        message = json.loads(line.decode("utf-8"), parse_constant=_finite_only,
                             object_pairs_hook=_unique_keys)
    except _DuplicateKeyError as exc:
        raise PeerError(f"the answer to '{request}' gives the key {one_line(str(exc), 40)!r} "
                        f"twice: {line[:SHOWN].decode('utf-8', 'replace')!r}") from None
    except _NonFiniteError as exc:
        raise PeerError(f"the answer to '{request}' holds the non-finite number {exc} (JSON "
                        f"has no NaN or Infinity; a solver that diverged should answer "
                        f"'error'): {line[:SHOWN].decode('utf-8', 'replace')!r}") from None
    except (UnicodeDecodeError, ValueError):
        message = None
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        shown = line[:SHOWN].decode("utf-8", "replace")
        raise PeerError(f"the answer to '{request}' is not a protocol message (a JSON object "
                        f"with a type): {shown!r}")
    return message


def auth_message(token: str) -> dict:
    """The first line a peer sends on a socket connection: the run's one-time token."""
    return {"type": "auth", "token": token}


def token_file(port: int) -> Path:
    """Where foldwing leaves the one-time token of a socket run on ``port`` for a peer started
    by hand: a file only this user can read, in a folder only this user can enter."""
    return Path(tempfile.gettempdir()) / f"foldwing-{os.getuid()}" / f"peer-{port}.token"


def private_folder(folder: Path) -> Path:
    """``folder`` created (mode 0700) or checked: a real folder of this user's that nobody
    else can enter; OSError otherwise (someone else's folder, a symlink, open permissions)."""
    with contextlib.suppress(FileExistsError):
        folder.mkdir(mode=0o700)
    st = os.lstat(folder)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
        raise OSError(f"{folder} is not a private folder of this user's (owner, mode 0700)")
    return folder


def read_token(port: int) -> str:
    """A peer's token: :data:`TOKEN_ENV` when foldwing started it, else the token file of
    ``port`` (a peer started by hand, by the same user). PeerError when there is none."""
    token = os.environ.get(TOKEN_ENV, "")
    if token:
        return token
    path = token_file(port)
    try:
        private_folder(path.parent)
        return path.read_text(encoding="ascii").strip()[:MAX_AUTH_LINE]
    except (OSError, UnicodeDecodeError) as exc:
        raise PeerError(f"no coupling token: {TOKEN_ENV} is not set and {path} cannot be "
                        f"read ({exc})") from None


WATCH_EVERY = 0.25   # [s] between calls of a channel's watch while it waits


class Channel:
    """JSON lines read from file descriptor ``rfd`` and written to ``wfd`` (the same one for
    a socket). ``on_eof()`` adds why the other side went away (e.g. its exit code);
    ``watch()``, called every :data:`WATCH_EVERY` s while nothing arrives, returns a reason to
    stop waiting (the other side is known gone although the channel is still open) or ''."""

    def __init__(self, rfd: int, wfd: int, on_eof: Callable[[], str] = lambda: "",
                 received: bytes = b"", watch: Callable[[], str] = lambda: ""):
        self.rfd, self.wfd = rfd, wfd
        self.on_eof = on_eof
        self.watch = watch
        self._buffer = bytearray(received)   # bytes read before the channel was made

    def send(self, message: dict, timeout: float | None) -> None:
        data = encode(message)
        deadline = None if timeout is None else time.monotonic() + timeout
        while data:
            if not self._ready(self.wfd, deadline, write=True):
                raise PeerError(f"the peer did not read '{message['type']}' within "
                                f"{timeout:g} s")
            try:
                data = data[os.write(self.wfd, data):]
            except OSError as exc:
                raise PeerError(f"the connection to the peer is closed ({exc.strerror}) "
                                f"before '{message['type']}' was sent{self.on_eof()}") from None

    @property
    def buffered(self) -> bool:
        """Bytes have arrived that no message has been taken from yet."""
        return bool(self._buffer)

    def receive(self, timeout: float | None, request: str) -> dict:
        """The next message; ``request`` names what it answers (for the reasons)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            end = self._buffer.find(b"\n")
            if end >= 0:
                line = bytes(self._buffer[:end])
                del self._buffer[:end + 1]
                return decode(line, request)
            if len(self._buffer) > MAX_LINE:
                raise PeerError(f"the answer to '{request}' is longer than {MAX_LINE} bytes "
                                "without a newline")
            if not self._ready(self.rfd, deadline):
                raise PeerError(f"no answer from the peer to '{request}' within {timeout:g} s")
            try:
                chunk = os.read(self.rfd, 65536)
            except OSError as exc:
                chunk, reason = b"", exc.strerror
            else:
                reason = None
            if not chunk:
                why = f" ({reason})" if reason else ""
                raise PeerError(f"the peer closed the connection before answering "
                                f"'{request}'{why}{self.on_eof()}")
            self._buffer += chunk

    def _ready(self, fd: int, deadline: float | None, write: bool = False) -> bool:
        while True:
            wait = WATCH_EVERY if deadline is None else \
                min(WATCH_EVERY, max(0.0, deadline - time.monotonic()))
            r, w, _ = select.select([] if write else [fd], [fd] if write else [], [], wait)
            if r or w:
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
            why = self.watch()
            if why:
                raise PeerError(why)


def split_address(address: str) -> tuple[str, int]:
    """``host:port`` (``[::1]:port`` for IPv6) -> (host, port); the host must be a loopback
    address (127.0.0.0/8, ::1 or localhost): the coupling never leaves this machine."""
    host, sep, port = address.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"address must be host:port with a port in [0, 65535], got "
                         f"{address!r}")
    if host != "localhost":
        try:
            loopback = ipaddress.ip_address(host).is_loopback
        except ValueError:
            loopback = False
        if not loopback:
            raise ValueError(f"host must be a loopback address (127.0.0.0/8, ::1 or "
                             f"localhost), got {host!r}")
    return ("127.0.0.1" if host == "localhost" else host), int(port)
