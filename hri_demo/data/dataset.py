"""Reading generated data: a ``torch.utils.data.Dataset`` of :class:`Sample` and the vocabulary.

The vocabulary is built from the training split only (utterances, references, intents and
suggestions, tokenized with :func:`hri_demo.evaluation.captions.tokenize`), so words that occur
only in held-out paraphrases map to ``<unk>``.
"""

from __future__ import annotations

import copy
import json
from collections import Counter
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from nltk.stem.porter import PorterStemmer
from torch.utils.data import Dataset

from hri_demo.data.generate import decode_frame
from hri_demo.data.records import Box, Sample
from hri_demo.evaluation.captions import tokenize

SPECIALS = ("<pad>", "<bos>", "<eos>", "<unk>", "<sep>")
_stem = PorterStemmer().stem  # one stemmer for every vocabulary (it keeps no state per call)


class SimDataset(Dataset):
    """Every decision frame of every episode in ``root/split/episodes``, in episode order;
    ``behaviours``: only the episodes whose robot behaved so (``meta["behaviour"]``)."""

    def __init__(self, root: Path, split: str, behaviours: tuple[str, ...] | None = None) -> None:
        folder = Path(root) / split / "episodes"
        paths = sorted(folder.glob("*.json"))
        if not paths:
            raise FileNotFoundError(f"{folder}: no episodes (run python -m hri_demo.generate_data)")
        episodes = [json.loads(p.read_text()) for p in paths]
        kept = [
            (ep, p.with_suffix(".frames.npz"))
            for ep, p in zip(episodes, paths, strict=True)
            if behaviours is None or ep["meta"]["behaviour"] in behaviours
        ]
        if not kept:
            raise FileNotFoundError(f"{folder}: no episodes of behaviour {', '.join(behaviours)}")
        self.episodes = [ep for ep, _ in kept]
        self.frame_files = [f for _, f in kept]
        self._reindex()

    def _reindex(self) -> None:
        self.index = [
            (e, r) for e, ep in enumerate(self.episodes) for r in range(len(ep["records"]))
        ]
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def __add__(self, other: SimDataset) -> SimDataset:
        """A dataset of this one's episodes, then ``other``'s (DAgger's aggregated data)."""
        both = copy.copy(self)
        both.episodes = [*self.episodes, *other.episodes]
        both.frame_files = [*self.frame_files, *other.frame_files]
        both._reindex()
        return both

    def __len__(self) -> int:
        return len(self.index)

    def _frames(self, e: int):
        if e not in self._cache:
            with np.load(self.frame_files[e], allow_pickle=False) as z:
                self._cache = {e: (z["data"], z["offsets"])}
        return self._cache[e]

    def __getitem__(self, i: int) -> Sample:
        e, r = self.index[i]
        ep = self.episodes[e]
        rec = ep["records"][r]
        data, offsets = self._frames(e)
        history = tuple(tuple(x["classes"]) for x in ep["records"][: r + 1])
        meta = ep["meta"]
        return Sample(
            image=decode_frame(data, offsets, r),
            boxes=tuple(Box(**b) for b in rec["boxes"]),
            utterances=rec["utterances"],
            references=tuple(rec["references"]),
            intent=rec["intent"],
            suggestion=rec["suggestion"],
            history=history,
            source=f"sim:{meta['split']}/{meta['task']}/{meta['index']}/t={rec['t']:.2f}",
            meta={
                "robot_busy": rec["robot_busy"],
                "robot_object": rec.get("robot_object"),  # generator version 5 on
                "task": meta["task"],
            },
        )

    def texts(self):
        """Every text of the split: utterances, references, intents, suggestions."""
        for ep in self.episodes:
            for rec in ep["records"]:
                yield rec["utterances"]
                yield from rec["references"]
                yield rec["intent"]
                yield rec["suggestion"] or "none"


@dataclass(frozen=True)
class Vocabulary:
    words: tuple[str, ...]  # index -> word; SPECIALS first

    @classmethod
    def build(cls, texts, min_count: int = 1) -> Vocabulary:
        counts = Counter(w for t in texts for w in tokenize(t))
        kept = sorted(w for w, n in counts.items() if n >= min_count and w not in SPECIALS)
        return cls((*SPECIALS, *kept))

    def __len__(self) -> int:
        return len(self.words)

    @cached_property
    def ids(self) -> dict[str, int]:
        return {w: i for i, w in enumerate(self.words)}

    @cached_property
    def stem_ids(self) -> dict[str, int]:
        """Porter stem -> id of the shortest vocabulary word with that stem."""
        out = {}
        for w in sorted(self.words[len(SPECIALS) :], key=len):
            out.setdefault(_stem(w), self.ids[w])
        return out

    def encode(self, text: str, stems: bool = False, near=None) -> list[int]:
        """Ids of ``text``'s words, ``<unk>`` for a word outside the vocabulary; with ``stems``
        such a word first takes the id of a vocabulary word with its Porter stem ("glasses" ->
        "glass", "toasted" -> "toast"); then ``near`` (word -> id or ``None``, e.g.
        ``word_neighbours.NearestWords``) may give it the id of a word near it in meaning.
        Words inside the vocabulary keep their own id."""
        unk = self.ids["<unk>"]
        out = []
        for w in tokenize(text):
            i = self.ids.get(w)
            if i is None and stems:
                i = self.stem_ids.get(_stem(w))
            if i is None and near is not None:
                i = near(w)
            out.append(unk if i is None else i)
        return out

    def decode(self, ids) -> str:
        return " ".join(self.words[i] for i in ids if self.words[i] not in SPECIALS)

    def to_json(self) -> list[str]:
        return list(self.words)
