"""The simulated kitchen: camera view, the person's body, the robot's skill, the person's script."""

from dataclasses import dataclass

import numpy as np
import pytest

from hri_demo.envs.collab import CollabEnv
from hri_demo.envs.state import EpisodeState
from hri_demo.sim.person import PersonBody
from hri_demo.sim.robot import Robot, RobotConfig
from hri_demo.sim.world import World
from hri_demo.vocab.actions import Move, encode
from hri_demo.vocab.catalog import PLACE_SLOTS, PLACES, STORAGE_NAME, STORAGE_SLOTS


@pytest.fixture
def state(tasks):
    s = EpisodeState(tasks["make_tea"], np.random.default_rng(0))
    yield s
    s.close()


def visible(world, frame):
    return {world.sim.names[i] for i in np.unique(frame.segmentation) if i >= 0}


def test_storage_is_out_of_the_cameras_view(state):
    w = state.world
    assert all(w.location(o) == STORAGE_NAME for o in w.objects)
    seen = visible(w, w.render(segmentation=True))
    assert not seen & set(w.objects)
    assert {"counter", "person"} <= seen


def test_person_is_in_the_segmentation_mask_while_reaching(state):
    w = state.world
    while "boil_water" not in state.started:
        state.advance(0.1)
    state.advance(1.5)  # walking and reaching for the kettle
    mask = w.render(segmentation=True).segmentation
    person = w.sim.bodies["person"]
    assert (mask == person).sum() > 200
    assert state.person.body.grip_point()[2] < 0.3


def test_robot_moves_an_object_by_a_contact_checked_grasp():
    w = World({"cup": 0})
    r = Robot(w)
    r.start_move("cup", "tray")
    result, touched = None, False
    while result is None:
        result = r.tick()
        w.sim.step()
        touched |= all(w.sim.in_contact("robot", "cup", link_a=f) for f in (9, 10))
    assert result.ok, result
    assert touched
    for _ in range(60):
        r.tick()
        w.sim.step()
    assert w.location("cup") == "tray"
    w.close()


def move_and_settle(w, r, obj: str, destination: str, after_tick=None):
    """Start ``move(obj, destination)``, tick until the skill ends (at most 6000 ticks, calling
    ``after_tick()`` after each), then 1 s more; the skill's result and ``obj``'s place then.
    Closes the world."""
    r.start_move(obj, destination)
    result = None
    for _ in range(6000):
        result = r.tick()
        w.sim.step()
        if after_tick is not None:
            after_tick()
        if result is not None:
            break
    for _ in range(240):
        r.tick()
        w.sim.step()
    place = w.location(obj)
    w.close()
    return result, place


def drop_mid_carry(regrasps: int):
    """A cup move whose grasp lets go 0.3 s after the lift-off began: the skill's result, the
    cup's place 1 s later and how many times the gripper took hold of it."""
    w = World({"cup": 0})
    r = Robot(w, RobotConfig(regrasps=regrasps))
    seen = {"grasps": 0, "dropped": False, "held_ticks": 0, "holding": None}

    def after_tick():
        seen["grasps"] += r.holding == "cup" and seen["holding"] is None
        seen["holding"] = r.holding
        seen["held_ticks"] = seen["held_ticks"] + 1 if r.holding else 0
        if not seen["dropped"] and seen["held_ticks"] == int(0.3 / w.sim.time_step):
            w.sim.detach(r._constraint)  # the grasp fails: the cup falls from the fingers
            r._constraint, seen["dropped"] = None, True
            r._open_fingers()

    result, place = move_and_settle(w, r, "cup", "tray", after_tick)
    return result, place, seen["grasps"]


def test_a_slipped_object_is_picked_up_again_and_placed():
    result, place, grasps = drop_mid_carry(regrasps=1)
    assert result.ok, result
    assert place == "tray"
    assert grasps == 2


def test_without_regrasps_a_slip_ends_the_skill():
    result, place, grasps = drop_mid_carry(regrasps=0)
    assert not result.ok and result.reason == "slipped"
    assert place != "tray"
    assert grasps == 1


def knocked_aside_at_the_grasp(retargets: int):
    """A napkin move whose first grasp closes on nothing: as the fingers start to close, the
    napkin lands 6 cm aside (knocked over from its edge). The skill's result and the napkin's
    place 1 s later."""
    w = World({"napkin": 0})
    r = Robot(w, RobotConfig(retargets=retargets))
    grasp, knocked = r._grasp, []

    def knocking(obj):
        if not knocked:
            x, y, _ = w.position(obj)
            w.sim.set_base_pose(obj, (x + 0.06, y, w.heights[obj] / 2))
            knocked.append(True)
        yield from grasp(obj)

    r._grasp = knocking
    return move_and_settle(w, r, "napkin", "tray")


