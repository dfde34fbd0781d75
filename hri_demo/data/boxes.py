"""Ground-truth boxes from PyBullet's segmentation mask.

A box is the tight pixel extent of a body's *visible* pixels: an object hidden behind another or
out of view has no pixels and so no box. Bodies with fewer than :data:`MIN_PIXELS` visible
pixels get no box either (a speck is not a detection target). Coordinates as in
:class:`hri_demo.vocab.records.Box` (x0, y0 inclusive; x1, y1 exclusive; pixels).
"""

from __future__ import annotations

import numpy as np

from hri_demo.vocab.records import Box

MIN_PIXELS = 4
PERSON = "person"


def boxes_from_mask(mask: np.ndarray, classes: dict[int, str]) -> tuple[Box, ...]:
    """One box per body id in ``classes`` (id -> class name) visible in ``mask`` (H, W)."""
    out = []
    for body, name in sorted(classes.items(), key=lambda kv: kv[1]):
        ys, xs = np.nonzero(mask == body)
        if len(xs) < MIN_PIXELS:
            continue
        out.append(
            Box(name, float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
        )
    return tuple(out)


def detection_classes(world) -> dict[int, str]:
    """Body id -> class for what the detector learns: the objects and the person."""
    classes = {world.sim.bodies[o]: o for o in world.objects}
    classes[world.sim.bodies[PERSON]] = PERSON
    return classes
