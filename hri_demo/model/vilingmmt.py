"""ViLing-MMT assembled: detector -> region tokens (+ R_emb) and words -> co-attention -> decoder.

The encoder-decoder half works on *cached* inputs (stage two of training freezes the detector):
per frame the region features pooled by :meth:`RegionEncoder.pool`, the detected boxes and
classes, the relation matrix of the detections seen so far, and the utterance tokens.
Checkpoints are plain dicts (config, state dict, vocabulary, relation prior) loaded with
``torch.load(weights_only=True)``: loading one never runs code from it.

An *ensemble* checkpoint also holds ``members``: further encoder-decoders trained on the same
frozen detector (so the same region features, prior and vocabulary), each stored without the
detector's weights; :func:`load_members` builds them around the first model's detector, and the
policy decodes with their mean log-probabilities (:func:`hri_demo.model.decoder.greedy_decode`).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from pickle import UnpicklingError

import torch
from torch import nn

from hri_demo.model import checkpoint_schema as schema
from hri_demo.model.coattention import CoattentionEncoder
from hri_demo.model.config import ModelConfig
from hri_demo.model.decoder import Decoder, join_memory
from hri_demo.model.detector import Detector
from hri_demo.model.language import LanguageEmbedding
from hri_demo.model.regions import RegionEncoder
from hri_demo.model.relation import RelationEncoder
from hri_demo.vocab.errors import CheckpointError, reason


class ViLingMMT(nn.Module):
    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.detector = Detector(config)
        self.regions = RegionEncoder(config)
        self.relation = RelationEncoder(config) if config.use_graph else None
        # idle 0 / busy 1: the robot's own state as one more visual token (config.robot_state)
        self.robot_state = nn.Embedding(2, config.d_model) if config.robot_state else None
        # nothing 0 / class k + 1: the object of the robot's current move (config.robot_object)
        carried = config.robot_state and config.robot_object
        self.robot_object = (
            nn.Embedding(config.num_classes + 1, config.d_model) if carried else None
        )
        self.language = LanguageEmbedding(config)
        self.encoder = CoattentionEncoder(config)
        self.decoder = Decoder(config)

    def memory(
        self, pooled, boxes, classes, relations, words, busy=None, carrying=None, motion=None
    ):
        """Encoder memory (B, M, d) and its padding mask (B, M) from cached frame inputs.

        ``pooled``/``boxes``/``classes``: per frame (K_i, C3), (K_i, 4) px, (K_i,);
        ``relations``: (B, C, C) relation matrices; ``words``: (B, L) utterance token ids;
        ``busy``: (B,) bool, the robot carrying out a move (None: idle; read only with
        ``config.robot_state``); ``carrying``: (B,) long, the detector class of the object the
        robot's current move handles, -1 for none (None: none; read only with
        ``config.robot_object``); ``motion``: per frame (K_i, 5)
        :func:`~hri_demo.model.regions.motion_features` (None: no previous frame; read only with
        ``config.motion``).
        """
        vis, vis_mask = self.regions.tokens(pooled, boxes, classes, motion)  # (B, R, d), (B, R)
        if self.relation is not None:
            vis, vis_mask = _prepend(self.relation(relations), vis, vis_mask)  # (B, 1 + R, d)
        if self.robot_state is not None:
            if busy is None:
                busy = torch.zeros(len(vis), dtype=torch.bool, device=vis.device)
            state = self.robot_state(busy.long().to(vis.device))[:, None]  # (B, 1, d)
            if self.robot_object is not None:
                state = state + self._carried(carrying, len(vis), vis.device)  # (B, 1, d)
            vis, vis_mask = _prepend(state, vis, vis_mask)  # (B, 1 + ..., d)
        lang, lang_mask = self.language(words)  # (B, L, d), (B, L)
        vis, lang = self.encoder(vis, vis_mask, lang, lang_mask)
        return join_memory(vis, vis_mask, lang, lang_mask)  # (B, M, d), (B, M)

    def _carried(self, carrying, batch: int, device) -> torch.Tensor:
        """(B, 1, d) embedding of the carried object's class (-1 or None: nothing)."""
        if carrying is None:
            carrying = torch.full((batch,), -1, dtype=torch.long)
        return self.robot_object(carrying.long().to(device) + 1)[:, None]  # (B, 1, d)

    def forward(
        self,
        pooled,
        boxes,
        classes,
        relations,
        words,
        target_in,
        busy=None,
        carrying=None,
        motion=None,
    ) -> torch.Tensor:
        """Teacher-forced logits (B, T, V) for the target sequence shifted right."""
        inputs = (pooled, boxes, classes, relations, words, busy, carrying, motion)
        memory, mask = self.memory(*inputs)
        return self.decoder(target_in, memory, mask)  # (B, T, V)


