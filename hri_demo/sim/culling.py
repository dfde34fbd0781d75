"""Frustum culling for the CPU renderer: links that cannot show are left out of a render.

PyBullet's Tiny renderer rasterizes every triangle of every visual shape, in view or not, and the
Panda's visual meshes (~100k triangles) are most of a frame's cost. A link whose oriented
bounding box (the box of its mesh vertices, in the link's URDF frame, grown by ``MARGIN``) lies
wholly outside one plane of the camera's view volume cannot put a pixel in the frame, so hiding
it for that render (alpha 0, which the renderer skips) gives the same image, depth and
segmentation mask, faster. Tests compare culled and full renders pixel for pixel, and culled and
unculled episodes frame for frame.
"""

from __future__ import annotations

from contextlib import contextmanager
from functools import cache

import numpy as np
import pybullet as p

MARGIN = 0.01  # m added to each side of a link's box: rounding never decides what is hidden
_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)  # (8, 3)


@cache
def _mesh_box(path: str, scale: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of an OBJ file's vertices times ``scale``, in the mesh's own frame (m)."""
    with open(path, errors="ignore") as f:
        v = np.array([[float(x) for x in line.split()[1:4]] for line in f if line.startswith("v ")])
    v = v * np.asarray(scale)
    return v.min(0) - MARGIN, v.max(0) + MARGIN


class BodyCuller:
    """Hides the mesh links of one body that a camera cannot see, for the length of a render."""

    def __init__(self, client, body: int) -> None:
        self.client, self.body = client, body
        self.links: dict[int, tuple[np.ndarray, list[float]]] = {}  # link -> (corners, rgba)
        for shape in client.getVisualShapeData(body):
            link, geometry, scale, path = shape[1], shape[2], shape[3], shape[4]
            offset_pos, offset_orn = shape[5], shape[6]
            if geometry != p.GEOM_MESH or not path or any(offset_pos) or offset_orn[3] != 1.0:
                continue  # primitives and offset visuals: always drawn
            lo, hi = _mesh_box(path.decode(), tuple(scale))
            self.links[link] = (lo + (hi - lo) * _CORNERS, list(shape[7]))  # (8, 3), rgba

    def _frame(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """The link's URDF frame in the world: (position (3,), rotation (3, 3))."""
        c = self.client
        if link == -1:  # the base's pose is its inertial frame's; undo the inertial offset
            pos, orn = c.getBasePositionAndOrientation(self.body)
            local_pos, local_orn = c.getDynamicsInfo(self.body, -1)[3:5]
            inv_pos, inv_orn = c.invertTransform(local_pos, local_orn)
            pos, orn = c.multiplyTransforms(pos, orn, inv_pos, inv_orn)
        else:
            # the transforms of the last step, not computeForwardKinematics=True: recomputing
            # them would change what the robot's controller reads next and so the episode
            state = c.getLinkState(self.body, link)
            pos, orn = state[4], state[5]
        return np.asarray(pos), np.array(c.getMatrixFromQuaternion(orn)).reshape(3, 3)

    def hidden(self, view_projection: np.ndarray) -> list[int]:
        """Links wholly outside the view volume of ``view_projection`` (4, 4), world -> clip."""
        out = []
        for link, (corners, _) in self.links.items():
            pos, rot = self._frame(link)
            world = corners @ rot.T + pos  # (8, 3)
            clip = np.c_[world, np.ones(8)] @ view_projection.T  # (8, 4)
            xyz, w = clip[:, :3], clip[:, 3:]
            if np.any(np.all(xyz < -w, axis=0)) or np.any(np.all(xyz > w, axis=0)):
                out.append(link)
        return out

    @contextmanager
    def culled(self, view_projection: np.ndarray):
        """Within the block, the links the camera cannot see are transparent (restored after)."""
        hide = self.hidden(view_projection)
        for link in hide:
            rgba = self.links[link][1]
            self.client.changeVisualShape(self.body, link, rgbaColor=[*rgba[:3], 0.0])
        try:
            yield hide
        finally:
            for link in hide:
                self.client.changeVisualShape(self.body, link, rgbaColor=self.links[link][1])
