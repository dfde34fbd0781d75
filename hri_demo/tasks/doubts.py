"""What a task file may get wrong although the loader takes it (``tasks check``'s warnings).

The loader refuses what cannot run; these are files that run but may not measure what their
author meant: a task the robot cannot help with, a time limit the person alone may not meet
(the generator's own estimate, :func:`hri_demo.tasks.generator.time_limit`, at margin 1), a
name another file of the registry already has.
"""

from __future__ import annotations

from hri_demo.tasks.generator import REQUEST_WAIT_S, STEP_ALONE_S, alone_s
from hri_demo.tasks.loader import display_path
from hri_demo.tasks.schema import Task


def doubts(task: Task, registry: dict[str, Task]) -> list[str]:
    """One line for each thing ``task`` may get wrong; ``registry``: the tasks it joins."""
    lines = []
    if not any(s.helpable or s.request for s in task.steps):
        lines.append(
            "no step is helpable or a request: the robot has nothing to do here, and F1 has no"
            " opportunity to count"
        )
    need = alone_s(s.request for s in task.steps)
    if task.time_limit_s < need:
        lines.append(
            f"time_limit_s {task.time_limit_s:g} is under the {need:g} s the person alone may"
            f" need ({STEP_ALONE_S:g} s a step, {REQUEST_WAIT_S:g} s more a request): episodes"
            " may end unfinished"
        )
    other = registry.get(task.name)
    if other is not None and other.path.resolve() != task.path.resolve():
        lines.append(
            f"the name {task.name!r} is already the task of {display_path(other.path)}: run"
            " --task refuses this file until its file name and 'name' change"
        )
    return lines
