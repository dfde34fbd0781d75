"""The kitchen: counter, named places, storage out of the camera's view, objects, robot, person.

World frame: counter top is z = 0, +x along the counter (storage at the +x end), +y from the
person's side to the robot's side. Metres, seconds (simulation time).
"""

from __future__ import annotations

from contextlib import ExitStack
from dataclasses import dataclass, field

import numpy as np

from hri_demo.sim.bullet import Sim
from hri_demo.sim.camera import Camera, CameraConfig, Frame, OverviewCamera
from hri_demo.sim.culling import BodyCuller
from hri_demo.vocab.catalog import PLACE_SLOTS, PLACES, STORAGE_NAME, STORAGE_SLOTS
from hri_demo.vocab.paths import OBJECT_URDF_DIR

COUNTER_HALF = (0.62, 0.25, 0.375)  # half extents of the counter block, m
COUNTER_CENTRE = (0.12, 0.0, -0.375)
STORAGE_X_MIN = 0.44  # objects with x beyond this lie in storage, m
RESTING_HEIGHT = 0.03  # an object whose bottom is within this of the counter top rests on it, m
SLOT_TOLERANCE = 0.02  # an object this far (m) from its storage slot's centre is off its slot
FALLEN_Z = -0.2  # an object whose centre is this far below the counter top has fallen off, m
STATIC_BODIES = ("floor", "counter", "pedestal")  # bodies that never move (besides the markers)
CULLED_BODIES = ("robot",)  # bodies whose unseen links renders leave out (sim.culling)


@dataclass(frozen=True)
class WorldConfig:
    gui: bool = False
    time_step: float = 1.0 / 120.0  # s
    camera: CameraConfig = field(default_factory=CameraConfig)
    counter_rgba: tuple[float, float, float, float] = (0.78, 0.70, 0.58, 1.0)
    cull: bool = True  # leave links the camera cannot see out of renders (same pixels, faster)


