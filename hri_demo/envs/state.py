"""One episode of a task in the kitchen: world, robot and person advanced together.

The state is the ground truth the env, the policies' oracle and the scoring read. It records
when each step was begun by the person and when it was completed, and every intervention.
Times are simulation seconds since the episode started.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from hri_demo.scoring.descriptions import SceneState
from hri_demo.scoring.noise import noisy_utterance
from hri_demo.scoring.outcomes import Intervention, StepSpec, StepTimes
from hri_demo.scoring.splits import HELD_OUT, NOISY_OF, VALIDATION, layout_allowed
from hri_demo.sim.appearance import FACTORS as SHIFT_FACTORS
from hri_demo.sim.person import Person, PersonBody, PersonConfig, PersonPace, draw_plans
from hri_demo.sim.robot import Robot, RobotConfig
from hri_demo.sim.world import World, WorldConfig
from hri_demo.tasks.schema import Step, Task
from hri_demo.vocab.catalog import DESTINATIONS, STORAGE_SLOTS

DONE_CHECK_EVERY = 6  # physics ticks between checks of the task's end conditions


@dataclass(frozen=True)
class EpisodeConfig:
    world: WorldConfig = field(default_factory=WorldConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    person: PersonConfig = field(default_factory=PersonConfig)
    pace: PersonPace = field(default_factory=PersonPace)
    split: str = "train"  # a split of scoring/splits.py: paraphrases and layout family
    cue_step: str | None = None  # step from which the intent can be known (tasks.cues)
    # what the shifted splits change (sim.appearance.FACTORS: colour, light, camera)
    shift_factors: tuple[str, ...] = SHIFT_FACTORS
    # share of the other splits' episodes whose look is randomised (domain randomisation of
    # training data: the shift family at sim.appearance.RANDOMISED_LOOK_SCALE times its ranges)
    randomise_look: float = 0.0


@dataclass(frozen=True)
class Event:
    """One line of the timeline."""

    t: float  # s
    actor: str  # person, robot, task
    kind: str
    step: str | None = None
    text: str = ""


def draw_layout(task: Task, rng: np.random.Generator, split: str) -> dict[str, int]:
    """Storage slot of each task object and distractor: a permutation drawn from the seed,
    redrawn until it lies in the split's layout family (:mod:`hri_demo.scoring.splits`)."""
    names = list(task.objects) + list(task.distractors)
    while True:
        slots = [int(x) for x in rng.permutation(len(STORAGE_SLOTS))[: len(names)]]
        if layout_allowed(slots, split):
            return dict(zip(names, slots, strict=True))


def _noisy_plans(plans: dict, rng: np.random.Generator) -> dict:
    """The person's plans with each utterance passed through the speech noise, in step order."""
    return {
        step: replace(plan, utterance=noisy_utterance(plan.utterance, rng))
        if plan.utterance
        else plan
        for step, plan in plans.items()
    }


