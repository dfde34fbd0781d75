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

A figure with nothing to divide by (no skill, no episode) shows as ``—``.

Targets: execution success >= 0.99 for the oracle, >= 0.98 for the learned policy.

``--out DIR`` keeps the episodes, one file per policy and split (``DIR/POLICY-SPLIT.jsonl``, e.g.
``oracle-test.jsonl``): the same command again runs only what is not there yet. ``--eval DIR``
reads the episodes from an evaluation folder (``python -m hri_demo.evaluate --out DIR`` over the
same tasks, policies, splits and seeds) instead of running them.

    python benchmarks/skill_reliability.py [--seeds 16] [--policies oracle,vilingmmt]
        [--splits test,shifted] [--tasks make_tea,...] [--workers 2] [--out DIR | --eval DIR]
"""

from __future__ import annotations

import os
import tempfile
import time
from collections import Counter
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail, folder_or_fail
from hri_demo.cli.evaluate import MAX_PROCESSES, parse_list, parse_policies
from hri_demo.cli.loading import results_or_fail
from hri_demo.cli.tasks import resolve_tasks, scan_or_fail
from hri_demo.harness.batch import Job, check_checkpoints, check_tasks, read_rows, run_jobs
from hri_demo.harness.summary import latest_rows, row_key
from hri_demo.policies.options import UnknownPolicyError
from hri_demo.policies.registry import make_policy
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.scoring.splits import EPISODE_SPLITS, SEEDS_PER_SPLIT


def share(value: float | None) -> str:
    """A ratio with three decimals, or ``—`` where it is undefined (nothing to divide by)."""
    return "—" if value is None else f"{value:.3f}"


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
    counted = sum(r == "ok" for r in results) / len(results) if results else None
    print(
        f"{policy:>10} {split:>8}: {len(ok)} episodes ({len(errors)} errors), completed {done},"
        f" {len(every)} skills, {len(correct)} on correct interventions:"
        f" execution success {share(summary)}"
        f" (with unfinished counted as failures {share(counted)};"
        f" unfinished {results.count('unfinished')})"
    )
    tally = Counter(s["outcome"] for s in every)
    print(
        f"{'':>20}  outcomes: "
        + ", ".join(f"{k} {tally[k]}" for k in ("correct", "too_early", "late", "wrong"))
        + f"; F1 {share(metrics.f1 if ok else None)}"  # no F1 of no episode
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


def results_file(out: Path, policy: str, split: str) -> Path:
    """``OUT/POLICY-SPLIT.jsonl`` (a ``/`` of a policy's checkpoint path written as ``_``)."""
    return out / f"{policy.replace('/', '_')}-{split}.jsonl"


def jobs_of(policy: str, split: str, tasks: list[str], seeds: int) -> list[Job]:
    return [Job(t, policy, split, i) for t in tasks for i in range(seeds)]


def parse(argv=None):
    """The arguments, each checked: a one-line error naming the flag at fault, before any work."""
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=16, help="episodes 0..N-1 of each task and split")
    ap.add_argument("--policies", default="oracle,vilingmmt", help="comma-separated, or all")
    ap.add_argument(
        "--splits", default="test,shifted", help=f"comma-separated: {', '.join(EPISODE_SPLITS)}"
    )
    ap.add_argument(
        "--tasks",
        default="all",
        help="comma-separated task names or task files (PATH.toml), or all (every task of tasks/)",
    )
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    where = ap.add_mutually_exclusive_group()
    where.add_argument(
        "--out",
        type=Path,
        help="keep the episodes here, one file per policy and split (POLICY-SPLIT.jsonl, e.g."
        " oracle-test.jsonl), resumable (default: a new temporary folder)",
    )
    where.add_argument("--eval", type=Path, help="read the episodes of an evaluate --out folder")
    args = ap.parse_args(argv)
    if not 1 <= args.seeds <= SEEDS_PER_SPLIT:
        fail(f"--seeds: must be 1..{SEEDS_PER_SPLIT}, got {args.seeds}")
    if not 1 <= args.workers <= MAX_PROCESSES:
        fail(f"--workers: must be 1..{MAX_PROCESSES}, got {args.workers}")
    args.splits = list(dict.fromkeys(parse_list(args.splits, list(EPISODE_SPLITS), "--splits")))
    args.tasks = resolve_tasks(args.tasks, scan_or_fail(), "--tasks")
    args.policies = list(dict.fromkeys(parse_policies(args.policies)))
    return args


def main(argv=None) -> int:
    args = parse(argv)
    if args.eval is not None:
        from_evaluation(args)
        return 0
    for policy in args.policies:
        try:
            make_policy(policy)
        except UnknownPolicyError as err:
            fail(f"--policies: {err}")
    if args.out is None:
        out = Path(tempfile.mkdtemp(prefix="skill-reliability-"))
    else:  # a resumed folder's files are read before any work
        for policy in args.policies:
            for split in args.splits:
                path = results_file(args.out, policy, split)
                jobs = jobs_of(policy, split, args.tasks, args.seeds)
                try:
                    rows = read_rows(path)
                    check_checkpoints(jobs, rows, path)
                    check_tasks(jobs, rows, path)
                except ValueError as err:
                    fail(f"--out: {err}")
        out = folder_or_fail(args.out, "--out")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; results in {out}")
    for policy in args.policies:
        for split in args.splits:
            jobs = jobs_of(policy, split, args.tasks, args.seeds)
            t0 = time.perf_counter()
            try:
                rows = run_jobs(jobs, results_file(out, policy, split), args.workers)
            except ValueError as err:  # a file that changed since it was checked
                fail(f"--out: {err}")
            minutes = (time.perf_counter() - t0) / 60
            keys = {j.key() for j in jobs}
            report(policy, split, [r for r in rows if row_key(r) in keys])
            print(f"{'':>20}  ({minutes:.1f} min)")
    return 0


def from_evaluation(args) -> None:
    """The report of every policy and split from an evaluation folder's rows (every episode
    checked to be there before any is printed)."""
    by_key = {row_key(r): r for r in latest_rows(results_or_fail(args.eval, "--eval"))}
    reports = []
    for policy in args.policies:
        for split in args.splits:
            jobs = jobs_of(policy, split, args.tasks, args.seeds)
            missing = [j for j in jobs if j.key() not in by_key]
            if missing:
                fail(
                    f"--eval {args.eval}: {len(missing)} of the {len(jobs)} episodes of {policy}"
                    f" on {split} are not there (first: {missing[0].task} #{missing[0].index})"
                )
            reports.append((policy, split, [by_key[j.key()] for j in jobs]))
    print(f"episodes of {args.eval}")
    for policy, split, rows in reports:
        report(policy, split, rows)


if __name__ == "__main__":
    raise SystemExit(main())
