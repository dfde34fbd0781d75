"""ViLing-MMT as a robot policy: frames and words in, description, intent and a move out.

At each decision it sees only the camera image, the utterances and its own memory (the classes
it detected in earlier frames of the episode, and the previous frame's boxes); never simulator
state or the task file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from hri_demo.model.backbone import fuse_batchnorm
from hri_demo.model.decoder import greedy_decode
from hri_demo.model.inputs import CLASSES, class_index, detections, utterance_ids
from hri_demo.model.regions import motion_features
from hri_demo.model.relation import CooccurrenceCounts, relation_matrix
from hri_demo.model.speech import Misspellings, typing_slip_of, without_disfluencies
from hri_demo.model.suggestion import decode_words, parse_output
from hri_demo.model.vilingmmt import load_checkpoint, load_members
from hri_demo.model.vocabulary import Vocabulary
from hri_demo.model.word_neighbours import NearestWords, dictionary, may_read_as
from hri_demo.policies.base import Attention, Decision, Policy
from hri_demo.policies.options import LEARNED_NAMES, count_range, in_count_range
from hri_demo.policies.requests import asked, has_request_words, parse_request, sentences
from hri_demo.vocab.actions import Move
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS
from hri_demo.vocab.errors import CheckpointError
from hri_demo.vocab.paths import POLICIES_DIR
from hri_demo.vocab.text import tokenize

#: Learned policies and the checkpoints they ship with (registered when the file exists).
CHECKPOINTS = {name: POLICIES_DIR / f"{name}.pt" for name in LEARNED_NAMES}


BUSY = "busy"  # an ``agree`` window's entry for a decision taken while the robot was busy


def _intent_moves(extra: dict, wanted: bool | None) -> dict[str, frozenset[Move]] | None:
    """The checkpoint's ``intent_moves`` table (:mod:`hri_demo.training.moves`) as intent ->
    moves; None when ``wanted`` is False, or None (the default) and the checkpoint has none."""
    table = extra.get("intent_moves")
    if wanted is False or (wanted is None and table is None):
        return None
    if table is None:
        raise CheckpointError("it holds no intent_moves table (intent_moves=1 needs one)")
    try:
        out = {i: frozenset(Move(o, d) for o, d in moves) for i, moves in table.items()}
    except (AttributeError, TypeError, ValueError):
        out = None
    if out is None or not all(isinstance(i, str) and all(map(_known, m)) for i, m in out.items()):
        raise CheckpointError("its intent_moves table is not {intent: [[object, place], ...]}")
    return out


def _known(move: Move) -> bool:
    return move.object in OBJECTS and move.destination in DESTINATIONS


def _said_since(before: str, now: str) -> str:
    """The words of the utterance text ``now`` that were not in ``before`` (the same text at the
    previous decision; once the text outgrows its length limit its oldest words fall off)."""
    if now.startswith(before):
        return now[len(before) :]
    tail = before[-100:]
    at = now.rfind(tail) if tail else -1
    return now[at + len(tail) :] if at >= 0 else now


class ViLingPolicy(Policy):
    """The model's suggestion becomes the robot's move, with four rules on the model's own output
    and memory, and one on the words heard (the model decides every move it makes unasked; no
    rule reads the scene):

    * ``intent_first``: no move while the model's own intent says it is not yet clear what the
      person is doing (tasks share their openings, so a move before the cue is a guess);
    * ``once_per_move``: the policy remembers the moves it started this episode and does not start
      the same one again (the model tends to redo a step while the scene still looks alike);
    * ``agree``: a move is started only once the model has proposed it at the last ``agree``
      decisions in a row (default 2; 1: at once), against moves proposed a decision before their
      window opens; with ``busy_agrees`` (default on) decisions taken while the robot was busy
      count as agreeing (the model's move there is never acted on, and training leaves it out of
      the loss), so a move that waited for the robot starts as soon as it is idle.
      ``agree=2`` with ``busy_agrees`` was chosen on the val splits (``docs/decisions.md``);
    * ``intent_moves``: a move is started only when the checkpoint's ``intent_moves`` table
      (:mod:`hri_demo.training.moves`: what its teacher did unasked under each intent) holds it
      under the model's own intent, or when the last sentence asks for it (object and place,
      :func:`hri_demo.policies.requests.asked`). On by default for a checkpoint that holds the
      table (``train`` and ``train --adapt`` write one; the shipped pair holds its library
      adapt's); a file without one decides without it; ``intent_moves=1`` there is an error;
    * ``requests_first`` (on by default; chosen on the val splits, ``docs/decisions.md``): an
      explicit request heard (:meth:`request_in`) is the robot's next move once it is idle, as
      the ``reactive`` and ``handcrafted`` baselines do, before the model's own move; each
      request once, and not when the policy started that move already.

    One option changes what the model reads: ``stem_words`` gives a word outside the vocabulary
    the id of a vocabulary word with the same Porter stem ("glasses" -> "glass") instead of
    ``<unk>`` (on by default: chosen on the val split's held-out paraphrases, policies/README.md);
    ``near_words=P`` then gives a word still outside it the id of the vocabulary word nearest it
    in a pretrained word embedding, when their cosine similarity is at least P / 100
    (``hri_demo.model.word_neighbours``; default 55, chosen on the val splits from
    50, 55 and 60; 0: off). Between the two, ``typo_words`` reads a slip (a word that is no
    English word and one edit from exactly one vocabulary word) as that word, and before any of
    them ``clean_speech`` leaves out filled pauses, fillers and false starts
    (``hri_demo.model.speech``; both on by default, chosen on ``val_noisy`` with ``val``
    unchanged, ``docs/decisions.md``). ``typo_words`` needs the embedding's dictionary of English
    words: with ``near_words=0`` it is off too. ``old_words`` (on by default; it changes nothing
    for a checkpoint never adapted): in a checkpoint ``train --adapt`` taught new tasks, a word
    is read by meaning as a word the checkpoint knew before when one is near enough, and only
    else as a newer word, so the old tasks' paraphrases keep their readings.
    """

    name = "vilingmmt"
    has_attention = True

    def __init__(
        self,
        checkpoint: Path,
        once_per_move: bool = True,
        intent_first: bool = True,
        stem_words: bool = True,
        agree: int = 2,
        busy_agrees: bool = True,
        near_words: int = 55,
        clean_speech: bool = True,
        typo_words: bool = True,
        old_words: bool = True,
        intent_moves: bool | None = None,
        requests_first: bool = True,
    ) -> None:
        counts = {"agree": agree, "near_words": near_words}
        for key, value in counts.items():  # the ranges the registry's option parser allows
            if not in_count_range(key, value):
                raise ValueError(f"{key} must be {count_range(key)}, got {value}")
        self.once_per_move, self.intent_first, self.agree = once_per_move, intent_first, agree
        self.busy_agrees, self.stem_words = busy_agrees, stem_words
        self.requests_first = requests_first
        self.model, blob = load_checkpoint(checkpoint)
        self.members = load_members(self.model, blob)  # [model] or an ensemble on its detector
        fuse_batchnorm(self.model.detector)  # inference only from here on (shared by members)
        self.vocab = Vocabulary(tuple(blob["vocab"]))
        self.prior = CooccurrenceCounts.from_dict(blob["prior"])
        self.near_words, self.clean_speech, self.typo_words = near_words, clean_speech, typo_words
        known = blob["extra"].get("known_words") if old_words else None
        known = known if type(known) is int and 0 < known <= len(self.vocab.words) else None
        nearest = NearestWords(self.vocab, near_words / 100, known=known) if near_words else None
        # English's words come with the embedding: without them any word could read as a slip
        misspelt = Misspellings(self.vocab, dictionary, nearest) if typo_words and nearest else None
        self.nearest, self.misspelt = nearest, misspelt  # the readers (None: off)
        self.near = misspelt or nearest  # what reads a word the vocabulary and stems do not
        self.checkpoint = Path(checkpoint)
        self.moves_of = _intent_moves(blob["extra"], intent_moves)
        self.unparsed = 0  # outputs whose suggestion did not parse (counted as no action)
        self.attention: Attention | None = None  # the last decision's (with keep_attention)

    def reset(self, task, rng: np.random.Generator) -> None:
        super().reset(task, rng)
        self.counts = CooccurrenceCounts.zeros(len(CLASSES))
        self.before = (None, None)  # the previous frame's detected boxes and classes
        self.started: set = set()  # moves this policy started in this episode
        self.previous: list[int] = []  # the last output's ids: the next decoding's draft
        self.proposed: list = []  # the moves the rules let through at the last decisions
        self.last_object: str | None = None  # object of the last move this policy started
        self.text_read = ""  # the utterance text already read for requests
        self.requests: list[Move] = []  # moves asked for and not yet started, oldest first

    @torch.no_grad()
    def describe(
        self, image: np.ndarray, utterances: str, busy: bool = False, carrying: str | None = None
    ):
        """Parsed output (description, intent, move, parse_ok) for one frame; ``busy``: the
        robot is carrying out a move (read by models trained with ``robot_state``), ``carrying``:
        that move's object (read by models trained with ``robot_object``)."""
        cfg = self.model.config
        ((boxes, classes, pooled),) = detections(self.model, [image])
        self.counts.add_frame(classes.tolist())
        motion = motion_features(boxes, classes, *self.before, cfg.image_size)
        self.before = (boxes, classes)
        rel = torch.from_numpy(relation_matrix(self.prior + self.counts))[None]  # (1, C, C)
        limit = cfg.max_utterance_tokens
        heard = self.heard(utterances)
        ids = utterance_ids(self.vocab, heard, limit, self.stem_words, near=self.near)
        words = ids[None]  # (1, L)
        state = torch.tensor([busy]), torch.tensor([class_index(carrying)])  # (1,), (1,)
        blocks = [m.encoder.blocks[-1] for m in self.members if len(m.encoder.blocks)]
        for block in blocks:
            block.cross_v.keep_weights = block.cross_l.keep_weights = self.keep_attention
        memories = self.memories(pooled, boxes, classes, rel, words, *state, motion)
        if self.keep_attention:
            self.attention = self._attention(blocks, boxes, classes, ids, image.shape[:2])
        parsed = parse_output(decode_words(self.decode(memories), self.vocab))
        self.unparsed += not parsed.parse_ok
        return parsed

    def heard(self, utterances: str) -> str:
        """The words the policy reads of ``utterances``: without disfluencies (``clean_speech``)."""
        return without_disfluencies(utterances) if self.clean_speech else utterances

    def asks_for(self, move: Move, utterances: str) -> bool:
        """Whether the last sentence the policy hears asks for ``move`` (:func:`asked`): as said,
        or as :meth:`words_read` (a slip, a stem, a neighbour: "mlik" as milk)."""
        said = sentences(self.heard(utterances))
        return bool(said) and (asked(move, said[-1]) or asked(move, self.words_read(said[-1])))

    def request_in(self, sentence: str) -> Move | None:
        """The move an explicit request asks for: a request's words (:func:`has_request_words`)
        as said or as :meth:`typed`, and one object and one place (:func:`parse_request`) as
        said, as :meth:`words_read` or as :meth:`typed`; ``None`` when there is no such move.
        (A neighbour in meaning makes no request: "if you could" reads "would you could".)"""
        said = self.heard(sentence)
        typed = self.typed(said)
        if not (has_request_words(said) or has_request_words(typed)):
            return None
        for text in (said, self.words_read(said), typed):
            if (move := parse_request(text, markers=False)) is not None:
                return move
        return None

    def typed(self, text: str) -> str:
        """``text`` with each word outside the vocabulary that is one typing slip of exactly one
        vocabulary word (:func:`typing_slip_of`, English word or not: "the eight counter")
        written as that word; never as an opposite or without its negation."""
        out = []
        for word in tokenize(text):
            meant = None if word in self.vocab.ids else typing_slip_of(word, self.vocab.ids)
            ok = meant is not None and may_read_as(word, meant, places=True)
            out.append(meant if ok else word)
        return " ".join(out)

    def words_read(self, text: str) -> str:
        """``text`` as the vocabulary words the model reads it as, each word as :meth:`read`
        reads it (``<unk>`` where none passes)."""
        ids = self.vocab.encode(text, self.stem_words, self.near)
        return " ".join(self.vocab.words[i] for i in ids)

    def read(self, utterances: str) -> list[int]:
        """The vocabulary ids the policy reads ``utterances`` as (all of them, unlimited)."""
        return self.vocab.encode(self.heard(utterances), self.stem_words, self.near)

    def _attention(self, blocks, boxes, classes, ids, shape) -> Attention | None:
        """The last co-attention block's weights between words and detected regions (the
        stream's leading relation and robot-state tokens and the null key left out)."""
        r, words = len(boxes), [self.vocab.words[int(i)] for i in ids]
        if not blocks or r == 0:
            return None
        to_regions = torch.stack([b.cross_l.weights[0] for b in blocks]).mean(0)  # (L, V + 1)
        to_words = torch.stack([b.cross_v.weights[0] for b in blocks]).mean(0)  # (V, L + 1)
        cfg = self.model.config
        lead = int(cfg.use_graph) + int(cfg.robot_state)  # visual tokens before the regions
        region_w = to_regions[: len(words), lead : lead + r].mean(0)  # (R,)
        word_w = to_words[lead : lead + r, : len(words)].mean(0)  # (L,)
        region_w, word_w = region_w / region_w.sum(), word_w / word_w.sum()
        scale = np.array([shape[1], shape[0]] * 2) / cfg.image_size
        regions = tuple(
            (CLASSES[int(c)], tuple(float(v) for v in np.asarray(b) * scale), float(w))
            for b, c, w in zip(boxes, classes, region_w, strict=True)
        )
        return Attention(regions, tuple(zip(words, map(float, word_w), strict=True)))

    @torch.no_grad()
    def memories(
        self, pooled, boxes, classes, relations, words, busy, carrying, motion=None
    ) -> list[tuple]:
        """Each member's encoder memory (1, M, d) and mask (1, M) for one frame's inputs
        (``motion``: the frame's (K, 5) motion features, None: every region new)."""
        inputs = ([pooled], [boxes], [classes], relations, words, busy, carrying, [motion])
        return [m.memory(*inputs) for m in self.members]

    @torch.no_grad()
    def decode(self, memories: list[tuple]) -> list[int]:
        """Greedy output ids for one frame's member memories (:meth:`memories`; an ensemble
        decodes with the members' mean log-probabilities), drafted from the previous frame's
        output (consecutive frames mostly say the same: same result, fewer steps)."""
        ids = greedy_decode(
            [m.decoder for m in self.members],
            [memory for memory, _ in memories],
            [mask for _, mask in memories],
            self.vocab.ids["<bos>"],
            self.vocab.ids["<eos>"],
            draft=self.previous,
        )[0].tolist()
        self.previous = ids
        return ids

    def act(self, observation, truth=None) -> Decision:
        busy = bool(observation.get("robot_busy"))
        carrying = self.last_object if busy else None  # its own move, which it remembers
        out = self.describe(observation["image"], observation["utterances"], busy, carrying)
        asked_for = self._requested(observation["utterances"], busy)
        attention = self.attention if self.keep_attention else None
        if asked_for is not None:
            self.started.add(asked_for)
            self.last_object = asked_for.object
            return Decision(asked_for, out.description, out.intent, attention)
        move = None if busy else out.move
        if self.intent_first and not out.intent:
            move = None
        if move is not None and self.moves_of is not None:
            if move not in self.moves_of.get(out.intent, ()) and not self.asks_for(
                move, observation["utterances"]
            ):
                move = None
        entry = BUSY if busy and self.busy_agrees else move
        self.proposed = [*self.proposed, entry][-self.agree :]
        if len(self.proposed) < self.agree or {p for p in self.proposed if p is not BUSY} != {move}:
            move = None
        if move is not None and self.once_per_move:
            if move in self.started:
                move = None
            else:
                self.started.add(move)
        if move is not None:
            self.last_object = move.object
        return Decision(move, out.description, out.intent, attention)

    def _requested(self, utterances: str, busy: bool) -> Move | None:
        """With ``requests_first``: the oldest move asked for (:meth:`request_in`, in the words
        said since the last decision, each sentence read once: speech-to-text may drop the
        full stop between two utterances) and not yet started, once the robot is idle."""
        if not self.requests_first:
            return None
        new = _said_since(self.text_read, utterances)
        self.text_read = utterances
        self.requests += [m for s in sentences(new) if (m := self.request_in(s))]
        self.requests = [m for m in self.requests if m not in self.started]
        return None if busy or not self.requests else self.requests.pop(0)