def _prepend(token: torch.Tensor, vis: torch.Tensor, vis_mask: torch.Tensor):
    """A never-padded token (B, 1, d) in front of the visual stream (B, R, d), mask (B, R)."""
    keep = torch.zeros(len(token), 1, dtype=torch.bool, device=vis.device)  # (B, 1)
    return torch.cat([token, vis], dim=1), torch.cat([keep, vis_mask], dim=1)


DETECTOR_PREFIX = "detector."  # state-dict keys of the detector, which members share
DETECTOR_FIELDS = ("image_size", "width", "num_classes", "anchors")  # equal in every member


def _state(model: nn.Module, half: bool, detector: bool = True) -> dict:
    state = model.state_dict()
    if not detector:
        state = {k: v for k, v in state.items() if not k.startswith(DETECTOR_PREFIX)}
    if half:
        state = {k: v.half() if v.is_floating_point() else v for k, v in state.items()}
    return state


def save_checkpoint(
    path: Path,
    model: ViLingMMT,
    vocab: list[str],
    prior: dict,
    extra=None,
    half: bool = False,
    members: list[ViLingMMT] = (),
):
    """Write config, weights, vocabulary and relation prior as plain types.

    ``half``: floating-point weights are stored as float16 (the shipped, compact form; loading
    casts them back to float32, so the model computes in float32 with rounded weights).
    ``members``: further encoder-decoders of an ensemble on ``model``'s detector (stored
    without it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {
        "config": model.config.to_dict(),
        "state_dict": _state(model, half),
        "vocab": vocab,
        "prior": prior,
        "extra": extra or {},
    }
    if members:
        blob["members"] = [
            {"config": m.config.to_dict(), "state_dict": _state(m, half, detector=False)}
            for m in members
        ]
    tmp = path.with_suffix(".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)


class RefusedCheckpointError(CheckpointError, UnpicklingError):
    """``torch.load(weights_only=True)`` refused the file: it asks to build objects other than
    plain types and tensors (code would run). Also an ``UnpicklingError``, as torch raises."""


#: What :func:`load_checkpoint` and :func:`load_members` raise for a file that is not a usable
#: ViLing-MMT checkpoint: a :class:`CheckpointError` (the other types stay for callers that
#: catch them around more than the loading).
CHECKPOINT_ERRORS = (
    CheckpointError,
    OSError,
    RuntimeError,
    KeyError,
    TypeError,
    ValueError,
    UnpicklingError,
)


def load_checkpoint(path: Path) -> tuple[ViLingMMT, dict]:
    """The model (eval mode) and the checkpoint's plain fields; never unpickles code.

    Every field is checked first (:mod:`hri_demo.model.checkpoint_schema`); anything wrong is
    a :class:`CheckpointError` naming the file and the field.
    """
    where = str(path)
    blob = schema.table(_read(Path(path)), schema.FIELDS, where)
    config = schema.config(blob["config"], where)
    schema.vocab(blob["vocab"], config, where)
    schema.prior(blob["prior"], where)
    if not isinstance(blob.get("extra", {}), dict):
        raise CheckpointError(f"{where}: 'extra' must be a dict, got {schema.kind(blob['extra'])}")
    schema.weights(blob["state_dict"], _shapes(config, where), where)
    for i, entry in enumerate(_members(blob, where), 1):
        at = f"{where}: member {i}"
        member = schema.config(schema.table(entry, schema.MEMBER_FIELDS, at)["config"], at)
        if member.vocab_size != config.vocab_size:
            raise CheckpointError(f"{at}: vocabulary size differs from the first model's")
        shared = [k for k in DETECTOR_FIELDS if getattr(member, k) != getattr(config, k)]
        if shared:
            raise CheckpointError(f"{at}: {shared[0]!r} differs from the first model's detector")
        expected = _shapes(member, at, detector=False)
        schema.weights(entry["state_dict"], expected, at)
    model = ViLingMMT(config)
    model.load_state_dict(blob["state_dict"])
    schema.finite(model, where)
    model.eval()
    return model, blob


def _read(path: Path):
    """``torch.load``'s plain types, or a :class:`CheckpointError` saying why not."""
    if path.is_dir():
        raise CheckpointError(f"{path}: is a folder, not a checkpoint file")
    if path.is_file() and path.stat().st_size == 0:
        raise CheckpointError(f"{path}: the file is empty")
    try:
        with warnings.catch_warnings():  # e.g. "Detected pickle protocol 4": the fields decide
            warnings.simplefilter("ignore")
            return torch.load(path, map_location="cpu", weights_only=True)
    except OSError as err:
        why = err.strerror or _first_sentence(err)
        raise CheckpointError(f"{path}: cannot read the file ({why})") from None
    except UnpicklingError as err:
        if not _pickled(path):  # garbage: torch's refusal would read like a security one
            raise CheckpointError(f"{path}: {NOT_TORCH}") from None
        message = "refused by torch.load(weights_only=True), which reads tensors and plain data"
        raise RefusedCheckpointError(f"{path}: {message} ({_refusal(err)})") from None
    except Exception as err:  # noqa: BLE001 - torch's readers fail on garbage in many ways
        cut = "central directory" in str(err)  # a zip (torch's format) without its end
        why = f"{NOT_TORCH[:-1]}, or one cut short)" if cut else NOT_TORCH
        raise CheckpointError(f"{path}: {why}") from None