def test_a_grasp_that_knocked_its_object_aside_aims_again():
    result, place = knocked_aside_at_the_grasp(retargets=3)
    assert result is not None and result.ok, result
    assert place == "tray"


def test_without_retargets_a_knocked_object_ends_the_skill_without_contact():
    result, place = knocked_aside_at_the_grasp(retargets=0)
    assert result is not None and not result.ok and result.reason == "no_contact"
    assert place != "tray"


def person_in_the_way_at_the_grasp(retargets: int):
    """A napkin move during whose first close the person is within the safety distance for
    0.5 s (their arm reaching past the hand into storage, which used to shove the hand off the
    napkin). The skill's result, the napkin's place 1 s later and the hand's highest point
    while the person was near."""
    w = World({"napkin": 0})
    r = Robot(w, RobotConfig(retargets=retargets))
    grasp, near = r._grasp, {"ticks": 0, "started": False, "top": 0.0}

    def grasping(obj):
        if not near["started"]:
            near["started"], near["ticks"] = True, int(0.5 / w.sim.time_step)
        yield from grasp(obj)

    def after_tick():
        if near["ticks"] > 0:
            near["ticks"] -= 1
            near["top"] = max(near["top"], float(r.ee_position()[2]))

    r._grasp = grasping
    r._person_near = lambda: near["ticks"] > 0
    result, place = move_and_settle(w, r, "napkin", "tray", after_tick)
    return result, place, near["top"]


def test_a_close_cut_short_by_the_person_backs_off_and_grasps_once_clear():
    result, place, top = person_in_the_way_at_the_grasp(retargets=3)
    assert result is not None and result.ok, result
    assert place == "tray"
    assert top > 0.1  # the hand rose towards home while the person was near


def test_without_retargets_the_person_in_the_way_ends_the_skill_as_blocked():
    result, place, _ = person_in_the_way_at_the_grasp(retargets=0)
    assert result is not None and not result.ok and result.reason == "blocked"
    assert place == STORAGE_NAME


def test_an_object_still_settling_counts_as_moved():
    w = World({"napkin": 0})
    r = Robot(w)
    now = w.position("napkin")
    assert r._moved("napkin", now + [0.0, 0.0, 0.03])  # it was leaning, 3 cm higher
    assert r._moved("napkin", now + [0.02, 0.0, 0.0])
    assert not r._moved("napkin", now + [0.005, 0.0, 0.005])
    w.close()


def test_grasp_out_of_reach_fails_cleanly_and_leaves_the_object():
    w = World({"cup": 0})
    w.sim.set_base_pose("cup", (-0.45, -0.2, w.heights["cup"] / 2))
    for _ in range(30):
        w.sim.step()
    before = w.position("cup")
    r = Robot(w)
    r.start_move("cup", "tray")
    result = None
    for _ in range(2400):
        result = r.tick() or result
        w.sim.step()
        if result is not None:
            break
    assert result is not None and not result.ok
    assert result.reason == "unreachable"
    assert np.allclose(w.position("cup"), before, atol=1e-3)
    w.close()


def run_until(state, condition, limit=60.0):
    while not condition() and state.time < limit:
        state.advance(0.25)
    assert condition(), f"timed out at {state.time:.1f} s"


def test_person_waits_while_the_robot_has_the_object_then_skips(state):
    state.start_intervention("kettle", "stove")
    run_until(state, lambda: state.completed or "get_teabag" in state.started)
    kinds = [(e.kind, e.step) for e in state.events if e.actor == "person"]
    assert ("waiting", "boil_water") in kinds
    assert ("skipped", "boil_water") in kinds
    assert "boil_water" not in state.started
    assert state.done_by["boil_water"] == "robot"


def test_person_fetches_an_object_from_where_the_robot_misplaced_it(state):
    state.start_intervention("cup", "sink")
    run_until(state, lambda: state.world.location("cup") == "sink")
    run_until(state, lambda: state.completed, limit=150)
    assert state.world.location("cup") == "counter_left"
    assert state.done_by["get_cup"] == "person"


