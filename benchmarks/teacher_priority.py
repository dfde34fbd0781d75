"""Which oracle makes the better teacher for a learner that answers late: first or last open step.

The learned policy imitates the oracle's choices, but starts its moves a few seconds after the
oracle would (it must see the scene settle and agree with itself, ``ViLingPolicy.agree``). This
runs the oracle itself with a reaction lag (``OraclePolicy(lag_s=...)``: a step is taken only
once its window has been open that long) for each priority, on the ``val`` split, and prints the
decision counts, F1 and mean completion time per (priority, lag, waits for the intent), summed
over the episodes. ``--wait-for-intent 0,1`` also runs the teacher tried in session 12, which
takes no step of its own before the person's intent is clear (``OraclePolicy.wait_for_intent``).

    python benchmarks/teacher_priority.py [--lags 0,2.5] [--priorities first,last]
        [--wait-for-intent 0|1|0,1] [--seeds 0-7] [--split val] [--workers 2]

Session 11 (policies/README.md): with no lag both priorities score F1 1.0; at 2.5 s the last-step
teacher misses 22 of 136 windows and the first-step teacher 1. Session 12: waiting for the intent
costs the first-step teacher 0.7 s of mean completion time and no window.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from hri_demo.cli.errors import fail
from hri_demo.cli.evaluate import parse_seeds
from hri_demo.evaluation.episode import run_episode
from hri_demo.evaluation.scoring import Counts, decision_metrics
from hri_demo.evaluation.splits import SPLITS, episode_seed
from hri_demo.policies.simple import OraclePolicy
from hri_demo.tasks.loader import task_names


def one(job: tuple) -> tuple[tuple[str, float, bool], dict, float | None]:
    """((priority, lag, waits), counts, completion time s or None) of one episode."""
    priority, task, lag, wait, split, index = job
    oracle = OraclePolicy(priority=priority, lag_s=lag, wait_for_intent=wait)
    record = run_episode(task, oracle, episode_seed(split, index), split).record
    time = record["completion_time_s"] if record["completed"] else None
    return (priority, lag, wait), record["counts"], time


def parse_list(flag: str, text: str, convert, allowed=None) -> list:
    """The comma-separated values of ``flag``, converted; a one-line error if one is not."""
    try:
        values = [convert(x) for x in text.split(",")]
    except ValueError:
        values = []
    if not values or (allowed is not None and not set(values) <= set(allowed)):
        fail(f"{flag}: {text!r} is not a comma-separated list of {allowed or convert.__name__}")
    return values


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--lags", default="0,2.5", help="reaction lags, simulated s, comma-separated")
    ap.add_argument("--priorities", default="first,last", help="comma-separated: first, last")
    ap.add_argument("--wait-for-intent", default="0", help="0, 1 or 0,1 (OraclePolicy option)")
    ap.add_argument("--seeds", default="0-7", help="episode indices of the split, e.g. 0-7")
    ap.add_argument("--split", default="val", choices=SPLITS)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    lags = parse_list("--lags", args.lags, float)
    waits = [bool(w) for w in parse_list("--wait-for-intent", args.wait_for_intent, int, (0, 1))]
    priorities = parse_list("--priorities", args.priorities, str, ("first", "last"))
    seeds = parse_seeds(args.seeds)
    jobs = [
        (p, t, lag, wait, args.split, i)
        for lag in lags
        for wait in waits
        for p in priorities
        for t in task_names()
        for i in seeds
    ]
    counts: dict[tuple[str, float, bool], Counts] = {}
    times: dict[tuple[str, float, bool], list[float | None]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for key, c, t in tqdm(pool.map(one, jobs), total=len(jobs), unit="ep"):
            counts[key] = counts.get(key, Counts()) + Counts(**c)
            times.setdefault(key, []).append(t)
    print(
        "| priority | lag s | waits for intent | windows | correct | missed | early | late |"
        " wrong | F1 | mean T |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for key, c in sorted(counts.items(), key=lambda kv: (kv[0][1], kv[0][2], kv[0][0])):
        priority, lag, wait = key
        done = [t for t in times[key] if t is not None]
        mean_t = f"{sum(done) / len(done):.2f}" if len(done) == len(times[key]) else "-"
        f1 = decision_metrics(c).f1
        print(
            f"| {priority} | {lag:g} | {'yes' if wait else 'no'} | {c.opportunities} |"
            f" {c.correct} | {c.missed} | {c.too_early} | {c.late} | {c.wrong} | {f1:.3f} |"
            f" {mean_t} |"
        )


if __name__ == "__main__":
    main()
