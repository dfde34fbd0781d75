"""The project's exception types. Library code raises them; only ``hri_demo.cli`` turns them into
one-line messages and exit codes.

Each message is one line that names the file, field or flag at fault, ready to print after
``error:``.
"""

from __future__ import annotations


class HriError(Exception):
    """Bad input or a state the user can fix, with a one-line message naming what is at fault."""


class TrainingError(HriError):
    """Training cannot go on: its data, its output file or a flag does not fit the recipe."""


class EvaluationError(HriError):
    """An evaluation folder or its arguments cannot be used."""


class DataError(HriError):
    """Training data cannot be generated: a flag, the task files or the output folder's episodes
    do not fit."""


class CheckpointError(HriError):
    """A file is not a usable ViLing-MMT checkpoint: not a torch file, refused by
    ``weights_only``, or a structure, config, vocabulary, prior or weight that does not fit."""


def reason(err: BaseException) -> str:
    """The first non-empty line of an exception's message, after its type (torch's unpickling
    errors run to a dozen lines): for one-line messages that quote a library's error."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__
