"""The fixed camera over the work area, rendered headless with PyBullet's CPU (Tiny) renderer,
and the demo video's wide overview camera beside it.

Frames: RGB ``(H, W, 3) uint8``, depth ``(H, W) float32`` in metres from the camera, and a
segmentation mask ``(H, W) int32`` of body ids (-1 for background).

The overview is for people only: no policy sees it, and rendering it leaves the scene exactly as it
found it (the policy camera's frames are the same with or without it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from hri_demo.sim.bullet import Sim


@dataclass(frozen=True)
class CameraConfig:
    """Pinhole camera above the robot's side looking down at the counter and the person.

    Its view covers the five places and the person, not the storage at the +x end.
    """

    width: int = 128  # px
    height: int = 128  # px
    fov_deg: float = 32.0  # vertical field of view
    eye: tuple[float, float, float] = (0.0, 0.30, 1.45)  # world, m
    target: tuple[float, float, float] = (0.0, -0.24, 0.0)  # world, m
    near: float = 0.1  # m
    far: float = 4.0  # m
    light_direction: tuple[float, float, float] = (0.4, 0.6, 1.0)


@dataclass(frozen=True)
class Frame:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray | None  # (H, W) float32, m
    segmentation: np.ndarray | None  # (H, W) int32 body ids, -1 background


class Camera:
    def __init__(self, client, config: CameraConfig = CameraConfig()) -> None:
        self.client = client
        self.config = config
        c = config
        self.view = client.computeViewMatrix(list(c.eye), list(c.target), [0, 0, 1])
        self.projection = client.computeProjectionMatrixFOV(
            c.fov_deg, c.width / c.height, c.near, c.far
        )
        # (4, 4) world -> clip space, OpenGL convention (pybullet's lists are column-major)
        self.view_projection = (
            np.asarray(self.projection).reshape(4, 4).T @ np.asarray(self.view).reshape(4, 4).T
        )

    def render(self, depth: bool = False, segmentation: bool = False) -> Frame:
        c = self.config
        flags = 0 if segmentation else p.ER_NO_SEGMENTATION_MASK
        _, _, rgba, z, seg = self.client.getCameraImage(
            c.width,
            c.height,
            self.view,
            self.projection,
            renderer=p.ER_TINY_RENDERER,
            flags=flags,
            lightDirection=list(c.light_direction),
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(c.height, c.width, 4)[:, :, :3].copy()
        d = None
        if depth:
            zb = np.asarray(z, dtype=np.float32).reshape(c.height, c.width)
            d = (c.far * c.near / (c.far - (c.far - c.near) * zb)).astype(np.float32)
        s = None
        if segmentation:
            s = np.asarray(seg, dtype=np.int32).reshape(c.height, c.width)
            s = np.where(s >= 0, s & ((1 << 24) - 1), -1).astype(np.int32)
        return Frame(rgb, d, s)


#: The overview: from beyond the storage end of the counter (+x), up and a little to the person's
#: side (-y), wide enough for the person from head to feet, the whole arm on its stand and every
#: place on the counter.
OVERVIEW_CAMERA = CameraConfig(
    width=640,
    height=480,
    fov_deg=52.0,
    eye=(1.75, -0.45, 1.2),
    target=(-0.1, 0.0, -0.25),
    near=0.1,
    far=8.0,
)
BACKGROUND_DEPTH = 1.0 - 1e-6  # z-buffer value at and above which nothing was drawn


class OverviewCamera:
    """The demo video's camera: ``render()`` gives an RGB frame ``(H, W, 3) uint8``.

    Speed: the Tiny renderer's time goes mostly into the pixels it fills, and the bodies that
    never move (the floor, the counter, the place markers, the robot's pedestal: ``static``) fill
    most of this view's. They are rendered once, alone, in a client of their own (the plate, with
    its depth); each frame is then rendered with them hidden and composed with the plate pixel by
    pixel, whichever is nearer the camera. Their colours are restored right after each frame, so
    other cameras never see the change. A static body is the floor (loaded again from
    ``floor_urdf``) or a body made of boxes.
    """

    def __init__(
        self,
        sim: Sim,
        config: CameraConfig = OVERVIEW_CAMERA,
        static: tuple[str, ...] = ("floor",),
        floor: str = "floor",
        floor_urdf: str = "plane.urdf",  # the file the world loaded the floor from
    ) -> None:
        self.sim, self.config = sim, config
        self.camera = Camera(sim.client, config)
        self._static = tuple(sim.bodies[name] for name in static)
        self._floor = sim.bodies[floor]
        self._floor_urdf = floor_urdf
        self._rgba = [
            (body, d[1], list(d[7]))
            for body in self._static
            for d in sim.client.getVisualShapeData(body)
        ]
        self._plate: tuple[np.ndarray, np.ndarray] | None = None

    def render(self) -> np.ndarray:
        if self._plate is None:
            self._plate = self._render_plate()
        client = self.sim.client
        for body, link, rgba in self._rgba:
            client.changeVisualShape(body, link, rgbaColor=[*rgba[:3], 0.0])
        try:
            rgb, zbuffer = self._render(client)
        finally:
            for body, link, rgba in self._rgba:
                client.changeVisualShape(body, link, rgbaColor=rgba)
        plate_rgb, plate_z = self._plate
        behind = zbuffer >= plate_z  # (H, W): the static scene is nearer, or nothing moves there
        rgb[behind] = plate_rgb[behind]
        return rgb

    def _render_plate(self) -> tuple[np.ndarray, np.ndarray]:
        """The static bodies alone, rebuilt in a client of their own: RGB and z-buffer."""
        source = self.sim.client
        plate = Sim()
        try:
            for body in self._static:
                position, orientation = source.getBasePositionAndOrientation(body)
                if body == self._floor:
                    plate.client.loadURDF(self._floor_urdf, position, orientation)
                    continue
                for d in source.getVisualShapeData(body):
                    if d[1] != -1 or d[2] != p.GEOM_BOX:
                        name = self.sim.names.get(body, body)
                        raise ValueError(f"static body {name!r}: the plate rebuilds boxes only")
                    vis = plate.client.createVisualShape(
                        p.GEOM_BOX,
                        halfExtents=[x / 2 for x in d[3]],
                        rgbaColor=list(d[7]),
                        visualFramePosition=list(d[5]),
                        visualFrameOrientation=list(d[6]),
                    )
                    plate.client.createMultiBody(0, -1, vis, position, orientation)
            return self._render(plate.client)
        finally:
            plate.close()

    def _render(self, client) -> tuple[np.ndarray, np.ndarray]:
        c = self.config
        _, _, rgba, z, _ = client.getCameraImage(
            c.width,
            c.height,
            self.camera.view,
            self.camera.projection,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            lightDirection=list(c.light_direction),
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(c.height, c.width, 4)[:, :, :3].copy()
        return rgb, np.asarray(z, dtype=np.float32).reshape(c.height, c.width)
