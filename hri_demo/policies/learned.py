"""ViLing-MMT as a robot policy: frames and words in, description, intent and a move out.

At each decision it sees only the camera image, the utterances and its own memory (the classes
it detected in earlier frames of the episode); never simulator state or the task file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from hri_demo.data.dataset import Vocabulary
from hri_demo.locations import POLICIES_DIR
from hri_demo.model.relation import CooccurrenceCounts, relation_matrix
from hri_demo.model.suggestion import decode_words, parse_output
from hri_demo.model.vilingmmt import load_checkpoint
from hri_demo.policies.base import Decision, Policy
from hri_demo.training.stages import CLASSES, detections, utterance_ids

#: Learned policies and the checkpoints they ship with (registered when the file exists).
CHECKPOINTS = {
    "vilingmmt": POLICIES_DIR / "vilingmmt.pt",
    "vilingmmt_nograph": POLICIES_DIR / "vilingmmt_nograph.pt",
}


class MoveBias:
    """Adds ``bias`` to the logit of "move" where the suggestion begins (right after the second
    ``<sep>``): the one choice between "move ..." and "none". 0 is plain greedy decoding; a
    positive bias helps more readily (a threshold on P(move) below one half)."""

    def __init__(self, vocab: Vocabulary, bias: float, batch: int = 1) -> None:
        self.sep, self.move, self.bias = vocab.ids["<sep>"], vocab.ids["move"], bias
        self.seps = torch.zeros(batch, dtype=torch.long)  # (B,) separators written so far

    def __call__(self, logits: torch.Tensor, previous: torch.Tensor) -> None:
        after_sep = previous == self.sep  # (B,)
        self.seps += after_sep
        logits[after_sep & (self.seps == 2), self.move] += self.bias


class ViLingPolicy(Policy):
    """``once_per_move``: the policy remembers the moves it has started this episode and does not
    start the same one again (its own memory, not a trigger: the model still decides every move;
    without it the model tends to redo a step it already did while the scene still looks alike)."""

    name = "vilingmmt"

    def __init__(
        self, checkpoint: Path, once_per_move: bool = True, move_bias: float | None = None
    ) -> None:
        self.once_per_move = once_per_move
        self.model, blob = load_checkpoint(checkpoint)
        self.vocab = Vocabulary(tuple(blob["vocab"]))
        self.prior = CooccurrenceCounts.from_dict(blob["prior"])
        self.checkpoint = Path(checkpoint)
        # the decision rule's bias, chosen on the val split and stored with the checkpoint
        self.move_bias = blob["extra"].get("move_bias", 0.0) if move_bias is None else move_bias
        self.unparsed = 0  # outputs whose suggestion did not parse (counted as no action)

    def reset(self, task, rng: np.random.Generator) -> None:
        super().reset(task, rng)
        self.counts = CooccurrenceCounts.zeros(len(CLASSES))
        self.started: set = set()  # moves this policy started in this episode

    @torch.no_grad()
    def describe(self, image: np.ndarray, utterances: str):
        """Parsed output (description, intent, move, parse_ok) for one frame."""
        cfg = self.model.config
        ((boxes, classes, pooled),) = detections(self.model, [image])
        self.counts.add_frame(classes.tolist())
        rel = torch.from_numpy(relation_matrix(self.prior + self.counts))[None]  # (1, C, C)
        words = utterance_ids(self.vocab, utterances, cfg.max_utterance_tokens)[None]  # (1, L)
        memory, mask = self.model.memory([pooled], [boxes], [classes], rel, words)
        bias = MoveBias(self.vocab, self.move_bias) if self.move_bias else None
        ids = self.model.decoder.greedy_decode(
            memory, mask, self.vocab.ids["<bos>"], self.vocab.ids["<eos>"], adjust=bias
        )[0]
        parsed = parse_output(decode_words(ids.tolist(), self.vocab))
        self.unparsed += not parsed.parse_ok
        return parsed

    def act(self, observation, truth=None) -> Decision:
        out = self.describe(observation["image"], observation["utterances"])
        move = None if observation.get("robot_busy") else out.move
        if move is not None and self.once_per_move:
            if move in self.started:
                move = None
            else:
                self.started.add(move)
        return Decision(move, out.description, out.intent)
