"""How well an observer can help on generated tasks it never saw: the grammar's ceiling.

A generated task fills each of its roles by drawing the object and the place among those the
role allows (:mod:`hri_demo.tasks.generator`, ``_fill``). Task objects start in storage, out of
the camera's view, and the person names a step's object when starting it, which closes that
step's window (SPEC §3, §6). So before a helpable step's window closes the frames and the words
show a helpable step's object and place only where the grammar fixes them: a robot that knows the
grammar, the task's activity, which of its steps are helpable and every other step's object and
place still guesses among the role's remaining (object, place) pairs. The grammar gives every
helpable role one object and one place and puts all of an activity's helpable roles in each of
its tasks, so on the library one pair is left to each step and the ceiling is F1 1; the counting
is kept to show it, and for task files written by hand, read by their family's roles.

:func:`guess_odds` gives, for one task, each such pair's chance of being one of the task's
helpable moves under the **uniform reading**: every pair left to the role equally likely (a step
matching several roles counts as the role with the fewest pairs; chances of one pair over
several steps are added, at most 1). :func:`best_f1` is the highest expected proactive F1
(SPEC §6, micro over the tasks) a fixed choice of guesses reaches with those chances, ignoring
timing and the robot's speed: a guess is worth making while its chance exceeds half the F1
reached so far.

Where a role leaves several pairs, it is an estimate, not a proof, in two ways. The grammar's
draws need not be uniform given the other steps (:func:`draw_check` measures the skew on fresh
draws, coarsely). And an observer may learn by acting: a move of an object that is not in
storage fails at once, at the price of a wrong move. ``benchmarks/unseen_ceiling.py`` reports it
per task split.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from hri_demo.tasks.generator import ACTIVITIES, FAMILIES, PLACE_CAP, Role, draw_task
from hri_demo.tasks.schema import Task

Move = tuple[str, str]  # (object, place)


@dataclass(frozen=True)
class Odds:
    """One task's helpable steps and the chance of each (object, place) guess being one."""

    task: str
    opportunities: int  # helpable steps
    chances: dict[Move, float]  # guess -> chance it is one of the task's helpable moves
    pairs: tuple[int, ...]  # per helpable step: the (object, place) pairs left to its role


def _roles(intent: str, opening: Move | None) -> tuple[Role, ...]:
    """The helpable roles of the activity of ``intent``; for a task written by hand, those of
    every activity of the family that opens with ``opening`` (the observer's best reading)."""
    activities = [a for a in ACTIVITIES if a.intent == intent]
    if not activities and opening is not None:
        families = {
            f.name for f in FAMILIES if set(opening) <= {*f.opening.objects, *f.opening.places}
        }
        activities = [a for a in ACTIVITIES if a.family in families]
    return tuple(r for a in activities for r in a.roles if r.helpable)


def _candidates(role: Role, others) -> list[Move]:
    """The role's pairs a task whose other steps are ``others`` (object, place) could draw."""
    used = {o for o, _ in others}
    room = Counter(p for _, p in others)
    return [
        (o, p) for o in role.objects if o not in used for p in role.places if room[p] < PLACE_CAP
    ]


def _left(roles, moves: list[Move], k: int) -> list[Move] | None:
    """The pairs left to step ``k``'s role: the role that can draw it with the fewest (the
    generous reading), or None when none can."""
    others = moves[:k] + moves[k + 1 :]
    options = [c for r in roles if moves[k] in (c := _candidates(r, others))]
    return min(options, key=len) if options else None


def guess_odds(task: Task) -> Odds:
    """The chances of the module docstring for one task (its intent names the activity, else its
    opening step the family). ValueError for a helpable step no helpable role can draw."""
    moves = [(s.object, s.destination) for s in task.steps]
    roles = _roles(task.intent, moves[0] if moves else None)
    if not roles:
        raise ValueError(f"{task.name}: neither its intent nor its opening is the grammar's")
    chances: dict[Move, float] = defaultdict(float)
    pairs = []
    for k, step in enumerate(task.steps):
        if not step.helpable:
            continue
        left = _left(roles, moves, k)
        if left is None:
            raise ValueError(f"{task.name}: helpable step {step.id!r} is no draw of the grammar")
        pairs.append(len(left))
        for move in left:
            chances[move] += 1 / len(left)
    return Odds(task.name, len(pairs), {m: min(1.0, c) for m, c in chances.items()}, tuple(pairs))


def draw_check(rng: np.random.Generator, draws: int) -> tuple[float, float, int]:
    """How far the uniform reading is from the grammar's own draws: over ``draws`` fresh tasks
    (:func:`~hri_demo.tasks.generator.draw_task`, any activity), (mean chance of one guess by the
    uniform reading, share of helpable steps whose pair is the likeliest of its group of
    (activity, pairs left) counted on the same draws, helpable steps). The second is optimistic:
    it is fitted on the draws it scores."""
    groups: dict[tuple, Counter] = defaultdict(Counter)
    uniform = []
    made = 0
    while made < draws:
        activity = ACTIVITIES[int(rng.integers(len(ACTIVITIES)))]
        task = draw_task(rng, activity, "draw")
        if task is None:
            continue
        made += 1
        moves = [(s["object"], s["destination"]) for s in task["steps"]]
        roles = _roles(task["intent"], None)
        for k, step in enumerate(task["steps"]):
            if step["helpable"]:
                left = _left(roles, moves, k)
                uniform.append(1 / len(left))
                groups[(task["intent"], tuple(sorted(left)))][moves[k]] += 1
    mode = sum(c.most_common(1)[0][1] for c in groups.values())
    return sum(uniform) / len(uniform), mode / len(uniform), len(uniform)


def best_f1(odds: Iterable[Odds]) -> float:
    """The highest expected micro F1 over the tasks (module docstring): guesses in falling
    chance, each taken while its chance exceeds half the F1 so far (it then raises F1).

    With ``C`` the expected correct guesses, ``G`` the guesses and ``N`` the opportunities,
    F1 = 2C / (G + N); one more guess of chance ``c`` raises it exactly when c > F1 / 2."""
    odds = list(odds)
    n = sum(o.opportunities for o in odds)
    if n == 0:
        raise ValueError("no helpable steps: F1 is undefined")
    correct = guesses = 0.0
    for c in sorted((c for o in odds for c in o.chances.values()), reverse=True):
        if c <= correct / (guesses + n):  # c <= F1 / 2
            break
        correct, guesses = correct + c, guesses + 1
    return 2 * correct / (guesses + n)


def one_guess_f1(odds: Iterable[Odds]) -> float:
    """Expected F1 of one guess per helpable step, the likeliest: precision = recall."""
    odds = list(odds)
    picks = [1 / m for o in odds for m in o.pairs]
    if not picks:
        raise ValueError("no helpable steps: F1 is undefined")
    return sum(picks) / len(picks)
