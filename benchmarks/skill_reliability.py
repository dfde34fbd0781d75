"""Skill reliability: how often the robot's pick-and-place succeeds, and why it fails.

Runs ``--policies`` (default: the oracle and the learned ``vilingmmt``) on the six shipped tasks
over ``--splits`` (default: test and shifted), ``--seeds`` episodes per task and split, on the
process backend (``--workers``), and prints per policy and split:

- execution success as the summary reports it (SPEC §6: correct interventions whose skill
  succeeded, over correct interventions; a skill still running when the episode ends is left out
  of both, as the summary does), and beside it with those ``unfinished`` skills counted as
  failures;
- every failed skill: its reason (``no_contact``, ``slipped``, ``blocked``, ``obstructed``,
  ``unreachable``, ``held_by_person``), counted per object and per destination place.

Targets: execution success >= 0.99 for the oracle, >= 0.98 for the learned policy.

``--eval DIR`` reads the episodes from an evaluation folder (``python -m hri_demo.evaluate
--out DIR`` over the same tasks, policies, splits and seeds) instead of running them.

    python benchmarks/skill_reliability.py [--seeds 16] [--policies oracle,vilingmmt]
        [--splits test,shifted] [--tasks make_tea,...] [--workers 2] [--out DIR | --eval DIR]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections import Counter
from pathlib import Path

from hri_demo.cli.errors import fail, results_or_fail
from hri_demo.harness.batch import Job, run_jobs
from hri_demo.harness.summary import latest_rows, row_key
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.tasks.loader import task_names


def skills(rows: list[dict]) -> list[dict]:
    """Every proactive intervention's skill in the rows: outcome, object, place, result."""
    out = []
    for row in rows:
        for iv in row["interventions"]:
            out.append(
                {
                    "outcome": iv["outcome"],
                    "object": iv["object"],
                    "place": iv["destination"],
                    "result": iv["skill_result"],
                    "episode": f"{row['task']}/{row['seed']}",
                }
            )
    return out


def report(policy: str, split: str, rows: list[dict]) -> None:
    errors = [r for r in rows if r["status"] != "ok"]
    ok = [r for r in rows if r["status"] == "ok"]
    done = sum(r["completed"] for r in ok)
    every = skills(ok)
    correct = [s for s in every if s["outcome"] == "correct"]
    results = [s["result"] for s in correct]
    metrics = decision_metrics(Counts.of_rows(ok))
    summary = metrics.execution_success  # the summary's definition (unfinished left out)
    counted = sum(r == "ok" for r in results) / len(results) if results else float("nan")
    print(
        f"{policy:>10} {split:>8}: {len(ok)} episodes ({len(errors)} errors), completed {done},"
        f" {len(every)} skills, {len(correct)} on correct interventions:"
        f" execution success {'—' if summary is None else f'{summary:.3f}'}"
        f" (with unfinished counted as failures {counted:.3f};"
        f" unfinished {results.count('unfinished')})"
    )
    tally = Counter(s["outcome"] for s in every)
    f1 = metrics.f1 or 0.0
    print(
        f"{'':>20}  outcomes: "
        + ", ".join(f"{k} {tally[k]}" for k in ("correct", "too_early", "late", "wrong"))
        + f"; F1 {f1:.3f}"
    )
    failed = [s for s in every if s["result"] not in ("ok", "unfinished")]
    if not failed:
        print(f"{'':>20}  no failed skill")
        return
    by_reason = Counter(s["result"] for s in failed)
    print(f"{'':>20}  failed skills: " + ", ".join(f"{k} {n}" for k, n in by_reason.items()))
    for key in ("object", "place"):
        table = Counter((s["result"], s[key]) for s in failed)
        cells = ", ".join(f"{r}@{v} {n}" for (r, v), n in sorted(table.items()))
        print(f"{'':>20}  per {key}: {cells}")
    for s in failed[:12]:
        print(
            f"{'':>20}    {s['episode']}: move({s['object']}, {s['place']})"
            f" [{s['outcome']}] {s['result']}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--policies", default="oracle,vilingmmt")
    ap.add_argument("--splits", default="test,shifted")
    ap.add_argument("--tasks", default=",".join(task_names()))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="keep results.jsonl here (resumable)")
    ap.add_argument("--eval", type=Path, default=None, help="read an evaluate --out folder")
    args = ap.parse_args()
    if args.eval is not None:
        from_evaluation(args)
        return
    out = args.out or Path(tempfile.mkdtemp(prefix="skill-reliability-"))
    out.mkdir(parents=True, exist_ok=True)
    tasks, splits = args.tasks.split(","), args.splits.split(",")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; results in {out}")
    for policy in args.policies.split(","):
        for split in splits:
            jobs = [Job(t, policy, split, i) for t in tasks for i in range(args.seeds)]
            t0 = time.perf_counter()
            rows = run_jobs(jobs, out / f"{policy}-{split}.jsonl", args.workers)
            minutes = (time.perf_counter() - t0) / 60
            keys = {j.key() for j in jobs}
            report(
                policy,
                split,
                [r for r in rows if row_key(r) in keys],
            )
            print(f"{'':>20}  ({minutes:.1f} min)")


def from_evaluation(args) -> None:
    """The report of every policy and split from an evaluation folder's rows."""
    by_key = {row_key(r): r for r in latest_rows(results_or_fail(args.eval, "--eval"))}
    print(f"episodes of {args.eval}")
    tasks = args.tasks.split(",")
    for policy in args.policies.split(","):
        for split in args.splits.split(","):
            jobs = [Job(t, policy, split, i) for t in tasks for i in range(args.seeds)]
            missing = [j for j in jobs if j.key() not in by_key]
            if missing:
                fail(
                    f"--eval {args.eval}: {len(missing)} of the {len(jobs)} episodes of {policy}"
                    f" on {split} are not there (first: {missing[0].task} #{missing[0].index})"
                )
            report(policy, split, [by_key[j.key()] for j in jobs])


if __name__ == "__main__":
    main()
