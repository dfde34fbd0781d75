"""The kitchen's vocabulary: object names (one URDF each) and named places.

All positions are in the world frame, metres. The counter top is the plane z = 0; +x runs along
the counter (storage at the +x end, out of the camera's view), +y points from the person's side
to the robot's side.
"""

from dataclasses import dataclass

from hri_demo.vocab.paths import OBJECT_URDF_DIR

#: Every object the world can load: the stem of each URDF in ``robots/urdf/objects/``.
OBJECTS: tuple[str, ...] = tuple(sorted(p.stem for p in OBJECT_URDF_DIR.glob("*.urdf")))


@dataclass(frozen=True)
class Place:
    """A named area of the counter; objects put there go to its slots in order."""

    name: str
    x: float  # centre, m
    y: float  # centre, m
    half_x: float = 0.065  # half the area's extent along x, m
    half_y: float = 0.09  # half the area's extent along y, m


#: Places an object can be moved to (the destinations of the skill vocabulary).
PLACES: dict[str, Place] = {
    p.name: p
    for p in (
        Place("sink", -0.28, 0.0),
        Place("stove", -0.14, 0.0),
        Place("counter_left", 0.0, 0.0),
        Place("counter_right", 0.14, 0.0),
        Place("tray", 0.28, 0.0),
    )
}
DESTINATIONS: tuple[str, ...] = tuple(PLACES)

#: Offsets of the four slots of a place from its centre, m (filled in this order). Rows are
#: 0.10 m apart in y, the direction the robot's fingers open, so they clear the neighbours.
PLACE_SLOTS: tuple[tuple[float, float], ...] = (
    (-0.033, -0.05),
    (0.033, -0.05),
    (-0.033, 0.05),
    (0.033, 0.05),
)

#: Storage shelf at the +x end of the counter, out of the camera's view: 3 x 3 slots (x, y), m.
STORAGE_NAME = "storage"
STORAGE_SLOTS: tuple[tuple[float, float], ...] = tuple(
    (x, y) for x in (0.52, 0.60, 0.68) for y in (-0.08, 0.0, 0.08)
)
