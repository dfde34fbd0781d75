"""The simulated person: a body that walks along the counter and works with one arm.

The arm is driven by a closed-form inverse kinematics of its own chain (shoulder yaw, shoulder
pitch, elbow, wrist), the walk by a prismatic joint. Motions are generators advanced one physics
tick at a time. World-frame metres, m/s, simulation seconds.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from hri_demo.sim.world import World
from hri_demo.vocab.paths import URDF_DIR

WALK, YAW, PITCH, ELBOW, WRIST = range(5)  # joint (and child link) indices in person.urdf
HAND = WRIST
FOREARM_LINK = ELBOW  # a link has the index of the joint that moves it
UPPER_ARM, FOREARM, HAND_LENGTH = 0.32, 0.30, 0.08  # m
SHOULDER_X = 0.22  # shoulder's x offset from the body axis, m

Tick = Generator[None, None, None]


@dataclass(frozen=True)
class PersonConfig:
    base_y: float = -0.38  # the body's axis stands this far on the person's side, m
    hover: float = 0.26  # height of the hand's grip point while carrying, m
    rest: tuple[float, float] = (-0.20, 0.10)  # grip point (y, z) when idle, near the body, m


def arm_ik(shoulder: np.ndarray, grip: np.ndarray) -> tuple[float, float, float, float]:
    """Joint angles (yaw, pitch, elbow, wrist) that put the hand's grip point at ``grip``.

    The hand hangs straight down from the wrist; the elbow stays below the shoulder-wrist line,
    by the body, as a person's does. Out-of-reach targets give the stretched arm pointing at them.
    """
    d = grip + np.array([0.0, 0.0, HAND_LENGTH]) - shoulder  # wrist relative to the shoulder
    yaw = math.atan2(-d[0], d[1])
    r, h = math.hypot(d[0], d[1]), d[2]
    cos_e = (r * r + h * h - UPPER_ARM**2 - FOREARM**2) / (2 * UPPER_ARM * FOREARM)
    bend = math.acos(min(1.0, max(-1.0, cos_e)))
    pitch = math.atan2(h, r) - math.atan2(
        FOREARM * math.sin(bend), UPPER_ARM + FOREARM * math.cos(bend)
    )
    elbow = bend
    wrist = -math.pi / 2 - pitch - elbow
    return yaw, pitch, elbow, wrist


class PersonBody:
    """The articulated body and its low-level motion: walking and moving the hand."""

    def __init__(self, world: World, config: PersonConfig = PersonConfig()) -> None:
        self.world, self.sim, self.config = world, world.sim, config
        self.body = self.sim.load_urdf(
            "person", URDF_DIR / "person.urdf", (0.0, config.base_y, 0.0), useFixedBase=True
        )
        c = self.sim.client
        for j in range(c.getNumJoints(self.body)):
            c.changeDynamics(self.body, j, linearDamping=0, angularDamping=0)
        self.grip_target = np.array([SHOULDER_X, config.rest[0], config.rest[1]])
        self.walk_target = 0.0
        self._settle()

    def _settle(self) -> None:
        c = self.sim.client
        for j, q in zip((YAW, PITCH, ELBOW, WRIST), self._ik(self.grip_target), strict=True):
            c.resetJointState(self.body, j, q)
        self._command()

    def shoulder(self) -> np.ndarray:
        return self.sim.get_link_position("person", YAW)

    def grip_point(self) -> np.ndarray:
        """World position of the hand's end (where it touches what it grasps), m."""
        state = self.sim.client.getLinkState(self.body, HAND)
        pos, _ = self.sim.client.multiplyTransforms(
            state[4], state[5], [0, HAND_LENGTH, 0], [0, 0, 0, 1]
        )
        return np.array(pos)

    def can_reach(self, grip) -> bool:
        """Whether the hand's grip point can get to ``grip`` (world m): the body walks along the
        counter (x), so only the shoulder's distance across it (y) and height (z) limit it."""
        wrist = np.asarray(grip, dtype=float) + np.array([0.0, 0.0, HAND_LENGTH])
        across = wrist[1:] - self.shoulder()[1:]  # (y, z) from the shoulder
        return float(np.linalg.norm(across)) <= UPPER_ARM + FOREARM

    def _ik(self, grip: np.ndarray):
        return arm_ik(self.shoulder(), grip)

    def _command(self) -> None:
        c = self.sim.client
        c.setJointMotorControl2(
            self.body, WALK, 2, targetPosition=self.walk_target, force=5000, maxVelocity=1.0
        )
        for j, q in zip((YAW, PITCH, ELBOW, WRIST), self._ik(self.grip_target), strict=True):
            c.setJointMotorControl2(self.body, j, 2, targetPosition=q, force=400, maxVelocity=6.0)

    def tick(self) -> None:
        """Re-solve the arm for the current targets; call once per physics tick."""
        self._command()

    def move_grip(self, goal, speed: float, walk_speed: float, tolerance: float = 0.02) -> Tick:
        """Move the grip point in a straight line to ``goal``, walking so the shoulder follows.

        Ends when the target has arrived and the hand is within ``tolerance`` of it, or after the
        travel time plus 3 s (the hand may be blocked).
        """
        goal = np.asarray(goal, dtype=float)
        dt = self.sim.time_step
        limit = (np.linalg.norm(goal - self.grip_target) / speed + 3.0) / dt
        for _ in range(int(limit)):
            delta = goal - self.grip_target
            dist = float(np.linalg.norm(delta))
            step = speed * dt
            self.grip_target = (
                goal.copy() if dist <= step else self.grip_target + delta * (step / dist)
            )
            body_goal = self.grip_target[0] - SHOULDER_X
            walk_delta = body_goal - self.walk_target
            self.walk_target += float(np.clip(walk_delta, -walk_speed * dt, walk_speed * dt))
            if dist <= step and abs(walk_delta) < 1e-9 and self._grip_error(goal) < tolerance:
                return
            yield

    def _grip_error(self, goal: np.ndarray) -> float:
        return float(np.linalg.norm(self.grip_point() - goal))


