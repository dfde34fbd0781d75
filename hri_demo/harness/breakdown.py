"""Where a policy's errors are: its bad moves and missed windows per split, task and object.

Read from the rows ``python -m hri_demo.evaluate`` writes (``results.jsonl``): each intervention
that was not ``correct`` counts under (task, object, outcome), each missed opportunity under
(task, step). Baselines that never move (``none``, ``reactive``) only miss. :func:`decision_scores`
gives each policy's precision, recall and F1 per split and pooled over the splits, optionally
leaving out the windows and moves of some (task, object) pairs: a judge that sets one known,
run-to-run error apart (the val cue's cup-or-mug guess, policies/README.md). :func:`move_timing`
gives how long after its window opened each move that matched a window started: a move that
lands just after the opening on val may land before it where the person moves differently
(the napkin of ``docs/decisions.md``). :func:`facts_markdown` gives each describing policy's
description facts by kind (scene, person, robot, intent; :func:`hri_demo.scoring.facts.fact_kinds`)
and, where the person clause names the wrong object, which one it names. :func:`wrong_moves`
sorts each ``wrong`` move by what it did against the steps of its task's file (the version the
row ran, by its ``task_sha256``): one of the person's own steps at its place or another, a step
the person asks for before asking or after (to another place), a helpable step's object to
another place, or an object the task does not use.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from hri_demo.harness.batch import file_digest
from hri_demo.harness.summary import fact_intents
from hri_demo.scoring.facts import (
    KINDS,
    fact_kinds,
    parsed_facts,
    person_misses,
    person_object_pairs,
    person_object_timing,
    scene_state_from_json,
)
from hri_demo.scoring.outcomes import Counts, DecisionMetrics, decision_metrics
from hri_demo.tasks.loader import load_task
from hri_demo.tasks.schema import Task, TaskFileError

POOLED = "pooled"  # decision_scores' split name for the sum over the splits


@dataclass
class Errors:
    """One policy's errors on one split."""

    bad: Counter = field(default_factory=Counter)  # (task, object, outcome) -> moves
    missed: Counter = field(default_factory=Counter)  # (task, step) -> windows
    episodes: int = 0


def breakdown(rows: list[dict]) -> dict[tuple[str, str], Errors]:
    """(split, policy) -> :class:`Errors` over the rows that ran (status ``ok``)."""
    out: dict[tuple[str, str], Errors] = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        errors = out.setdefault((r["split"], r["policy"]), Errors())
        errors.episodes += 1
        for iv in r["interventions"]:
            if iv["outcome"] != "correct":
                errors.bad[(r["task"], iv["object"], iv["outcome"])] += 1
        for o in r["opportunities"]:
            if o["outcome"] == "missed":
                errors.missed[(r["task"], o["step"])] += 1
    return out


def to_markdown(found: dict[tuple[str, str], Errors]) -> list[str]:
    """One table per (split, policy): each error kind and its count, most frequent first."""
    lines = []
    for (split, policy), errors in sorted(found.items()):
        lines += [f"## {split}: {policy} ({errors.episodes} episodes)", ""]
        lines += ["| task | error | object or step | count |", "|---|---|---|---|"]
        rows = [(n, t, o, obj) for (t, obj, o), n in errors.bad.items()]
        rows += [(n, t, "missed", step) for (t, step), n in errors.missed.items()]
        for n, task, kind, what in sorted(rows, key=lambda x: (-x[0], x[1:])):
            lines.append(f"| {task} | {kind} | {what} | {n} |")
        if not rows:
            lines.append("| — | none | — | 0 |")
        lines.append("")
    return lines


def _counts(row: dict, exclude: frozenset[tuple[str, str]]) -> Counts:
    moves = [iv for iv in row["interventions"] if (row["task"], iv["object"]) not in exclude]
    windows = [o for o in row["opportunities"] if (row["task"], o.get("object")) not in exclude]
    return Counts(
        interventions=len(moves),
        correct=sum(iv["outcome"] == "correct" for iv in moves),
        opportunities=len(windows),
        helped=sum(o["outcome"] == "helped" for o in windows),
    )


def decision_scores(
    rows: list[dict], exclude: frozenset[tuple[str, str]] = frozenset()
) -> dict[tuple[str, str], DecisionMetrics]:
    """(split, policy) -> precision, recall and F1 (micro average, as ``evaluate``), and
    (:data:`POOLED`, policy) over all splits; the windows and moves of ``exclude``'s (task,
    object) pairs are left out."""
    totals: dict[tuple[str, str], Counts] = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        counts = _counts(r, exclude)
        for key in ((r["split"], r["policy"]), (POOLED, r["policy"])):
            totals[key] = totals.get(key, Counts()) + counts
    return {key: decision_metrics(c) for key, c in totals.items()}


