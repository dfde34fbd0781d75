"""What the model reads: detector class ids, image tensors, utterance ids and frozen detections.

Shared by training (stage two's cache) and the learned policy at decision time, so both turn
frames and words into tensors the same way.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from hri_demo.model.vilingmmt import ViLingMMT
from hri_demo.model.vocabulary import SPECIALS, Vocabulary
from hri_demo.vocab.catalog import OBJECTS

CLASSES: tuple[str, ...] = (*OBJECTS, "person")  # detector class ids
CLASS_INDEX = {name: i for i, name in enumerate(CLASSES)}
UNK_ID = SPECIALS.index("<unk>")  # every Vocabulary starts with SPECIALS
SEP_ID = SPECIALS.index("<sep>")


def images_tensor(images: list[np.ndarray], size: int) -> torch.Tensor:
    """RGB uint8 (H, W, 3) images -> (B, 3, size, size) float in [0, 1] (resized if needed)."""
    batch = torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).float() / 255  # (B, 3, H, W)
    if batch.shape[-1] != size or batch.shape[-2] != size:
        batch = F.interpolate(batch, size=(size, size), mode="bilinear", align_corners=False)
    return batch


@torch.no_grad()
def detections(model: ViLingMMT, images: list[np.ndarray]):
    """Per image (boxes, classes, pooled features) from the frozen detector."""
    x = images_tensor(images, model.config.image_size)
    decoded, features = model.detector.detect(x)
    boxes = [b for b, _, _ in decoded]
    pooled = model.regions.pool(features, boxes)
    return [(b, c, p) for (b, _, c), p in zip(decoded, pooled, strict=True)]


def utterance_ids(
    vocab: Vocabulary,
    text: str,
    limit: int,
    stems: bool = False,
    skip_unknown: bool = False,
    near=None,
) -> torch.Tensor:
    """(L,) ids of the last ``limit`` words of ``text`` (``Vocabulary.encode``, with ``stems``
    and ``near``), at least one (``<unk>`` alone when nothing was said); ``skip_unknown``
    leaves out the words that encode to ``<unk>``."""
    unk = vocab.ids["<unk>"]
    ids = vocab.encode(text, stems, near)
    if skip_unknown:
        ids = [i for i in ids if i != unk]
    return torch.tensor(ids[-limit:] or [unk], dtype=torch.long)


def class_index(obj: str | None) -> int:
    """The detector class id of ``obj`` (:data:`CLASSES`), -1 for None."""
    return -1 if obj is None else CLASSES.index(obj)
