"""The model's word vocabulary: words to ids and back, with stems and near words for the rest.

It is built from the training split only (utterances, references, intents and suggestions,
tokenized with :func:`hri_demo.vocab.text.tokenize`), so words that occur only in held-out
paraphrases are read through their stem or a near word, or map to ``<unk>``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from functools import cached_property

from nltk.stem.porter import PorterStemmer

from hri_demo.vocab.text import tokenize

SPECIALS = ("<pad>", "<bos>", "<eos>", "<unk>", "<sep>")
porter_stem = PorterStemmer().stem  # one stemmer for every vocabulary (it keeps no state per call)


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
            out.setdefault(porter_stem(w), self.ids[w])
        return out

    def encode(self, text: str, stems: bool = False, near=None) -> list[int]:
        """Ids of ``text``'s words, ``<unk>`` for a word outside the vocabulary; with ``stems``
        such a word first takes the id of a vocabulary word with its Porter stem ("glasses" ->
        "glass", "toasted" -> "toast"); then ``near`` (word -> id or ``None``, e.g.
        ``word_neighbours.NearestWords``) may give it the id of a word near it in meaning.
        Words inside the vocabulary keep their own id."""
        unk = self.ids["<unk>"]
        return [unk if (i := self.word_id(w, stems, near)) is None else i for w in tokenize(text)]

    def word_id(self, word: str, stems: bool = False, near=None) -> int | None:
        """The id of one token as :meth:`encode` reads it, ``None`` where it would be ``<unk>``."""
        i = self.ids.get(word)
        if i is None and stems:
            i = self.stem_ids.get(porter_stem(word))
        if i is None and near is not None:
            i = near(word)
        return i

    def decode(self, ids) -> str:
        return " ".join(self.words[i] for i in ids if self.words[i] not in SPECIALS)

    def to_json(self) -> list[str]:
        return list(self.words)
