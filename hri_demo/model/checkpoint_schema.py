"""What a ViLing-MMT checkpoint must hold, checked field by field when it is loaded.

``torch.load(weights_only=True)`` guarantees that a file runs no code, not that what it returns
is a checkpoint: a bare tensor, a vocabulary that is a string or lacks ``<unk>``, a config with
``image_size = 0`` or eight anchors all load, and fail later as a ``KeyError``, an ``IndexError``
or a cv2 assertion. Every check here raises :class:`CheckpointError` with one line naming the
file and the field. The config is checked for types and ranges (the ranges bound what a
checkpoint can ask of memory and time at inference), the vocabulary for its special tokens, the
prior for its shape and counts, and the weights against a model built from the config on the
``meta`` device (shapes only, no memory), so a model is only built for real once it fits.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import torch

from hri_demo.model.config import ModelConfig
from hri_demo.model.vocabulary import SPECIALS
from hri_demo.vocab.catalog import OBJECTS
from hri_demo.vocab.errors import CheckpointError

CLASSES = len(OBJECTS) + 1  # detector classes: the catalogue's objects and the person

FIELDS = ("config", "state_dict", "vocab", "prior")  # required; "extra" and "members" optional
MEMBER_FIELDS = ("config", "state_dict")
MAX_VOCAB = 100_000
MAX_WORD_CHARS = 100
MAX_COUNT = 2**53  # prior counts stay exact as float64 (relation.relation_matrix)

#: (smallest, largest) of each number of the config; everything else is a bool, the anchors or
#: ``extra``. Upper bounds are far above any trained model and keep inference bounded.
RANGES: dict[str, tuple[float, float]] = {
    "image_size": (32, 1024),
    "width": (0.01, 4.0),
    "num_classes": (CLASSES, CLASSES),
    "max_regions": (1, 256),
    "score_threshold": (0.0, 1.0),
    "nms_iou": (0.0, 1.0),
    "roi_size": (1, 32),
    "d_model": (1, 4096),
    "region_dim": (1, 8192),
    "n_heads": (1, 64),
    "dropout": (0.0, 0.99),
    "vocab_size": (len(SPECIALS), MAX_VOCAB),
    "max_utterance_tokens": (1, 4096),
    "max_output_tokens": (2, 1024),
    "visual_layers": (0, 32),
    "language_layers": (0, 32),
    "coattention_layers": (0, 32),
    "decoder_layers": (1, 32),
    "ff_mult": (1, 16),
}


def kind(value: Any) -> str:
    """A value's type in a message (never the value itself, which may be large)."""
    if isinstance(value, torch.Tensor):
        return f"a tensor of shape {tuple(value.shape)}"
    return f"a {type(value).__name__}"


def table(value: Any, keys: tuple[str, ...], where: str) -> dict:
    """``value`` as a dict with string keys holding ``keys``."""
    if not isinstance(value, dict):
        raise CheckpointError(f"{where}: expected a dict with {', '.join(keys)}, got {kind(value)}")
    missing = [k for k in keys if k not in value]
    if missing:
        raise CheckpointError(f"{where}: no {missing[0]!r} (a checkpoint holds {', '.join(keys)})")
    return value


def config(value: Any, where: str) -> ModelConfig:
    """The config dict checked for unknown keys, types and ranges, as a :class:`ModelConfig`
    (keys it lacks take their defaults: older checkpoints predate some switches)."""
    where = f"{where}: config"
    if not isinstance(value, dict):
        raise CheckpointError(f"{where}: expected a dict, got {kind(value)}")
    defaults = {f.name: f for f in fields(ModelConfig)}
    for key, item in value.items():
        if key not in defaults:
            raise CheckpointError(f"{where}: unknown field {str(key)[:40]!r}")
        if key == "anchors":
            _anchors(item, where)
        elif key == "extra":
            if not isinstance(item, dict):
                raise CheckpointError(f"{where}: 'extra' must be a dict, got {kind(item)}")
        elif key in RANGES:
            _number(key, item, type(defaults[key].default), where)
        elif not isinstance(item, bool):
            raise CheckpointError(f"{where}: {key!r} must be true or false, got {kind(item)}")
    cfg = ModelConfig.from_dict({"anchors": ModelConfig().to_dict()["anchors"], **value})
    if cfg.d_model % cfg.n_heads:
        raise CheckpointError(f"{where}: d_model {cfg.d_model} is not a multiple of n_heads")
    if cfg.robot_object and not cfg.robot_state:
        raise CheckpointError(f"{where}: robot_object needs robot_state")
    return cfg


