"""How the robot behaves while training data is recorded: a mix, so every kind of state appears.

* ``oracle``: the oracle's help;
* ``lagged``: the oracle reacting late, as the learned policy does: it takes a step only once
  its window has been open a lag drawn per episode from :data:`LAG_S` (requests at once), so
  robot and person fall into the orders a late robot meets (e.g. a request served before a
  step whose window opened earlier: session 12, policies/README.md);
* ``none``: no help, the person alone;
* ``delayed``: the oracle's choices, each made 3 to 8 decision steps late (some become late);
* ``noisy``: the oracle, plus now and then a wrong or too-early move of a random task object.

The target suggestion recorded at every step is always the *oracle's* (no lag) choice at that
moment, whatever the behaviour did. Since generator version 6 that oracle, and the ``lagged``
one, take no step of their own before the person's intent is clear (``wait_for_intent``).
"""

from __future__ import annotations

import numpy as np

from hri_demo.envs.actions import Move
from hri_demo.policies.simple import OraclePolicy
from hri_demo.sim.catalog import DESTINATIONS

BEHAVIOURS = ("oracle", "lagged", "none", "delayed", "noisy")
WEIGHTS = (0.3, 0.3, 0.15, 0.1, 0.15)
LAG_S = (0.5, 3.0)  # the ``lagged`` oracle's reaction lag, simulated seconds (uniform)


def draw_behaviour(rng: np.random.Generator) -> str:
    return str(rng.choice(BEHAVIOURS, p=WEIGHTS))


class Behaviour:
    """Chooses the robot's move from the oracle's, as the behaviour says."""

    def __init__(self, kind: str, task, rng: np.random.Generator) -> None:
        self.kind, self.task, self.rng = kind, task, rng
        self.queue: list[tuple[int, Move]] = []  # (step to act at, move) for ``delayed``
        self.step = 0
        if kind == "lagged":
            self.lagged = OraclePolicy(lag_s=float(rng.uniform(*LAG_S)), wait_for_intent=True)
            self.lagged.reset(task, rng)

    def act(self, target: Move | None, session) -> Move | None:
        self.step += 1
        if self.kind == "oracle":
            return target
        if self.kind == "lagged":
            return self.lagged.act(None, session).move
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
