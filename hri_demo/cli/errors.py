"""One-line errors for the command-line entry points (no tracebacks, no usage blocks).

Every entry point imports this module before anything else of the package, so pybullet is
imported here first, with its build-time banner (printed on stderr by the C library) held back:
an error must be the only line on stderr.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from hri_demo.vocab.quiet import quiet_stderr

with quiet_stderr():
    import pybullet  # noqa: F401 - imported first for its banner; the package imports it below

from hri_demo.harness.batch import read_rows  # noqa: E402
from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS, load_checkpoint  # noqa: E402
from hri_demo.vocab.errors import CheckpointError, reason  # noqa: E402


def fail(message: str, code: int = 2) -> NoReturn:
    print(f"error: {' '.join(str(message).split())}", file=sys.stderr)
    raise SystemExit(code)


#: the second half of the interrupt line of a command that resumes (``interruptible``)
RESUMES = "what was finished is kept; the same command goes on from there"


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is (as Ctrl-C raises ``KeyboardInterrupt``)."""


def _terminated(signum, frame) -> NoReturn:
    raise Terminated


def interruptible(kept: str | None = None) -> Callable:
    """Decorates a command's ``main(argv)``: Ctrl-C (SIGINT) or SIGTERM end it with one line,
    ``error: interrupted`` and ``kept`` (what stays and how to go on), exit code 130 or 143,
    never a traceback. SIGTERM is raised like Ctrl-C, so the command's ``with`` blocks stop its
    workers (``hri_demo.vocab.processes``) and close its files before it ends."""

    def wrap(main: Callable) -> Callable:
        @functools.wraps(main)
        def run(argv=None):
            main_thread = threading.current_thread() is threading.main_thread()
            before = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
            try:
                return main(argv)
            except KeyboardInterrupt as err:
                signal_name, code = (
                    ("SIGTERM", 143) if isinstance(err, Terminated) else ("Ctrl-C", 130)
                )
                fail(f"interrupted ({signal_name})" + (f": {kept}" if kept else ""), code)
            finally:
                if main_thread:
                    signal.signal(signal.SIGTERM, before)

        return run

    return wrap


class ArgumentParser(argparse.ArgumentParser):
    """argparse with its errors as one line naming the flag (``--help`` still shows usage)."""

    def error(self, message: str) -> NoReturn:
        fail(message)

    def parse_args(self, args=None, namespace=None):
        """Also refuses an argument holding a NUL character (no path or name can; a shell
        never passes one, but ``main(argv)`` may be called with anything)."""
        for arg in sys.argv[1:] if args is None else args:
            if "\x00" in str(arg):
                fail(f"argument {str(arg)[:40]!r}: holds a NUL character")
        return super().parse_args(args, namespace)


def checkpoint_message(err: BaseException, path: Path, flag: str) -> str:
    """The one line for a checkpoint that does not load: the loader's own words where it has
    them (:class:`CheckpointError` names the file and what is wrong)."""
    if isinstance(err, CheckpointError):
        return f"{flag}: {err}"
    return f"{flag} {path}: not a readable ViLing-MMT checkpoint ({reason(err)})"


def checkpoint_or_fail(path: Path, flag: str):
    """``load_checkpoint(path)``'s model and fields, or a one-line error naming ``flag`` and the
    file (never a traceback): for the entry points that take a checkpoint by flag."""
    try:
        return load_checkpoint(Path(path))
    except CHECKPOINT_ERRORS as err:
        fail(checkpoint_message(err, path, flag))


def results_or_fail(folder: Path, flag: str = "--eval") -> list[dict]:
    """The rows of ``folder/results.jsonl`` (``evaluate``'s ``--out``; none where the file is not
    there), or a one-line error naming ``flag`` and the line that is not JSON: for the entry
    points that read an evaluation folder."""
    try:
        return read_rows(Path(folder) / "results.jsonl")
    except ValueError as err:
        fail(f"{flag}: {err}")


def warn(message: str) -> None:
    """One warning line on stderr: the command goes on."""
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def evaluation_or_fail(folder: Path, flag: str = "--eval") -> list[dict]:
    """The rows of an ``evaluate --out`` folder, for the commands that analyse one; a one-line
    error naming ``flag`` when there is no such folder, it is a file, or it holds no rows."""
    folder = Path(folder)
    if not folder.exists():
        fail(f"{flag} {folder}: no such folder")
    if not folder.is_dir():
        fail(f"{flag} {folder}: a file, not a folder (name evaluate's --out folder)")
    if not (folder / "results.jsonl").is_file():
        fail(f"{flag} {folder}: no results.jsonl there (not an evaluate --out folder)")
    rows = results_or_fail(folder, flag)
    if not rows:
        fail(f"{flag} {folder}: results.jsonl holds no rows yet")
    return rows


def warn_unfinished(folder: Path, flag: str = "--eval") -> None:
    """A warning line when the evaluation in ``folder`` had not finished (no ``summary.json``
    written after its last row: an interrupted or running ``evaluate``) or the last line of its
    ``results.jsonl`` is cut off: the figures then cover the episodes written so far. Called
    once every argument has been checked, so that a refusal stays the only line."""
    results, summary = Path(folder) / "results.jsonl", Path(folder) / "summary.json"
    text = results.read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if line.strip()]
    if not summary.is_file() or summary.stat().st_mtime < results.stat().st_mtime:
        warn(
            f"{flag} {folder}: its evaluate has not finished (no summary.json after the last row):"
            f" these figures cover the {len(read_rows(results))} rows written so far"
        )
    elif lines and not _is_json(lines[-1]):
        warn(f"{flag} {folder}: the last line of results.jsonl is cut off and left out")


def _is_json(line: str) -> bool:
    try:
        json.loads(line)
    except ValueError:
        return False
    return True


def folder_or_fail(folder: Path, flag: str) -> Path:
    """``folder`` created if need be and shown writable (a file is made in it and removed), or a
    one-line error naming ``flag``: call it after every other argument is checked and before
    any work, so that nothing is computed and then lost, and a bad argument leaves nothing."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        fail(f"{flag} {folder}: exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        fail(f"{flag} {folder}: cannot write there ({err.strerror or reason(err)})")
    return folder


def file_or_fail(path: Path, flag: str) -> Path:
    """``path`` shown to be a file that can be written (its folder via :func:`folder_or_fail`;
    the file itself is not created), or a one-line error naming ``flag``."""
    path = Path(path)
    if path.is_dir():
        fail(f"{flag} {path}: is a folder; name a file in it, e.g. {path / 'describe.json'}")
    if path.exists() and not os.access(path, os.W_OK):
        fail(f"{flag} {path}: the file cannot be written")
    folder_or_fail(path.parent, flag)
    return path
