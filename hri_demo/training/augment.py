"""Stage two's augmentations: what the held-out splits change, the training split must not
teach the model to rely on.

* **Words.** Held-out episodes say their steps with paraphrases training never hears, so most of
  their words are ``<unk>`` to the model. :func:`mask_words` replaces each utterance token by
  ``<unk>`` with a rate drawn per sample from U(0, ``max_rate``): some samples keep every word,
  some keep almost none, and the model must read the intent from what it sees as well.
* **Pixels.** The shifted split re-colours the scene, turns the light and moves the camera
  (:mod:`hri_demo.sim.appearance`). :func:`jitter_image` applies a *different* family of changes
  (global, not per object): per-channel gain, brightness offset and a shift of a few pixels, to a
  share of the frames whose detections feed the cache. The detector itself is trained on clean
  frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch


@dataclass(frozen=True)
class ImageJitter:
    """Ranges of :func:`jitter_image` (uniform). ``probability``: share of frames jittered."""

    probability: float = 0.5
    gain: float = 0.12  # per-channel multiplicative gain in 1 +- gain
    offset: float = 0.06  # brightness offset in +-offset (of the 0..1 range)
    shift_frac: float = 0.025  # translation in +-shift_frac of the image size, each axis


def jitter_image(image: np.ndarray, rng: np.random.Generator, jitter: ImageJitter) -> np.ndarray:
    """A jittered copy of an RGB uint8 (H, W, 3) image, or the image itself (probability
    ``1 - jitter.probability``). Border pixels are replicated after the shift."""
    if rng.random() >= jitter.probability:
        return image
    h, w = image.shape[:2]
    gain = 1 + rng.uniform(-jitter.gain, jitter.gain, 3)  # (3,)
    offset = 255 * rng.uniform(-jitter.offset, jitter.offset)
    out = np.clip(image.astype(np.float32) * gain + offset, 0, 255).astype(np.uint8)
    dx, dy = rng.uniform(-jitter.shift_frac, jitter.shift_frac, 2) * (w, h)
    shift = np.float32([[1, 0, dx], [0, 1, dy]])
    return cv2.warpAffine(out, shift, (w, h), borderMode=cv2.BORDER_REPLICATE)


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