#: a file torch cannot read at all (the library's own words, e.g. ``KeyError: 101`` or
#: ``[enforce fail at inline_container.cc:180]``, say nothing to a user)
NOT_TORCH = "not a ViLing-MMT checkpoint (not a torch checkpoint file)"


def _pickled(path: Path) -> bool:
    """Whether the file is a pickle or a zip (torch's formats, the first a legacy one) rather
    than other bytes: only then is an ``UnpicklingError`` torch refusing what the file holds."""
    try:
        with open(path, "rb") as f:
            head = f.read(4)
    except OSError:
        return False
    return head.startswith(b"PK\x03\x04") or (
        len(head) > 1 and head[0] == 0x80 and 2 <= head[1] <= 5
    )


def _refusal(err: BaseException) -> str:
    """What ``torch.load(weights_only=True)`` refused (e.g. ``Unsupported global: GLOBAL exec
    was not an allowed global by default``), not its paragraph about ``weights_only``."""
    _, found, rest = str(err).partition("WeightsUnpickler error:")
    lines = [line.strip() for line in rest.splitlines() if line.strip()]
    if not found or not lines:
        return _first_sentence(err)
    text = lines[0].split(". ")[0].rstrip(".")
    return text if len(text) <= 100 else text[:100] + "…"


def _first_sentence(err: BaseException, chars: int = 100) -> str:
    """The first sentence of a library's message, shortened (torch's run to a paragraph)."""
    text = reason(err).split(". ")[0]
    return text if len(text) <= chars else text[:chars] + "…"


def _members(blob: dict, where: str) -> list:
    members = blob.get("members", [])
    if not isinstance(members, list):
        raise CheckpointError(f"{where}: 'members' must be a list, got {schema.kind(members)}")
    return members


def _shapes(config: ModelConfig, where: str, detector: bool = True) -> dict[str, torch.Tensor]:
    """The state dict a model of ``config`` has, built on the ``meta`` device (no memory)."""
    try:
        with torch.device("meta"):
            return _state(ViLingMMT(config), half=False, detector=detector)
    except Exception as err:  # noqa: BLE001 - a config within its ranges that still builds nothing
        raise CheckpointError(f"{where}: config builds no model ({reason(err)})") from None


def load_members(model: ViLingMMT, blob: dict) -> list[ViLingMMT]:
    """``[model, *members]`` of a checkpoint read by :func:`load_checkpoint` (just ``[model]``
    for a single model); every member uses ``model``'s detector (the same module)."""
    members = [model]
    for i, entry in enumerate(blob.get("members", []), 1):
        member = ViLingMMT(schema.config(entry["config"], f"member {i}"))
        if member.config.vocab_size != model.config.vocab_size:
            raise CheckpointError(f"member {i}: vocabulary size differs from the first model's")
        member.detector = model.detector
        missing, unexpected = member.load_state_dict(entry["state_dict"], strict=False)
        if unexpected or any(not k.startswith(DETECTOR_PREFIX) for k in missing):
            raise CheckpointError(f"member {i}: weights do not fit its config")
        members.append(member.eval())
    return members
