"""Visual tokens from detections (SPEC §5.1): RoIAlign, pooling, projection, box position embedding.

For each detected box (image pixels, x0y0x1y1, :class:`hri_demo.vocab.records.Box` conventions):
RoIAlign (``roi_size`` x ``roi_size``, ``aligned=True``) on the stride-8 backbone map ``c3`` (the
finest map, so that the small objects of a 128 px frame still span a few cells), global average
pooling, ``Linear`` to ``region_dim`` (512 by default) and ``Linear`` to ``d_model``. Added to it:
a position embedding, ``Linear`` of the box ``(x0, y0, x1, y1, w, h)`` divided by the image size
(``config.image_size``, so values in [0, 1]), and, when classes are given, a learned embedding of
the detected class (the detector's decision, which the pooled features carry only implicitly).
Then LayerNorm and dropout. Tokens are padded to ``max_regions``; boxes beyond that are dropped,
so pass them best first (as :func:`hri_demo.model.detector.decode` returns them).

Stage two of training (SPEC §5.7) freezes the detector: :meth:`RegionEncoder.pool` is the frozen
part whose outputs can be cached, :meth:`RegionEncoder.tokens` the trained part.
"""

from __future__ import annotations

import torch
from torch import nn
from torchvision.ops import roi_align

from hri_demo.model.backbone import feature_channels
from hri_demo.model.config import ModelConfig

STRIDE = 8  # the feature map the regions are pooled from: c3


class RegionEncoder(nn.Module):
    """``forward(features, boxes_list, classes_list=None) -> (tokens, mask)``.

    ``features``: the backbone's ``(c3, c4, c5)`` (or c3 alone, (B, C3, H/8, W/8)); ``boxes_list``
    per image a (K_i, 4) px tensor; ``classes_list`` per image (K_i,) class indices or None.
    Returns ``tokens`` (B, max_regions, d_model), zeros where padded, and ``mask``
    (B, max_regions) bool, True = padding.
    """

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.region = nn.Linear(feature_channels(config)[0], config.region_dim)
        self.proj = nn.Linear(config.region_dim, config.d_model)
        self.position = nn.Linear(6, config.d_model)
        self.classes = nn.Embedding(config.num_classes, config.d_model)
        self.norm = nn.LayerNorm(config.d_model)
        self.drop = nn.Dropout(config.dropout)

    def pool(self, features, boxes_list: list[torch.Tensor]) -> list[torch.Tensor]:
        """RoIAlign + global average pooling: per image (K_i, C3) features of its first boxes."""
        c3 = features[0] if isinstance(features, (tuple, list)) else features  # (B, C3, h, w)
        boxes_list = [b.to(c3).view(-1, 4)[: self.config.max_regions] for b in boxes_list]
        rois = roi_align(
            c3,
            boxes_list,
            output_size=self.config.roi_size,
            spatial_scale=1 / STRIDE,
            sampling_ratio=2,
            aligned=True,
        )  # (sum K_i, C3, roi, roi)
        pooled = rois.mean(dim=(2, 3))  # (sum K_i, C3)
        return list(pooled.split([len(b) for b in boxes_list]))

    def position_features(self, boxes: torch.Tensor) -> torch.Tensor:
        """(K, 4) px boxes -> (K, 6) ``(x0, y0, x1, y1, w, h) / image_size``."""
        wh = boxes[:, 2:] - boxes[:, :2]  # (K, 2)
        return torch.cat([boxes, wh], -1) / self.config.image_size  # (K, 6)

    def tokens(
        self,
        pooled: list[torch.Tensor],
        boxes_list: list[torch.Tensor],
        classes_list: list[torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Pooled features (per image (K_i, C3)) + boxes (+ classes) -> (tokens, mask), padded."""
        M, B = self.config.max_regions, len(pooled)
        dev = self.proj.weight.device
        tokens = torch.zeros(B, M, self.config.d_model, device=dev)  # (B, M, d)
        mask = torch.ones(B, M, dtype=torch.bool, device=dev)  # (B, M)
        for b, feats in enumerate(pooled):
            k = min(len(feats), M)
            if k == 0:
                continue
            boxes = boxes_list[b].to(dev, torch.float32).view(-1, 4)[:k]  # (k, 4)
            x = self.proj(self.region(feats[:k].to(dev)))  # (k, d)
            x = x + self.position(self.position_features(boxes))  # (k, d)
            if classes_list is not None:
                x = x + self.classes(classes_list[b].to(dev, torch.long)[:k])  # (k, d)
            tokens[b, :k] = self.drop(self.norm(x))
            mask[b, :k] = False
        return tokens, mask

    def forward(
        self,
        features,
        boxes_list: list[torch.Tensor],
        classes_list: list[torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.tokens(self.pool(features, boxes_list), boxes_list, classes_list)
