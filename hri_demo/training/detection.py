"""The detector's mAP@0.5 per class on a generated split (SPEC §5.7, stage one's report).

Boxes are compared at the model's input size: the ground-truth boxes of a frame (px of the
recorded image) are scaled to ``config.image_size``. Detections are kept down to a score of
0.01 and up to 100 per image, as is usual for mAP.
"""

from __future__ import annotations

import torch
from tqdm import tqdm

from hri_demo.data.dataset import SimDataset
from hri_demo.model.detector import mean_average_precision, target_tensor
from hri_demo.model.inputs import CLASS_INDEX, CLASSES, images_tensor
from hri_demo.model.vilingmmt import ViLingMMT


@torch.no_grad()
def detector_map(model: ViLingMMT, data: SimDataset, batch: int = 32) -> dict:
    """``{"mAP": float, "ap": {class: AP or None}, "frames": n, "boxes": {class: n}}``."""
    size = model.config.image_size
    predictions, targets = [], []
    for i in tqdm(range(0, len(data), batch), desc="detector mAP"):
        samples = [data[j] for j in range(i, min(i + batch, len(data)))]
        x = images_tensor([s.image for s in samples], size)  # (B, 3, size, size)
        decoded, _ = model.detector.detect(x, score_threshold=0.01, max_regions=100)
        predictions += decoded
        for s in samples:
            scale = size / s.image.shape[0]
            targets.append(target_tensor(s.boxes, CLASS_INDEX) * torch.tensor([1, *[scale] * 4]))
    result = mean_average_precision(predictions, targets, len(CLASSES))
    counts = torch.cat(targets)[:, 0].long().bincount(minlength=len(CLASSES)).tolist()
    return {
        "mAP": result["mAP"],
        "ap": dict(zip(CLASSES, result["ap"], strict=True)),
        "boxes": dict(zip(CLASSES, counts, strict=True)),
        "frames": len(data),
    }
