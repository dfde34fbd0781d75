"""Which oracle makes the better teacher for a learner that answers late: first or last open step.

The learned policy imitates the oracle's choices, but starts its moves a few seconds after the
oracle would (it must see the scene settle and agree with itself, ``ViLingPolicy.agree``). This
runs the oracle itself with a reaction lag (``OraclePolicy(lag_s=...)``: a step is taken only
once its window has been open that long) for each priority, on the ``val`` split, and prints the
decision counts, F1 and mean completion time per (priority, lag), summed over the episodes.

    python benchmarks/teacher_priority.py [--lags 0,2.5] [--seeds 0-7] [--split val] [--workers 2]

Session 11 (policies/README.md): with no lag both priorities score F1 1.0; at 2.5 s the last-step
teacher misses 22 of 136 windows and the first-step teacher 1.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from hri_demo.cli.evaluate import parse_seeds
from hri_demo.evaluation.episode import run_episode
from hri_demo.evaluation.scoring import Counts, decision_metrics
from hri_demo.evaluation.splits import episode_seed
from hri_demo.policies.simple import OraclePolicy
from hri_demo.tasks.loader import task_names


def one(job: tuple[str, str, float, str, int]) -> tuple[str, float, dict, float | None]:
    """(priority, lag, counts, completion time s or None) of one episode."""
    priority, task, lag, split, index = job
    oracle = OraclePolicy(priority=priority, lag_s=lag)
    record = run_episode(task, oracle, episode_seed(split, index), split).record
    time = record["completion_time_s"] if record["completed"] else None
    return priority, lag, record["counts"], time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--lags", default="0,2.5", help="reaction lags, simulated s, comma-separated")
    ap.add_argument("--seeds", default="0-7", help="episode indices of the split, e.g. 0-7")
    ap.add_argument("--split", default="val")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    lags = [float(x) for x in args.lags.split(",")]
    jobs = [
        (p, t, lag, args.split, i)
        for lag in lags
        for p in ("first", "last")
        for t in task_names()
        for i in parse_seeds(args.seeds)
    ]
    counts: dict[tuple[str, float], Counts] = {}
    times: dict[tuple[str, float], list[float | None]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for priority, lag, c, t in tqdm(pool.map(one, jobs), total=len(jobs), unit="ep"):
            counts[(priority, lag)] = counts.get((priority, lag), Counts()) + Counts(**c)
            times.setdefault((priority, lag), []).append(t)
    print("| priority | lag s | windows | correct | missed | early | late | wrong | F1 | mean T |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (priority, lag), c in sorted(counts.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        done = [t for t in times[(priority, lag)] if t is not None]
        mean_t = f"{sum(done) / len(done):.2f}" if len(done) == len(times[(priority, lag)]) else "-"
        f1 = decision_metrics(c).f1
        print(
            f"| {priority} | {lag:g} | {c.opportunities} | {c.correct} | {c.missed} |"
            f" {c.too_early} | {c.late} | {c.wrong} | {f1:.3f} | {mean_t} |"
        )


if __name__ == "__main__":
    main()
