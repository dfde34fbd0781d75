"""A visual copy of a simulation: the same bodies, colours and poses in a client of its own, no
physics. The demo video renders its overview from a copy in a second process, so an episode does
not wait for that camera (the episode's own client is never shared between processes).

:func:`describe` gives what a copy needs to be built (plain data, so it can be sent to another
process), :func:`build` builds it, :func:`poses` reads every body's pose and joint positions and
:func:`apply` sets them on the copy. A body loaded from a URDF is loaded again from the same file;
any other body must be made of boxes (the counter, the markers, the pedestal), rebuilt from its
visual shapes.
"""

from __future__ import annotations

from dataclasses import dataclass

import pybullet as p

from hri_demo.sim.bullet import Sim

Pose = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]  # position, orn, joints


@dataclass(frozen=True)
class BodyLook:
    """How one body looks: its source, the colour of each visual shape, its number of joints."""

    name: str
    urdf: tuple[str, dict] | None  # (file, loadURDF keywords) it was loaded with; None: boxes
    boxes: tuple[tuple[tuple, tuple, tuple, tuple], ...]  # (half extents, rgba, frame pos, orn)
    colours: tuple[tuple[int, tuple[float, ...]], ...]  # (link, rgba) per visual shape
    joints: int


def describe(sim: Sim) -> tuple[BodyLook, ...]:
    """Every body of ``sim`` as it looks now, in the order it was made."""
    c, looks = sim.client, []
    for name, body in sim.bodies.items():
        shapes = c.getVisualShapeData(body)
        boxes = ()
        if name not in sim.urdfs:
            if any(d[1] != -1 or d[2] != p.GEOM_BOX for d in shapes):
                raise ValueError(f"body {name!r}: a copy rebuilds URDF bodies and boxes only")
            boxes = tuple((tuple(x / 2 for x in d[3]), d[7], d[5], d[6]) for d in shapes)
        colours = tuple((d[1], tuple(d[7])) for d in shapes)
        looks.append(BodyLook(name, sim.urdfs.get(name), boxes, colours, c.getNumJoints(body)))
    return tuple(looks)


def build(looks: tuple[BodyLook, ...]) -> Sim:
    """A client with a copy of each body, the same names and colours (poses: :func:`apply`)."""
    sim = Sim()
    c = sim.client
    for look in looks:
        if look.urdf is not None:
            path, kw = look.urdf
            sim.load_urdf(look.name, path, (0, 0, 0), **kw)
        else:
            shapes = [
                c.createVisualShape(
                    p.GEOM_BOX,
                    halfExtents=list(half),
                    rgbaColor=list(rgba),
                    visualFramePosition=list(pos),
                    visualFrameOrientation=list(orn),
                )
                for half, rgba, pos, orn in look.boxes
            ]
            sim.register(look.name, c.createMultiBody(0, -1, shapes[0]))
        body = sim.bodies[look.name]
        index: dict[int, int] = {}  # link -> shapes seen on it so far
        for (link, rgba), d in zip(look.colours, c.getVisualShapeData(body), strict=True):
            shape = index[link] = index.get(link, -1) + 1
            if tuple(d[7]) != rgba:
                c.changeVisualShape(body, link, shapeIndex=shape, rgbaColor=list(rgba))
    return sim


def poses(sim: Sim) -> tuple[Pose, ...]:
    """Every body's base pose and joint positions, in :func:`describe`'s order."""
    c, out = sim.client, []
    for body in sim.bodies.values():
        position, orientation = c.getBasePositionAndOrientation(body)
        n = c.getNumJoints(body)
        joints = tuple(s[0] for s in c.getJointStates(body, range(n))) if n else ()
        out.append((position, orientation, joints))
    return tuple(out)


def apply(sim: Sim, pose: tuple[Pose, ...]) -> None:
    """Put every body of the copy ``sim`` in the pose read by :func:`poses`."""
    c = sim.client
    for body, (position, orientation, joints) in zip(sim.bodies.values(), pose, strict=True):
        c.resetBasePositionAndOrientation(body, position, orientation)
        for j, q in enumerate(joints):
            c.resetJointState(body, j, q)
