"""``python -m hri_demo.breakdown --eval DIR``: each policy's bad moves and missed windows per
split, task and object, from an evaluation folder (``hri_demo.evaluation.breakdown``); printed
as markdown and written to ``DIR/breakdown.md``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hri_demo.cli.errors import fail
from hri_demo.evaluation.batch import read_rows
from hri_demo.evaluation.breakdown import breakdown, to_markdown
from hri_demo.evaluation.summary import latest_rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hri_demo.breakdown", description=__doc__)
    ap.add_argument("--eval", type=Path, required=True, help="a folder evaluate wrote")
    ap.add_argument("--policy", help="only policies whose name contains this")
    args = ap.parse_args(argv)
    try:
        rows = latest_rows(read_rows(args.eval / "results.jsonl"))
    except ValueError as err:
        fail(f"--eval: {err}")
    if args.policy:
        rows = [r for r in rows if args.policy in r["policy"]]
    if not rows:
        fail(f"--eval {args.eval}: no results.jsonl rows (for --policy {args.policy})")
    text = "\n".join(["# Errors by task", "", *to_markdown(breakdown(rows))])
    (args.eval / "breakdown.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
