"""YOLOv3 detector on Darknet-53 (SPEC §5.1): neck, heads, anchors, targets, loss, decoding, mAP.

Coordinates are image pixels, x right and y down, boxes ``(x0, y0, x1, y1)`` with ``x0, y0``
inclusive and ``x1, y1`` exclusive (:class:`hri_demo.vocab.records.Box`), so as continuous
coordinates pixel ``k`` spans ``[k, k+1)`` and a box's centre is ``((x0+x1)/2, (y0+y1)/2)``.

Raw head outputs are ordered by stride (8, 16, 32), each ``(B, 3*(5+C), H/s, W/s)``; the channel
block of anchor ``a`` holds ``(tx, ty, tw, th, objectness logit, C class logits)``. A prediction at
cell ``(i, j)`` of stride ``s`` with anchor ``(aw, ah)`` px decodes to centre
``((sigmoid(tx) + j) * s, (sigmoid(ty) + i) * s)`` and size ``(aw * exp(tw), ah * exp(th))``.

Loss (YOLOv3): each ground-truth box goes to the anchor of best shape IoU among all nine, at the
cell of that anchor's stride containing the box centre. Box loss is MSE on ``sigmoid(tx, ty)``
against the centre's offset in the cell plus MSE on ``tw, th`` against ``log(w/aw, h/ah)``, weighted
by ``2 - w*h/(W*H)`` (small boxes count more); objectness is BCE, where predictions that are not
assigned but overlap some ground truth with IoU > 0.5 are ignored; classes are per-class BCE on
the assigned predictions. Every term is summed and divided by the batch size.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torchvision.ops import batched_nms, box_convert, box_iou

from hri_demo.model.backbone import ConvBN, Darknet53, channels
from hri_demo.model.config import ModelConfig
from hri_demo.vocab.records import Box

STRIDES = (8, 16, 32)
IGNORE_IOU = 0.5  # unassigned predictions overlapping a ground truth more than this: no loss
MAX_LOG_SCALE = 8.0  # tw, th are clamped to this when decoding (exp(8) ~ 3000 anchor sizes)
PRIOR = 0.01  # initial objectness and class probability (bias of the last conv)


def anchor_grid(config: ModelConfig) -> torch.Tensor:
    """The 9 ``config.anchors`` by area: (3 strides, 3 anchors, (w, h)) px, row 0 at stride 8."""
    anchors = sorted(config.anchors, key=lambda a: a[0] * a[1])
    if len(anchors) != 9:
        raise ValueError(f"YOLOv3 needs 9 anchors, config has {len(anchors)}")
    return torch.tensor(anchors, dtype=torch.float32).view(3, 3, 2)  # (3, 3, 2)


# --- network -------------------------------------------------------------------------------------


def conv_set(c_in: int, c: int) -> nn.Sequential:
    """The five alternating 1x1 (c) / 3x3 (2c) convs of a YOLOv3 neck level."""
    return nn.Sequential(
        ConvBN(c_in, c, 1), ConvBN(c, 2 * c, 3), ConvBN(2 * c, c, 1),
        ConvBN(c, 2 * c, 3), ConvBN(2 * c, c, 1),
    )  # fmt: skip


class Head(nn.Module):
    """3x3 ConvBN to 2c channels, then a 1x1 conv (with bias) to 3 * (5 + num_classes)."""

    def __init__(self, c: int, num_classes: int):
        super().__init__()
        self.conv = ConvBN(c, 2 * c, 3)
        self.out = nn.Conv2d(2 * c, 3 * (5 + num_classes), 1)
        with torch.no_grad():  # start at low objectness / class probability: a calm first loss
            bias = self.out.bias.view(3, 5 + num_classes)
            bias.zero_()
            bias[:, 4:] = math.log(PRIOR / (1 - PRIOR))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.out(self.conv(x))  # (B, 3*(5+C), h, w)


class Detector(nn.Module):
    """Darknet-53 + YOLOv3 neck and heads.

    ``forward(images (B, 3, H, W) in [0, 1]) -> (outputs, features)``: ``outputs`` the raw head
    maps at strides 8, 16, 32, each ``(B, 3*(5+C), H/s, W/s)``; ``features`` the backbone maps
    ``(c3, c4, c5)``. H and W must be multiples of 32.
    """

    strides = STRIDES

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.backbone = Darknet53(config)
        c3, c4, c5 = self.backbone.out_channels
        n5, n4, n3 = (channels(config, b) for b in (512, 256, 128))  # neck widths per level
        self.set5 = conv_set(c5, n5)
        self.head5 = Head(n5, config.num_classes)
        self.lat5 = ConvBN(n5, n4, 1)  # to stride 16 (then upsample, concat with c4)
        self.set4 = conv_set(n4 + c4, n4)
        self.head4 = Head(n4, config.num_classes)
        self.lat4 = ConvBN(n4, n3, 1)  # to stride 8 (then upsample, concat with c3)
        self.set3 = conv_set(n3 + c3, n3)
        self.head3 = Head(n3, config.num_classes)

    def forward(self, images: torch.Tensor) -> tuple[list[torch.Tensor], tuple[torch.Tensor, ...]]:
        c3, c4, c5 = self.backbone(images)  # (B, C3, H/8, W/8), (B, C4, H/16, ..), (B, C5, ..)
        x5 = self.set5(c5)  # (B, n5, H/32, W/32)
        up = F.interpolate(self.lat5(x5), scale_factor=2, mode="nearest")  # (B, n4, H/16, W/16)
        x4 = self.set4(torch.cat([up, c4], dim=1))  # (B, n4, H/16, W/16)
        up = F.interpolate(self.lat4(x4), scale_factor=2, mode="nearest")  # (B, n3, H/8, W/8)
        x3 = self.set3(torch.cat([up, c3], dim=1))  # (B, n3, H/8, W/8)
        outputs = [self.head3(x3), self.head4(x4), self.head5(x5)]  # strides 8, 16, 32
        return outputs, (c3, c4, c5)

    @torch.no_grad()
    def detect(self, images: torch.Tensor, **kw):
        """``(decode(outputs, config, **kw), features)`` for a batch of images."""
        outputs, features = self(images)
        return decode(outputs, self.config, **kw), features


# --- anchors -------------------------------------------------------------------------------------


def _shape_iou(wh: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """IoU of boxes (N, 2) and (K, 2) sizes aligned at a common centre: (N, K)."""
    inter = np.minimum(wh[:, None, 0], centres[None, :, 0]) * np.minimum(
        wh[:, None, 1], centres[None, :, 1]
    )  # (N, K)
    union = wh[:, None].prod(-1) + centres[None].prod(-1) - inter  # (N, K)
    return inter / union


def _kmeans(wh: np.ndarray, k: int, rng: np.random.Generator, iters: int) -> np.ndarray:
    """One k-means run with 1 - IoU distance and k-means++ seeding: (k, 2) centres."""
    centres = [wh[rng.integers(len(wh))]]
    for _ in range(1, k):  # k-means++: next seed with probability ~ squared distance
        d = (1 - _shape_iou(wh, np.array(centres))).min(1) ** 2  # (N,)
        p = d / d.sum() if d.sum() > 0 else np.full(len(wh), 1 / len(wh))
        centres.append(wh[rng.choice(len(wh), p=p)])
    centres = np.array(centres, dtype=np.float64)  # (k, 2)
    assign = None
    for _ in range(iters):
        dist = 1 - _shape_iou(wh, centres)  # (N, k)
        new = dist.argmin(1)  # (N,)
        if assign is not None and np.array_equal(new, assign):
            break
        assign = new
        for c in range(k):
            members = wh[assign == c]
            # an emptied cluster is re-seeded at the box farthest from its centre
            centres[c] = members.mean(0) if len(members) else wh[dist.min(1).argmax()]
    return centres


def fit_anchors(
    boxes: list[Box],
    k: int = 9,
    rng: np.random.Generator | None = None,
    n_init: int = 5,
    iters: int = 300,
) -> tuple[tuple[float, float], ...]:
    """k (w, h) anchors in px from the sizes of ``boxes``: k-means with distance 1 - IoU.

    ``n_init`` k-means++ runs, the one with the highest mean IoU (box to its best anchor) wins;
    deterministic given ``rng``. Returned sorted by area, ready for ``ModelConfig(anchors=...)``.
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    wh = np.array([(b.x1 - b.x0, b.y1 - b.y0) for b in boxes], dtype=np.float64)  # (N, 2)
    wh = wh[(wh > 0).all(1)]
    if len(np.unique(wh, axis=0)) < k:
        raise ValueError(f"need at least {k} distinct box sizes, got {len(np.unique(wh, axis=0))}")
    best, best_fit = None, -1.0
    for _ in range(n_init):
        centres = _kmeans(wh, k, rng, iters)
        fit = _shape_iou(wh, centres).max(1).mean()
        if fit > best_fit:
            best, best_fit = centres, fit
    best = best[np.argsort(best.prod(1), kind="stable")]
    return tuple((float(w), float(h)) for w, h in best)


