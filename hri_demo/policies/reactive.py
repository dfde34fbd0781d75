"""``reactive``: the robot does only what the person explicitly asks for, never anything else."""

from __future__ import annotations

from hri_demo.policies.base import Decision, Policy
from hri_demo.policies.requests import parse_request, sentences


class ReactivePolicy(Policy):
    """Acts on each new request heard (one at a time, oldest first), otherwise waits."""

    name = "reactive"

    def reset(self, task, rng) -> None:
        super().reset(task, rng)
        self.heard = 0  # sentences already read from the utterance text
        self.pending = []

    def act(self, observation, truth=None) -> Decision:
        said = sentences(observation["utterances"])
        for sentence in said[self.heard :]:
            move = parse_request(sentence)
            if move is not None:
                self.pending.append(move)
        self.heard = len(said)
        if self.pending and not observation.get("robot_busy", False):
            return Decision(self.pending.pop(0))
        return Decision()
