"""What one training sample is, whatever it comes from (simulator, Flickr8K, COCO).

Boxes are in pixels of the sample's image: ``x0, y0`` the top-left corner (inclusive), ``x1, y1``
the bottom-right corner (exclusive), x to the right and y down, so ``x1 - x0`` is the width.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Box:
    cls: str  # class name: a catalogue object, "person", or a COCO category name
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def area(self) -> float:
        return max(0.0, self.x1 - self.x0) * max(0.0, self.y1 - self.y0)


@dataclass(frozen=True)
class Sample:
    """One image with what is known about it; fields a source does not have stay empty."""

    image: np.ndarray  # (H, W, 3) uint8 RGB
    boxes: tuple[Box, ...] = ()
    utterances: str = ""  # the words said so far
    references: tuple[str, ...] = ()  # reference descriptions (five for sim and Flickr8K)
    intent: str | None = None  # e.g. "making tea"; "" while not yet knowable; None: unknown
    suggestion: str | None = None  # target move, e.g. "move(cup, counter_left)"; None: none
    history: tuple[
        tuple[str, ...], ...
    ] = ()  # classes detected in each frame so far, this one last
    source: str = ""  # where it came from, e.g. "sim:train/make_tea/s12/t=4.5" or a file name
    meta: dict = field(default_factory=dict, compare=False)
