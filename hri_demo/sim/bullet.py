"""One PyBullet physics client and the names of the bodies in it.

Modelled on panda-gym's ``PyBullet`` wrapper: the client is owned here (``p.DIRECT`` unless a GUI
is asked for), bodies are looked up by name, and nothing touches pybullet's module-global state,
so several worlds can live in one process. Positions are world-frame metres, orientations
quaternions (x, y, z, w), times simulation seconds.
"""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils.bullet_client import BulletClient


@contextlib.contextmanager
def _quiet_stdout():
    """Silence what PyBullet's C code prints on connect ("argv[0]=") on file descriptor 1."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(devnull)
        os.close(saved)


class Sim:
    """A physics client with a name -> body-id map and a fixed time step."""

    def __init__(self, gui: bool = False, time_step: float = 1.0 / 240.0) -> None:
        with _quiet_stdout():
            self.client = BulletClient(connection_mode=p.GUI if gui else p.DIRECT)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.client.setTimeStep(time_step)
        self.client.setPhysicsEngineParameter(
            deterministicOverlappingPairs=1, numSolverIterations=50
        )
        self.client.setGravity(0.0, 0.0, -9.81)
        if gui:
            self.client.configureDebugVisualizer(p.COV_ENABLE_GUI, 0)
        self.time_step = time_step
        self.steps = 0
        self.bodies: dict[str, int] = {}
        self.names: dict[int, str] = {}
        self.urdfs: dict[str, tuple[str, dict]] = {}  # name -> (file, loadURDF keywords)

    @property
    def time(self) -> float:
        """Simulation time since the client was made, s."""
        return self.steps * self.time_step

    def step(self) -> None:
        self.client.stepSimulation()
        self.steps += 1

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    # --- bodies -------------------------------------------------------------------------------
    def register(self, name: str, body_id: int) -> int:
        if name in self.bodies:
            raise ValueError(f"body name {name!r} is already used")
        self.bodies[name] = body_id
        self.names[body_id] = name
        return body_id

    def load_urdf(self, name: str, path: str, position, orientation=(0, 0, 0, 1), **kw) -> int:
        body = self.client.loadURDF(
            str(path), basePosition=list(position), baseOrientation=list(orientation), **kw
        )
        self.register(name, body)
        self.urdfs[name] = (str(path), dict(kw))
        return body

    def create_box(self, name: str, half_extents, position, rgba, mass: float = 0.0) -> int:
        """A box body; mass 0 makes it static."""
        c = self.client
        col = c.createCollisionShape(p.GEOM_BOX, halfExtents=list(half_extents))
        vis = c.createVisualShape(p.GEOM_BOX, halfExtents=list(half_extents), rgbaColor=list(rgba))
        body = c.createMultiBody(mass, col, vis, basePosition=list(position))
        return self.register(name, body)

    def get_base_position(self, name: str) -> np.ndarray:
        return np.array(self.client.getBasePositionAndOrientation(self.bodies[name])[0])

    def get_base_orientation(self, name: str) -> np.ndarray:
        return np.array(self.client.getBasePositionAndOrientation(self.bodies[name])[1])

    def set_base_pose(self, name: str, position, orientation=(0, 0, 0, 1)) -> None:
        self.client.resetBasePositionAndOrientation(
            self.bodies[name], list(position), list(orientation)
        )

    def get_link_position(self, name: str, link: int) -> np.ndarray:
        return np.array(self.client.getLinkState(self.bodies[name], link)[4])

    def get_aabb(self, name: str, link: int = -1) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.client.getAABB(self.bodies[name], link)
        return np.array(lo), np.array(hi)

    def in_contact(self, a: str, b: str, link_a: int | None = None) -> bool:
        kw = {} if link_a is None else {"linkIndexA": link_a}
        return len(self.client.getContactPoints(self.bodies[a], self.bodies[b], **kw)) > 0

    def closer_than(self, a: str, b: str, distance: float) -> bool:
        pts = self.client.getClosestPoints(self.bodies[a], self.bodies[b], distance)
        return len(pts) > 0

    def attach(self, holder: str, link: int, obj: str) -> int:
        """Fix ``obj`` to ``holder``'s ``link`` in their current relative pose; returns the id."""
        c = self.client
        h_pos, h_orn = c.getLinkState(self.bodies[holder], link)[4:6]
        o_pos, o_orn = c.getBasePositionAndOrientation(self.bodies[obj])
        inv_pos, inv_orn = c.invertTransform(h_pos, h_orn)
        rel_pos, rel_orn = c.multiplyTransforms(inv_pos, inv_orn, o_pos, o_orn)
        cid = c.createConstraint(
            self.bodies[holder],
            link,
            self.bodies[obj],
            -1,
            p.JOINT_FIXED,
            [0, 0, 0],
            rel_pos,
            [0, 0, 0],
            rel_orn,
        )
        c.changeConstraint(cid, maxForce=200.0)
        return cid

    def detach(self, constraint_id: int) -> None:
        self.client.removeConstraint(constraint_id)
