"""The two training stages of ViLing-MMT (SPEC §5.7).

Stage one trains the detector on the frames' ground-truth boxes. Stage two freezes it, runs it
once over every frame to cache what the encoder-decoder needs (pooled region features, boxes,
classes, relation matrix of the detections so far on top of the training prior, utterance
tokens, target tokens), then trains encoder and decoder with teacher forcing.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from hri_demo.data.dataset import SimDataset
from hri_demo.model.detector import target_tensor, yolo_loss
from hri_demo.model.inputs import (
    CLASS_INDEX,
    CLASSES,
    SEP_ID,
    UNK_ID,
    class_index,
    detections,
    images_tensor,
    utterance_ids,
)
from hri_demo.model.language import PAD_ID
from hri_demo.model.regions import motion_features
from hri_demo.model.relation import CooccurrenceCounts, relation_matrix
from hri_demo.model.suggestion import encode_words, target_words
from hri_demo.model.vilingmmt import ViLingMMT
from hri_demo.model.vocabulary import Vocabulary
from hri_demo.training.augment import Randomisation, mask_words, randomise

#: segments of the output tokens: description 0, intent 1, MOVE; IGNORED marks a move's tokens
#: that the loss leaves out (frames taken while the robot was busy)
MOVE, IGNORED = 2, 3


def cosine_schedule(
    opt: torch.optim.Optimizer, total_steps: int, done_steps: int = 0
) -> torch.optim.lr_scheduler.LambdaLR:
    """Linear warm-up over the first 10 % of steps (at most 100), then cosine decay to 5 %.

    ``done_steps`` are steps an earlier (resumed) run already took, so a resumed run continues
    the same curve.
    """

    warmup = max(1, min(100, total_steps // 10))

    def factor(step: int) -> float:
        t = step + done_steps
        if t < warmup:
            return (t + 1) / warmup
        progress = min(1.0, (t - warmup) / max(1, total_steps - warmup))
        return 0.05 + 0.95 * 0.5 * (1 + np.cos(np.pi * progress))

    return torch.optim.lr_scheduler.LambdaLR(opt, factor)


def train_detector(
    model: ViLingMMT,
    data: SimDataset,
    epochs: int,
    stride: int,
    batch: int,
    lr: float,
    rng: np.random.Generator,
    log,
    randomisation: Randomisation | None = None,
) -> None:
    """Stage one: the YOLOv3 loss on every ``stride``-th frame, shuffled each epoch; each frame
    and its boxes randomised first (:func:`randomise`, from ``rng``) when ``randomisation`` is
    given."""
    det, size = model.detector, model.config.image_size
    opt = torch.optim.AdamW(det.parameters(), lr=lr, weight_decay=1e-4)
    frames = np.arange(0, len(data), stride)
    steps_per_epoch = -(-len(frames) // batch)
    schedule = cosine_schedule(opt, epochs * steps_per_epoch)
    det.train()
    for epoch in range(epochs):
        order, total = rng.permutation(frames), 0.0
        for i in tqdm(range(0, len(order), batch), desc=f"detector {epoch + 1}/{epochs}"):
            samples = [data[int(j)] for j in order[i : i + batch]]
            scale = size / samples[0].image.shape[0]
            pairs = [(s.image, target_tensor(s.boxes, CLASS_INDEX)) for s in samples]
            if randomisation is not None:
                pairs = [randomise(im, b, rng, randomisation) for im, b in pairs]
            targets = [b * torch.tensor([1, *[scale] * 4]) for _, b in pairs]
            outputs, _ = det(images_tensor([im for im, _ in pairs], size))
            loss = yolo_loss(outputs, targets, model.config)["total"]
            opt.zero_grad()
            loss.backward()
            opt.step()
            schedule.step()
            total += loss.item() * len(samples)
        log({"stage": "detector", "epoch": epoch + 1, "loss": total / len(frames)})
    det.eval()


@dataclass
class Cached:
    """Stage two's inputs for one frame."""

    pooled: torch.Tensor  # (K, C3)
    boxes: torch.Tensor  # (K, 4) px at the model's image size
    classes: torch.Tensor  # (K,)
    relations: torch.Tensor  # (C, C)
    words: torch.Tensor  # (L,) utterance token ids
    target: torch.Tensor  # (T,) <bos> ... <eos>
    segment: torch.Tensor  # (T - 1,) part of each predicted token: 0 description, 1 intent,
    # MOVE, IGNORED a move the loss leaves out
    busy: bool = False  # the robot was carrying out a move (its own state, known at decision time)
    carrying: int = -1  # CLASSES index of the object of that move (-1: none), known as well
    motion: torch.Tensor | None = None  # (K, 5) regions.motion_features since the episode's
    # previous frame (None: not computed, every region new)


