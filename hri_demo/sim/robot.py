"""The robot: pybullet_data's Franka Panda with a contact-checked pick-and-place skill.

Skills are generators advanced one physics tick at a time by :meth:`Robot.tick`, so the robot,
the person and the physics run together. Deciding *what* to move is the policy's job; this file
only knows *how*. Positions are world-frame metres, speeds m/s, durations simulation seconds.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from hri_demo.sim.world import World

ARM_JOINTS = tuple(range(7))
FINGERS = (9, 10)
EE_LINK = 11  # panda_grasptarget
PALM = 8  # panda_hand: 0.2 m wide along the finger axis
IK_EVERY = 2  # physics ticks between inverse-kinematics solves (the motors keep their targets)
DOWN = (1.0, 0.0, 0.0, 0.0)  # gripper pointing down, fingers closing along world y
REST_JOINTS = (0.0, -0.2, 0.0, -2.2, 0.0, 2.0, 0.785)  # IK seed for the home pose
# Joint limits of the 7 arm joints and the 2 fingers (panda.urdf), for null-space IK.
LOWER = [-2.9, -1.76, -2.9, -3.07, -2.9, -0.02, -2.9, 0.0, 0.0]
UPPER = [2.9, 1.76, 2.9, -0.07, 2.9, 3.75, 2.9, 0.04, 0.04]
RANGES = [u - lo for u, lo in zip(UPPER, LOWER, strict=True)]
IK_REST = [0.0, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785, 0.02, 0.02]


@dataclass(frozen=True)
class RobotConfig:
    base_position: tuple[float, float, float] = (0.17, 0.40, 0.0)
    base_yaw: float = -math.pi / 2  # faces the person (-y)
    speed: float = 0.9  # end-effector speed, m/s
    hover: float = 0.14  # approach height above the grasp or place point, m
    reach: float = 0.74  # horizontal reach from the base axis, m
    min_reach: float = 0.30  # nearer the base, the gripper cannot point down at counter height, m
    home: tuple[float, float, float] = (0.17, 0.30, 0.42)  # end effector, outside the camera view
    tolerance: float = 0.015  # end-effector position error accepted at a waypoint, m
    segment_timeout: float = 4.0  # s to reach one waypoint before the skill fails
    safety_distance: float = 0.05  # the arm backs off when the person is closer than this, m
    blocked_timeout: float = 12.0  # s of backing off before the skill gives up
    regrasps: int = 1  # times a move picks its object up again after it slipped from the gripper
    settle_time: float = 0.6  # s a dropped object is left to come to rest before the re-grasp
    retargets: int = 3  # times a pick starts its approach again when the object moved meanwhile
    moved: float = 0.01  # m (horizontal): an object this far from where the approach aimed moved


@dataclass(frozen=True)
class SkillResult:
    """How a skill ended: ``ok`` or a ``reason`` (unreachable, no_contact, slipped, blocked)."""

    ok: bool
    reason: str = ""


class PersonInTheWay(Exception):
    """The person came within the safety distance while the fingers were closing."""


class SkillFailure(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


Tick = Generator[None, None, None]


class Robot:
    def __init__(self, world: World, config: RobotConfig = RobotConfig()) -> None:
        self.world = world
        self.sim = world.sim
        self.config = config
        c = self.sim.client
        orn = c.getQuaternionFromEuler([0, 0, config.base_yaw])
        self.body = self.sim.load_urdf(
            "robot", "franka_panda/panda.urdf", config.base_position, orn, useFixedBase=True
        )
        self.sim.create_box(
            "pedestal",
            (0.12, 0.12, 0.375),
            (config.base_position[0], config.base_position[1], -0.375),
            (0.3, 0.3, 0.32, 1),
        )
        self._reset_to_home()
        for obj in world.objects:  # the palm passes over neighbours; the fingers do collide
            c.setCollisionFilterPair(self.body, self.sim.bodies[obj], PALM, -1, 0)
        self._open_fingers()
        self._skill: Generator[None, None, SkillResult] | None = None
        self._constraint: int | None = None
        self.holding: str | None = None

    def _reset_to_home(self) -> None:
        """Put the arm at the home pose before the episode starts (no physics steps taken)."""
        c = self.sim.client
        q = REST_JOINTS
        for _ in range(20):
            for j, qj in zip(ARM_JOINTS, q, strict=False):
                c.resetJointState(self.body, j, qj)
            q = c.calculateInverseKinematics(self.body, EE_LINK, list(self.config.home), list(DOWN))
        for j in FINGERS:
            c.resetJointState(self.body, j, 0.04)
        self.home = self.ee_position()
        self.target = self.home.copy()
        self._solved_for = self.target.copy()
        self._hold_joints(q[:7])

    # --- low level ------------------------------------------------------------------------------
    def ee_position(self) -> np.ndarray:
        return self.sim.get_link_position("robot", EE_LINK)

    def _hold_joints(self, q) -> None:
        c = self.sim.client
        for j, qj in zip(ARM_JOINTS, q, strict=False):
            c.setJointMotorControl2(self.body, j, 2, targetPosition=qj, force=240, maxVelocity=2.0)

    def _track_target(self) -> None:
        """Null-space IK towards the target, pulled to a rest pose so it does not stall at limits.

        Solved every ``IK_EVERY`` ticks, and not while the hand rests at a target that stands
        still (each solve starts from the arm's current joints, so it refines as the arm moves).
        """
        if self.sim.steps % IK_EVERY:
            return
        if np.array_equal(self.target, self._solved_for) and self._ee_error(self.target) < 0.003:
            return
        self._solved_for = self.target.copy()
        q = self.sim.client.calculateInverseKinematics(
            self.body,
            EE_LINK,
            list(self.target),
            list(DOWN),
            lowerLimits=LOWER,
            upperLimits=UPPER,
            jointRanges=RANGES,
            restPoses=IK_REST,
            maxNumIterations=60,
            residualThreshold=1e-4,
        )
        self._hold_joints(q[:7])

    def _open_fingers(self, width: float = 0.08) -> None:
        """Open the gripper to ``width`` between the fingers (at most 0.08 m)."""
        for j in FINGERS:
            q = min(0.04, width / 2)
            self.sim.client.setJointMotorControl2(self.body, j, 2, targetPosition=q, force=40)

    def _close_fingers(self) -> None:
        for j in FINGERS:
            self.sim.client.setJointMotorControl2(self.body, j, 2, targetPosition=0.0, force=30)

    def reachable(self, xy) -> bool:
        """Whether the gripper can reach down to the counter at ``xy`` (world x, y in m): between
        ``min_reach`` and ``reach`` from the base axis (every place slot and storage slot is)."""
        base = np.asarray(self.config.base_position[:2])
        distance = float(np.linalg.norm(np.asarray(xy) - base))
        return self.config.min_reach <= distance <= self.config.reach

    # --- skill driver ---------------------------------------------------------------------------
    @property
    def busy(self) -> bool:
        return self._skill is not None

    def start_move(self, obj: str, destination: str) -> None:
        if self.busy:
            raise RuntimeError("the robot is already executing a skill")
        self._skill = self._move(obj, destination)

    def tick(self) -> SkillResult | None:
        """Advance the current skill by one physics tick (call before ``sim.step``)."""
        result = None
        if self._skill is not None:
            try:
                next(self._skill)
            except StopIteration as done:
                self._skill = None
                result = done.value
        else:
            self._idle()
        self._track_target()
        return result

    def _idle(self) -> None:
        """Between skills the arm lifts, then returns home (out of the camera's view)."""
        if self.target[2] < self.config.home[2] - 1e-6 and not self._person_near():
            up = np.array([self.target[0], self.target[1], self.config.home[2]])
            self._step_target_towards(up, self.config.speed * self.sim.time_step)
        else:
            self._step_target_towards(self.home, self.config.speed * self.sim.time_step)

    # --- the pick-and-place skill ---------------------------------------------------------------
    def _move(self, obj: str, destination: str) -> Generator[None, None, SkillResult]:
        """Pick ``obj`` and place it at ``destination``; ends once the gripper has let go. An
        object that slips from the gripper is left to settle and picked up again, up to
        ``config.regrasps`` times (where it landed may be out of the person's reach)."""
        self.world.claimed_by_robot = obj
        for attempt in range(self.config.regrasps + 1):
            try:
                yield from self._pick(obj)
                yield from self._place(obj, destination)
                result = SkillResult(True)
                break
            except SkillFailure as failure:
                self._release()
                result = SkillResult(False, failure.reason)
                if failure.reason != "slipped" or attempt == self.config.regrasps:
                    break
                for _ in range(int(self.config.settle_time / self.sim.time_step)):
                    yield
        self.world.claimed_by_robot = None
        return result

    def _pick(self, obj: str) -> Tick:
        """Approach ``obj`` from above, grasp it and lift it. The approach aims at where the
        object is; when it has moved by the time the gripper is above it or down at it (the
        person nudged it, the world put it back in storage), the approach starts again from
        where it is now, up to ``config.retargets`` times. A grasp that closes on nothing because
        the fingers knocked the object over or aside (a napkin standing on its edge) counts as
        such a move too, and so does a close cut short by the person coming within the safety
        distance (their arm reaching past into storage would shove the hand off its object):
        the hand backs off as on any approach and aims again once the way is clear."""
        for attempt in range(self.config.retargets + 1):
            last = attempt == self.config.retargets
            pos = self.world.position(obj)
            if not self.reachable(pos[:2]):
                raise SkillFailure("unreachable")
            if obj in self.world.holder:
                raise SkillFailure("held_by_person")
            top = self.world.top(obj)
            grasp = np.array([pos[0], pos[1], max(top - 0.025, 0.018)])  # pads clear the counter
            self._open_fingers(self._clearance(obj))
            yield from self._go(grasp + [0, 0, self.config.hover])
            if self._moved(obj, pos) and not last:
                continue
            yield from self._go(grasp)
            if self._moved(obj, pos) and not last:
                yield from self._go(grasp + [0, 0, self.config.hover])  # up, clear of it
                continue
            try:
                yield from self._grasp(obj)
            except PersonInTheWay:
                if last:
                    raise SkillFailure("blocked") from None
                yield from self._go(grasp + [0, 0, self.config.hover])  # backs off, then above it
                continue
            except SkillFailure:
                if last or not self._moved(obj, pos):
                    raise
                yield from self._go(grasp + [0, 0, self.config.hover])  # up, clear of it
                continue
            break
        yield from self._go(grasp + [0, 0, self.config.hover + 0.08], carrying=obj)

    def _moved(self, obj: str, aimed: np.ndarray) -> bool:
        """Whether ``obj`` is now ``config.moved`` or more from ``aimed``, across the counter or
        up and down (one still settling after a fall: the grasp's height was aimed at its top)."""
        now = self.world.position(obj)
        across = float(np.linalg.norm(now[:2] - aimed[:2]))
        return max(across, abs(float(now[2] - aimed[2]))) >= self.config.moved

    def _grasp(self, obj: str) -> Tick:
        """Close the fingers on ``obj``; :class:`PersonInTheWay` (fingers opened again) when the
        person comes near before both fingers touch it."""
        self._close_fingers()
        for _ in range(int(0.8 / self.sim.time_step)):
            yield
            if all(self.sim.in_contact("robot", obj, link_a=f) for f in FINGERS):
                self._constraint = self.sim.attach("robot", EE_LINK, obj)
                self.holding = obj
                self.world.holder[obj] = "robot"
                return
            if self._person_near():
                self._open_fingers(self._clearance(obj))
                raise PersonInTheWay
        self._open_fingers()
        raise SkillFailure("no_contact")

    def _place(self, obj: str, destination: str) -> Tick:
        xy = self.world.reserve_slot(destination, obj, side="robot")
        if not self.reachable(xy):
            raise SkillFailure("unreachable")
        offset = self.ee_position()[2] - self.world.position(obj)[2]
        place = np.array([xy[0], xy[1], self.world.heights[obj] / 2 + 0.004 + offset])
        yield from self._go(place + [0, 0, self.config.hover + 0.08], carrying=obj)
        yield from self._go(place, carrying=obj)
        self._release()
        for _ in range(int(0.2 / self.sim.time_step)):
            yield
        yield from self._go(place + [0, 0, 0.1], speed=0.3)  # straight up, clear of neighbours

    def _clearance(self, obj: str) -> float:
        """Gripper opening (m) that clears ``obj`` across the fingers (world y)."""
        lo, hi = self.sim.get_aabb(obj)
        return float(hi[1] - lo[1]) + 0.025

    def _release(self) -> None:
        width = self._clearance(self.holding) if self.holding else 0.08
        if self._constraint is not None:
            self.sim.detach(self._constraint)
            self._constraint = None
        if self.holding is not None:
            self.world.unreserve(self.holding)
            self.world.holder.pop(self.holding, None)
            self.world.last_placed_by[self.holding] = "robot"
            self.holding = None
        self._open_fingers(width)

    def _go(self, goal, carrying: str | None = None, speed: float | None = None) -> Tick:
        """Move the end-effector target straight to ``goal``, backing off from the person."""
        cfg, dt = self.config, self.sim.time_step
        speed = speed or cfg.speed
        goal = np.asarray(goal, dtype=float)
        grip = None if carrying is None else self._grip_offset(carrying)
        waited = blocked = 0.0
        while True:
            if self._person_near():
                blocked += dt
                waited = 0.0  # the segment's time budget restarts once the way is clear
                if blocked > cfg.blocked_timeout:
                    raise SkillFailure("blocked")
                self._step_target_towards(self.home, speed * dt)
            else:
                waited += dt
                self._step_target_towards(goal, speed * dt)
                done = np.allclose(self.target, goal) and self._ee_error(goal) < cfg.tolerance
                if done:
                    return
                if waited > cfg.segment_timeout + np.linalg.norm(goal - self.target) / speed:
                    raise SkillFailure("obstructed" if self.reachable(goal[:2]) else "unreachable")
            yield
            if grip is not None and abs(self._grip_offset(carrying) - grip) > 0.03:
                raise SkillFailure("slipped")

    def _step_target_towards(self, goal: np.ndarray, max_step: float) -> None:
        delta = goal - self.target
        dist = float(np.linalg.norm(delta))
        self.target = goal.copy() if dist <= max_step else self.target + delta * (max_step / dist)

    def _ee_error(self, goal: np.ndarray) -> float:
        return float(np.linalg.norm(self.ee_position() - goal))

    def _grip_offset(self, obj: str) -> float:
        return float(np.linalg.norm(self.ee_position() - self.world.position(obj)))

    def _person_near(self) -> bool:
        return "person" in self.sim.bodies and self.sim.closer_than(
            "robot", "person", self.config.safety_distance
        )
