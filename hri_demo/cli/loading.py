"""One-line errors for what the commands load: checkpoints and evaluation folders.

Apart from :mod:`hri_demo.cli.errors` because these bring torch and the policies (about 6 s of a
start on 2 cores), which ``tasks check``, ``--help`` and a refused flag do not need.
"""

from __future__ import annotations

import json
from pathlib import Path

from hri_demo.cli.errors import fail, warn
from hri_demo.harness.batch import read_rows
from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS, load_checkpoint
from hri_demo.vocab.errors import CheckpointError, reason


def checkpoint_message(err: BaseException, path: Path, flag: str) -> str:
    """The one line for a checkpoint that does not load, ``FLAG FILE: what is wrong``: the
    loader's own words where it has them (:class:`CheckpointError` names the file first)."""
    if isinstance(err, CheckpointError):
        text, head = str(err), f"{path}: "
        return f"{flag} {text}" if text.startswith(head) else f"{flag} {head}{text}"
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
    torn = bool(lines) and not _is_json(lines[-1])  # read_rows leaves such a last line out
    if not summary.is_file() or summary.stat().st_mtime < results.stat().st_mtime:
        warn(
            f"{flag} {folder}: its evaluate has not finished (no summary.json after the last row):"
            f" these figures cover the {len(lines) - torn} rows written so far"
        )
    elif torn:
        warn(f"{flag} {folder}: the last line of results.jsonl is cut off and left out")


def _is_json(line: str) -> bool:
    try:
        json.loads(line)
    except ValueError:
        return False
    return True
