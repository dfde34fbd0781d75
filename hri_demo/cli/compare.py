"""``python -m hri_demo.compare --eval DIR --policies A,B``: how far apart two policies'
proactive F1 is on the episodes both ran, with the 95 % interval of the gap over paired
resamplings of those episodes (``hri_demo.harness.paired``), per split; printed as markdown.
``--eval`` may be given more than once (rows of several evaluation folders, e.g. a new file's
and the shipped pair's); where an episode's row is in more than one, the last folder's counts."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hri_demo.cli.errors import ArgumentParser, fail, interruptible
from hri_demo.cli.loading import evaluation_or_fail, warn_unfinished
from hri_demo.harness.paired import paired_gap, shared_episodes
from hri_demo.harness.summary import latest_rows
from hri_demo.scoring.splits import EPISODE_SPLITS


def _rows(folders: list[Path]) -> list[dict]:
    rows = []
    for folder in folders:
        rows += evaluation_or_fail(folder)
    return latest_rows(rows)


@interruptible()
def main(argv=None) -> int:
    ap = ArgumentParser(prog="python -m hri_demo.compare", description=__doc__)
    ap.add_argument("--eval", type=Path, action="append", required=True, metavar="DIR")
    ap.add_argument("--policies", required=True, help="A,B: the gap is A's F1 minus B's")
    ap.add_argument(
        "--split",
        help="comma-separated (default: every split on which both policies ran)",
    )
    ap.add_argument("--resamples", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=0, help="of the resampling")
    args = ap.parse_args(argv)
    names = args.policies.split(",")
    if len(names) != 2 or not all(names):
        fail(f"--policies {args.policies!r}: expected two names, A,B")
    if names[0] == names[1]:
        fail(f"--policies {args.policies}: the same policy twice; name two, A,B")
    if args.resamples < 100:
        fail("--resamples: must be at least 100")
    rows = _rows(args.eval)
    a, b = names
    if args.split is None:
        both = [sp for sp in EPISODE_SPLITS if shared_episodes(rows, a, b, sp)[0]]
        if not both:
            there = sorted({r["policy"] for r in rows})
            fail(f"--policies {args.policies}: no split on which both ran (there: {there})")
        args.split = ",".join(both)
    unknown = [sp for sp in args.split.split(",") if sp not in EPISODE_SPLITS]
    if unknown:
        fail(f"--split: unknown {', '.join(unknown)} (known: {', '.join(EPISODE_SPLITS)})")
    lines = [
        f"F1 gap of `{a}` (A) minus `{b}` (B), paired bootstrap over shared episodes"
        f" ({args.resamples} resamples, seed {args.seed})",
        "",
        "| split | episodes | F1 A | F1 B | gap | 95 % interval | resamples with A ≤ B |",
        "|---|---|---|---|---|---|---|",
    ]
    rng = np.random.default_rng(args.seed)
    for split in args.split.split(","):
        rows_a, rows_b = shared_episodes(rows, a, b, split)
        if not rows_a:
            known = sorted({r["policy"] for r in rows if r["split"] == split})
            fail(f"--policies {args.policies}: no {split} episodes of both (there: {known})")
        g = paired_gap(rows_a, rows_b, rng, args.resamples)
        lines.append(
            f"| {split} | {g.episodes} | {g.f1_a:.3f} | {g.f1_b:.3f} | {g.gap:+.3f}"
            f" | {g.low:+.3f} to {g.high:+.3f} | {g.share_not_above:.3f} |"
        )
    for folder in args.eval:
        warn_unfinished(folder)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
