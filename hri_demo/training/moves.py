"""The moves a checkpoint's teacher made unasked under each intent: its ``intent_moves`` table.

Counted over the training episodes' records: each record whose intent is known and whose target
suggestion is a move, except a move the last sentence said asks for (``hri_demo.policies.requests.
asked``: a request's object and place), since fulfilling a request is not help the robot offers
on its own. The learned policy's ``intent_moves`` rule (``hri_demo.policies.learned``) starts a
move only when this table holds it under the model's own intent, or when it was just asked for.
The table is stored in the checkpoint's ``extra`` as ``{intent: [[object, place], ...]}``,
sorted, so the policy reads no task file.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from hri_demo.policies.requests import asked
from hri_demo.vocab.actions import Move
from hri_demo.vocab.text import tokenize

_MOVE = re.compile(r"move\((\w+), (\w+)\)")  # str(Move): "move(cup, counter_left)"

Table = dict[str, list[list[str]]]


def intent_key(intent: str) -> str:
    """The table's key of an intent: its tokens, as the decoder's intent reads back."""
    return " ".join(tokenize(intent))


def unasked_moves(episodes: Iterable[dict]) -> Table:
    """``{intent: [[object, place], ...]}`` of the episodes' records (``generate_data``'s
    episode files, read as dicts), sorted."""
    table: dict[str, set[tuple[str, str]]] = {}
    for episode in episodes:
        for rec in episode["records"]:
            found = _MOVE.fullmatch(rec.get("suggestion") or "")
            if not rec.get("intent") or found is None:
                continue
            move = Move(*found.groups())
            if not asked(move, rec.get("utterances") or ""):
                table.setdefault(intent_key(rec["intent"]), set()).add(found.groups())
    return {i: [list(m) for m in sorted(moves)] for i, moves in sorted(table.items())}


def merged(*tables: Table | None) -> Table:
    """The union of the tables, sorted (None: none)."""
    out: dict[str, set[tuple[str, str]]] = {}
    for table in filter(None, tables):
        for intent, moves in table.items():
            out.setdefault(intent, set()).update((o, d) for o, d in moves)
    return {i: [list(m) for m in sorted(moves)] for i, moves in sorted(out.items())}
