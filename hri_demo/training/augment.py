"""Training augmentations: what the held-out splits change, the training split must not teach
the model to rely on.

* **Words.** Held-out episodes say their steps with paraphrases training never hears, so most of
  their words are ``<unk>`` to the model. :func:`mask_words` replaces each utterance token by
  ``<unk>`` with a rate drawn per sample from U(0, ``max_rate``): some samples keep every word,
  some keep almost none, and the model must read the intent from what it sees as well.
* **Look (domain randomisation).** :class:`Randomisation` is a generic sim-to-real family drawn
  per frame with torchvision's transforms: colour jitter (brightness, contrast, saturation,
  hue), per-channel gain, and a random affine and perspective warp of the whole image, boxes
  moved with it. It is not the shifted split's generator (that one re-colours each object
  separately, turns the light and moves the camera in 3-D), and its ranges were set before any
  shifted episode was looked at. Stage one trains the detector on randomised frames.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import torch
from torchvision import tv_tensors
from torchvision.transforms import v2


def mask_words(
    words: torch.Tensor, rng: np.random.Generator, unk_id: int, max_rate: float, pad_id: int
) -> torch.Tensor:
    """(B, L) utterance ids with each non-pad token replaced by ``unk_id`` at a per-row rate drawn
    from U(0, ``max_rate``); ``max_rate`` 0 returns ``words`` unchanged."""
    if max_rate <= 0:
        return words
    rate = rng.uniform(0, max_rate, (len(words), 1))  # (B, 1)
    hit = torch.from_numpy(rng.random(tuple(words.shape)) < rate)  # (B, L)
    return torch.where(hit & (words != pad_id), torch.full_like(words, unk_id), words)


@dataclass(frozen=True)
class Randomisation:
    """Ranges of :func:`randomise` (torchvision's conventions). ``probability``: share of frames
    randomised; the rest are left as they are."""

    probability: float = 0.8
    brightness: float = 0.3  # factor in 1 +- brightness
    contrast: float = 0.3
    saturation: float = 0.4
    hue: float = 0.04  # hue turned by up to this share of the colour circle
    gain: float = 0.12  # per-channel multiplicative gain in 1 +- gain
    degrees: float = 5.0  # image rotation in +-degrees
    translate: float = 0.1  # translation in +-translate of the image size, each axis (YOLOv3's)
    scale: float = 0.15  # zoom in 1 +- scale
    perspective: float = 0.15  # distortion scale of the perspective warp (half the frames)


@functools.cache
def _transform(r: Randomisation) -> v2.Transform:
    """The torchvision pipeline of ``r`` (built once per set of ranges; it holds no state)."""
    return v2.Compose(
        [
            v2.ColorJitter(r.brightness, r.contrast, r.saturation, r.hue),
            v2.RandomPerspective(r.perspective, p=0.5, fill=0),
            v2.RandomAffine(r.degrees, (r.translate, r.translate), (1 - r.scale, 1 + r.scale)),
            v2.ClampBoundingBoxes(),
            v2.SanitizeBoundingBoxes(min_size=2.0),
        ]
    )


def randomise(
    image: np.ndarray, boxes: torch.Tensor | None, rng: np.random.Generator, r: Randomisation
) -> tuple[np.ndarray, torch.Tensor | None]:
    """A randomised copy of an RGB uint8 (H, W, 3) image and its (N, 5) ``[cls, x0, y0, x1, y1]``
    px boxes (``None``: the image alone), or both unchanged (probability ``1 - r.probability``).
    Boxes are moved with the warp, clipped to the image, and dropped when under 2 px wide or high.
    Every draw comes from ``rng``: torchvision's draws run on a torch stream seeded from it and
    leave the global torch stream as it was."""
    if rng.random() >= r.probability:
        return image, boxes
    h, w = image.shape[:2]
    gain = torch.from_numpy(1 + rng.uniform(-r.gain, r.gain, 3)).float().view(3, 1, 1)  # (3,1,1)
    picture = tv_tensors.Image(torch.from_numpy(image).permute(2, 0, 1).float() / 255)  # (3,H,W)
    picture = tv_tensors.wrap((picture * gain).clamp(0, 1), like=picture)
    given = boxes if boxes is not None else torch.zeros(0, 5)  # (N, 5)
    sample = {
        "image": picture,
        "boxes": tv_tensors.BoundingBoxes(given[:, 1:], format="XYXY", canvas_size=(h, w)),
        "labels": given[:, 0],
    }
    with torch.random.fork_rng():
        torch.manual_seed(int(rng.integers(2**62)))
        out = _transform(r)(sample)
    pixels = (out["image"].clamp(0, 1) * 255).round().byte().permute(1, 2, 0).numpy()  # (H,W,3)
    if boxes is None:
        return np.ascontiguousarray(pixels), None
    moved = torch.cat([out["labels"].view(-1, 1), out["boxes"].as_subclass(torch.Tensor)], 1)
    return np.ascontiguousarray(pixels), moved.view(-1, 5)  # (N', 5)
