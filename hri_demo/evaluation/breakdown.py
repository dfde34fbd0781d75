"""Where a policy's errors are: its bad moves and missed windows per split, task and object.

Read from the rows ``python -m hri_demo.evaluate`` writes (``results.jsonl``): each intervention
that was not ``correct`` counts under (task, object, outcome), each missed opportunity under
(task, step). Baselines that never move (``none``, ``reactive``) only miss.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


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
