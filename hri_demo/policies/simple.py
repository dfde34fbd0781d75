"""The reference policies that need no learning: ``none``, ``random`` and ``oracle``."""

from __future__ import annotations

from hri_demo.policies.base import Decision, Policy
from hri_demo.scoring.descriptions import oracle_description
from hri_demo.scoring.outcomes import t_open
from hri_demo.vocab.actions import ACTIONS, Move


class NonePolicy(Policy):
    """The robot does nothing: the person works alone (the speedup's baseline)."""

    name = "none"

    def act(self, observation, truth=None) -> Decision:
        return Decision()


class RandomPolicy(Policy):
    """Now and then moves a random object of the vocabulary to a random place."""

    name = "random"
    act_probability = 0.1  # per decision step

    def act(self, observation, truth=None) -> Decision:
        if self.rng.random() >= self.act_probability:
            return Decision()
        return Decision(ACTIONS[1 + int(self.rng.integers(len(ACTIONS) - 1))])


class OraclePolicy(Policy):
    """Helps with an open opportunity, read from the task's ground truth.

    It fulfils explicit requests first, and describes the true scene with a template that is
    not one of the five references (the ceiling of the caption score).

    Of the helpable steps whose ``ready_after`` steps are done, that are not done and that the
    person has not begun, it takes the *first* in task order: the one the person would reach
    soonest, whose window closes first. The person waits while the robot handles an object it
    needs, so starting the soonest step first never blocks a later one, and a robot that answers
    late still starts each step before the person does. An earlier teacher took the *last*: with
    no lag both score F1 1.0, but a learner that imitated it a few seconds late missed the first
    of two windows that open together, which closed while the robot did the second
    (``docs/decisions.md``).

    ``priority`` ("first" or "last") and ``lag_s`` exist to measure teachers: with ``lag_s`` > 0
    it takes a step only once its window has been open that long, as a late imitator would.
    With ``wait_for_intent`` it takes no step of its own while the person's intent is not yet
    clear from what they did (the scene's intent is empty: tasks share their openings), only
    explicit requests: a teacher tried and not adopted (``docs/decisions.md``), so
    that it teaches no guess the learned policy's ``intent_first`` rule would refuse anyway.
    """

    name = "oracle"
    privileged = True

    def __init__(self, priority: str = "first", lag_s: float = 0.0, wait_for_intent: bool = False):
        if priority not in ("first", "last"):
            raise ValueError(f"priority must be 'first' or 'last', got {priority!r}")
        self.priority, self.lag_s, self.wait_for_intent = priority, lag_s, wait_for_intent

    def act(self, observation, truth=None) -> Decision:
        s = truth
        state = s.scene_state()
        described = {"description": oracle_description(state), "intent": state.intent or ""}
        if s.robot.busy:
            return Decision(**described)
        for st in self.task.steps:
            if st.id in s.requested and st.id not in s.done and st.object not in s.world.holder:
                return Decision(Move(st.object, st.destination), **described)
        open_steps = [] if self.wait_for_intent and not state.intent else self.open_steps(s)
        if not open_steps:
            return Decision(**described)
        step = open_steps[0] if self.priority == "first" else open_steps[-1]
        return Decision(Move(step.object, step.destination), **described)

    def open_steps(self, s) -> list:
        """The helpable steps that are ready, not done, not begun and not held, in task order,
        whose window opened (``scoring.t_open``) at least ``lag_s`` simulated seconds ago."""
        return [
            st
            for st in self.task.helpable_steps
            if s.time - t_open(st, s.done) >= self.lag_s
            and st.id not in s.started
            and st.id not in s.done
            and st.object not in s.world.holder
        ]