class EpisodeState:
    def __init__(
        self, task: Task, rng: np.random.Generator, config: EpisodeConfig = EpisodeConfig()
    ):
        self.task, self.config = task, config
        layout_rng, person_rng = rng.spawn(2)
        self.world = World(draw_layout(task, layout_rng, config.split), config.world)
        self.robot = Robot(self.world, config.robot)
        body = PersonBody(self.world, config.person)
        plans = draw_plans(task.steps, person_rng, config.pace, self._utterances_of)
        if config.split in NOISY_OF:  # the clean twin's plans, then its words made noisy
            plans = _noisy_plans(plans, person_rng.spawn(1)[0])
        self.person = Person(body, task.steps, plans, self.is_done, config.pace.request_wait_s)
        self.started: dict[str, float] = {}
        self.done: dict[str, float] = {}
        self.done_by: dict[str, str] = {}
        self.interventions: list[Intervention] = []
        self.skill_results: list[str] = []  # per intervention: "ok", a failure reason, "unfinished"
        self.utterances: list[tuple[float, str]] = []
        self.requested: dict[str, float] = {}  # request step id -> time the person asked
        self.events: list[Event] = []
        self.completion_time: float | None = None
        self._seen_person_events = 0
        self.current_skill: tuple[float, str, str] | None = None  # (t, object, destination)

    def _utterances_of(self, step: Step) -> tuple[str, ...]:
        if self.config.split in HELD_OUT and step.test_utterances:
            return step.test_utterances
        if self.config.split in VALIDATION and step.val_utterances:
            return step.val_utterances
        return step.utterances

    # --- state ----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.world.sim.time

    def is_done(self, step: Step) -> bool:
        """The step's end condition: its object rests at its destination."""
        return self.world.location(step.object) == step.destination

    @property
    def completed(self) -> bool:
        return self.completion_time is not None

    @property
    def timed_out(self) -> bool:
        return self.time >= self.task.time_limit_s

    @property
    def intent_known(self) -> bool:
        """Whether what has happened so far tells the task apart from the others (tasks.cues)."""
        cue = self.config.cue_step
        return cue is None or cue in self.started or cue in self.requested or cue in self.done

    def scene_state(self) -> SceneState:
        """The true state that reference descriptions are written from."""
        at: dict[str, list[str]] = {d: [] for d in DESTINATIONS}
        for obj in self.world.objects:
            place = self.world.location(obj)
            if place in at:
                at[place].append(obj)
        kind, obj, dest = self.person.activity
        return SceneState(
            t=self.time,
            at_places={p: tuple(sorted(o)) for p, o in at.items() if o},
            person_activity=kind,
            person_object=obj,
            person_destination=dest,
            robot_object=self.world.claimed_by_robot,
            intent=self.task.intent if self.intent_known else None,
        )

    @property
    def requests_fulfilled(self) -> set[str]:
        """Requested steps that the robot completed."""
        return {st for st in self.requested if self.done_by.get(st) == "robot"}

    def step_specs(self) -> list[StepSpec]:
        return [
            StepSpec(s.id, s.object, s.destination, s.helpable, s.ready_after)
            for s in self.task.steps
        ]

    def step_times(self) -> StepTimes:
        return StepTimes(dict(self.started), dict(self.done), self.time)

    # --- acting ---------------------------------------------------------------------------------
    def start_intervention(self, obj: str, destination: str) -> bool:
        """The robot starts ``move(obj, destination)`` of its own choosing; False if busy."""
        if self.robot.busy:
            return False
        if obj not in self.world.objects:
            self.interventions.append(Intervention(self.time, obj, destination, False))
            self.skill_results.append("absent")
            self._log("robot", "decides", None, f"move({obj}, {destination}): no {obj} here")
            return False
        self.robot.start_move(obj, destination)
        request = self.open_request(obj, destination)
        self.current_skill = (self.time, obj, destination, request)
        how = f" (asked for: {request})" if request else ""
        self._log("robot", "decides", None, f"move({obj}, {destination}){how}")
        return True

    def open_request(self, obj: str, destination: str) -> str | None:
        """The step the person has asked the robot for that this move fulfils, if any."""
        for st in self.task.steps:
            if (st.object, st.destination) == (obj, destination) and st.id in self.requested:
                if st.id not in self.done:
                    return st.id
        return None

    def advance(self, duration: float) -> None:
        """Run robot, person and physics for ``duration`` seconds (or until the task completes)."""
        sim = self.world.sim
        for _ in range(round(duration / sim.time_step)):
            result = self.robot.tick()
            if result is not None:
                self._skill_finished(result)
            self.person.tick()
            sim.step()
            self._collect_person_events()
            if sim.steps % DONE_CHECK_EVERY == 0:
                self._return_lost_objects()
                if self._check_steps():
                    return

    def _return_lost_objects(self) -> None:
        """Objects nobody in the scene can pick up any more, then those beyond the person's arm,
        go back to their storage slots (a task line each)."""
        for name in self.world.return_fallen():
            self._log("task", "returned", None, f"{name} fell off the counter: back in storage")
        for name in self.world.return_stranded(self._can_be_picked):
            self._log("task", "returned", None, f"{name} out of everyone's reach: back in storage")
        for name in self.world.return_beyond_person(self.person.body.can_reach):
            text = f"{name} beyond the person's reach: back on its storage slot"
            self._log("task", "returned", None, text)

    def _can_be_picked(self, top) -> bool:
        return self.robot.reachable(top[:2]) or self.person.body.can_reach(top)

    def _skill_finished(self, result) -> None:
        t, obj, dest, request = self.current_skill
        if request is None:  # answering a request is not a proactive intervention
            self.interventions.append(Intervention(t, obj, dest, result.ok))
            self.skill_results.append("ok" if result.ok else result.reason)
        self.current_skill = None
        text = "succeeded" if result.ok else f"failed: {result.reason}"
        self._log("robot", "skill", None, f"move({obj}, {dest}) {text}")

    def finish(self) -> None:
        """Record a skill still running at the episode's end as unfinished."""
        if self.current_skill is not None:
            t, obj, dest, request = self.current_skill
            if request is None:
                self.interventions.append(Intervention(t, obj, dest, None))
                self.skill_results.append("unfinished")
            self.current_skill = None

    def _collect_person_events(self) -> None:
        events = self.person.events
        for ev in events[self._seen_person_events :]:
            if ev.kind == "started":
                self.started.setdefault(ev.step, ev.t)
            if ev.kind == "requests":
                self.requested.setdefault(ev.step, ev.t)
            if ev.kind in ("started", "requests", "says") and ev.text:  # says: words alone
                self.utterances.append((ev.t, ev.text))
            self.events.append(Event(ev.t, "person", ev.kind, ev.step, ev.text))
        self._seen_person_events = len(events)

    def _check_steps(self) -> bool:
        now_done = [s for s in self.task.steps if self.is_done(s)]
        for s in now_done:
            if s.id not in self.done:
                self.done[s.id] = self.time
                self.done_by[s.id] = self.world.last_placed_by.get(s.object, "person")
                self._log("task", "step_done", s.id, f"by the {self.done_by[s.id]}")
        if len(now_done) == len(self.task.steps) and self.completion_time is None:
            self.completion_time = self.time
            self._log("task", "completed", None, f"in {self.time:.2f} s")
            return True
        return False

    def _log(self, actor: str, kind: str, step: str | None, text: str) -> None:
        self.events.append(Event(self.time, actor, kind, step, text))

    def close(self) -> None:
        self.world.close()