# --- targets and loss ----------------------------------------------------------------------------


def _split(out: torch.Tensor, num_classes: int) -> torch.Tensor:
    """Raw head map (B, 3*(5+C), h, w) -> (B, 3, h, w, 5+C)."""
    B, _, h, w = out.shape
    return out.view(B, 3, 5 + num_classes, h, w).permute(0, 1, 3, 4, 2)  # (B, 3, h, w, 5+C)


def _decode_boxes(p: torch.Tensor, anchors: torch.Tensor, stride: int) -> torch.Tensor:
    """(B, 3, h, w, 5+C) predictions and (3, 2) anchors -> (B, 3, h, w, 4) x0y0x1y1 px."""
    _, _, h, w, _ = p.shape
    ys, xs = torch.meshgrid(
        torch.arange(h, device=p.device), torch.arange(w, device=p.device), indexing="ij"
    )
    grid = torch.stack([xs, ys], -1).to(p.dtype)  # (h, w, 2) cell (j, i)
    xy = (p[..., :2].sigmoid() + grid) * stride  # (B, 3, h, w, 2)
    wh = anchors.to(p)[None, :, None, None] * p[..., 2:4].clamp(max=MAX_LOG_SCALE).exp()
    return box_convert(torch.cat([xy, wh], -1), "cxcywh", "xyxy")  # (B, 3, h, w, 4)


