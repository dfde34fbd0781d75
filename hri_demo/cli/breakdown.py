"""``python -m hri_demo.breakdown --eval DIR``: each policy's bad moves and missed windows per
split, task and object, from an evaluation folder (``hri_demo.harness.breakdown``); printed
as markdown and written to ``DIR/breakdown.md``, after each policy's precision, recall and F1
per split and pooled (``--exclude TASK:OBJECT``: also without that pair's windows and moves);
``--timing`` adds how long after its window opened each matched move started."""

from __future__ import annotations

import sys
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail, interruptible
from hri_demo.cli.loading import evaluation_or_fail, warn_unfinished
from hri_demo.harness.breakdown import (
    breakdown,
    facts_markdown,
    scores_markdown,
    timing_markdown,
    to_markdown,
)
from hri_demo.harness.summary import latest_rows


def _pair(text: str) -> tuple[str, str]:
    task, sep, obj = text.partition(":")
    if not (sep and task and obj):
        fail(f"--exclude {text!r}: expected TASK:OBJECT, e.g. make_tea:mug")
    return task, obj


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
    args = ap.parse_args(argv)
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
    errors = ["# Errors by task", "", *to_markdown(breakdown(rows))]
    text = "\n".join([*scores, *errors, *timing, *facts])
    (args.eval / "breakdown.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
