"""Diagnostics of the command line through the standard :mod:`logging` module.

The packages log to ``logging.getLogger(__name__)`` (``orchestrator.*``, ``surrogate.*``);
the command's own output (summaries, tables) is printed on stdout and never logged. The CLI's
``-v``/``-q`` choose the level (:func:`level_of`) and :func:`configure` sends the records to
stderr, one line each: ``debug: ...``, ``...`` (information), ``warning: ...``, ``error: ...``.
Python warnings (``warnings.warn``) are logged as warnings. Used as a library, nothing is
configured: the application's logging settings apply.
"""

from __future__ import annotations

import logging
import sys

LOGGERS = ("orchestrator", "surrogate", "py.warnings")
_PREFIX = {logging.DEBUG: "debug: ", logging.INFO: "", logging.WARNING: "warning: ",
           logging.ERROR: "error: ", logging.CRITICAL: "error: "}


def level_of(verbose: int, quiet: int) -> int:
    """The logging level of ``-v`` x ``verbose`` and ``-q`` x ``quiet``: DEBUG with ``-v``,
    INFO by default, WARNING with ``-q``, ERROR with ``-qq`` (errors are never silenced)."""
    n = verbose - quiet
    return logging.DEBUG if n > 0 else logging.INFO if n == 0 else \
        logging.WARNING if n == -1 else logging.ERROR


class _StderrHandler(logging.Handler):
    """Writes to the current ``sys.stderr`` (looked up at each record, so that a redirected
    or captured stderr gets the lines)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            if record.name == "py.warnings":  # "file:line: Category: text\n  source line"
                text = str(record.args[0] if record.args else record.msg).split("\n")[0]
                message = text.split(": ", 2)[-1]
            else:
                message = record.getMessage()
            sys.stderr.write(_PREFIX.get(record.levelno, "") + message + "\n")
            sys.stderr.flush()
        except (ValueError, OSError):  # stderr closed
            pass


_HANDLER = _StderrHandler()


def configure(level: int) -> None:
    """Send the records of the packages' loggers at ``level`` and above to stderr (again
    callable: the level is replaced, the handler attached once)."""
    logging.captureWarnings(False)  # (re)install over whatever replaced it since
    logging.captureWarnings(True)
    for name in LOGGERS:
        log = logging.getLogger(name)
        log.setLevel(level)
        if _HANDLER not in log.handlers:
            log.addHandler(_HANDLER)
        log.propagate = False