def scores_markdown(
    rows: list[dict], exclude: frozenset[tuple[str, str]] = frozenset()
) -> list[str]:
    """A table of each (split, policy)'s P, R and F1; with ``exclude``, also without those pairs."""
    found = decision_scores(rows)
    left = decision_scores(rows, exclude) if exclude else {}
    head = "| split | policy | P | R | F1 |"
    if exclude:
        pairs = ", ".join(f"{t}:{o}" for t, o in sorted(exclude))
        head += f" P, R, F1 without {pairs} |"
    lines = [head, "|---|---|---|---|---|" + ("---|" if exclude else "")]
    fmt = lambda m: " | ".join("—" if x is None else f"{x:.3f}" for x in m)  # noqa: E731
    for (split, policy), m in sorted(found.items(), key=lambda kv: (kv[0][0] == POOLED, kv[0])):
        line = f"| {split} | {policy} | {fmt((m.precision, m.recall, m.f1))} |"
        if exclude:
            k = left[(split, policy)]
            line += f" {fmt((k.precision, k.recall, k.f1)).replace(' | ', ', ')} |"
        lines.append(line)
    return lines


def move_timing(rows: list[dict]) -> dict[tuple[str, str, str, str], list[float]]:
    """(split, policy, task, object) -> for each move that matched a window (correct, too early
    or late), its decision time minus the window's opening, in seconds of simulation time
    (negative: too early; ``-inf`` for a window that never opened, whose ``t_open`` a row
    stores as None)."""
    out: dict[tuple[str, str, str, str], list[float]] = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        opened = {
            o["step"]: math.inf if o["t_open"] is None else o["t_open"] for o in r["opportunities"]
        }
        for iv in r["interventions"]:
            if iv.get("step") in opened:
                key = (r["split"], r["policy"], r["task"], iv["object"])
                out.setdefault(key, []).append(iv["t"] - opened[iv["step"]])
    return out