class World:
    """Owns one :class:`Sim` with the scene loaded; objects start in the given storage slots."""

    def __init__(self, objects: dict[str, int], config: WorldConfig = WorldConfig()) -> None:
        """``objects`` maps object name -> storage slot index (0..8)."""
        self.config = config
        self.sim = Sim(gui=config.gui, time_step=config.time_step)
        self._build_scene()
        self.objects = tuple(objects)
        self.storage_xy = {name: STORAGE_SLOTS[slot] for name, slot in objects.items()}
        self.heights: dict[str, float] = {}
        for name in self.objects:
            self._load_object(name)
        self.camera = Camera(self.sim.client, config.camera)
        self.holder: dict[str, str] = {}  # object -> "robot" / "person" while held
        self.last_placed_by: dict[str, str] = {}  # object -> who put it down last
        self.reserved: dict[str, np.ndarray] = {}  # object -> slot (x, y) it is being carried to
        self.claimed_by_robot: str | None = None  # object the robot's current skill is handling
        self._cullers: dict[str, BodyCuller] = {}  # made at the first render (robot loaded)

    # --- construction ---------------------------------------------------------------------------
    def _build_scene(self) -> None:
        s = self.sim
        s.load_urdf("floor", "plane.urdf", (0, 0, -0.75))
        s.create_box("counter", COUNTER_HALF, COUNTER_CENTRE, self.config.counter_rgba)
        for place in PLACES.values():
            half = (place.half_x - 0.004, place.half_y - 0.004)
            self._marker(place.name, (place.x, place.y), half, (0.9, 0.9, 0.88, 1))
        self._marker(STORAGE_NAME, (0.60, 0.0), (0.13, 0.13), (0.45, 0.32, 0.22, 1))

    def _marker(self, name: str, xy, half, rgba) -> None:
        c = self.sim.client
        vis = c.createVisualShape(3, halfExtents=[half[0], half[1], 0.001], rgbaColor=list(rgba))
        body = c.createMultiBody(0, -1, vis, basePosition=[xy[0], xy[1], 0.001])
        self.sim.register(f"marker_{name}", body)

    def _load_object(self, name: str) -> None:
        xy = self.storage_xy[name]
        self.sim.load_urdf(name, OBJECT_URDF_DIR / f"{name}.urdf", (xy[0], xy[1], 0.5))
        lo, hi = self.sim.get_aabb(name)
        self.heights[name] = float(hi[2] - lo[2])
        self._put_in_storage(name)

    def _put_in_storage(self, name: str) -> None:
        """Stand the object upright, at rest, on its storage slot."""
        xy = self.storage_xy[name]
        self.sim.set_base_pose(name, (xy[0], xy[1], self.heights[name] / 2 + 1e-4))
        self.sim.client.resetBaseVelocity(self.sim.bodies[name], [0, 0, 0], [0, 0, 0])

    def return_fallen(self) -> list[str]:
        """Put every object that has fallen off the counter (nobody in the scene can pick it up
        from the floor) back upright in its storage slot, at rest; returns their names."""
        fallen = [
            o for o in self.objects if o not in self.holder and self.position(o)[2] < FALLEN_Z
        ]
        for name in fallen:
            self._put_in_storage(name)
        return fallen

    def return_stranded(self, can_be_picked) -> list[str]:
        """Put back in storage every object at rest on the counter outside the places and storage
        that nobody can pick up: ``can_be_picked(point)`` is False for its top point (world, m).
        (A dropped object can land by the robot's base, out of the person's reach.)"""
        return self._return_resting(
            lambda o: self.location(o) is None and not can_be_picked(self._top_point(o))
        )

    def return_beyond_person(self, person_can_reach) -> list[str]:
        """Put back on its slot every object at rest in storage or outside every place that is
        off its slot (by more than ``SLOT_TOLERANCE``) and beyond the person's arm:
        ``person_can_reach(point)`` is False for its top point (world, m). The person takes each
        object from wherever it lies and would try for ever; the robot's reach does not count,
        as it moves only what its policy chooses. (A gripper that misses an object beside the
        person's hand can shove its neighbour across the storage row.)"""
        return self._return_resting(
            lambda o: (
                self.location(o) in (None, STORAGE_NAME)
                and np.linalg.norm(self.position(o)[:2] - self.storage_xy[o]) > SLOT_TOLERANCE
                and not person_can_reach(self._top_point(o))
            )
        )

    def _return_resting(self, lost) -> list[str]:
        """Put every object at rest that the robot has not claimed and ``lost(name)`` holds for
        back upright on its storage slot; returns their names."""
        names = [
            o for o in self.objects if o != self.claimed_by_robot and self._resting(o) and lost(o)
        ]
        for name in names:
            self._put_in_storage(name)
        return names

    def _resting(self, name: str) -> bool:
        """Not held, on the counter and still (below 1 cm/s)."""
        if name in self.holder or self.position(name)[2] < 0:
            return False
        velocity, _ = self.sim.client.getBaseVelocity(self.sim.bodies[name])
        return float(np.linalg.norm(velocity)) < 0.01

    def _top_point(self, name: str) -> np.ndarray:
        pos = self.position(name)
        return np.array([pos[0], pos[1], self.top(name)])

    # --- queries --------------------------------------------------------------------------------
    def position(self, name: str) -> np.ndarray:
        return self.sim.get_base_position(name)

    def top(self, name: str) -> float:
        """Height of the object's highest point now (it may have toppled), m."""
        return float(self.sim.get_aabb(name)[1][2])

    def location(self, name: str) -> str | None:
        """The place an object rests in, ``"storage"``, or None (held, moving, elsewhere)."""
        if name in self.holder:
            return None
        pos = self.position(name)
        if pos[2] - self.heights[name] / 2 > RESTING_HEIGHT:
            return None
        if pos[0] >= STORAGE_X_MIN and abs(pos[1]) < 0.2:
            return STORAGE_NAME
        for place in PLACES.values():
            if abs(pos[0] - place.x) <= place.half_x and abs(pos[1] - place.y) <= place.half_y:
                return place.name
        return None

    def reserve_slot(self, place: str, for_object: str, side: str = "person") -> np.ndarray:
        """Counter position (x, y) of a slot of ``place`` that no other object occupies or is
        being carried to, the row nearest ``side`` ("person": -y, "robot": +y) first. It stays
        reserved for ``for_object`` until :meth:`unreserve`."""
        p = PLACES[place]
        others = [self.position(o)[:2] for o in self.objects if o != for_object]
        others += [xy for o, xy in self.reserved.items() if o != for_object]
        slots = sorted(PLACE_SLOTS, key=lambda d: d[1] if side == "person" else -d[1])
        xy = np.array([p.x, p.y])
        for dx, dy in slots:
            slot = np.array([p.x + dx, p.y + dy])
            if all(np.linalg.norm(slot - o) > 0.045 for o in others):
                xy = slot
                break
        self.reserved[for_object] = xy
        return xy

    def unreserve(self, obj: str) -> None:
        self.reserved.pop(obj, None)

    def static_bodies(self) -> tuple[str, ...]:
        """The names of the bodies that never move."""
        return tuple(n for n in self.sim.bodies if n in STATIC_BODIES or n.startswith("marker_"))

    def overview_camera(self) -> OverviewCamera:
        """The demo video's camera over this world, its plate made of the bodies that never move."""
        return OverviewCamera(self.sim, static=self.static_bodies())

    def render(self, depth: bool = False, segmentation: bool = False) -> Frame:
        """The camera's frame; the robot's links it cannot see are culled (``config.cull``)."""
        if not self.config.cull or self.config.gui:  # (a window would show the arm flicker)
            return self.camera.render(depth=depth, segmentation=segmentation)
        for name in CULLED_BODIES:
            if name in self.sim.bodies and name not in self._cullers:
                self._cullers[name] = BodyCuller(self.sim.client, self.sim.bodies[name])
        with ExitStack() as stack:
            for culler in self._cullers.values():
                stack.enter_context(culler.culled(self.camera.view_projection))
            return self.camera.render(depth=depth, segmentation=segmentation)

    def close(self) -> None:
        self.sim.close()
