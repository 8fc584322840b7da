"""Errors that the CLI reports as one line: exit code 2 (bad input), 75 (file busy) or 1."""


class SpecError(ValueError):
    """Bad user input: the message names the field (YAML path) and the allowed range."""


class BusyError(RuntimeError):
    """Another process is writing the file (the message names it); retry, or ``--wait``."""


def one_line(text: str, limit: int = 300) -> str:
    """``text`` squeezed onto one line of at most ``limit`` characters, control characters
    (a peer's terminal escapes, say) shown escaped (``\\x1b``), never sent to a terminal."""
    text = " ".join(str(text).split())
    text = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)
    return text if len(text) <= limit else text[:limit - 3] + "..."
