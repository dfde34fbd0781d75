"""``python -m hri_demo.evaluate``: tasks x seeds x policies, headless, in parallel.

Writes ``OUT/results.jsonl`` (one row per episode, appended as each finishes), then
``OUT/summary.json``, ``OUT/summary.md`` (a table per split like the paper's Table 1, widened)
and ``OUT/outcomes.png``. The ``none`` policy always runs too: it is the speedup's baseline.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

from hri_demo.cli.backend import add_backend_flags, map_jobs_or_fail
from hri_demo.cli.errors import RESUMES, ArgumentParser, fail, folder_or_fail, interruptible, warn
from hri_demo.cli.loading import results_or_fail
from hri_demo.cli.tasks import resolve_tasks, scan_or_fail
from hri_demo.harness.batch import Job, run_jobs
from hri_demo.harness.ray_backend import RayStartError
from hri_demo.harness.summary import plot_outcomes, summarize, to_markdown
from hri_demo.policies.options import UnknownPolicyError
from hri_demo.policies.registry import make_policy, policy_names
from hri_demo.scoring.splits import (
    EPISODE_SPLITS,
    SEEDS_PER_SPLIT,
    UNSEEN_SPLITS,
    library_files,
    split_task_files,
)
from hri_demo.tasks.loader import add_task_file, quote
from hri_demo.tasks.schema import TaskFileError
from hri_demo.vocab.paths import RUNS_DIR, TASKS_DIR

MAX_PROCESSES = 64  # --workers and --threads: more is a typo, not a machine


def parse_list(text: str, known: list[str], flag: str) -> list[str]:
    """``"all"`` or comma-separated names of ``known``; one line naming ``flag`` otherwise."""
    if text == "all":
        return list(known)
    names = [n.strip() for n in text.split(",") if n.strip()]
    _known_or_fail(names, [n for n in names if n not in known], known, flag)
    return names


def _known_or_fail(names: list[str], unknown: list[str], known, flag: str) -> None:
    """One line naming ``flag`` when ``unknown`` names are given, or no name at all."""
    if unknown or not names:
        fail(f"{flag}: unknown {', '.join(unknown) or 'empty list'} (known: {', '.join(known)})")


def policies_or_fail(text: str, flag: str = "--policies") -> list[str]:
    """:func:`parse_policies`, each made once (a learned one's checkpoint and options read), or
    a one-line error naming ``flag``: before any work."""
    names = parse_policies(text, flag)
    for name in names:
        try:
            make_policy(name)
        except UnknownPolicyError as err:
            fail(f"{flag}: {err}")
    return names


def parse_policies(text: str, flag: str = "--policies") -> list[str]:
    """``--policies``: as :func:`parse_list` over the registry's names, where a learned policy may
    also carry a checkpoint or options (``vilingmmt=FILE``, ``vilingmmt:agree=1``: checked when
    made) and a rule policy given options is named as taking none."""
    known = policy_names()
    if text == "all":
        return list(known)
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in known and not n.startswith("vilingmmt")]
    for name in unknown:
        base = name.partition(":")[0]
        if base in known:  # "oracle:agree=1"
            fail(f"{flag}: {quote(name)}: {base} takes no options (the learned policies do)")
    _known_or_fail(names, unknown, known, flag)
    return names


def parse_seeds(text: str) -> list[int]:
    """``"0-9"``, ``"3"`` or ``"0,2,5-7"``: episode indices within the split."""
    seeds: set[int] = set()
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        if not (lo.strip().isdigit() and (hi.strip().isdigit() or not hi)) or len(part) > 20:
            fail(f"--seeds: {quote(text)} is not like 0-9 or 0,2,5-7")
        lo, hi = int(lo), int(hi or lo)
        if not 0 <= lo <= hi < SEEDS_PER_SPLIT:
            fail(
                f"--seeds: {quote(text)}: indices must lie in 0..{SEEDS_PER_SPLIT - 1}, low to high"
            )
        seeds.update(range(lo, hi + 1))
    return sorted(seeds)


#: The library's task splits whose tasks an unseen split's figure must not run: training's,
#: and for ``unseen`` also ``val``'s (recipes and rules are chosen on them).
SEEN_BY = {"val_unseen": ("train",), "unseen": ("train", "val")}


def seen_tasks(split: str, names: list[str]) -> list[str]:
    """Those of ``names`` that training or choosing has seen, for an unseen ``split``: the
    registry's own tasks (``tasks/``) and files with the content of a library task of the
    task splits of :data:`SEEN_BY` (``make_tasks``'s default seed remakes them)."""
    digests = {
        hashlib.sha256(path.read_bytes()).digest()
        for task_split in SEEN_BY[split]
        for path in library_files(task_split)
    }
    known = scan_or_fail().tasks
    seen = []
    for name in names:
        path = Path(known[name].path) if name in known else None
        if path is None or not path.is_file():
            continue
        if path.parent == TASKS_DIR or hashlib.sha256(path.read_bytes()).digest() in digests:
            seen.append(name)
    return seen


def split_tasks(split: str, tasks: str, names: list[str]) -> list[str]:
    """The tasks ``split`` runs: ``names`` (``--tasks``), or for an unseen split with ``--tasks
    all`` the generated library's tasks of its task split, added to the registry. An unseen
    split's ``names`` that training or choosing has seen (:func:`seen_tasks`) get a warning."""
    if split not in UNSEEN_SPLITS:
        return names
    if tasks != "all":
        seen = seen_tasks(split, names)
        if seen:
            more = f" and {len(seen) - 3} more" if len(seen) > 3 else ""
            warn(
                f"--split {split}: {', '.join(seen[:3])}{more}: tasks that training or choosing"
                " has seen (the registry's, or a library train or val task's file), not unseen ones"
            )
        return names
    try:
        return [add_task_file(path).name for path in split_task_files(split)]
    except TaskFileError as err:
        fail(f"--split {split}: {err}")


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="python -m hri_demo.evaluate", description=__doc__)
    ap.add_argument(
        "--tasks",
        default="all",
        help="comma-separated task names, task files anywhere (PATH.toml), folders of them and"
        " library:train|val|unseen, or all (default: every task of tasks/ that loads; python -m"
        " hri_demo.tasks list shows the broken ones)",
    )
    ap.add_argument(
        "--policies",
        default="oracle,handcrafted,reactive,random,none",
        help="comma-separated policy names, or all (default: oracle,handcrafted,reactive,random,"
        "none; none is always added: the speedup's baseline)",
    )
    ap.add_argument("--seeds", default="0-9", help="episode indices within the split (default 0-9)")
    ap.add_argument(
        "--split",
        default="test",
        help=f"one or more of {', '.join(EPISODE_SPLITS)}; {' and '.join(UNSEEN_SPLITS)} run the"
        " generated library's tasks of that task split (tasks/generated) unless --tasks names some"
        " (default: test)",
    )
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument(
        "--threads",
        type=int,
        help="torch threads per worker (default 1: workers never oversubscribe shared cores)",
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=RUNS_DIR / "evaluate",
        help="output folder (default: runs/evaluate)",
    )
    add_backend_flags(ap)
    return ap


@interruptible(RESUMES)
def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    names = resolve_tasks(args.tasks, scan_or_fail(), "--tasks")
    policies = policies_or_fail(args.policies)
    policies += [] if "none" in policies else ["none"]
    splits = parse_list(args.split, list(EPISODE_SPLITS), "--split")
    seeds = parse_seeds(args.seeds)
    if not 1 <= args.workers <= MAX_PROCESSES:
        fail(f"--workers: must be 1..{MAX_PROCESSES}")
    # one torch thread per worker: more oversubscribe a shared machine (decision_latency.py)
    threads = 1 if args.threads is None else args.threads
    if not 1 <= threads <= MAX_PROCESSES:
        fail(f"--threads: must be 1..{MAX_PROCESSES}")
    map_jobs = map_jobs_or_fail(args, threads)
    results_or_fail(args.out, "--out")  # a resumed folder's rows are read before any work
    folder_or_fail(args.out, "--out")
    tasks_of = {sp: split_tasks(sp, args.tasks, names) for sp in splits}
    jobs = [
        Job(t, p, sp, i) for sp in splits for t in tasks_of[sp] for i in seeds for p in policies
    ]
    try:
        rows = run_jobs(jobs, args.out / "results.jsonl", args.workers, threads, map_jobs)
    except (ValueError, RayStartError) as err:
        fail(str(err))
    wanted = {j.key() for j in jobs}
    held = len(rows)
    rows = [r for r in rows if (r["split"], r["task"], r["policy"], r["seed"]) in wanted]
    summary = summarize(rows)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (args.out / "summary.md").write_text(to_markdown(summary))
    plot_outcomes(summary, args.out / "outcomes.png")
    print(to_markdown(summary))
    errors = [r for r in rows if r["status"] == "error"]
    for r in errors:
        print(f"error: {r['task']} {r['policy']} seed {r['seed']}: {r['error']}", file=sys.stderr)
    print(f"wrote {args.out / 'summary.md'} ({len(rows)} episodes, {len(errors)} errors)")
    if held > len(rows):  # a folder shared by several runs (held-out splits, then unseen)
        print(
            f"{args.out / 'results.jsonl'} also holds {held - len(rows)} episodes of other runs:"
            f" summary.md is this run's; python -m hri_demo.results --eval {args.out} tabulates all"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
