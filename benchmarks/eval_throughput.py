"""Evaluation throughput: episodes per minute with 1 and 2 workers, and their ratio.

Runs the same small evaluation (``--tasks``, oracle and none, ``--seeds``) into two fresh
folders, once with one worker and once with two, side by side in this process's run.

    python benchmarks/eval_throughput.py [--tasks make_tea,pour_juice] [--seeds 0-1]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hri_demo.cli.evaluate import parse_seeds
from hri_demo.harness.batch import Job, run_jobs


def rate(jobs, workers: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rows = run_jobs(jobs, Path(tmp) / "results.jsonl", workers)
        minutes = (time.perf_counter() - t0) / 60
    assert all(r["status"] == "ok" for r in rows)
    return len(rows) / minutes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="make_tea,pour_juice")
    ap.add_argument("--seeds", default="0-1")
    args = ap.parse_args()
    jobs = [
        Job(t, p, "test", i)
        for t in args.tasks.split(",")
        for i in parse_seeds(args.seeds)
        for p in ("oracle", "none")
    ]
    one, two = rate(jobs, 1), rate(jobs, 2)
    print(
        f"{len(jobs)} episodes: {one:.1f} episodes/min with 1 worker, {two:.1f} with 2 workers,"
        f" ratio {two / one:.2f}"
    )


if __name__ == "__main__":
    main()
