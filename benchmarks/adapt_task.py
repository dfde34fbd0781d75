"""Teaching the shipped model a new task: how long ``train --adapt`` takes and what it gains.

1. ``python -m hri_demo.train --adapt CKPT --tasks FILE --out OUT`` (default options), timed, on
   a task file no training run saw (default: ``examples/tasks/warm_milk.toml``).
2. The new task's ``--split`` (``--seeds`` episodes) with the checkpoint before and after, and the
   six shipped tasks' same split (``--shipped-seeds`` episodes each) before and after, side by
   side: proactive F1 of each, and the shipped tasks' drop. ``--split test`` (the default) gives
   the figures to report; choose adapt options on ``--split val`` (the val paraphrases and seeds)
   or ``val_noisy`` (the same with speech noise); ``test_noisy`` reports under noise.
   ``--no-adapt`` evaluates an ``--out`` folder's checkpoint again (another split) without
   training it again.

Targets (issue #33): adapting takes <= 15 min on 2 cores; F1 >= 0.95 on the new task's test
seeds; F1 on the shipped tasks drops by <= 0.01.

    python benchmarks/adapt_task.py [--task examples/tasks/warm_milk.toml] [--seeds 8]
        [--shipped-seeds 4] [--split test] [--checkpoint policies/vilingmmt.pt]
        [--out runs/adapt-bench] [--no-adapt] [-- TRAIN OPTIONS...]

Options after ``--`` go to ``train --adapt`` (``-- --epochs 6``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from hri_demo.harness.batch import Job, run_jobs
from hri_demo.model.vilingmmt import load_checkpoint
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.tasks.loader import add_task_file, scan_tasks
from hri_demo.vocab.paths import POLICIES_DIR, ROOT, TASKS_DIR


def f1(rows: list[dict]) -> float:
    counts = sum((Counts(**r["counts"]) for r in rows if r["status"] == "ok"), Counts())
    return decision_metrics(counts).f1 or 0.0


def evaluate(policy: str, tasks: list[str], split: str, seeds: int, results: Path) -> list[dict]:
    jobs = [Job(t, policy, split, i) for t in tasks for i in range(seeds)]
    rows = run_jobs(jobs, results, workers=2)
    keys = {j.key() for j in jobs}
    return [r for r in rows if (r["split"], r["task"], r["policy"], r["seed"]) in keys]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", type=Path, default=ROOT / "examples" / "tasks" / "warm_milk.toml")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--shipped-seeds", type=int, default=4)
    ap.add_argument("--checkpoint", type=Path, default=POLICIES_DIR / "vilingmmt.pt")
    ap.add_argument("--split", choices=("test", "val", "test_noisy", "val_noisy"), default="test")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "adapt-bench")
    ap.add_argument("--no-adapt", action="store_true", help="evaluate --out's checkpoint again")
    ap.add_argument("train_options", nargs="*", help="after --: options of train --adapt")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    adapted = args.out / "adapted.pt"
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    command = [sys.executable, "-m", "hri_demo.train", "--adapt", str(args.checkpoint)]
    command += ["--tasks", str(args.task), "--out", str(adapted), *args.train_options]
    minutes = None
    if not args.no_adapt:
        print(" ".join(command[1:]))
        t0 = time.perf_counter()
        subprocess.run(command, check=True)
        minutes = (time.perf_counter() - t0) / 60
    extra = load_checkpoint(adapted)[1]["extra"]
    seconds = extra.get("adapt_seconds")
    print(f"adapt options {extra.get('adapt_options')}")
    wall = "not timed (--no-adapt)" if minutes is None else f"{minutes:.1f} min wall"
    print(f"adapt: {wall} ({seconds} s inside train --adapt)  target <= 15 min")
    new = add_task_file(args.task).name
    shipped = list(scan_tasks(TASKS_DIR).tasks)
    results = args.out / f"results-{args.split}.jsonl"
    table = {}
    for label, policy in (("before", "vilingmmt"), ("after", f"vilingmmt={adapted}")):
        if label == "before" and args.checkpoint != POLICIES_DIR / "vilingmmt.pt":
            policy = f"vilingmmt={args.checkpoint}"
        table[label] = (
            f1(evaluate(policy, [new], args.split, args.seeds, results)),
            f1(evaluate(policy, shipped, args.split, args.shipped_seeds, results)),
        )
    (b_new, b_old), (a_new, a_old) = table["before"], table["after"]
    print(
        f"new task {new}, {args.split} split, {args.seeds} seeds: F1 before {b_new:.3f}, after"
        f" {a_new:.3f}  target >= 0.95"
    )
    print(
        f"shipped tasks, {args.split} split, {args.shipped_seeds} seeds each:"
        f" F1 before {b_old:.3f}, after {a_old:.3f}, drop {b_old - a_old:+.3f}  target <= 0.01"
    )
    summary = {"split": args.split, "adapt_minutes": minutes, "adapt_seconds": seconds}
    summary |= {"new": [b_new, a_new], "shipped": [b_old, a_old]}
    (args.out / f"adapt_task-{args.split}.json").write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
