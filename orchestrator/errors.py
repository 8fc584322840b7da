"""Errors that the CLI reports as one line with exit code 2 (bad input) or 1 (run failure)."""


class SpecError(ValueError):
    """Bad user input: the message names the field (YAML path) and the allowed range."""