def _number(key: str, value: Any, want: type, where: str) -> None:
    low, high = RANGES[key]
    if want is int and (not isinstance(value, int) or isinstance(value, bool)):
        raise CheckpointError(f"{where}: {key!r} must be a whole number, got {kind(value)}")
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise CheckpointError(f"{where}: {key!r} must be a number, got {kind(value)}")
    if not (math.isfinite(value) and low <= value <= high):
        shown = value if isinstance(value, float) or abs(value) < 10**12 else "a huge number"
        raise CheckpointError(f"{where}: {key!r} is {shown}, outside {low:g}..{high:g}")


def _anchors(value: Any, where: str) -> None:
    """Nine (w, h) pairs of positive sizes in pixels."""
    ok = isinstance(value, list | tuple) and len(value) == 9
    for pair in value if ok else ():
        ok = ok and isinstance(pair, list | tuple) and len(pair) == 2
        for size in pair if ok else ():
            number = isinstance(size, int | float) and not isinstance(size, bool)
            ok = ok and number and math.isfinite(size) and 0 < size <= 4096
    if not ok:
        raise CheckpointError(f"{where}: 'anchors' must be 9 pairs (w, h) of sizes in 0..4096 px")


def vocab(value: Any, cfg: ModelConfig, where: str) -> list[str]:
    """A list of distinct short words, the special tokens first, as long as the config says."""
    where = f"{where}: vocab"
    if not isinstance(value, list | tuple) or not all(isinstance(w, str) for w in value):
        raise CheckpointError(f"{where}: expected a list of words, got {kind(value)}")
    if tuple(value[: len(SPECIALS)]) != SPECIALS:
        raise CheckpointError(f"{where}: must begin with the special tokens {', '.join(SPECIALS)}")
    if len(value) != cfg.vocab_size:
        raise CheckpointError(f"{where}: {len(value)} words, the config says {cfg.vocab_size}")
    if len(set(value)) != len(value):
        raise CheckpointError(f"{where}: a word is listed twice")
    if any(not w or len(w) > MAX_WORD_CHARS or not w.isprintable() for w in value):
        raise CheckpointError(
            f"{where}: a word is empty, unprintable or over {MAX_WORD_CHARS} chars"
        )
    return list(value)


def prior(value: Any, where: str) -> None:
    """The relation prior: ``n`` (C,) and ``nn`` (C, C) counts of whole numbers >= 0."""
    where = f"{where}: prior"
    value = table(value, ("n", "nn"), where)
    c = CLASSES
    n, nn = value["n"], value["nn"]
    if not _counts(n, c) or not isinstance(nn, list) or len(nn) != c:
        raise CheckpointError(f"{where}: 'n' must be {c} counts and 'nn' {c} rows of them")
    if not all(_counts(row, c) for row in nn):
        raise CheckpointError(f"{where}: 'nn' must be {c} rows of {c} whole numbers >= 0")


def _counts(value: Any, length: int) -> bool:
    if not isinstance(value, list) or len(value) != length:
        return False
    return all(
        isinstance(x, int) and not isinstance(x, bool) and 0 <= x <= MAX_COUNT for x in value
    )


def weights(state: Any, expected: dict[str, torch.Tensor], where: str) -> None:
    """``state`` holds exactly ``expected``'s keys (a model's state dict, e.g. on ``meta``),
    each a tensor of the same shape and kind (floating or not); :func:`finite` checks values."""
    where = f"{where}: state_dict"
    if not isinstance(state, dict):
        raise CheckpointError(f"{where}: expected a dict of tensors, got {kind(state)}")
    missing = [k for k in expected if k not in state]
    extra = [k for k in state if k not in expected]
    if missing or extra:
        name, what = (missing[0], "missing") if missing else (str(extra[0])[:80], "unexpected")
        count = len(missing) + len(extra)
        raise CheckpointError(
            f"{where}: {what} weight {name!r} ({count} keys do not fit the config)"
        )
    for key, want in expected.items():
        got = state[key]
        if not isinstance(got, torch.Tensor):
            raise CheckpointError(f"{where}: {key!r} is {kind(got)}, not a tensor")
        if got.shape != want.shape or got.is_floating_point() != want.is_floating_point():
            shape = f"{tuple(got.shape)} {got.dtype}"
            raise CheckpointError(
                f"{where}: {key!r} is {shape}, the config needs {tuple(want.shape)}"
            )


def finite(model: torch.nn.Module, where: str) -> None:
    """Every floating-point weight of a loaded ``model`` is finite (checked in float32: half
    precision is slow on CPUs)."""
    for key, value in model.state_dict().items():
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            raise CheckpointError(f"{where}: state_dict: {key!r} holds NaN or infinite values")
