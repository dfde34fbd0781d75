"""One-line errors for the command-line entry points (no tracebacks, no usage blocks)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn

from hri_demo.harness.batch import read_rows
from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS, load_checkpoint
from hri_demo.vocab.errors import reason


def fail(message: str, code: int = 2) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(code)


class ArgumentParser(argparse.ArgumentParser):
    """argparse with its errors as one line naming the flag (``--help`` still shows usage)."""

    def error(self, message: str) -> NoReturn:
        fail(message)


def checkpoint_or_fail(path: Path, flag: str):
    """``load_checkpoint(path)``'s model and fields, or a one-line error naming ``flag`` and the
    file (never a traceback): for the entry points that take a checkpoint by flag."""
    try:
        return load_checkpoint(Path(path))
    except CHECKPOINT_ERRORS as err:
        fail(f"{flag} {path}: not a readable ViLing-MMT checkpoint ({reason(err)})")


def results_or_fail(folder: Path, flag: str = "--eval") -> list[dict]:
    """The rows of ``folder/results.jsonl`` (``evaluate``'s ``--out``; none where the file is not
    there), or a one-line error naming ``flag`` and the line that is not JSON: for the entry
    points that read an evaluation folder."""
    try:
        return read_rows(Path(folder) / "results.jsonl")
    except ValueError as err:
        fail(f"{flag}: {err}")
