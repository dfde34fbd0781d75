"""Object relation encoder (SPEC §5.2): class co-occurrence counts -> relation matrix -> R_emb.

Counting. Every frame contributes the *set* of classes detected in it (two cups in one frame count
once): ``n[c]`` is the number of frames in which class ``c`` was detected and ``nn[c1, c2]`` the
number in which both were, so ``nn`` is symmetric and its diagonal equals ``n``. Counts add, so the
model's counts at a step are the prior (counted over the training episodes, stored with the
checkpoint as :meth:`CooccurrenceCounts.to_dict`) plus the counts of the frames of the episode so
far: ``prior + episode``.

Matrix. ``w(c1, c2) = N(c1 ∩ c2) / (N(c1) · N(c2))``, 0 where any of the three counts is 0. The
diagonal follows the same formula: ``w(c, c) = N(c) / N(c)² = 1 / N(c)``.

Encoding. The matrix is symmetric, so :class:`RelationEncoder` reads its upper triangle, diagonal
included (``C (C + 1) / 2`` values). The raw weights shrink like 1 / (number of frames counted), so
they are first divided by the mean of the matrix's non-zero entries and then passed through
``log1p``: the input is the same whether the counts cover a hundred frames or a million (scaling all
counts by k scales every weight by 1/k), and an all-zero matrix (nothing seen) stays all zero. An
MLP maps that vector to one token R_emb of width ``d_model`` that joins the visual stream.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn as nn

from hri_demo.model.config import ModelConfig


@dataclass
class CooccurrenceCounts:
    """Per-frame detection counts of ``C`` classes: ``n`` (C,) and ``nn`` (C, C), int64."""

    n: np.ndarray  # (C,) frames in which class c was detected
    nn: np.ndarray  # (C, C) frames in which both were; symmetric, diagonal == n

    @classmethod
    def zeros(cls, num_classes: int) -> CooccurrenceCounts:
        return cls(np.zeros(num_classes, np.int64), np.zeros((num_classes,) * 2, np.int64))

    @property
    def num_classes(self) -> int:
        return len(self.n)

    def add_frame(self, class_ids: Iterable[int]) -> None:
        """Count one frame in which the classes ``class_ids`` were detected (repeats count once)."""
        ids = np.array(sorted({int(c) for c in class_ids}), np.int64)
        if ids.size == 0:
            return
        if ids[0] < 0 or ids[-1] >= self.num_classes:
            raise ValueError(f"class ids {ids.tolist()} outside 0..{self.num_classes - 1}")
        self.n[ids] += 1
        self.nn[np.ix_(ids, ids)] += 1

    def __add__(self, other: CooccurrenceCounts) -> CooccurrenceCounts:
        if other.num_classes != self.num_classes:
            raise ValueError(f"cannot add counts of {self.num_classes} and {other.num_classes}")
        return CooccurrenceCounts(self.n + other.n, self.nn + other.nn)

    def copy(self) -> CooccurrenceCounts:
        return CooccurrenceCounts(self.n.copy(), self.nn.copy())

    def to_dict(self) -> dict:
        """Plain lists of ints (JSON- and checkpoint-safe)."""
        return {"n": self.n.tolist(), "nn": self.nn.tolist()}

    @classmethod
    def from_dict(cls, d: Mapping) -> CooccurrenceCounts:
        n, nn_ = np.asarray(d["n"], np.int64), np.asarray(d["nn"], np.int64)
        if nn_.shape != (len(n), len(n)):
            raise ValueError(f"nn has shape {nn_.shape}, expected {(len(n), len(n))}")
        return cls(n, nn_)

    @classmethod
    def from_histories(
        cls, histories: Iterable[Iterable[str]], class_index: Mapping[str, int] | Sequence[str]
    ) -> CooccurrenceCounts:
        """Counts over frames, each given as the class *names* detected in it.

        ``histories`` is any iterable of frames (e.g. ``Sample.history``, or the frames of every
        training episode chained together); ``class_index`` maps a name to its class id (a mapping,
        or the sequence of class names in id order). An unknown name is a KeyError.
        """
        if not isinstance(class_index, Mapping):
            class_index = {name: i for i, name in enumerate(class_index)}
        counts = cls.zeros(max(class_index.values(), default=-1) + 1)
        for frame in histories:
            counts.add_frame(class_index[name] for name in frame)
        return counts


def relation_matrix(counts: CooccurrenceCounts) -> np.ndarray:
    """(C, C) float32 ``w(c1, c2) = N(c1 ∩ c2) / (N(c1) N(c2))``; 0 where a count is 0."""
    n = counts.n.astype(np.float64)  # (C,)
    denom = np.outer(n, n)  # (C, C)
    w = np.divide(counts.nn, denom, out=np.zeros_like(denom), where=denom > 0)  # (C, C)
    return w.astype(np.float32)


def scale_relations(matrix: torch.Tensor) -> torch.Tensor:
    """``log1p(w / mean of the non-zero w)`` per matrix (B, C, C); see the module docstring."""
    nonzero = (matrix > 0).sum(dim=(1, 2)).clamp(min=1)  # (B,)
    mean = matrix.sum(dim=(1, 2)) / nonzero  # (B,)
    mean = torch.where(mean > 0, mean, torch.ones_like(mean))  # (B,) all-zero matrix stays zero
    return torch.log1p(matrix / mean[:, None, None])  # (B, C, C)


class RelationEncoder(nn.Module):
    """Relation matrix (B, C, C) -> one R_emb token (B, 1, d_model) for the visual stream."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        c = config.num_classes
        rows, cols = torch.triu_indices(c, c)
        self.register_buffer("rows", rows, persistent=False)
        self.register_buffer("cols", cols, persistent=False)
        hidden = config.ff_mult * config.d_model
        self.mlp = nn.Sequential(
            nn.Linear(len(rows), hidden),
            nn.GELU(),
            nn.Linear(hidden, config.d_model),
            nn.Dropout(config.dropout),
        )

    def forward(self, matrix: torch.Tensor) -> torch.Tensor:
        x = scale_relations(matrix.float())  # (B, C, C)
        x = x[:, self.rows, self.cols]  # (B, C (C + 1) / 2) upper triangle, diagonal included
        return self.mlp(x).unsqueeze(1)  # (B, 1, d_model)
