"""``python -m hri_demo.breakdown --eval DIR``: each policy's bad moves and missed windows per
split, task and object, from an evaluation folder (``hri_demo.harness.breakdown``); printed
as markdown and written to ``DIR/breakdown.md``, after each policy's precision, recall and F1
per split and pooled (``--exclude TASK:OBJECT``: also without that pair's windows and moves);
``--timing`` adds how long after its window opened each matched move started; ``--wrong``
sorts the wrong moves by what they did against their task's steps: the person's own step, a
step asked for, a helpable object taken elsewhere, an object the task does not use (each row's
task file is found by its SHA-256 among ``tasks/``, the generated library, and ``--tasks``)."""

from __future__ import annotations

import sys
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail, interruptible
from hri_demo.cli.loading import evaluation_or_fail, warn_unfinished
from hri_demo.harness.breakdown import (
    breakdown,
    facts_markdown,
    scores_markdown,
    tasks_by_digest,
    timing_markdown,
    to_markdown,
    wrong_markdown,
)
from hri_demo.harness.summary import latest_rows
from hri_demo.tasks.generator import LIBRARY_DIR
from hri_demo.tasks.loader import added_task_files, user_path
from hri_demo.tasks.schema import TaskFileError
from hri_demo.vocab.paths import TASKS_DIR


def _pair(text: str) -> tuple[str, str]:
    task, sep, obj = text.partition(":")
    if not (sep and task and obj):
        fail(f"--exclude {text!r}: expected TASK:OBJECT, e.g. make_tea:mug")
    return task, obj


def _task_files(text: str | None) -> list[Path]:
    """``tasks/``'s and the library's task files, the registry's added ones, and those of
    ``--tasks`` (comma-separated files and folders of them)."""
    files = [*TASKS_DIR.glob("*.toml"), *LIBRARY_DIR.glob("*.toml"), *added_task_files()]
    for part in filter(None, (p.strip() for p in (text or "").split(","))):
        try:
            path = user_path(part)
        except TaskFileError as err:
            fail(f"--tasks: {err}")
        if path.is_dir():
            files += sorted(path.glob("*.toml"))
        elif path.is_file():
            files.append(path)
        else:
            fail(f"--tasks {part}: no such task file or folder")
    return files


@interruptible()
def main(argv=None) -> int:
    ap = ArgumentParser(prog="python -m hri_demo.breakdown", description=__doc__)
    ap.add_argument("--eval", type=Path, required=True, help="a folder evaluate wrote")
    ap.add_argument("--policy", help="only policies whose name contains this")
    ap.add_argument(
        "--exclude",
        action="append",
        default=[],
        metavar="TASK:OBJECT",
        help="also score without this task's windows and moves of this object (repeatable)",
    )
    ap.add_argument(
        "--timing",
        action="store_true",
        help="also tabulate each matched move's lead after its window opened (s)",
    )
    ap.add_argument(
        "--facts",
        action="store_true",
        help="also tabulate the description facts by kind: at (what is on which place), person,"
        " robot, intent",
    )
    ap.add_argument(
        "--wrong",
        action="store_true",
        help="also sort the wrong moves by what they did against their task's steps",
    )
    ap.add_argument(
        "--tasks",
        metavar="FILES",
        help="with --wrong: task files or folders outside tasks/ that the rows ran"
        " (comma-separated)",
    )
    args = ap.parse_args(argv)
    if args.tasks and not args.wrong:
        fail("--tasks: only with --wrong (the task files its moves are sorted against)")
    exclude = frozenset(_pair(e) for e in args.exclude)
    rows = latest_rows(evaluation_or_fail(args.eval))
    if args.policy:
        there = sorted({r["policy"] for r in rows})
        rows = [r for r in rows if args.policy in r["policy"]]
        if not rows:
            known = ", ".join(there)
            fail(f"--policy {args.policy}: no rows of it in {args.eval} (there: {known})")
    warn_unfinished(args.eval)
    scores = ["# Decision metrics", "", *scores_markdown(rows, exclude), ""]
    timing = ["", "# Move timing", "", *timing_markdown(rows)] if args.timing else []
    facts = ["", "# Description facts by kind", "", *facts_markdown(rows)] if args.facts else []
    wrong = []
    if args.wrong:
        tasks = tasks_by_digest(_task_files(args.tasks))
        wrong = ["", "# Wrong moves by what they did", "", *wrong_markdown(rows, tasks)]
    errors = ["# Errors by task", "", *to_markdown(breakdown(rows))]
    text = "\n".join([*scores, *errors, *timing, *facts, *wrong])
    (args.eval / "breakdown.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
