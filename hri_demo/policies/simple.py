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
    """

    name = "oracle"
    privileged = True

    def act(self, observation, truth=None) -> Decision:
        s = truth
        state = s.scene_state()
        described = {"description": oracle_description(state), "intent": state.intent or ""}
        if s.robot.busy:
            return Decision(**described)
        for st in self.task.steps:
            if st.id in s.requested and st.id not in s.done and st.object not in s.world.holder:
                return Decision(Move(st.object, st.destination), **described)
        open_steps = self.open_steps(s)
        if not open_steps:
            return Decision(**described)
        return Decision(Move(open_steps[0].object, open_steps[0].destination), **described)

    def open_steps(self, s) -> list:
        """The helpable steps that are ready (their window opened: ``scoring.t_open``), not done,
        not begun and not held, in task order."""
        return [
            st
            for st in self.task.helpable_steps
            if s.time >= t_open(st, s.done)
            and st.id not in s.started
            and st.id not in s.done
            and st.object not in s.world.holder
        ]