@dataclass(frozen=True)
class StepPlan:
    """How the person will do one step; drawn from the seed before the episode starts."""

    pause_s: float  # thinking time before starting the step, s
    utterance: str | None  # what the person says when starting it (None: silent)
    hand_speed: float  # m/s
    walk_speed: float  # m/s


@dataclass(frozen=True)
class PersonEvent:
    t: float  # s
    kind: str  # started, placed, skipped, waiting, resumed, failed
    step: str
    text: str = ""


@dataclass(frozen=True)
class PersonPace:
    """Ranges the seed draws the person's pace from (uniform)."""

    pause_s: tuple[float, float] = (0.4, 1.2)
    hand_speed: tuple[float, float] = (0.32, 0.45)
    walk_speed: tuple[float, float] = (0.45, 0.65)
    speak_probability: float = 0.85
    request_wait_s: float = 8.0  # how long the person waits for the robot after asking, s


def draw_plans(steps, rng: np.random.Generator, pace: PersonPace, utterances_of) -> dict:
    """One :class:`StepPlan` per step; ``utterances_of(step)`` gives its paraphrases."""
    plans = {}
    for step in steps:
        said = tuple(utterances_of(step))
        speak = bool(said) and (rng.random() < pace.speak_probability or step.request)
        plans[step.id] = StepPlan(
            pause_s=float(rng.uniform(*pace.pause_s)),
            utterance=str(said[rng.integers(len(said))]) if speak else None,
            hand_speed=float(rng.uniform(*pace.hand_speed)),
            walk_speed=float(rng.uniform(*pace.walk_speed)),
        )
    return plans


