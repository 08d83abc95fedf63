"""The harness's exceptions for bad input, and the "did you mean" suggestion its messages end
with (one module, so that the case parser and the material library need not import each other)."""
from __future__ import annotations

import difflib
import re

#: A word of a message longer than this (a pasted expression, a name of thousands of characters)
#: is shown by its ends and its length, so that a refusal stays one readable line.
LONGEST_WORD = 200
_LONG_WORD = re.compile(r"\S{%d,}" % (LONGEST_WORD + 1))


def abbreviated(text: str) -> str:
    """``text`` on one line, each overlong word cut to its first 60 and last 20 characters."""
    one_line = " ".join(str(text).splitlines())
    return _LONG_WORD.sub(lambda m: f"{m[0][:60]}...({len(m[0]):,} characters)...{m[0][-20:]}", one_line)


class CaseError(ValueError):
    """A case file (or an override) is malformed; the message says where and why, on one line
    (user text echoed in it is abbreviated where overlong, see :func:`abbreviated`)."""

    def __init__(self, message="", *args):
        super().__init__(abbreviated(message), *args)


def suggest(word: str, allowed) -> str:
    """" (did you mean 'x'?)" for the closest of ``allowed`` to ``word``, or ""."""
    close = difflib.get_close_matches(word, list(allowed), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""
