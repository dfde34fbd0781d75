"""What a robot policy is: at each decision it sees the observation and may propose a move.

A policy is *privileged* when it reads the ground truth (the episode's :class:`EpisodeState`); the
harness passes the truth only to those. Learned and rule-based policies get ``truth=None``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hri_demo.tasks.schema import Task
from hri_demo.vocab.actions import Move


@dataclass(frozen=True)
class Attention:
    """Where a learned policy's co-attention looked at one decision (its last co-attention block,
    heads and ensemble members averaged): how much the words attended to each detected region,
    and the regions to each word. Each list's weights sum to 1 (the null key left out)."""

    regions: tuple[tuple[str, tuple[float, float, float, float], float], ...]  # class, box, weight
    words: tuple[tuple[str, float], ...]  # (word as the model read it, weight)

    def to_json(self) -> dict:
        """``regions``: [{class, box (x0, y0, x1, y1) px of the policy's image, weight}],
        ``words``: [{word, weight}]."""
        return {
            "regions": [{"class": c, "box": list(b), "weight": w} for c, b, w in self.regions],
            "words": [{"word": t, "weight": w} for t, w in self.words],
        }


@dataclass
class Decision:
    """What a policy returns at one decision step."""

    move: Move | None = None
    description: str | None = None  # scene description (None: the policy gives none)
    intent: str | None = None  # inferred intent phrase, e.g. "making tea"
    attention: Attention | None = None  # set by policies asked to keep it (``keep_attention``)


class Policy:
    name = "base"
    privileged = False  # reads the ground truth (the EpisodeState)
    needs_detections = False  # gets observation["visible"]: object names in the segmentation mask
    has_attention = False  # it can fill Decision.attention (a model with co-attention)
    keep_attention = False  # with has_attention: fill Decision.attention at each decision

    def reset(self, task: Task, rng: np.random.Generator) -> None:
        """Start an episode; ``task`` may be read only by privileged policies."""
        self.task = task if self.privileged else None
        self.rng = rng

    def act(self, observation: dict, truth=None) -> Decision:
        raise NotImplementedError
