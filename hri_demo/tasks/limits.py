"""Bounds on a task file, checked on its raw text before it is parsed, and on its values after.

``tomllib`` is exact but not defensive: a 5,000-digit integer is a ``ValueError`` ("Exceeds the
limit (4300 digits)"), a value nested a few hundred deep a ``RecursionError``, and a dotted key or
table header 100,000 parts deep takes seconds. A task file needs none of these, so one linear pass
over the text (skipping strings and comments) refuses them first: the file's size, the nesting of
``[`` and ``{``, the parts of a dotted key and the length of a number. The value bounds below are
checked by the loader once the file is parsed; each is far above what a real task file holds.
"""

from __future__ import annotations

MAX_FILE_BYTES = 64 * 1024  # a shipped task file is about 2 KB
MAX_NESTING = 8  # brackets and braces open at once ([[steps]] is 2)
MAX_KEY_PARTS = 8  # parts of a dotted key or table header (a.b.c is 3)
MAX_NUMBER_CHARS = 20  # characters of one number outside strings (2**64 has 20 digits)

MAX_NAME_CHARS = 64  # a task's name and a step's id
MAX_TEXT_CHARS = 300  # an intent or one utterance
MAX_LIST_ITEMS = 32  # utterances of one kind, ready_after, objects, distractors
MAX_STEPS = 32
TIME_LIMIT_S = (1.0, 3600.0)  # smallest and largest time_limit_s, simulation seconds

_DIGITS = frozenset("0123456789")
_WORD = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_")
_KEY_BREAKS = frozenset("=,[]{}\n")


def text_problem(text: str) -> str | None:
    """Why ``text`` is too large or too deep to parse as a task file, or ``None`` if it is not.

    Linear in the text; strings and comments are skipped, so their contents never count.
    """
    depth = parts = number = 0
    previous, i, n = "", 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            end = text.find("\n", i)
            i, previous = (n if end < 0 else end), ""
            continue
        if c in "\"'":
            i, previous = _string_end(text, i), ""
            continue
        if c in "[{":
            depth += 1
            if depth > MAX_NESTING:
                return f"nested more than {MAX_NESTING} deep (brackets and braces)"
        elif c in "]}":
            depth = max(0, depth - 1)
        parts = parts + 1 if c == "." else (0 if c in _KEY_BREAKS else parts)
        if parts >= MAX_KEY_PARTS:
            return f"a dotted key or table header has more than {MAX_KEY_PARTS} parts"
        number = number + 1 if _in_number(c, previous, number) else 0
        if number > MAX_NUMBER_CHARS:
            return f"a number is longer than {MAX_NUMBER_CHARS} characters"
        previous, i = c, i + 1
    return None


def _in_number(c: str, previous: str, run: int) -> bool:
    """Whether ``c`` extends (or starts, after a non-word character) a number's run."""
    if run:
        return c in _WORD
    return c in _DIGITS and previous not in _WORD


def _string_end(text: str, start: int) -> int:
    """Index just after the string that opens at ``start``; where it is not closed, the end of
    the text or of a single-line string's line (the parser reports that)."""
    quote, n = text[start], len(text)
    triple = text.startswith(quote * 3, start)
    i = start + (3 if triple else 1)
    while i < n:
        c = text[i]
        if c == "\\" and quote == '"':
            i += 2
        elif c == quote and (not triple or text.startswith(quote * 3, i)):
            i += 3 if triple else 1
            while triple and i < n and text[i] == quote:  # up to two more quotes are content
                i += 1
            return i
        elif c == "\n" and not triple:
            return i
        else:
            i += 1
    return n