def segments(target: list[int]) -> torch.Tensor:
    """(T - 1,) part of each predicted token ``target[1:]``: the number of ``<sep>`` before it
    (a ``<sep>`` opens the part it introduces; ``<eos>`` belongs to the suggestion)."""
    seps = np.cumsum([t == SEP_ID for t in target[1:]])
    return torch.from_numpy(np.minimum(seps, MOVE)).long()


def ignore_move(segment: torch.Tensor) -> torch.Tensor:
    """``segment`` with its suggestion tokens (``<eos>`` included) marked :data:`IGNORED`."""
    return torch.where(segment == MOVE, IGNORED, segment)


def detect_split(model: ViLingMMT, data: SimDataset, batch: int = 32) -> list[tuple]:
    """The frozen detector's (boxes, classes, pooled features) for every frame of ``data``."""
    out = []
    for i in tqdm(range(0, len(data), batch), desc="detecting"):
        out += detections(model, [data[j].image for j in range(i, min(i + batch, len(data)))])
    return out


def prior_from(detected: list[tuple]) -> CooccurrenceCounts:
    """Co-occurrence counts of the detected classes over the given frames (the relation prior)."""
    counts = CooccurrenceCounts.zeros(len(CLASSES))
    for _, classes, _ in detected:
        counts.add_frame(classes.tolist())
    return counts


def cache_split(
    model: ViLingMMT,
    data: SimDataset,
    vocab: Vocabulary,
    prior: CooccurrenceCounts,
    detected: list[tuple],
) -> list[Cached]:
    """Stage two's inputs for every frame of ``data`` (episode order) from its detections.

    The suggestion of frames taken while the robot was busy is left out of the loss
    (:func:`ignore_move`): the recorded target there is "no move" only because the robot cannot
    take one (the policy's move is ignored then too), while the scene often looks like an idle
    frame whose target is a move; description and intent are still learned from those frames."""
    cfg, out = model.config, []
    episode_counts, last_episode, before = None, None, (None, None)
    bos, eos = vocab.ids["<bos>"], vocab.ids["<eos>"]
    for j, (boxes, classes, pooled) in enumerate(detected):
        s = data[j]
        episode, _ = data.index[j]
        if episode != last_episode:
            episode_counts, last_episode = CooccurrenceCounts.zeros(len(CLASSES)), episode
            before = (None, None)
        motion = motion_features(boxes, classes, *before, cfg.image_size)
        before = (boxes, classes)
        episode_counts.add_frame(classes.tolist())
        rel = torch.from_numpy(relation_matrix(prior + episode_counts))
        words = target_words(s.references[0], s.intent, s.suggestion)
        target = [bos, *encode_words(words, vocab), eos][: cfg.max_output_tokens + 1]
        words_in = utterance_ids(vocab, s.utterances, cfg.max_utterance_tokens)
        segment = segments(target)
        busy = bool(s.meta.get("robot_busy"))
        if busy:
            segment = ignore_move(segment)
        target = torch.tensor(target)
        carrying = class_index(s.meta.get("robot_object"))
        state = (busy, carrying, motion)
        out.append(Cached(pooled, boxes, classes, rel, words_in, target, segment, *state))
    return out


