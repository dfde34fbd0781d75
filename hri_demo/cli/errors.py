"""One-line errors for the command-line entry points (no tracebacks for bad input)."""

import sys
from pathlib import Path
from typing import NoReturn


def reason(err: BaseException) -> str:
    """The first non-empty line of an exception's message (torch's unpickling errors run to
    a dozen lines), for a one-line :func:`fail` message."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__


def fail(message: str, code: int = 2) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(code)


def checkpoint_or_fail(path: Path, flag: str):
    """``load_checkpoint(path)``'s model and fields, or a one-line error naming ``flag`` and the
    file (never a traceback): for the entry points that take a checkpoint by flag."""
    from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS, load_checkpoint

    try:
        return load_checkpoint(Path(path))
    except CHECKPOINT_ERRORS as err:
        fail(f"{flag} {path}: not a readable ViLing-MMT checkpoint ({reason(err)})")


def results_or_fail(folder: Path, flag: str = "--eval") -> list[dict]:
    """The rows of ``folder/results.jsonl`` (``evaluate``'s ``--out``; none where the file is not
    there), or a one-line error naming ``flag`` and the line that is not JSON: for the entry
    points that read an evaluation folder."""
    from hri_demo.evaluation.batch import read_rows

    try:
        return read_rows(Path(folder) / "results.jsonl")
    except ValueError as err:
        fail(f"{flag}: {err}")
