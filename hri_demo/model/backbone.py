"""Darknet-53, the vision backbone of ViLing-MMT (SPEC §5.1).

A stem (3x3 conv, 32 channels at width 1) then five stride-2 stages; a stage is a 3x3 stride-2 conv
that doubles the channels followed by 1, 2, 8, 8, 4 residual blocks (1x1 conv halving, 3x3 conv
restoring, add). Every conv is Conv2d(bias=False) + BatchNorm2d + LeakyReLU(0.1):
1 + 5 + 2 * 23 = 52 convolutions. Channels are scaled by ``config.width`` (never below 8).

Feature maps come out at strides 8, 16 and 32 px (the last three stages); a feature cell ``(i, j)``
at stride ``s`` covers image pixels ``[j*s, (j+1)*s) x [i*s, (i+1)*s)``.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from hri_demo.model.config import ModelConfig

BLOCKS = (1, 2, 8, 8, 4)  # residual blocks per stage
STEM = 32  # stem channels at width 1.0; stage k has STEM * 2 ** (k + 1)


def channels(config: ModelConfig, base: int) -> int:
    """Channels of a layer that has ``base`` channels at width 1.0 (at least 8)."""
    return max(8, int(round(base * config.width)))


def feature_channels(config: ModelConfig) -> tuple[int, int, int]:
    """Channels of the stride-8, 16, 32 feature maps (the outputs of stages 3, 4, 5)."""
    return tuple(channels(config, STEM * 2 ** (k + 1)) for k in (2, 3, 4))


class ConvBN(nn.Module):
    """Conv2d (no bias, 'same' padding) + BatchNorm2d + LeakyReLU(0.1)."""

    def __init__(self, c_in: int, c_out: int, k: int, stride: int = 1):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, k, stride=stride, padding=k // 2, bias=False)
        self.bn = nn.BatchNorm2d(c_out)
        self.act = nn.LeakyReLU(0.1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))  # (B, c_out, H/stride, W/stride)


def fuse_batchnorm(module: nn.Module) -> int:
    """Fold every :class:`ConvBN`'s batch norm into its convolution, in place, for inference
    (same outputs up to float rounding, ~20 % faster on the CPU). Returns how many were folded.

    Only for a model in eval mode that is not trained further: the folded layers have no batch
    statistics left to update.
    """
    if module.training:
        raise ValueError("fuse_batchnorm: call .eval() first (batch statistics are folded in)")
    folded = 0
    for layer in module.modules():
        if isinstance(layer, ConvBN) and isinstance(layer.bn, nn.BatchNorm2d):
            layer.conv = fuse_conv_bn_eval(layer.conv, layer.bn)
            layer.bn = nn.Identity()
            folded += 1
    return folded


class Residual(nn.Module):
    """x + conv3x3(conv1x1(x)), the 1x1 halving the channels and the 3x3 restoring them."""

    def __init__(self, c: int):
        super().__init__()
        self.reduce = ConvBN(c, max(1, c // 2), 1)
        self.expand = ConvBN(max(1, c // 2), c, 3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.expand(self.reduce(x))  # (B, C, H, W)


class Stage(nn.Module):
    """A 3x3 stride-2 conv from ``c_in`` to ``c_out`` channels, then ``n_blocks`` residuals."""

    def __init__(self, c_in: int, c_out: int, n_blocks: int):
        super().__init__()
        self.down = ConvBN(c_in, c_out, 3, stride=2)
        self.blocks = nn.Sequential(*[Residual(c_out) for _ in range(n_blocks)])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.blocks(self.down(x))  # (B, c_out, H/2, W/2)


class Darknet53(nn.Module):
    """``forward(images (B, 3, H, W) in [0, 1]) -> (c3, c4, c5)`` at strides 8, 16, 32.

    H and W must be multiples of 32. Inputs are used as they are (no mean/std normalisation: the
    first BatchNorm takes care of the scale).
    """

    strides = (8, 16, 32)

    def __init__(self, config: ModelConfig):
        super().__init__()
        c = [channels(config, STEM * 2**k) for k in range(len(BLOCKS) + 1)]  # stem, stage 1..5
        self.stem = ConvBN(3, c[0], 3)
        self.stages = nn.ModuleList(Stage(c[k], c[k + 1], n) for k, n in enumerate(BLOCKS))
        self.out_channels = (c[3], c[4], c[5])
        assert self.out_channels == feature_channels(config)

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = self.stem(images)  # (B, c0, H, W)
        feats = []
        for stage in self.stages:
            x = stage(x)  # (B, c_k, H / 2^k, W / 2^k)
            feats.append(x)
        c3, c4, c5 = feats[2:]  # (B, C3, H/8, W/8), (B, C4, H/16, W/16), (B, C5, H/32, W/32)
        return c3, c4, c5