def build_targets(
    outputs: list[torch.Tensor], targets: list[torch.Tensor], config: ModelConfig
) -> list[dict[str, torch.Tensor]]:
    """Per stride (8, 16, 32) the YOLOv3 training targets for raw ``outputs``.

    ``targets``: per image an (N_i, 5) tensor ``[cls, x0, y0, x1, y1]`` (px). Returns per stride a
    dict with ``pos`` (B, 3, h, w) bool assigned predictions, ``ignore`` (B, 3, h, w) bool
    unassigned ones overlapping a ground truth with IoU > 0.5, and, valid where ``pos``, ``xy``
    (B, 3, h, w, 2) centre offsets in the cell in [0, 1), ``wh`` (B, 3, h, w, 2) log size ratios
    to the anchor, ``cls`` (B, 3, h, w) class index, ``weight`` (B, 3, h, w) box-loss weight.
    """
    anchors = anchor_grid(config).to(outputs[0].device)  # (3, 3, 2)
    B = outputs[0].shape[0]
    H, W = outputs[0].shape[2] * STRIDES[0], outputs[0].shape[3] * STRIDES[0]
    levels = []
    for out, stride, anc in zip(outputs, STRIDES, anchors, strict=True):
        p = _split(out.detach(), config.num_classes)  # (B, 3, h, w, 5+C)
        _, _, h, w, _ = p.shape
        levels.append(dict(
            pos=torch.zeros(B, 3, h, w, dtype=torch.bool, device=out.device),
            ignore=torch.zeros(B, 3, h, w, dtype=torch.bool, device=out.device),
            xy=torch.zeros(B, 3, h, w, 2, device=out.device),
            wh=torch.zeros(B, 3, h, w, 2, device=out.device),
            cls=torch.zeros(B, 3, h, w, dtype=torch.long, device=out.device),
            weight=torch.zeros(B, 3, h, w, device=out.device),
            boxes=_decode_boxes(p, anc, stride),  # (B, 3, h, w, 4), for the ignore mask
        ))  # fmt: skip
    for b, t in enumerate(targets):
        t = t.to(outputs[0].device, torch.float32)  # (N, 5)
        t = t[(t[:, 3] > t[:, 1]) & (t[:, 4] > t[:, 2])]  # drop degenerate boxes
        if len(t) == 0:
            continue
        gt = t[:, 1:]  # (N, 4)
        for lv in levels:
            iou = box_iou(lv["boxes"][b].reshape(-1, 4), gt).max(1).values  # (3*h*w,)
            lv["ignore"][b] = (iou > IGNORE_IOU).view(lv["ignore"][b].shape)
        cxcy = (gt[:, :2] + gt[:, 2:]) / 2  # (N, 2)
        wh = gt[:, 2:] - gt[:, :2]  # (N, 2)
        flat = anchors.view(9, 2)  # (9, 2)
        inter = torch.minimum(wh[:, None], flat[None]).prod(-1)  # (N, 9)
        shape_iou = inter / (wh.prod(-1)[:, None] + flat.prod(-1)[None] - inter)  # (N, 9)
        best = shape_iou.argmax(1)  # (N,)
        for n in range(len(t)):
            s, a = int(best[n]) // 3, int(best[n]) % 3
            lv, stride = levels[s], STRIDES[s]
            h, w = lv["pos"].shape[2:]
            j = min(int(cxcy[n, 0] // stride), w - 1)
            i = min(int(cxcy[n, 1] // stride), h - 1)
            lv["pos"][b, a, i, j] = True
            lv["xy"][b, a, i, j] = cxcy[n] / stride - torch.tensor([j, i], device=t.device)
            lv["wh"][b, a, i, j] = torch.log(wh[n] / anchors[s, a])
            lv["cls"][b, a, i, j] = int(t[n, 0])
            lv["weight"][b, a, i, j] = 2 - wh[n].prod() / (H * W)
    for lv in levels:
        lv["ignore"] &= ~lv["pos"]
        del lv["boxes"]
    return levels


def yolo_loss(
    outputs: list[torch.Tensor], targets: list[torch.Tensor], config: ModelConfig
) -> dict[str, torch.Tensor]:
    """YOLOv3 loss of raw ``outputs`` against ``targets`` (see the module docstring).

    Returns ``box`` (MSE of sigmoid(tx, ty) and tw, th), ``obj`` (BCE), ``cls`` (BCE) and
    ``total``, each summed over predictions and divided by the batch size.
    """
    B = outputs[0].shape[0]
    zero = outputs[0].sum() * 0
    box, obj, cls = zero, zero, zero
    for out, lv in zip(outputs, build_targets(outputs, targets, config), strict=True):
        p = _split(out, config.num_classes)  # (B, 3, h, w, 5+C)
        pos, keep = lv["pos"], ~lv["ignore"]  # (B, 3, h, w)
        obj = obj + F.binary_cross_entropy_with_logits(
            p[..., 4][keep], pos[keep].to(p.dtype), reduction="sum"
        )
        if pos.any():
            pp = p[pos]  # (P, 5+C)
            err = (pp[:, :2].sigmoid() - lv["xy"][pos]) ** 2 + (pp[:, 2:4] - lv["wh"][pos]) ** 2
            box = box + (err.sum(1) * lv["weight"][pos]).sum()
            onehot = F.one_hot(lv["cls"][pos], config.num_classes).to(p.dtype)  # (P, C)
            cls = cls + F.binary_cross_entropy_with_logits(pp[:, 5:], onehot, reduction="sum")
    box, obj, cls = box / B, obj / B, cls / B
    return dict(box=box, obj=obj, cls=cls, total=box + obj + cls)


def target_tensor(boxes: list[Box] | tuple[Box, ...], class_index: dict[str, int]) -> torch.Tensor:
    """``Box`` records -> (N, 5) ``[cls, x0, y0, x1, y1]`` (px); unknown classes are dropped."""
    rows = [[class_index[b.cls], b.x0, b.y0, b.x1, b.y1] for b in boxes if b.cls in class_index]
    return torch.tensor(rows, dtype=torch.float32).view(-1, 5)  # (N, 5)


# --- decoding ------------------------------------------------------------------------------------


def decode(
    outputs: list[torch.Tensor],
    config: ModelConfig,
    score_threshold: float | None = None,
    max_regions: int | None = None,
) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """Raw outputs -> per image ``(boxes (K, 4) x0y0x1y1 px, scores (K,), classes (K,) long)``.

    A prediction's score is ``sigmoid(obj) * sigmoid(cls)`` of its best class. Kept: score above
    ``score_threshold`` (default ``config.score_threshold``), boxes clipped to the image, per-class
    NMS at ``config.nms_iou``, then the ``max_regions`` (default ``config.max_regions``) best,
    sorted by decreasing score.
    """
    thr = config.score_threshold if score_threshold is None else score_threshold
    top = config.max_regions if max_regions is None else max_regions
    anchors = anchor_grid(config)  # (3, 3, 2)
    H, W = outputs[0].shape[2] * STRIDES[0], outputs[0].shape[3] * STRIDES[0]
    boxes, scores = [], []
    for out, stride, anc in zip(outputs, STRIDES, anchors, strict=True):
        p = _split(out.detach(), config.num_classes)  # (B, 3, h, w, 5+C)
        boxes.append(_decode_boxes(p, anc, stride).flatten(1, 3))  # (B, 3*h*w, 4)
        scores.append((p[..., 4:5].sigmoid() * p[..., 5:].sigmoid()).flatten(1, 3))  # (B, 3hw, C)
    boxes, scores = torch.cat(boxes, 1), torch.cat(scores, 1)  # (B, N, 4), (B, N, C)
    scale = boxes.new_tensor([W, H, W, H])
    boxes = torch.minimum(boxes.clamp(min=0), scale)  # (B, N, 4) clipped to the image
    best, classes = scores.max(-1)  # (B, N), (B, N)
    result = []
    for bx, sc, cl in zip(boxes, best, classes, strict=True):
        ok = (sc > thr) & (bx[:, 2] > bx[:, 0]) & (bx[:, 3] > bx[:, 1])  # (N,)
        bx, sc, cl = bx[ok], sc[ok], cl[ok]
        keep = batched_nms(bx, sc, cl, config.nms_iou)[:top]  # sorted by decreasing score
        result.append((bx[keep], sc[keep], cl[keep]))
    return result


# --- evaluation ----------------------------------------------------------------------------------


def average_precision(tp: np.ndarray, scores: np.ndarray, n_gt: int) -> float:
    """VOC all-point interpolated AP of detections (``tp`` 0/1, ``scores``) against n_gt boxes."""
    order = np.argsort(-scores, kind="stable")
    tp = tp[order].astype(np.float64)
    ctp, cfp = np.cumsum(tp), np.cumsum(1 - tp)
    recall = ctp / n_gt
    precision = ctp / np.maximum(ctp + cfp, np.finfo(np.float64).eps)
    mrec = np.concatenate([[0.0], recall, [1.0]])
    mpre = np.concatenate([[0.0], precision, [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]  # precision envelope
    steps = np.nonzero(mrec[1:] != mrec[:-1])[0]
    return float(((mrec[steps + 1] - mrec[steps]) * mpre[steps + 1]).sum())


def true_positives(
    boxes: torch.Tensor,
    scores: torch.Tensor,
    classes: torch.Tensor,
    target: torch.Tensor,
    iou: float = 0.5,
) -> torch.Tensor:
    """(K,) bool: which of one image's detections are true positives, by the VOC rule that
    :func:`mean_average_precision` counts. Per class, by decreasing score, a detection is one
    when its best-IoU ground truth of that class (``target`` (N, 5) ``[cls, x0, y0, x1, y1]``)
    reaches ``iou`` and is not matched yet."""
    boxes, scores = boxes.detach().cpu().float(), scores.detach().cpu()
    classes, target = classes.cpu(), target.detach().cpu().float().view(-1, 5)
    hits = torch.zeros(len(boxes), dtype=torch.bool)
    for c in classes.unique().tolist():
        gt = target[target[:, 0] == c, 1:]  # (G, 4)
        if not len(gt):
            continue
        mine = torch.nonzero(classes == c).flatten()
        mine = mine[torch.argsort(scores[mine], descending=True, stable=True)]
        ious = box_iou(boxes[mine], gt)  # (k, G)
        matched = torch.zeros(len(gt), dtype=torch.bool)
        for k, det in enumerate(mine.tolist()):
            best, g = ious[k].max(0)
            if best >= iou and not matched[g]:
                matched[g] = hits[det] = True
    return hits


def mean_average_precision(
    predictions: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]],
    targets: list[torch.Tensor],
    num_classes: int,
    iou: float = 0.5,
) -> dict:
    """AP per class at IoU >= ``iou`` (VOC all-point interpolation) and their mean.

    ``predictions`` as :func:`decode` returns them, ``targets`` per image (N_i, 5)
    ``[cls, x0, y0, x1, y1]``. Detections of a class are taken by decreasing score over all
    images; each is a true positive when its best-IoU ground truth of the same class in the same
    image reaches ``iou`` and is not matched yet. Returns ``{"ap": [AP or None per class],
    "mAP": mean over classes with ground truth}``; None for a class without ground truth (and
    ``mAP`` None when no class has any).
    """
    tp = [[] for _ in range(num_classes)]
    sc = [[] for _ in range(num_classes)]
    n_gt = [0] * num_classes
    for (boxes, scores, classes), t in zip(predictions, targets, strict=True):
        t = t.detach().cpu().float().view(-1, 5)
        scores, classes = scores.detach().cpu(), classes.cpu()
        hits = true_positives(boxes, scores, classes, t, iou)  # (K,)
        for c in range(num_classes):
            n_gt[c] += int((t[:, 0] == c).sum())
            mine = torch.nonzero(classes == c).flatten()
            mine = mine[torch.argsort(scores[mine], descending=True, stable=True)]
            tp[c] += hits[mine].tolist()
            sc[c] += [float(v) for v in scores[mine]]
    ap = [
        average_precision(np.array(tp[c]), np.array(sc[c]), n_gt[c]) if n_gt[c] else None
        for c in range(num_classes)
    ]
    valid = [a for a in ap if a is not None]
    return {"ap": ap, "mAP": float(np.mean(valid)) if valid else None}
