"""What a robot policy is: at each decision it sees the observation and may propose a move.

A policy is *privileged* when it reads the ground truth (the episode's :class:`EpisodeState`); the
harness passes the truth only to those. Learned and rule-based policies get ``truth=None``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hri_demo.tasks.schema import Task
from hri_demo.vocab.actions import Move


@dataclass
class Decision:
    """What a policy returns at one decision step."""

    move: Move | None = None
    description: str | None = None  # scene description (None: the policy gives none)
    intent: str | None = None  # inferred intent phrase, e.g. "making tea"


class Policy:
    name = "base"
    privileged = False  # reads the ground truth (the EpisodeState)
    needs_detections = False  # gets observation["visible"]: object names in the segmentation mask

    def reset(self, task: Task, rng: np.random.Generator) -> None:
        """Start an episode; ``task`` may be read only by privileged policies."""
        self.task = task if self.privileged else None
        self.rng = rng

    def act(self, observation: dict, truth=None) -> Decision:
        raise NotImplementedError
