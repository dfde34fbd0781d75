"""Reading generated data: a ``torch.utils.data.Dataset`` of :class:`Sample` and the vocabulary.

The vocabulary is built from the training split only (utterances, references, intents and
suggestions, tokenized with :func:`hri_demo.scoring.captions.tokenize`), so words that occur
only in held-out paraphrases map to ``<unk>``.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
from torch.utils.data import Dataset

from hri_demo.data.generate import decode_frame
from hri_demo.vocab.records import Box, Sample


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
