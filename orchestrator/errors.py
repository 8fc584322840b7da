"""Errors that the CLI reports as one line: exit code 2 (bad input), 75 (file busy) or 1."""


class SpecError(ValueError):
    """Bad user input: the message names the field (YAML path) and the allowed range."""


class BusyError(RuntimeError):
    """Another process is writing the file (the message names it); retry, or ``--wait``."""
