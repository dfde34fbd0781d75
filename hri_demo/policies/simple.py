"""The reference policies that need no learning: ``none``, ``random`` and ``oracle``."""

from __future__ import annotations

from hri_demo.envs.actions import ACTIONS, Move
from hri_demo.evaluation.descriptions import oracle_description
from hri_demo.policies.base import Decision, Policy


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
    person has not begun, it takes the *last* in task order: the person reaches it latest, so the
    robot has the most time to finish before the person would start it.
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
        open_steps = [
            st
            for st in self.task.helpable_steps
            if all(r in s.done for r in st.ready_after)
            and st.id not in s.started
            and st.id not in s.done
            and st.object not in s.world.holder
        ]
        if not open_steps:
            return Decision(**described)
        step = open_steps[-1]
        return Decision(Move(step.object, step.destination), **described)
