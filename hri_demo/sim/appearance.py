"""Visual shifts of the kitchen: the "shifted" split, our stand-in for the paper's real scenes.

A shift changes only what the camera sees, never the physics: the counter's colour, each
object's colour, the light direction and the camera pose. Ranges (uniform, drawn from the
episode's own visual stream so states and targets stay those of the unshifted episode):

* counter colour: each RGB channel +-0.15 (clipped to 0..1);
* object colours: each RGB channel of each object +-0.12 (clipped);
* light direction: the default direction turned by up to 35 degrees (kept above the horizon);
* camera: eye moved by up to 4 cm and target by up to 3 cm along each axis.

``scale`` multiplies every range: training data may randomise its look with this family at
:data:`RANDOMISED_LOOK_SCALE` times the ranges (``generate_data --randomise-look``, domain
randomisation), so the shifted splits' looks lie inside what training saw. ``factors`` keeps
only some of the three (``colour``, ``light``, ``camera``): every draw is
still made, so a factor looks the same with or without the others
(measured per factor on val_shifted, ``docs/decisions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hri_demo.sim.camera import CameraConfig

COUNTER_JITTER = 0.15
OBJECT_JITTER = 0.12
LIGHT_MAX_TURN_DEG = 35.0
EYE_JITTER = 0.04  # m
TARGET_JITTER = 0.03  # m
FACTORS = ("colour", "light", "camera")
RANDOMISED_LOOK_SCALE = 1.5  # ranges of the training split's randomised looks, in shift ranges


@dataclass(frozen=True)
class Appearance:
    """Colour changes applied after loading; (0, 0, 0) offsets change nothing."""

    counter_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    object_offsets: tuple[tuple[str, tuple[float, float, float]], ...] = ()


def _turn(direction, rng: np.random.Generator, max_deg: float) -> tuple[float, float, float]:
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    axis = rng.normal(size=3)
    axis -= axis.dot(d) * d
    axis /= np.linalg.norm(axis)
    angle = np.radians(rng.uniform(0, max_deg))
    turned = d * np.cos(angle) + axis * np.sin(angle)
    turned[2] = abs(turned[2])
    return tuple(float(v) for v in turned)


def draw_shift(
    rng: np.random.Generator,
    objects,
    camera: CameraConfig,
    factors: tuple[str, ...] = FACTORS,
    scale: float = 1.0,
):
    """A random shift within the documented ranges times ``scale``: (Appearance, shifted
    CameraConfig), of the given ``factors`` only (the others left as they are)."""
    unknown = set(factors) - set(FACTORS)
    if unknown:
        raise ValueError(f"unknown shift factors {sorted(unknown)} (known: {', '.join(FACTORS)})")
    jitter = lambda r: tuple(float(v) for v in rng.uniform(-r * scale, r * scale, 3))  # noqa: E731
    appearance = Appearance(
        counter_offset=jitter(COUNTER_JITTER),
        object_offsets=tuple((o, jitter(OBJECT_JITTER)) for o in sorted(objects)),
    )
    shifted = replace(
        camera,
        eye=tuple(e + d for e, d in zip(camera.eye, jitter(EYE_JITTER), strict=True)),
        target=tuple(t + d for t, d in zip(camera.target, jitter(TARGET_JITTER), strict=True)),
        light_direction=_turn(camera.light_direction, rng, LIGHT_MAX_TURN_DEG * scale),
    )
    if "colour" not in factors:
        appearance = Appearance()
    if "light" not in factors:
        shifted = replace(shifted, light_direction=camera.light_direction)
    if "camera" not in factors:
        shifted = replace(camera, light_direction=shifted.light_direction)
    return appearance, shifted


def apply(sim, appearance: Appearance) -> None:
    """Re-colour the counter and the objects in ``sim`` (visual shapes only)."""
    c = sim.client
    changes = [("counter", appearance.counter_offset), *appearance.object_offsets]
    for name, offset in changes:
        body = sim.bodies[name]
        rgba = np.array(c.getVisualShapeData(body)[0][7], dtype=float)
        rgba[:3] = np.clip(rgba[:3] + offset, 0.0, 1.0)
        c.changeVisualShape(body, -1, rgbaColor=rgba.tolist())
