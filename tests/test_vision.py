"""The vision encoder: Darknet-53, YOLOv3 (anchors, loss, decoding, mAP), region tokens."""

import math

import numpy as np
import pytest
import torch
from torch import nn
from torchvision.ops import box_iou

from hri_demo.model.backbone import Darknet53, Residual, Stage, feature_channels
from hri_demo.model.config import ModelConfig
from hri_demo.model.detector import (
    STRIDES,
    Detector,
    anchor_grid,
    build_targets,
    decode,
    fit_anchors,
    mean_average_precision,
    target_tensor,
    yolo_loss,
)
from hri_demo.model.regions import RegionEncoder
from hri_demo.vocab.records import Box

CFG = ModelConfig.tiny()


# --- backbone ------------------------------------------------------------------------------------


def test_backbone_has_52_convs_in_stages_of_1_2_8_8_4_residual_blocks():
    net = Darknet53(CFG)
    convs = [m for m in net.modules() if isinstance(m, nn.Conv2d)]
    assert len(convs) == 52
    assert all(c.bias is None for c in convs)
    assert sum(isinstance(m, nn.BatchNorm2d) for m in net.modules()) == 52
    assert sum(isinstance(m, nn.LeakyReLU) and m.negative_slope == 0.1 for m in net.modules()) == 52
    stages = [m for m in net.modules() if isinstance(m, Stage)]
    assert [sum(isinstance(b, Residual) for b in s.modules()) for s in stages] == [1, 2, 8, 8, 4]
    for s in stages:  # each stage: a 3x3 stride-2 conv doubling channels (from 8 up)
        assert s.down.conv.kernel_size == (3, 3) and s.down.conv.stride == (2, 2)
        for block in s.blocks:
            assert block.reduce.conv.kernel_size == (1, 1)
            assert block.expand.conv.kernel_size == (3, 3)
            assert block.reduce.conv.out_channels == block.expand.conv.in_channels
            assert block.expand.conv.out_channels == block.reduce.conv.in_channels


def test_backbone_channels_scale_with_width():
    full = Darknet53(ModelConfig(width=1.0))
    assert full.stem.conv.out_channels == 32
    assert full.out_channels == (256, 512, 1024)
    assert Darknet53(ModelConfig(width=0.25)).out_channels == (64, 128, 256)
    assert Darknet53(CFG).stem.conv.out_channels == 8  # the minimum
    assert Darknet53(CFG).out_channels == feature_channels(CFG)


