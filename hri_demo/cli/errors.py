"""One-line errors for the command-line entry points (no tracebacks for bad input)."""

import sys
from typing import NoReturn


def fail(message: str, code: int = 2) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(code)
