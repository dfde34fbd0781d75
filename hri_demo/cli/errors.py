"""One-line errors for the command-line entry points (no tracebacks for bad input)."""

import sys
from typing import NoReturn


def reason(err: BaseException) -> str:
    """The first non-empty line of an exception's message (torch's unpickling errors run to
    a dozen lines), for a one-line :func:`fail` message."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__


def fail(message: str, code: int = 2) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(code)
