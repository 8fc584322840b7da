"""How a run ended: a verdict (an enum) plus the reason, stored as one readable text.

The stored text (the ``outcome`` attribute of a case group and the ``/summary`` column) is
``deployed``, ``not deployed by t_end`` or ``failed: <reason>``, with
``; coupling not converged in N steps`` appended when implicit iterations hit their cap.
:class:`Outcome` *is* that text (a ``str``), so it is written, compared and printed as before,
and it carries what the text says: ``verdict``, ``reason`` and ``nonconverged_steps``.
:meth:`Outcome.parse` reads every text any version of foldwing has stored.
"""

from __future__ import annotations

import re
from enum import Enum


class Verdict(Enum):
    """Deployed (both axes arrived at their deployed angles), not deployed by the end of the
    run, or failed (the backend raised or answered a non-finite moment, the state diverged)."""

    DEPLOYED = "deployed"
    NOT_DEPLOYED = "not deployed by t_end"
    FAILED = "failed"
    UNKNOWN = "unknown"   # a text of no known form (missing, or a file made elsewhere)


_NONCONVERGED = re.compile(r"; coupling not converged in (\d+) steps$")


class Outcome(str):
    """The outcome text of a run with its parts: ``Outcome(verdict, reason, steps)`` (the
    reason is kept for FAILED only) or :meth:`parse` of a stored text."""

    verdict: Verdict
    reason: str
    nonconverged_steps: int

    def __new__(cls, verdict: Verdict, reason: str = "", nonconverged_steps: int = 0):
        failed = verdict is Verdict.FAILED
        text = f"failed: {reason}" if failed else verdict.value
        if nonconverged_steps:
            text += f"; coupling not converged in {nonconverged_steps} steps"
        return cls._made(text, verdict, reason if failed else "", nonconverged_steps)

    @classmethod
    def _made(cls, text: str, verdict: Verdict, reason: str, steps: int) -> Outcome:
        self = super().__new__(cls, text)
        self.verdict, self.reason, self.nonconverged_steps = verdict, reason, int(steps)
        return self

    @classmethod
    def parse(cls, text: str) -> Outcome:
        """The outcome a stored text says; a text of no known form (missing, or from a file
        made elsewhere) is UNKNOWN with the text as reason, spelled as stored."""
        if isinstance(text, Outcome):
            return text
        text = str(text)
        m = _NONCONVERGED.search(text)
        head, steps = (text[:m.start()], int(m.group(1))) if m else (text, 0)
        if head == Verdict.DEPLOYED.value:
            return cls(Verdict.DEPLOYED, "", steps)
        if head == Verdict.NOT_DEPLOYED.value:
            return cls(Verdict.NOT_DEPLOYED, "", steps)
        if head.startswith("failed: "):
            return cls(Verdict.FAILED, head[len("failed: "):], steps)
        return cls._made(text, Verdict.UNKNOWN, text, 0)

    @property
    def deployed(self) -> bool:
        return self.verdict is Verdict.DEPLOYED

    @property
    def failed(self) -> bool:
        return self.verdict is Verdict.FAILED

    def __reduce__(self):
        return Outcome.parse, (str(self),)