@pytest.mark.parametrize("size", [64, 128])
def test_backbone_strides(size):
    torch.manual_seed(0)
    net = Darknet53(CFG).eval()
    with torch.no_grad():
        feats = net(torch.rand(2, 3, size, size))
    assert net.strides == (8, 16, 32)
    for f, s, c in zip(feats, net.strides, net.out_channels, strict=True):
        assert f.shape == (2, c, size // s, size // s)


# --- detector ------------------------------------------------------------------------------------


@pytest.mark.parametrize("size", [64, 128])
def test_head_output_shapes(size):
    torch.manual_seed(0)
    det = Detector(CFG).eval()
    with torch.no_grad():
        outputs, feats = det(torch.rand(2, 3, size, size))
    assert len(outputs) == 3 and len(feats) == 3
    for out, s in zip(outputs, STRIDES, strict=True):
        assert out.shape == (2, 3 * (5 + CFG.num_classes), size // s, size // s)


def test_anchor_grid_sorts_by_area_smallest_at_stride_8():
    shuffled = CFG.anchors[::-1]
    grid = anchor_grid(ModelConfig.tiny(anchors=shuffled))
    assert grid.shape == (3, 3, 2)
    assert torch.equal(grid, torch.tensor(CFG.anchors, dtype=torch.float32).view(3, 3, 2))


def _synthetic_boxes(rng, sizes, per=40, noise=0.05):
    boxes = []
    for w, h in sizes:
        for _ in range(per):
            bw, bh = np.array([w, h]) * (1 + noise * rng.standard_normal(2))
            x0, y0 = rng.uniform(0, 50), rng.uniform(0, 50)
            boxes.append(Box("cup", x0, y0, x0 + bw, y0 + bh))
    return boxes


def test_fit_anchors_recovers_clusters_deterministically():
    sizes = [(5, 5), (10, 6), (6, 14), (16, 16), (30, 18), (20, 40), (48, 48), (90, 60), (70, 110)]
    boxes = _synthetic_boxes(np.random.default_rng(1), sizes)
    anchors = fit_anchors(boxes, k=9, rng=np.random.default_rng(7))
    assert anchors == fit_anchors(boxes, k=9, rng=np.random.default_rng(7))
    assert len(anchors) == 9
    areas = [w * h for w, h in anchors]
    assert areas == sorted(areas)
    found = np.array(anchors)
    for w, h in sizes:  # every true cluster has an anchor within 5 %
        rel = np.abs(found - [w, h]) / [w, h]
        assert rel.max(1).min() < 0.05, (w, h, anchors)
    ModelConfig(anchors=anchors)  # usable as they are


def test_fit_anchors_needs_enough_distinct_sizes():
    with pytest.raises(ValueError):
        fit_anchors([Box("cup", 0, 0, 4, 4)] * 20, k=9, rng=np.random.default_rng(0))


def test_build_targets_assigns_the_best_shape_anchor_at_the_centre_cell():
    outputs = [torch.zeros(1, 3 * (5 + CFG.num_classes), 64 // s, 64 // s) for s in STRIDES]
    # a 16 x 16 box centred at (20, 44): anchor (16, 16) is the first of stride 16
    t = [torch.tensor([[2.0, 12, 36, 28, 52]])]
    levels = build_targets(outputs, t, CFG)
    assert [int(lv["pos"].sum()) for lv in levels] == [0, 1, 0]
    lv = levels[1]
    assert lv["pos"][0, 0, 2, 1]  # cell i = 44 // 16, j = 20 // 16
    assert torch.allclose(lv["xy"][0, 0, 2, 1], torch.tensor([0.25, 0.75]))
    assert torch.allclose(lv["wh"][0, 0, 2, 1], torch.zeros(2), atol=1e-6)
    assert lv["cls"][0, 0, 2, 1] == 2
    assert math.isclose(float(lv["weight"][0, 0, 2, 1]), 2 - 256 / 64**2, rel_tol=1e-6)
    assert not any(bool((lv["ignore"] & lv["pos"]).any()) for lv in levels)


def test_yolo_loss_is_finite_without_boxes():
    torch.manual_seed(0)
    outputs, _ = Detector(CFG)(torch.rand(2, 3, 64, 64))
    loss = yolo_loss(outputs, [torch.zeros(0, 5), torch.zeros(0, 5)], CFG)
    assert set(loss) == {"box", "obj", "cls", "total"}
    assert loss["box"] == 0 and loss["cls"] == 0 and torch.isfinite(loss["total"])
    loss["total"].backward()


def test_detector_overfits_one_image_and_decode_finds_its_boxes():
    torch.manual_seed(0)
    det = Detector(CFG)
    image = torch.zeros(1, 3, 64, 64)
    image[0, 0, 8:24, 10:30] = 1.0  # a red box
    image[0, 1, 36:60, 30:50] = 1.0  # a green box
    boxes = (Box("cup", 10, 8, 30, 24), Box("person", 30, 36, 50, 60))
    targets = [target_tensor(boxes, {"cup": 1, "person": 3})]
    assert targets[0].tolist() == [[1, 10, 8, 30, 24], [3, 30, 36, 50, 60]]
    opt = torch.optim.Adam(det.parameters(), lr=1e-2)
    history = []
    for _ in range(40):
        outputs, _ = det(image)
        loss = yolo_loss(outputs, targets, CFG)
        assert all(torch.isfinite(v) for v in loss.values())
        opt.zero_grad()
        loss["total"].backward()
        opt.step()
        history.append(loss["total"].item())
    assert history[-1] < 0.2 * history[0]
    with torch.no_grad():
        found, scores, classes = decode(det(image)[0], CFG)[0]
    assert len(found) <= CFG.max_regions
    iou = box_iou(found, targets[0][:, 1:])  # (K, 2)
    assert (iou.max(0).values > 0.5).all()
    assert sorted(classes[iou.argmax(0)].tolist()) == [1, 3]
    result = mean_average_precision([(found, scores, classes)], targets, CFG.num_classes)
    assert result["mAP"] == 1.0


def _raw_outputs(size=64, fill=-10.0):
    return [torch.full((1, 3 * (5 + CFG.num_classes), size // s, size // s), fill) for s in STRIDES]


def test_decode_hand_crafted_prediction():
    outputs = _raw_outputs()
    C = CFG.num_classes
    p = outputs[0].view(1, 3, 5 + C, 8, 8)  # stride 8, anchor 0 is (4, 4) px
    p[0, 0, 0:2, 2, 3] = 0.0  # centre in the middle of cell (i=2, j=3): (28, 20)
    p[0, 0, 2:4, 2, 3] = math.log(3.0)  # 12 x 12 px
    p[0, 0, 4, 2, 3] = 10.0  # objectness
    p[0, 0, 5 + 2, 2, 3] = 10.0  # class 2
    ((boxes, scores, classes),) = decode(outputs, CFG)
    assert torch.allclose(boxes, torch.tensor([[22.0, 14.0, 34.0, 26.0]]), atol=1e-4)
    assert classes.tolist() == [2]
    assert math.isclose(
        float(scores[0]), torch.sigmoid(torch.tensor(10.0)).item() ** 2, rel_tol=1e-5
    )


def test_decode_keeps_at_most_max_regions_inside_the_image():
    torch.manual_seed(0)
    outputs = [torch.randn_like(o) * 3 for o in _raw_outputs(size=64)]
    for boxes, scores, classes in decode(outputs, CFG, score_threshold=0.0):
        assert 0 < len(boxes) <= CFG.max_regions
        assert (boxes >= 0).all() and (boxes[:, 2:] <= 64).all()
        assert (boxes[:, 2:] > boxes[:, :2]).all()
        assert (scores[:-1] >= scores[1:]).all()
        assert ((classes >= 0) & (classes < CFG.num_classes)).all()
    assert [len(d[0]) for d in decode(_raw_outputs(), CFG)] == [0]  # nothing above threshold


# --- mAP -----------------------------------------------------------------------------------------


def _pred(boxes, scores, classes):
    return (
        torch.tensor(boxes, dtype=torch.float32).view(-1, 4),
        torch.tensor(scores),
        torch.tensor(classes, dtype=torch.long),
    )


def test_map_perfect_and_empty():
    targets = [
        torch.tensor([[0.0, 0, 0, 10, 10], [1, 20, 20, 40, 40]]),
        torch.tensor([[1.0, 5, 5, 15, 25]]),
    ]
    perfect = [_pred(t[:, 1:].tolist(), [0.9] * len(t), t[:, 0].long().tolist()) for t in targets]
    result = mean_average_precision(perfect, targets, num_classes=3)
    assert result["ap"] == [1.0, 1.0, None] and result["mAP"] == 1.0
    empty = [_pred([], [], []) for _ in targets]
    result = mean_average_precision(empty, targets, num_classes=3)
    assert result["ap"] == [0.0, 0.0, None] and result["mAP"] == 0.0


def test_map_hand_computed_mixed_case():
    targets = [torch.tensor([[0.0, 0, 0, 10, 10], [0, 50, 50, 60, 60], [1, 20, 20, 30, 30]])]
    predictions = [_pred(
        [[0, 0, 10, 10], [30, 0, 40, 10], [50, 50, 60, 61], [20, 20, 26, 26], [0, 40, 9, 49]],
        [0.9, 0.8, 0.7, 0.6, 0.5],
        [0, 0, 0, 1, 2],
    )]  # fmt: skip
    # class 0: TP, FP, TP -> recall 0.5, 0.5, 1; precision 1, 1/2, 2/3 -> AP = 0.5 * 1 + 0.5 * 2/3
    # class 1: IoU 36/100 < 0.5 -> AP 0; class 2: no ground truth -> None
    result = mean_average_precision(predictions, targets, num_classes=3)
    assert result["ap"][0] == pytest.approx(0.5 + 0.5 * 2 / 3)
    assert result["ap"][1] == 0.0 and result["ap"][2] is None
    assert result["mAP"] == pytest.approx((0.5 + 0.5 * 2 / 3) / 2)
    # a duplicate of a matched box is a false positive
    dup = [_pred([[0, 0, 10, 10], [0, 0, 10, 10]], [0.9, 0.8], [1, 1])]
    one = [torch.tensor([[1.0, 0, 0, 10, 10]])]
    assert mean_average_precision(dup, one, num_classes=2)["ap"] == [None, 1.0]


def test_true_positives_per_detection_follow_the_map_rule():
    from hri_demo.model.detector import true_positives

    target = torch.tensor([[0.0, 0, 0, 10, 10], [0, 50, 50, 60, 60], [1, 20, 20, 30, 30]])
    boxes, scores, classes = _pred(
        [[0, 0, 10, 10], [30, 0, 40, 10], [50, 50, 60, 61], [20, 20, 26, 26], [0, 0, 10, 10],
         [0, 0, 10, 10]],
        [0.9, 0.8, 0.7, 0.6, 0.5, 0.95],
        [0, 0, 0, 1, 2, 1],
    )  # fmt: skip
    # the last (best-scoring) box has the wrong class; the duplicate of box 0 comes in as class 2
    assert true_positives(boxes, scores, classes, target).tolist() == [
        True, False, True, False, False, False
    ]  # fmt: skip
    low_first = true_positives(boxes[[0, 0]], torch.tensor([0.5, 0.9]), classes[[0, 0]], target)
    assert low_first.tolist() == [False, True]  # the higher score takes the box


# --- region tokens -------------------------------------------------------------------------------


def _features(batch=2, size=64, seed=0):
    torch.manual_seed(seed)
    return tuple(
        torch.randn(batch, c, size // s, size // s)
        for c, s in zip(feature_channels(CFG), STRIDES, strict=True)
    )


def test_region_tokens_shapes_and_padding_mask():
    torch.manual_seed(0)
    enc = RegionEncoder(CFG).eval()
    boxes = [torch.tensor([[0.0, 0, 16, 16], [8, 8, 40, 30], [30, 30, 64, 64]]), torch.zeros(0, 4)]
    classes = [torch.tensor([0, 1, 2]), torch.zeros(0, dtype=torch.long)]
    tokens, mask = enc(_features(), boxes, classes)
    assert tokens.shape == (2, CFG.max_regions, CFG.d_model) and mask.shape == (2, CFG.max_regions)
    assert mask.dtype == torch.bool
    assert mask[0].tolist() == [False] * 3 + [True] * (CFG.max_regions - 3)
    assert mask[1].all()
    assert (tokens[mask] == 0).all() and (tokens[~mask].abs().sum(-1) > 0).all()
    many = [torch.tensor([[0.0, 0, 16, 16]]).repeat(CFG.max_regions + 3, 1)] * 2
    tokens, mask = enc(_features(), many)  # too many boxes: the first max_regions are kept
    assert tokens.shape == (2, CFG.max_regions, CFG.d_model) and not mask.any()


def test_region_position_and_class_embeddings_tell_identical_features_apart():
    torch.manual_seed(0)
    enc = RegionEncoder(CFG).eval()
    c3 = torch.ones(1, feature_channels(CFG)[0], 8, 8)  # the same features everywhere
    boxes = [torch.tensor([[0.0, 0, 16, 16], [40, 40, 56, 56], [0, 0, 16, 16]])]
    pooled = enc.pool((c3,), boxes)[0]
    assert torch.allclose(pooled[0], pooled[1]) and torch.allclose(pooled[0], pooled[2])
    tokens, _ = enc((c3,), boxes)
    assert not torch.allclose(tokens[0, 0], tokens[0, 1], atol=1e-3)
    assert torch.allclose(tokens[0, 0], tokens[0, 2])
    tokens, _ = enc(c3, boxes, [torch.tensor([0, 0, 1])])
    assert not torch.allclose(tokens[0, 0], tokens[0, 2], atol=1e-3)


def test_region_encoder_pools_from_the_right_place():
    enc = RegionEncoder(CFG)
    c3 = torch.zeros(1, feature_channels(CFG)[0], 8, 8)
    c3[0, :, 0:2, 0:2] = 1.0  # image pixels [0, 16) x [0, 16)
    pooled = enc.pool(c3, [torch.tensor([[0.0, 0, 16, 16], [32, 32, 48, 48]])])[0]
    # bilinear sampling at aligned cell centres: the box edge at 16 px lies between cells 1 and 2
    assert torch.allclose(pooled[0], torch.full_like(pooled[0], (7.5 / 8) ** 2))
    assert torch.allclose(pooled[1], torch.zeros_like(pooled[1]))


def test_folding_batchnorm_keeps_the_detector_outputs():
    from hri_demo.model.backbone import fuse_batchnorm
    from hri_demo.model.detector import Detector

    torch.manual_seed(0)
    det = Detector(ModelConfig.tiny())
    with torch.no_grad():  # non-trivial statistics, as after training
        for m in det.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
    x = torch.rand(2, 3, 64, 64)
    with pytest.raises(ValueError, match="eval"):
        fuse_batchnorm(det)
    det.eval()
    with torch.no_grad():
        before, _ = det(x)
        n_bn = sum(isinstance(m, nn.BatchNorm2d) for m in det.modules())
        assert n_bn >= 52 and fuse_batchnorm(det) == n_bn
        after, _ = det(x)
    assert not any(isinstance(m, nn.BatchNorm2d) for m in det.modules())
    for a, b in zip(before, after, strict=True):
        torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-4)
