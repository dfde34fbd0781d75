"""The fixed camera over the work area, rendered headless with PyBullet's CPU (Tiny) renderer.

Frames: RGB ``(H, W, 3) uint8``, depth ``(H, W) float32`` in metres from the camera, and a
segmentation mask ``(H, W) int32`` of body ids (-1 for background).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p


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