def test_culling_leaves_the_physics_alone():
    """Episodes with and without culling see the same frames: deciding what to hide must not
    touch the state the robot's controller reads (it once refreshed the links' kinematics)."""
    from hri_demo.envs.collab import CollabEnv
    from hri_demo.envs.state import EpisodeConfig
    from hri_demo.policies.simple import OraclePolicy
    from hri_demo.sim.world import WorldConfig
    from hri_demo.vocab.actions import encode

    images = []
    for cull in (True, False):
        env = CollabEnv("make_toast", config=EpisodeConfig(world=WorldConfig(cull=cull)))
        try:
            obs, _ = env.reset(seed=3)
            oracle, frames = OraclePolicy(), []
            oracle.reset(env.task, np.random.default_rng(0))
            for _ in range(24):
                frames.append(obs["image"])
                obs, *_ = env.step(encode(oracle.act(obs, env.state).move))
            images.append(np.stack(frames))
        finally:
            env.close()
    assert np.array_equal(*images)


def test_culled_renders_equal_full_renders_pixel_for_pixel():
    """The robot's unseen links are left out of renders (sim.culling): same RGB, depth and mask
    as the full render, at home and while the arm reaches into view."""
    from hri_demo.envs.collab import CollabEnv
    from hri_demo.policies.simple import OraclePolicy
    from hri_demo.vocab.actions import encode

    env = CollabEnv("make_tea", split="shifted")  # shifted: a moved camera too
    try:
        obs, _ = env.reset(seed=1)
        oracle = OraclePolicy()
        oracle.reset(env.task, np.random.default_rng(0))
        world, culled_links, in_view = env.state.world, 0, 0
        for _ in range(60):
            culler = world._cullers["robot"]
            hidden = culler.hidden(world.camera.view_projection)
            culled_links += len(hidden)
            full = world.camera.render(depth=True, segmentation=True)
            fast = world.render(depth=True, segmentation=True)
            assert np.array_equal(full.rgb, fast.rgb)
            assert np.array_equal(full.depth, fast.depth)
            assert np.array_equal(full.segmentation, fast.segmentation)
            in_view += int(np.any(full.segmentation == world.sim.bodies["robot"]))
            obs, _, terminated, truncated, _ = env.step(encode(oracle.act(obs, env.state).move))
            if terminated or truncated:
                break
        assert culled_links > 0 and in_view > 10  # both cases were met
        after = [d[7] for d in world.sim.client.getVisualShapeData(world.sim.bodies["robot"])]
        assert all(rgba[3] == 1.0 for rgba in after)  # colours restored
    finally:
        env.close()


def test_an_object_fallen_off_the_counter_goes_back_to_its_storage_slot():
    w = World({"cup": 3, "milk": 5})
    slot = w.storage_xy["milk"]
    w.sim.set_base_pose("milk", (1.4, 0.0, -0.5))  # beyond the counter's end, above the floor
    for _ in range(120):
        w.sim.step()
    assert w.position("milk")[2] < -0.6 and w.return_fallen() == ["milk"]
    for _ in range(60):
        w.sim.step()
    assert np.allclose(w.position("milk")[:2], slot, atol=0.01)
    assert w.location("milk") == STORAGE_NAME and w.return_fallen() == []
    w.close()


def test_the_robot_reaches_every_slot_but_not_the_counter_by_its_base():
    r = Robot(w := World({"cup": 0}))
    for xy in [
        *STORAGE_SLOTS,
        *(np.add((p.x, p.y), d) for p in PLACES.values() for d in PLACE_SLOTS),
    ]:
        assert r.reachable(xy), xy
    base = np.array(r.config.base_position[:2])
    assert not r.reachable(base + (0.1, -0.18))  # 0.21 m from the axis: the arm cannot point down
    assert not r.reachable((-0.6, -0.2))  # beyond its reach
    w.close()


def test_the_person_reaches_across_the_counter_only_to_the_middle():
    w = World({"napkin": 0})
    body = PersonBody(w)
    assert body.can_reach((0.27, 0.0, 0.012)) and body.can_reach((-0.4, -0.2, 0.012))
    assert not body.can_reach((0.27, 0.216, 0.012))  # by the robot's base
    w.close()


@pytest.mark.parametrize(
    "xy, returned",
    [((0.272, 0.216), True), ((0.08, 0.0), False), ((0.30, -0.17), False)],
    ids=["by-the-robot-base", "between-places", "on-the-person-side"],
)
def test_an_object_out_of_everyones_reach_goes_back_to_storage(tasks, xy, returned):
    s = EpisodeState(tasks["pour_juice"], np.random.default_rng(0))
    w = s.world
    w.sim.set_base_pose("napkin", (*xy, w.heights["napkin"] / 2 + 0.002))
    s.advance(0.5)
    in_storage = w.location("napkin") == STORAGE_NAME
    assert in_storage == returned
    lines = [e.text for e in s.events if e.kind == "returned"]
    assert lines == (["napkin out of everyone's reach: back in storage"] if returned else [])
    s.close()


