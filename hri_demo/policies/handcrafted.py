"""``handcrafted``: hand-written trigger rules, the kind of system the paper argues does not scale.

The rules below were written once by hand from kitchen common sense; they read no task file,
step or window. Each rule has a trigger and the moves it proposes:

* a *keyword* trigger fires when any word of it appears in what the person has said so far;
* an *appearance* trigger fires when its object is visible in the camera image.

Visible objects come from the frame's segmentation mask (``observation["visible"]``, which the
harness adds for this policy only): a perfect detector, which flatters the baseline. A proposed
move is made once per episode, when the robot is idle and the object is not yet in view (so
assumed still in storage); explicit requests ("Could you ...") are fulfilled first.
"""

from __future__ import annotations

from dataclasses import dataclass

from hri_demo.policies.base import Decision, Policy
from hri_demo.policies.requests import parse_request, sentences
from hri_demo.vocab.actions import Move
from hri_demo.vocab.text import tokenize


@dataclass(frozen=True)
class Rule:
    keywords: tuple[str, ...]  # any of these words heard fires the rule
    appears: tuple[str, ...]  # any of these objects visible fires the rule
    moves: tuple[Move, ...]


RULES: tuple[Rule, ...] = (
    Rule(("water", "kettle"), ("kettle",), (Move("cup", "counter_left"),)),
    Rule(("tea",), ("teabag",), (Move("sugar", "counter_right"), Move("spoon", "tray"))),
    Rule(
        ("coffee", "caffeine"),
        ("coffee_jar",),
        (Move("mug", "counter_left"), Move("sugar", "counter_right")),
    ),
    Rule(
        ("cereal",), ("bowl", "cereal_box"), (Move("milk", "counter_right"), Move("spoon", "tray"))
    ),
    Rule(("toast", "bread"), ("bread",), (Move("knife", "counter_left"), Move("juice", "tray"))),
    Rule(("plate", "breakfast"), ("plate",), (Move("napkin", "tray"),)),
    Rule(("glass", "thirsty"), ("glass",), (Move("napkin", "tray"),)),
    Rule(("table", "dinner"), (), (Move("fork", "tray"), Move("knife", "tray"))),
    Rule(("juice",), ("juice",), (Move("bread", "counter_left"),)),
)


class HandcraftedPolicy(Policy):
    name = "handcrafted"
    needs_detections = True

    def reset(self, task, rng) -> None:
        super().reset(task, rng)
        self.done: set[Move] = set()
        self.heard = 0
        self.requests: list[Move] = []

    def act(self, observation, truth=None) -> Decision:
        said = sentences(observation["utterances"])
        self.requests += [m for s in said[self.heard :] if (m := parse_request(s))]
        self.heard = len(said)
        if observation.get("robot_busy"):
            return Decision()
        if self.requests:
            return Decision(self.requests.pop(0))
        words = set(tokenize(observation["utterances"]))
        visible = set(observation.get("visible", ()))
        for rule in RULES:
            if words.intersection(rule.keywords) or visible.intersection(rule.appears):
                for move in rule.moves:
                    if move not in self.done and move.object not in visible:
                        self.done.add(move)
                        return Decision(move)
        return Decision()