def timing_markdown(rows: list[dict]) -> list[str]:
    """A table of each (split, policy, task, object)'s matched moves: how many, the median and
    the smallest lead after the window opened (s), and how many started before it."""
    lines = [
        "| split | policy | task | object | moves | median lead (s) | smallest (s) | before |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (split, policy, task, obj), leads in sorted(move_timing(rows).items()):
        median, least, early = statistics.median(leads), min(leads), sum(t < 0 for t in leads)
        lines.append(
            f"| {split} | {policy} | {task} | {obj} | {len(leads)} | {median:+.2f} | {least:+.2f}"
            f" | {early} |"
        )
    return lines


def facts_markdown(rows: list[dict], top: int = 5) -> list[str]:
    """Each describing policy's facts by kind per split (said, true, right, P, R), its ``top``
    most frequent person-clause misses (:func:`~hri_demo.scoring.facts.person_misses`), and
    which object a person clause names when it names the wrong one
    (:func:`~hri_demo.scoring.facts.person_object_timing`, ``person_object_pairs``)."""
    episodes: dict[tuple[str, str], list[list[dict]]] = {}
    for r in rows:
        if r["status"] == "ok" and r.get("captions"):
            caps = [c for c in r["captions"] if "state" in c]
            episodes.setdefault((r["split"], r["policy"]), []).append(caps)
    kinds_table = ["| split | policy | facts | said | true | right | P | R |", "|" + "---|" * 8]
    misses_table = ["| split | policy | person was | said | object | steps |", "|" + "---|" * 6]
    timing_table = ["| split | policy | previous | next | elsewhere | never |", "|" + "---|" * 6]
    pairs_table = ["| split | policy | person's object | said | steps |", "|" + "---|" * 5]
    for (split, policy), runs in sorted(episodes.items()):
        intents = fact_intents([c for caps in runs for c in caps])
        parsed_runs = [_parsed(caps, intents) for caps in runs]
        parsed = [step for run in parsed_runs for step in run]
        kinds = fact_kinds(parsed)
        for kind in KINDS if kinds else ():
            k = kinds[kind]
            p, r = (f"{v:.3f}" if v is not None else "—" for v in (k.precision, k.recall))
            row = f"| {split} | {policy} | {kind} | {k.said} | {k.true} | {k.right} | {p} | {r} |"
            kinds_table.append(row)
        for (was, read, same), n in person_misses(parsed).most_common(top):
            obj = "right" if same else "wrong"
            misses_table.append(
                f"| {split} | {policy} | {was} | {read or 'nothing'} | {obj} | {n} |"
            )
        if kinds:
            timing = sum((person_object_timing(run) for run in parsed_runs), Counter())
            counts = " | ".join(str(timing[k]) for k in ("previous", "next", "elsewhere", "never"))
            timing_table.append(f"| {split} | {policy} | {counts} |")
        for (was, said), n in person_object_pairs(parsed).most_common(top):
            pairs_table.append(f"| {split} | {policy} | {was or 'none (idle)'} | {said} | {n} |")
    return [
        *kinds_table,
        "",
        "Person clauses that were wrong, most frequent first:",
        "",
        *misses_table,
        "",
        "Person clauses naming another object than the person's: the one they handled before, the"
        " one they handle next, one they handle at another time, or one they never handle:",
        "",
        *timing_table,
        "",
        "The objects most often named in place of the person's:",
        "",
        *pairs_table,
    ]


def _parsed(caps: list[dict], intents: list[str]) -> list:
    states = [scene_state_from_json(c["state"]) for c in caps]
    return parsed_facts([c.get("generated") for c in caps], states, intents)


#: what a wrong move did, in :func:`wrong_moves`' order, with its column heading
WRONG_KINDS = {
    "own_here": "the person's step, its place",
    "own_elsewhere": "the person's step, another place",
    "asked_early": "a step asked for, before the ask",
    "asked_elsewhere": "a step asked for, another place",
    "helpable_elsewhere": "a helpable step's object, another place",
    "foreign": "an object the task does not use",
    "no_file": "task file not found",
}


def wrong_kind(task: Task | None, move: dict, started: dict[str, float | None]) -> str:
    """What a ``wrong`` move (``t``, ``object``, ``destination``) did against ``task``'s steps
    (a key of :data:`WRONG_KINDS`); ``started``: when the person started each step (asked, for a
    request step; None: never). A wrong move matches no window, so its object is a step's of the
    person's own, a helpable step's taken elsewhere, or none of the task's."""
    if task is None:
        return "no_file"
    step = next((st for st in task.steps if st.object == move["object"]), None)
    if step is None:
        return "foreign"
    if step.helpable:
        return "helpable_elsewhere"  # at its own place it would have matched the step's window
    if step.request:
        asked = started.get(step.id)
        return "asked_early" if asked is None or move["t"] < asked else "asked_elsewhere"
    return "own_here" if step.destination == move["destination"] else "own_elsewhere"


def tasks_by_digest(paths: Iterable[Path]) -> dict[str, Task]:
    """The task files among ``paths`` that load, by the SHA-256 ``evaluate`` records of a row's
    task file (:func:`~hri_demo.harness.batch.file_digest`; a broken file is left out: no row
    ran it as it is)."""
    out = {}
    for path in paths:
        try:
            task = load_task(path)
        except TaskFileError:
            continue
        out[file_digest(path)] = task
    return out


def wrong_moves(rows: list[dict], tasks: dict[str, Task]) -> dict[tuple[str, str], Counter]:
    """(split, policy) -> :data:`WRONG_KINDS` key -> wrong moves; ``tasks``: task files by the
    SHA-256 of their bytes (a row's task is the file of its ``task_sha256``)."""
    out: dict[tuple[str, str], Counter] = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        found = out.setdefault((r["split"], r["policy"]), Counter())
        task = tasks.get(r.get("task_sha256") or "")
        started = {s["step"]: s.get("started") for s in r.get("steps", [])}
        for move in r["interventions"]:
            if move["outcome"] == "wrong":
                found[wrong_kind(task, move, started)] += 1
    return out


def wrong_markdown(rows: list[dict], tasks: dict[str, Task]) -> list[str]:
    """A table of each (split, policy)'s wrong moves by :data:`WRONG_KINDS` (policies that
    moved; the kinds no row has are left out)."""
    found = {k: c for k, c in wrong_moves(rows, tasks).items() if c}
    if not found:
        return ["No wrong moves."]
    kinds = [k for k in WRONG_KINDS if any(c[k] for c in found.values())]
    lines = [
        "| split | policy | wrong | " + " | ".join(WRONG_KINDS[k] for k in kinds) + " |",
        "|" + "---|" * (3 + len(kinds)),
    ]
    for (split, policy), c in sorted(found.items()):
        counts = "".join(f" {c[k]} |" for k in kinds)
        lines.append(f"| {split} | {policy} | {sum(c.values())} |{counts}")
    if "no_file" in kinds:
        lines += [
            "",
            "A row's task file is found by its SHA-256: give those outside tasks/ with --tasks.",
        ]
    return lines
