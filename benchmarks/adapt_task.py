"""Teaching the shipped model a new task: how long ``train --adapt`` takes and what it gains.

1. ``python -m hri_demo.train --adapt CKPT --tasks FILE --out OUT`` (default options), timed, on
   a task file no training run saw (default: ``examples/tasks/warm_milk.toml``).
2. The new task's ``--split`` (``--seeds`` episodes) with the checkpoint before and after, and the
   six shipped tasks' same split (``--shipped-seeds`` episodes each) before and after, side by
   side: proactive F1 of each, and the shipped tasks' drop. ``--split test`` (the default) gives
   the figures to report; choose adapt options on ``--split val`` (the val paraphrases and seeds)
   or ``val_noisy`` (the same with speech noise); ``test_noisy`` reports under noise.
   ``--no-adapt`` evaluates an ``--out`` folder's checkpoints again (another split) without
   training them again. ``--adapt-seeds N`` fine-tunes with seeds 0..N-1 (the episodes are
   generated once) and reports each seed and the mean ± sd: the figures of the recipe, not of
   one draw. A seed whose checkpoint ``--out`` holds already is not adapted again (its time is
   the one its run recorded), so a larger ``--adapt-seeds`` adds seeds to a folder.

Targets (issue #33): adapting takes <= 15 min on 2 cores; F1 >= 0.95 on the new task's test
seeds; F1 on the shipped tasks drops by <= 0.01.

    python benchmarks/adapt_task.py [--task examples/tasks/warm_milk.toml] [--seeds 8]
        [--shipped-seeds 4] [--adapt-seeds 1] [--split test] [--checkpoint policies/vilingmmt.pt]
        [--out runs/adapt-bench] [--no-adapt] [-- TRAIN OPTIONS...]

Options after ``--`` go to ``train --adapt`` (``-- --epochs 6``).
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, counts_or_fail, fail, folder_or_fail
from hri_demo.cli.loading import checkpoint_or_fail
from hri_demo.harness.batch import Job, run_jobs
from hri_demo.model.vilingmmt import load_checkpoint
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.tasks.loader import add_task_file, scan_tasks
from hri_demo.tasks.schema import TaskFileError
from hri_demo.training.adapt import FINE_TUNED
from hri_demo.vocab.paths import POLICIES_DIR, ROOT, TASKS_DIR


def f1(rows: list[dict]) -> float:
    return decision_metrics(Counts.of_rows(r for r in rows if r["status"] == "ok")).f1 or 0.0


def evaluate(policy: str, tasks: list[str], split: str, seeds: int, results: Path) -> list[dict]:
    jobs = [Job(t, policy, split, i) for t in tasks for i in range(seeds)]
    try:
        rows = run_jobs(jobs, results, workers=2)
    except ValueError as err:  # a broken results file, or rows of another checkpoint
        fail(str(err))
    keys = {j.key() for j in jobs}
    return [r for r in rows if (r["split"], r["task"], r["policy"], r["seed"]) in keys]


def seed_file(out: Path, seed: int, copy: bool = True) -> Path:
    """The adapted checkpoint of ``seed``: ``OUT/adapted.pt`` for 0, ``OUT/adapted-sS.pt`` else.
    With ``copy``, a later seed's data folder starts as a copy of seed 0's episodes (they do not
    depend on the seed), so only the fine-tuning runs again."""
    path = out / ("adapted.pt" if seed == 0 else f"adapted-s{seed}.pt")
    first, work = out / "adapted.adapt", path.with_suffix(".adapt")
    if copy and seed and first.is_dir() and not work.exists():
        shutil.copytree(first, work, ignore=shutil.ignore_patterns(*FINE_TUNED))
    return path


def spread(values: list[float]) -> str:
    """``mean ± sd`` (sample standard deviation; the mean alone for one value)."""
    if len(values) == 1:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def _earlier_seeds(path: Path) -> list[dict]:
    """The seeds of an earlier run's summary at ``path`` (none when it is missing or unreadable):
    a seed adapted before keeps the time it was measured at."""
    try:
        return list(json.loads(path.read_text())["seeds"])
    except (OSError, ValueError, KeyError, TypeError):
        return []


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", type=Path, default=ROOT / "examples" / "tasks" / "warm_milk.toml")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--shipped-seeds", type=int, default=4)
    ap.add_argument("--adapt-seeds", type=int, default=1, help="fine-tuning seeds 0..N-1")
    ap.add_argument("--checkpoint", type=Path, default=POLICIES_DIR / "vilingmmt.pt")
    ap.add_argument("--split", choices=("test", "val", "test_noisy", "val_noisy"), default="test")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "adapt-bench")
    ap.add_argument("--no-adapt", action="store_true", help="evaluate --out's checkpoints again")
    ap.add_argument("train_options", nargs="*", help="after --: options of train --adapt")
    args = ap.parse_args(argv)
    counts = {"--seeds": args.seeds, "--shipped-seeds": args.shipped_seeds}
    counts_or_fail({**counts, "--adapt-seeds": args.adapt_seeds})
    checkpoint_or_fail(args.checkpoint, "--checkpoint")
    missing = [seed_file(args.out, s, copy=False) for s in range(args.adapt_seeds)]
    missing = [p for p in missing if not p.is_file()]
    try:  # the task file first: a bad one leaves no --out folder behind
        new = add_task_file(args.task).name
    except TaskFileError as err:
        fail(f"--task: {err}")
    if args.no_adapt and missing:
        fail(f"--no-adapt: {missing[0]} is missing: run that seed without --no-adapt first")
    folder_or_fail(args.out, "--out")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    shipped = list(scan_tasks(TASKS_DIR).tasks)
    results = args.out / f"results-{args.split}.jsonl"

    def scores(policy: str) -> tuple[float, float]:
        return (
            f1(evaluate(policy, [new], args.split, args.seeds, results)),
            f1(evaluate(policy, shipped, args.split, args.shipped_seeds, results)),
        )

    before = "vilingmmt"
    if args.checkpoint != POLICIES_DIR / "vilingmmt.pt":
        before = f"vilingmmt={args.checkpoint}"
    b_new, b_old = scores(before)
    summary_file = args.out / f"adapt_task-{args.split}.json"
    timed = {r["seed"]: r for r in _earlier_seeds(summary_file)}
    runs = []
    for seed in range(args.adapt_seeds):
        adapted = seed_file(args.out, seed, copy=not args.no_adapt)
        done = adapted.is_file()  # written last: a finished run
        earlier = timed.get(seed, {}) if done else {}
        command = [sys.executable, "-m", "hri_demo.train", "--adapt", str(args.checkpoint)]
        command += ["--tasks", str(args.task), "--out", str(adapted), "--seed", str(seed)]
        command += args.train_options
        if done:  # run again it would be rewritten, and its rows would be of another file
            print(f"seed {seed}: {adapted} is there already, not adapted again")
            minutes = earlier.get("adapt_minutes")
        else:  # (--no-adapt refused a missing one above)
            print(" ".join(command[1:]))
            t0 = time.perf_counter()
            subprocess.run(command, check=True)
            minutes = (time.perf_counter() - t0) / 60
        extra = load_checkpoint(adapted)[1]["extra"]
        seconds = earlier.get("adapt_seconds") or extra.get("adapt_seconds")
        print(f"seed {seed}: adapt options {extra.get('adapt_options')}")
        wall = "not timed in this run" if minutes is None else f"{minutes:.1f} min wall"
        print(f"seed {seed}: adapt {wall} ({seconds} s inside train --adapt)  target <= 15 min")
        a_new, a_old = scores(f"vilingmmt={adapted}")
        print(
            f"seed {seed}: new task {new} F1 {a_new:.3f}; shipped tasks {a_old:.3f},"
            f" drop {b_old - a_old:+.3f}"
        )
        runs.append({"seed": seed, "adapt_minutes": minutes, "adapt_seconds": seconds})
        runs[-1] |= {"new": a_new, "shipped": a_old, "drop": b_old - a_old}
    after = [r["new"] for r in runs]
    drops = [r["drop"] for r in runs]
    label = f"{len(runs)} fine-tuning seed{'s' * (len(runs) > 1)}"
    print(
        f"new task {new}, {args.split} split, {args.seeds} seeds: F1 before {b_new:.3f}, after"
        f" {spread(after)} ({label})  target >= 0.95"
    )
    print(
        f"shipped tasks, {args.split} split, {args.shipped_seeds} seeds each: F1 before"
        f" {b_old:.3f}, after {spread([r['shipped'] for r in runs])}, drop {spread(drops)}"
        "  target <= 0.01"
    )
    summary = {"split": args.split, "before": {"new": b_new, "shipped": b_old}, "seeds": runs}
    if len(runs) == 1:  # the one-seed form of earlier runs
        summary |= {k: runs[0][k] for k in ("adapt_minutes", "adapt_seconds")}
        summary |= {"new": [b_new, runs[0]["new"]], "shipped": [b_old, runs[0]["shipped"]]}
    summary_file.write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
