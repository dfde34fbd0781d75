"""How the robot behaves while training data is recorded: a mix, so every kind of state appears.

* ``oracle``: the oracle's help (half of the episodes);
* ``none``: no help, the person alone;
* ``delayed``: the oracle's choices, each made 3 to 8 decision steps late (some become late);
* ``noisy``: the oracle, plus now and then a wrong or too-early move of a random task object.

The target suggestion recorded at every step is always the *oracle's* choice at that moment,
whatever the behaviour did.
"""

from __future__ import annotations

import numpy as np

from hri_demo.envs.actions import Move
from hri_demo.sim.catalog import DESTINATIONS

BEHAVIOURS = ("oracle", "none", "delayed", "noisy")
WEIGHTS = (0.5, 0.2, 0.15, 0.15)


def draw_behaviour(rng: np.random.Generator) -> str:
    return str(rng.choice(BEHAVIOURS, p=WEIGHTS))


class Behaviour:
    """Chooses the robot's move from the oracle's, as the behaviour says."""

    def __init__(self, kind: str, task, rng: np.random.Generator) -> None:
        self.kind, self.task, self.rng = kind, task, rng
        self.queue: list[tuple[int, Move]] = []  # (step to act at, move) for ``delayed``
        self.step = 0

    def act(self, target: Move | None, session) -> Move | None:
        self.step += 1
        if self.kind == "oracle":
            return target
        if self.kind == "delayed":
            return self._delayed(target, session)
        if self.kind == "noisy" and not session.robot.busy and self.rng.random() < 0.04:
            return Move(str(self.rng.choice(self.task.objects)), str(self.rng.choice(DESTINATIONS)))
        return target if self.kind == "noisy" else None

    def _delayed(self, target: Move | None, session) -> Move | None:
        if target is not None and all(m != target for _, m in self.queue):
            self.queue.append((self.step + int(self.rng.integers(3, 9)), target))
        due = [(s, m) for s, m in self.queue if s <= self.step]
        if due and not session.robot.busy:
            self.queue.remove(due[0])
            return due[0][1]
        return None