def collate(items: list[Cached]):
    pad = lambda seqs: torch.nn.utils.rnn.pad_sequence(seqs, True, PAD_ID)  # noqa: E731
    target = pad([c.target for c in items])  # (B, T + 1)
    segment = pad([c.segment for c in items])  # (B, T)
    t_out = target[:, 1:].masked_fill(segment == IGNORED, PAD_ID)  # (B, T): ignored -> no loss
    return (
        [c.pooled for c in items],
        [c.boxes for c in items],
        [c.classes for c in items],
        torch.stack([c.relations for c in items]),
        pad([c.words for c in items]),
        torch.tensor([c.busy for c in items]),  # (B,)
        torch.tensor([c.carrying for c in items]),  # (B,)
        [c.motion for c in items],  # per frame (K_i, 5) or None
        target[:, :-1],
        t_out,
        segment,
    )


def token_loss(logits: torch.Tensor, t_out: torch.Tensor) -> torch.Tensor:
    """Mean cross-entropy of ``logits`` (B, T, V) against ``t_out`` (B, T) over its non-pad
    tokens (ignored moves are pad there: :func:`collate`)."""
    return F.cross_entropy(logits.flatten(0, 1), t_out.flatten(), ignore_index=PAD_ID)


def train_encoder_decoder(
    model: ViLingMMT,
    cached: list[Cached],
    epochs: int,
    batch: int,
    lr: float,
    rng: np.random.Generator,
    log,
    on_epoch=None,
    done_epochs: int = 0,
    word_dropout: float = 0.0,
    bar: tuple[str, int | None] = ("encoder-decoder", None),
) -> list[float]:
    """Stage two: teacher-forced cross-entropy of the output sequence; detector frozen.

    Trains ``epochs`` more epochs; ``done_epochs`` were taken by an earlier run (resume), so the
    learning-rate curve spans ``done_epochs + epochs``. ``word_dropout`` is :func:`mask_words`'
    largest rate. ``bar``: the progress bar's label and line (members trained side by side each
    take a line of their own). Returns the mean cross-entropy per epoch.
    """
    for p in model.detector.parameters():
        p.requires_grad_(False)
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=1e-2)
    steps_per_epoch = -(-len(cached) // batch)
    schedule = cosine_schedule(
        opt, (done_epochs + epochs) * steps_per_epoch, done_epochs * steps_per_epoch
    )
    losses = []
    for epoch in range(epochs):
        model.train()
        model.detector.eval()
        order = rng.permutation(len(cached))
        batches = tqdm(
            [order[i : i + batch] for i in range(0, len(order), batch)],
            f"{bar[0]} {epoch + 1}/{epochs}",
            position=bar[1],
        )
        step = partial(_step, model, params, opt, schedule, rng, word_dropout)
        total = sum(step([cached[int(j)] for j in rows]) for rows in batches)
        losses.append(total / len(cached))
        log({"stage": "encoder_decoder", "epoch": epoch + 1, "loss": losses[-1]})
        if on_epoch:
            on_epoch(epoch + 1)
    model.eval()
    return losses


def _step(model, params, opt, schedule, rng, word_dropout: float, items: list[Cached]) -> float:
    """One optimiser step of stage two on ``items``; their summed loss (mean times count)."""
    pooled, boxes, classes, rel, words, busy, carrying, motion, t_in, t_out, _ = collate(items)
    words = mask_words(words, rng, UNK_ID, word_dropout, PAD_ID)  # (B, L)
    logits = model(pooled, boxes, classes, rel, words, t_in, busy, carrying, motion)  # (B, T, V)
    loss = token_loss(logits, t_out)
    opt.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(params, 1.0)
    opt.step()
    schedule.step()
    return loss.item() * len(t_in)
