"""Visual tokens from detections (SPEC §5.1): RoIAlign, pooling, projection, box position embedding.

For each detected box (image pixels, x0y0x1y1, :class:`hri_demo.vocab.records.Box` conventions):
RoIAlign (``roi_size`` x ``roi_size``, ``aligned=True``) on the stride-8 backbone map ``c3`` (the
finest map, so that the small objects of a 128 px frame still span a few cells), global average
pooling, ``Linear`` to ``region_dim`` (512 by default) and ``Linear`` to ``d_model``. Added to it:
a position embedding, ``Linear`` of the box ``(x0, y0, x1, y1, w, h)`` divided by the image size
(``config.image_size``, so values in [0, 1]), and, when classes are given, a learned embedding of
the detected class (the detector's decision, which the pooled features carry only implicitly).
With ``config.motion``, also ``Linear`` of the region's motion since the previous decision's
frame (:func:`motion_features`). Then LayerNorm and dropout. Tokens are padded to
``max_regions``; boxes beyond that are dropped, so pass them best first (as
:func:`hri_demo.model.detector.decode` returns them).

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
MOTION_FEATURES = 5  # per region: centre and size change (4), whether its class was seen (1)
MOTION_SCALE = 4.0  # box changes are in image sizes, times this (a step moves a few pixels)


def motion_features(
    boxes: torch.Tensor,
    classes: torch.Tensor,
    previous_boxes: torch.Tensor | None,
    previous_classes: torch.Tensor | None,
    image_size: int,
) -> torch.Tensor:
    """(K, 5) how each of a frame's K boxes (px) moved since the previous frame's detections.

    Each box is matched to the previous frame's box of its class whose centre is nearest; the
    features are that match's change of centre (x, y) and size (w, h), in image sizes times
    :data:`MOTION_SCALE`, and 1; a box with no match (its class was not detected before, or
    there is no previous frame: ``None``) gets zeros.
    """
    boxes = boxes.float().view(-1, 4)
    out = torch.zeros(len(boxes), MOTION_FEATURES, device=boxes.device)
    if previous_boxes is None or len(boxes) == 0 or len(previous_boxes) == 0:
        return out
    before = previous_boxes.to(boxes).view(-1, 4)
    centre, size = (boxes[:, :2] + boxes[:, 2:]) / 2, boxes[:, 2:] - boxes[:, :2]  # (K, 2)
    centre0, size0 = (before[:, :2] + before[:, 2:]) / 2, before[:, 2:] - before[:, :2]  # (P, 2)
    distance = torch.cdist(centre, centre0)  # (K, P)
    same = classes.view(-1, 1).long() == previous_classes.to(classes.device).view(1, -1).long()
    distance = distance.masked_fill(~same, float("inf"))
    nearest = distance.argmin(1)  # (K,)
    found = same.any(1)  # (K,)
    change = torch.cat([centre - centre0[nearest], size - size0[nearest]], 1)  # (K, 4)
    out[:, :4] = change * MOTION_SCALE / image_size
    out[:, 4] = 1.0
    return out * found[:, None]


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
        self.motion = nn.Linear(MOTION_FEATURES, config.d_model) if config.motion else None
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
        motion_list: list[torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Pooled features (per image (K_i, C3)) + boxes (+ classes) -> (tokens, mask), padded.

        ``motion_list``: per image (K_i, 5) :func:`motion_features`, read only with
        ``config.motion`` (None, for all or one image: every region new)."""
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
            if self.motion is not None:
                moved = None if motion_list is None else motion_list[b]
                moved = torch.zeros(k, MOTION_FEATURES) if moved is None else moved
                x = x + self.motion(moved.to(dev, torch.float32)[:k])  # (k, d)
            tokens[b, :k] = self.drop(self.norm(x))
            mask[b, :k] = False
        return tokens, mask

    def forward(
        self,
        features,
        boxes_list: list[torch.Tensor],
        classes_list: list[torch.Tensor] | None = None,
        motion_list: list[torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        pooled = self.pool(features, boxes_list)
        return self.tokens(pooled, boxes_list, classes_list, motion_list)
