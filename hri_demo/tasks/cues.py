"""When a task's intent can be known: the first step whose prefix no other task shares.

Tasks open alike on purpose (make_tea and make_coffee both boil water first), so what the person
does tells the intent only from a distinguishing step on: the *cue*. For each task, the cue is
the first step such that the sequence of (object, destination) pairs up to and including it is
not a prefix of any task's sequence with another intent (tasks of one intent may go on alike:
once the intent is told apart, it is known). The intent counts as known once the person has begun
(or asked for) the cue step, or anyone has completed it.
"""

from __future__ import annotations

from hri_demo.tasks.schema import Task


def _pairs(task: Task) -> list[tuple[str, str]]:
    return [(s.object, s.destination) for s in task.steps]


def cue_step(task: Task, tasks: dict[str, Task]) -> str:
    """Id of ``task``'s cue step among ``tasks`` (the last step if every prefix is shared with
    a task of another intent)."""
    mine = _pairs(task)
    others = [_pairs(t) for t in tasks.values() if t.intent != task.intent]
    for k in range(1, len(mine) + 1):
        if not any(other[:k] == mine[:k] for other in others):
            return task.steps[k - 1].id
    return task.steps[-1].id