@pytest.mark.parametrize(
    "y, claimed, returned",
    [(0.19, False, True), (0.24, False, True), (0.11, False, False), (0.19, True, False)],
    ids=["storage-beyond-the-arm", "beside-storage", "off-its-slot-in-reach", "robot-claimed"],
)
def test_an_object_beyond_the_persons_arm_goes_back_to_its_slot(y, claimed, returned):
    """In storage or outside every place; the robot could reach it, but that does not count."""
    w = World({"bowl": 5})  # slot (0.60, 0.08)
    body, robot = PersonBody(w), Robot(w)
    w.sim.set_base_pose("bowl", (0.6, y, w.heights["bowl"] / 2 + 0.002))
    w.claimed_by_robot = "bowl" if claimed else None
    for _ in range(60):
        w.sim.step()
    assert w.location("bowl") == (STORAGE_NAME if y < 0.2 else None)
    assert robot.reachable(w.position("bowl")[:2])
    assert w.return_beyond_person(body.can_reach) == (["bowl"] if returned else [])
    for _ in range(30):
        w.sim.step()
    assert np.allclose(w.position("bowl")[:2], (0.6, 0.08 if returned else y), atol=0.01)
    w.close()


@dataclass(frozen=True)
class Stall:
    """A test episode that used to stall, replayed with its robot moves (env step index: move)."""

    task: str
    seed: int
    moves: dict
    failure: str  # the robot's failed skill that set it off
    returned: str  # the task line that now puts the object back
    steps: int  # env steps of 0.5 s within which the task must now complete


STALLS = {
    # the person's arm knocks the napkin out of the gripper; it lands by the robot's base, where
    # neither can pick it up
    "napkin-dropped-by-the-robot-base": Stall(
        "pour_juice",
        2000000,
        {12: Move("napkin", "tray"), 29: Move("bread", "counter_left")},
        "skill: move(napkin, tray) failed: unreachable",
        "returned: napkin out of everyone's reach: back in storage",
        steps=120,
    ),
}


@pytest.mark.parametrize("case", STALLS, ids=str)
def test_an_object_out_of_the_persons_reach_does_not_stall_the_task(case):
    """The person used to try for ever."""
    stall = STALLS[case]
    env = CollabEnv(task=stall.task, split="test")
    env.reset(seed=stall.seed)
    texts = []
    for i in range(stall.steps):
        *_, terminated, _, info = env.step(encode(stall.moves.get(i)))
        texts += [f"{e['kind']}: {e['text']}" for e in info["events"]]
        if terminated:
            break
    assert stall.failure in texts
    assert stall.returned in texts
    assert env.unwrapped.state.completed
    env.close()


def test_a_grasp_beside_the_persons_hand_waits_instead_of_shoving_the_storage_row():
    """set_table, test seed 2000008: the gripper used to close on the napkin while the person's
    arm reached past it into storage; the arm was shoved, missed the napkin and pushed the bowl
    beyond the person's reach. The close now gives way to the person and grasps once clear."""
    moves = {12: Move("napkin", "tray"), 27: Move("fork", "tray"), 51: Move("knife", "tray")}
    env = CollabEnv(task="set_table", split="test")
    env.reset(seed=2000008)
    texts = []
    for i in range(200):
        *_, terminated, _, info = env.step(encode(moves.get(i)))
        texts += [f"{e['kind']}: {e['text']}" for e in info["events"]]
        if terminated:
            break
    assert "skill: move(napkin, tray) succeeded" in texts
    assert not [t for t in texts if t.startswith("returned:") or "failed" in t]
    assert env.unwrapped.state.completed
    env.close()


def test_shift_factors_change_only_what_they_name_and_look_the_same_alone():
    from hri_demo.sim.appearance import FACTORS, Appearance, draw_shift
    from hri_demo.sim.camera import CameraConfig

    cam, objects = CameraConfig(), ["cup", "milk"]
    draw = lambda factors: draw_shift(np.random.default_rng(7), objects, cam, factors)  # noqa: E731
    full_look, full_cam = draw(FACTORS)
    assert draw(()) == (Appearance(), cam)
    look, moved = draw(("camera",))
    assert look == Appearance() and moved.light_direction == cam.light_direction
    assert moved.eye == full_cam.eye != cam.eye and moved.target == full_cam.target
    look, lit = draw(("light",))
    assert lit.eye == cam.eye and lit.light_direction == full_cam.light_direction
    look, same = draw(("colour",))
    assert look == full_look != Appearance() and same == cam
    with pytest.raises(ValueError, match="unknown shift factors"):
        draw(("fog",))
