"""The harness's exceptions for bad input, and the "did you mean" suggestion its messages end
with (one module, so that the case parser and the material library need not import each other)."""
from __future__ import annotations

import difflib


class CaseError(ValueError):
    """A case file (or an override) is malformed; the message says where and why."""


def suggest(word: str, allowed) -> str:
    """" (did you mean 'x'?)" for the closest of ``allowed`` to ``word``, or ""."""
    close = difflib.get_close_matches(word, list(allowed), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""