class Person:
    """Works through a task's steps in order with a :class:`PersonBody`.

    Skips a step that is already done, waits while the robot handles the object it needs, and
    takes each object from wherever it lies. ``is_done(step)`` is the task's end condition.
    """

    def __init__(
        self, body: PersonBody, steps, plans: dict, is_done, request_wait_s: float = 8.0
    ) -> None:
        self.body, self.world, self.sim = body, body.world, body.sim
        self.request_wait_s = request_wait_s
        self.activity: tuple[str, str | None, str | None] = ("idle", None, None)
        self.steps, self.plans, self.is_done = tuple(steps), plans, is_done
        self.events: list[PersonEvent] = []
        self.holding: str | None = None
        self._constraint: int | None = None
        self._script = self._work()

    def tick(self) -> None:
        next(self._script, None)
        self.body.tick()

    def _emit(self, kind: str, step, text: str = "") -> None:
        self.events.append(PersonEvent(self.sim.time, kind, step.id, text))

    def _robot_has(self, obj: str) -> bool:
        return self.world.claimed_by_robot == obj or self.world.holder.get(obj) == "robot"

    def _work(self) -> Tick:
        for step in self.steps:  # in order, skipping (visibly) what is already done
            yield from self._do_step(step)
        while True:  # then redo whatever was undone since (moved away by the robot)
            pending = [s for s in self.steps if not self.is_done(s)]
            if not pending:
                yield
                continue
            for step in pending:
                yield from self._do_step(step)

    def _do_step(self, step) -> Tick:
        plan = self.plans[step.id]
        yield from self._wait_for_robot(step)
        if self.is_done(step):
            self._emit("skipped", step, "already done")
            return
        for _ in range(int(plan.pause_s / self.sim.time_step)):
            yield
        yield from self._wait_for_robot(step)
        if step.request and not self.is_done(step):
            yield from self._ask_robot(step, plan)
        if self.is_done(step):
            self._emit("skipped", step, "already done")
            return
        self._emit("started", step, "" if step.request else plan.utterance or "")
        for _attempt in range(3):
            if (yield from self._pick(step.object, plan)):
                yield from self._place(step.object, step.destination, plan)
                self._emit("placed", step)
                return
            yield from self._wait_for_robot(step)
            if self.is_done(step):
                self._emit("skipped", step, "done by the robot meanwhile")
                return
        self._emit("failed", step, "could not grasp")

    def _wait_for_robot(self, step) -> Tick:
        if not self._robot_has(step.object):
            return
        self._emit("waiting", step, f"the robot has the {step.object}")
        self.activity = ("waiting", step.object, None)
        yield from self._go_rest(self.plans[step.id])
        while self._robot_has(step.object):
            yield
        self.activity = ("idle", None, None)
        self._emit("resumed", step)

    def _ask_robot(self, step, plan: StepPlan) -> Tick:
        """Say the request, then wait a while for the robot to do the step."""
        self._emit("requests", step, plan.utterance or "")
        self.activity = ("waiting", step.object, None)
        for _ in range(int(self.request_wait_s / self.sim.time_step)):
            if self.is_done(step):
                break
            yield
        yield from self._wait_for_robot(step)
        self.activity = ("idle", None, None)

    def _go_rest(self, plan: StepPlan) -> Tick:
        y, z = self.body.config.rest
        x = self.body.grip_target[0]
        yield from self.body.move_grip((x, y, z), plan.hand_speed, plan.walk_speed)

    def _pick(self, obj: str, plan: StepPlan) -> Generator[None, None, bool]:
        """Reach for ``obj`` and grasp it; False if the robot took it or the hand missed it."""
        hover = self.body.config.hover
        self.activity = ("reaching", obj, None)
        for goal in ("above", "top"):
            pos = self.world.position(obj)
            top = self.world.top(obj)
            z, tol = (hover, 0.02) if goal == "above" else (top + 0.002, 0.006)
            target = (pos[0], pos[1], z)
            for _ in self.body.move_grip(target, plan.hand_speed, plan.walk_speed, tol):
                if self._robot_has(obj):
                    self.activity = ("idle", None, None)
                    return False
                yield
        if not self._touching(obj):
            self.activity = ("idle", None, None)
            return False
        self._grasp(obj)
        top = self.body.grip_point()
        yield from self.body.move_grip((top[0], top[1], hover), plan.hand_speed, plan.walk_speed)
        return True

    def _place(self, obj: str, destination: str, plan: StepPlan) -> Tick:
        hover = self.body.config.hover
        self.activity = ("carrying", obj, destination)
        xy = self.world.reserve_slot(destination, obj)
        below = self.body.grip_point()[2] - self.world.position(obj)[2]
        put = self.world.heights[obj] / 2 + 0.004 + below
        yield from self.body.move_grip((xy[0], xy[1], hover), plan.hand_speed, plan.walk_speed)
        yield from self.body.move_grip((xy[0], xy[1], put), plan.hand_speed, plan.walk_speed, 0.006)
        self._release(obj)
        self.activity = ("idle", None, None)
        yield from self.body.move_grip((xy[0], xy[1], hover), plan.hand_speed, plan.walk_speed)
        yield from self._go_rest(plan)

    def _touching(self, obj: str) -> bool:
        c = self.sim.client
        pts = c.getClosestPoints(self.body.body, self.sim.bodies[obj], 0.012, linkIndexA=HAND)
        return len(pts) > 0

    def _grasp(self, obj: str) -> None:
        c = self.sim.client
        for link in (FOREARM_LINK, HAND):
            c.setCollisionFilterPair(self.body.body, self.sim.bodies[obj], link, -1, 0)
        self._constraint = self.sim.attach("person", HAND, obj)
        self.holding = obj
        self.world.holder[obj] = "person"

    def _release(self, obj: str) -> None:
        c = self.sim.client
        self.sim.detach(self._constraint)
        self._constraint = None
        self.holding = None
        self.world.holder.pop(obj, None)
        self.world.unreserve(obj)
        self.world.last_placed_by[obj] = "person"
        for link in (FOREARM_LINK, HAND):
            c.setCollisionFilterPair(self.body.body, self.sim.bodies[obj], link, -1, 1)
