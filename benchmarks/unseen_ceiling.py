"""The highest proactive F1 an observer can expect on tasks it never saw (issue #33's target).

For every task of the generated library's task splits it counts the (object, place) pairs each
helpable step's role leaves open and gives two ceilings of expected F1 over the split
(:mod:`hri_demo.tasks.ceiling`, under the uniform reading, which grants the observer the
activity, which steps are helpable and every other step): one guess per helpable step, the
likeliest; and the best fixed choice of any number of guesses. The grammar fixes each helpable
step's object and place by the activity, so on the library both are 1.000 (one pair per step);
a grammar change that leaves a pair open shows here. Beside them, the issue's target (0.85).
``--tasks`` files (default: the two hand-written ones of ``examples/tasks/``) get the same
figures under the grammar's prior, read by their opening step's family: what an observer that
learnt only the grammar may expect of them, not a ceiling (a file is written, not drawn); one
whose helpable step no role of that family can draw is listed with that step.

    python benchmarks/unseen_ceiling.py [--tasks FILE,...] [--draws 6000] [--seed 0]
        [--out runs/unseen_ceiling.json]

``--draws`` fresh tasks of the grammar measure how far its draws are from the uniform reading
(:func:`hri_demo.tasks.ceiling.draw_check`). Counting only, no simulator: about 10 s.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np

from hri_demo.cli.errors import ArgumentParser, fail
from hri_demo.scoring.splits import TASK_SPLITS, library_files
from hri_demo.tasks.ceiling import best_f1, draw_check, guess_odds, one_guess_f1
from hri_demo.tasks.loader import TaskFileError, load_task
from hri_demo.vocab.paths import ROOT, shown

TARGET = 0.85  # issue #33: F1 on the unseen split and on hand-written task files
EXAMPLES = (ROOT / "examples/tasks/warm_milk.toml", ROOT / "examples/tasks/jam_sandwich.toml")


def row(name: str, paths) -> dict:
    odds, outside = [], []
    for path in paths:
        try:
            task = load_task(Path(path))
        except TaskFileError as err:
            fail(f"--tasks: {err}")
        try:
            odds.append(guess_odds(task))
        except ValueError as err:  # a step no role of the grammar draws
            outside.append(str(err))
    pairs = Counter(m for o in odds for m in o.pairs)
    out = {"tasks": name, "files": len(odds), "outside_grammar": outside}
    if odds:
        out |= {
            "helpable_steps": sum(o.opportunities for o in odds),
            "pairs_per_step": {str(k): pairs[k] for k in sorted(pairs)},
            "one_guess_f1": round(one_guess_f1(odds), 3),
            "best_f1": round(best_f1(odds), 3),
        }
    return out


def main(argv=None) -> int:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default=",".join(map(str, EXAMPLES)), help="task files (paths)")
    ap.add_argument("--draws", type=int, default=6000, help="fresh draws checking the reading")
    ap.add_argument("--seed", type=int, default=0, help="of the fresh draws")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "unseen_ceiling.json")
    args = ap.parse_args(argv)
    rows = [row(f"library {s}", library_files(s)) for s in TASK_SPLITS]
    rows += [row(shown(Path(p)), [Path(p)]) for p in filter(None, args.tasks.split(","))]
    columns = ("tasks", "files", "helpable steps", "pairs left per step (1/2/3/4)", "one guess")
    print("| " + " | ".join((*columns, "best", "target")) + " |")
    print("|---" * (len(columns) + 2) + "|")
    for r in rows:
        if "best_f1" not in r:
            print(f"| {r['tasks']} | outside the grammar: {'; '.join(r['outside_grammar'])} ||||||")
            continue
        hist = "/".join(str(r["pairs_per_step"].get(str(k), 0)) for k in range(1, 5))
        print(
            f"| {r['tasks']} | {r['files']} | {r['helpable_steps']} | {hist} |"
            f" {r['one_guess_f1']:.3f} | {r['best_f1']:.3f} | {TARGET:.2f} |"
        )
    check = {}
    if args.draws > 0:
        uniform, mode, steps = draw_check(np.random.default_rng(args.seed), args.draws)
        check = {"draws": args.draws, "helpable_steps": steps, "uniform": uniform, "mode": mode}
        print(
            f"{args.draws} fresh draws ({steps} helpable steps): one guess by the uniform reading"
            f" {uniform:.3f}, the likeliest pair of each group counted on the draws {mode:.3f}"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    blob = {"target": TARGET, "rows": rows, "draw_check": check}
    args.out.write_text(json.dumps(blob, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
