"""How the robot behaves while training data is recorded: a mix, so every kind of state appears.

* ``oracle``: the oracle's help (half of the episodes);
* ``none``: no help, the person alone;
* ``delayed``: the oracle's choices, each made 3 to 8 decision steps late (some become late);
* ``noisy``: the oracle, plus now and then a wrong or too-early move of a random task object;
* ``learner`` (only with a learner checkpoint, ``generate_data --learner``): a trained
  ViLing-MMT policy drives the robot from the frames and words, as at evaluation, so the data
  hold the states the learned robot gets itself into (late moves, wrong ones, a request that
  arrives while a step is still open): DAgger's first round, labelled by the oracle.

The target suggestion recorded at every step is always the *oracle's* choice at that moment,
whatever the behaviour did.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from hri_demo.policies.learned import ViLingPolicy
from hri_demo.vocab.actions import Move
from hri_demo.vocab.catalog import DESTINATIONS

BEHAVIOURS = ("oracle", "none", "delayed", "noisy")
WEIGHTS = (0.5, 0.2, 0.15, 0.15)


def draw_behaviour(rng: np.random.Generator) -> str:
    return str(rng.choice(BEHAVIOURS, p=WEIGHTS))


LEARNER_STREAM = 5  # spawn key (under the episode seed) of the draw that makes ``learner`` episodes


def draw_learner(seed: int, share: float) -> bool:
    """Whether an ``oracle`` episode of ``seed`` becomes a ``learner`` one (probability
    ``share``, from a stream of its own, so the other episodes are drawn as without a learner)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(LEARNER_STREAM,)))
    return bool(rng.random() < share)


@lru_cache(maxsize=1)
def learner_policy(checkpoint: str):
    """The ViLing-MMT policy of ``checkpoint``, loaded once per process (one thread: the
    generator's workers share the cores)."""
    torch.set_num_threads(1)
    return ViLingPolicy(Path(checkpoint))


class Behaviour:
    """Chooses the robot's move from the oracle's, as the behaviour says (``learner``: from
    the observation, by ``policy``)."""

    def __init__(self, kind: str, task, rng: np.random.Generator, policy=None) -> None:
        self.kind, self.task, self.rng, self.policy = kind, task, rng, policy
        self.queue: list[tuple[int, Move]] = []  # (step to act at, move) for ``delayed``
        self.step = 0
        if kind == "learner":
            policy.reset(task, rng)

    def act(self, target: Move | None, state, observation: dict | None = None) -> Move | None:
        self.step += 1
        if self.kind == "oracle":
            return target
        if self.kind == "learner":
            return self.policy.act(observation).move
        if self.kind == "delayed":
            return self._delayed(target, state)
        if self.kind == "noisy" and not state.robot.busy and self.rng.random() < 0.04:
            return Move(str(self.rng.choice(self.task.objects)), str(self.rng.choice(DESTINATIONS)))
        return target if self.kind == "noisy" else None

    def _delayed(self, target: Move | None, state) -> Move | None:
        if target is not None and all(m != target for _, m in self.queue):
            self.queue.append((self.step + int(self.rng.integers(3, 9)), target))
        due = [(s, m) for s, m in self.queue if s <= self.step]
        if due and not state.robot.busy:
            self.queue.remove(due[0])
            return due[0][1]
        return None
