"""What a task is once loaded: frozen dataclasses, built only by :mod:`hri_demo.tasks.loader`.

A task is an ordered list of steps; each step moves one object from storage to a named place.
The format of the files they come from is documented in ``tasks/README.md``.
"""

from dataclasses import dataclass
from pathlib import Path


class TaskFileError(ValueError):
    """A task file is broken; the message is one line naming the file, step and field."""


@dataclass(frozen=True)
class Step:
    """One step of a task: the person (or the robot) moves ``object`` to ``destination``."""

    id: str
    object: str  # one of catalog.OBJECTS
    destination: str  # one of catalog.DESTINATIONS
    utterances: tuple[str, ...]  # paraphrases the person may say when starting the step
    test_utterances: tuple[str, ...]  # held-out paraphrases, used only by the test split
    helpable: bool  # the robot may do this step proactively
    ready_after: tuple[str, ...]  # ids of earlier steps to be completed before help is appropriate
    request: bool = False  # the person explicitly asks the robot to do this step
    val_utterances: tuple[str, ...] = ()  # held-out paraphrases of the val split (model selection)


@dataclass(frozen=True)
class Task:
    """A household task: its objects, distractors, time limit (s) and ordered steps."""

    name: str  # equals the file's stem, e.g. "make_tea"
    intent: str  # what the person is doing, e.g. "making tea"
    objects: tuple[str, ...]  # objects the steps move, all start in storage
    distractors: tuple[str, ...]  # objects in storage that no step needs
    time_limit_s: float  # simulation time allowed to finish the task, s
    steps: tuple[Step, ...]  # in the order the person does them
    path: Path  # the file the task was loaded from

    def step(self, id: str) -> Step:
        """The step with this id; KeyError if there is none."""
        for step in self.steps:
            if step.id == id:
                return step
        raise KeyError(f"task {self.name!r} has no step {id!r}")

    @property
    def helpable_steps(self) -> tuple[Step, ...]:
        """The steps the robot may do proactively, in task order."""
        return tuple(step for step in self.steps if step.helpable)
