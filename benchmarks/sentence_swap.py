"""Which words a learned robot acts on: a task's episodes again with one sentence changed.

A copy of ``--task`` with each ``--swap 'OLD=>NEW'`` applied (OLD: one of its utterances, word for
word; NEW: what the person says instead) is written to ``--out`` under the name ``NAME_swap_HASH``
(the swaps' digest: another swap is another task, never the rows of an earlier run), and both files'
``--split`` episodes (``--seeds``) run with ``--policy``, side by side: proactive F1 of each, every
episode whose moves differ, and (a learned policy) the words it reads each sentence as, unknown
words read by stem, slip or meaning. An episode's seed fixes the person, the scene and the timing,
not the task's name, so the two runs differ only in the words heard. The copy goes through the
loader as any task file: a NEW that is another split's sentence of the same step is refused in one
line, as ``python -m hri_demo.tasks check`` refuses it.

    python benchmarks/sentence_swap.py --task examples/tasks/warm_milk.toml
        --policy vilingmmt=runs/adapt-bench-milk/adapted.pt --split test --seeds 8
        --swap 'A glass of warm milk sounds perfect.=>A mug of warm milk sounds perfect.'
        [--out runs/sentence-swap]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import tempfile
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, counts_or_fail, fail, folder_or_fail
from hri_demo.harness.batch import Job, run_jobs
from hri_demo.harness.summary import row_key
from hri_demo.policies.options import UnknownPolicyError
from hri_demo.policies.registry import make_policy
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.scoring.splits import SPLITS
from hri_demo.tasks.loader import add_task_file, load_task, user_path
from hri_demo.tasks.schema import TaskFileError
from hri_demo.vocab.paths import ROOT

NAME = re.compile(r'^name\s*=\s*"([^"]+)"', re.MULTILINE)


def swapped_text(task: Path, swaps: list[tuple[str, str]]) -> tuple[str, str]:
    """The name and text of ``task``'s copy: each ``(old, new)`` utterance replaced and
    ``_swap_HASH`` added to its name; a one-line exit when an OLD is not one of its sentences."""
    text = task.read_text(encoding="utf-8")
    for old, new in swaps:
        quoted = json.dumps(old, ensure_ascii=False)
        if quoted not in text:
            fail(f"--swap {old!r}: not a sentence of {task} (give it word for word)")
        text = text.replace(quoted, json.dumps(new, ensure_ascii=False))
    digest = hashlib.sha256(json.dumps(swaps).encode()).hexdigest()[:8]
    name = f"{load_task(task).name[:48]}_swap_{digest}"
    text, found = NAME.subn(f'name = "{name}"', text, count=1)
    if not found:
        fail(f'--task {task}: no name = "..." line to rename')
    return name, text


def check_copy(name: str, text: str, out: Path) -> None:
    """The copy loaded as a task file from a temporary folder (before ``out`` is made), or a
    one-line error naming ``--swap`` and the file the copy will be, ``out/NAME.toml``."""
    with tempfile.TemporaryDirectory() as tmp:
        trial = Path(tmp) / f"{name}.toml"
        trial.write_text(text, encoding="utf-8")
        try:
            load_task(trial)
        except TaskFileError as err:
            message = str(err)
            for shown in {str(trial.resolve()), str(trial)}:
                message = message.replace(shown, str(out / trial.name))
            fail(f"--swap: {message}")


def swapped_file(task: Path, swaps: list[tuple[str, str]], out: Path) -> Path:
    """``task``'s copy (:func:`swapped_text`) written to ``out`` once it loads as a task file;
    a one-line exit, with ``out`` not made, when it does not."""
    name, text = swapped_text(task, swaps)
    check_copy(name, text, out)
    path = folder_or_fail(out, "--out") / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def swap(text: str) -> tuple[str, str]:
    old, sep, new = text.partition("=>")
    if not sep or not old.strip() or not new.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: give OLD=>NEW")
    return old.strip(), new.strip()


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", type=Path, required=True, help="a task file")
    ap.add_argument("--policy", default="vilingmmt", help="a policy, e.g. vilingmmt=FILE.pt")
    ap.add_argument("--swap", type=swap, action="append", required=True, metavar="OLD=>NEW")
    ap.add_argument("--split", choices=SPLITS, default="test")
    ap.add_argument("--seeds", type=int, default=8, help="episodes 0..N-1 of the split")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "sentence-swap")
    args = ap.parse_args(argv)
    counts_or_fail({"--seeds": args.seeds, "--workers": args.workers})
    try:
        policy = make_policy(args.policy)
    except UnknownPolicyError as err:
        fail(f"--policy: {err}")
    try:  # the task file and its copy first: a bad one leaves no --out folder behind
        task = user_path(args.task)
        original = add_task_file(task).name
    except TaskFileError as err:
        fail(f"--task: {err}")
    copy = swapped_file(task, args.swap, args.out)
    try:
        changed = add_task_file(copy).name
    except TaskFileError as err:  # its name already another file's task
        fail(f"--swap: {err}")
    jobs = [
        Job(t, args.policy, args.split, i) for t in (original, changed) for i in range(args.seeds)
    ]
    try:
        rows = run_jobs(jobs, args.out / "results.jsonl", workers=args.workers)
    except ValueError as err:  # a broken results file, or rows of another checkpoint
        fail(str(err))
    last = {row_key(r): r for r in rows}  # the row each job wrote last
    by = {(j.task, j.index): last[j.key()] for j in jobs}

    def moves(row: dict) -> str:
        if row["status"] != "ok":
            return f"not run ({row['status']})"
        return ", ".join(f"{m['object']} {m['outcome']}" for m in row["interventions"]) or "none"

    print(f"{args.policy} on {args.split}, {args.seeds} episodes; swapped: {args.swap}")
    for task in (original, changed):
        ran = [by[(task, i)] for i in range(args.seeds) if by[(task, i)]["status"] == "ok"]
        f1 = decision_metrics(Counts.of_rows(ran)).f1 or 0.0
        print(f"{task}: F1 {f1:.3f} ({len(ran)} episodes)")
    for i in range(args.seeds):
        before, after = moves(by[(original, i)]), moves(by[(changed, i)])
        if before != after:
            print(f"episode {i}: {before}  ->  {after}")
    if hasattr(policy, "read"):  # a learned policy: its vocabulary and word readers
        for said in (s for pair in args.swap for s in pair):
            words = " ".join(policy.vocab.words[i] for i in policy.read(said))
            print(f"{args.policy} reads {said!r} as: {words}")


if __name__ == "__main__":
    main()
