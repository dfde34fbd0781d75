"""Reading speech as a speech-to-text engine writes it: disfluencies left out, misspelt words read
as the word they are one slip away from.

Three rules of the learned policy's word reading (``hri_demo.policies.learned``), all general
knowledge of spoken English and of typing, not of our tasks or of the harness's noise:

* :func:`without_disfluencies` leaves out filled pauses (:data:`FILLED_PAUSES`: "um", "uh",
  "er", ...), filler phrases (:data:`FILLER_PHRASES`: "you know", "I mean"; kept after a word of
  :data:`PHRASE_AFTER`, "do you know where") and "like" as a filler (kept after a word of
  :data:`LIKE_AFTER`, "I'd like", "feel like"), and repairs false starts: a cut-off fragment
  ending in a dash ("b-") is left out with the words before it that the speaker says again after
  it ("I'll b- I'll boil" -> "I'll boil"). A dash inside a word ("re-heat") is no fragment.
* :class:`Misspellings` reads a slip: a word outside the vocabulary and outside a dictionary of
  English (the embedding's word list, ``word_neighbours.dictionary``; a word English has is read
  by meaning instead: "spill" is no slip of "still"). It is read as the one vocabulary word one
  edit from it (a letter replaced, left out, added, or two neighbours swapped: Damerau-Levenshtein
  distance 1, :func:`one_edit`); failing that, as the one vocabulary word whose Porter stem is
  one edit from the word's stem ("cpus" -> "cups" -> "cup"); failing both, as the one dictionary
  word one edit from it ("tthis" -> "this"), read in turn by its stem or its meaning. A word with
  two or more such neighbours stays unread ("ths": "the" or "this"), as does a word shorter than
  :data:`MIN_LETTERS` letters, and a slip is never read as an opposite or without its negation
  (``word_neighbours.may_read_as``); unlike a neighbour in meaning it may be read as a place word
  ("snik" -> "sink").
* :func:`typing_slip_of` reads a word of an explicit request as the one vocabulary word it is one
  slip of the finger from (a neighbouring key on a QWERTY keyboard, a letter left out or
  doubled, two letters swapped: "iam" -> "jam"). Only a request is read so, where the words must
  name one object and one place, so a word English has may be read too ("eight" -> "right").
"""

from __future__ import annotations

from hri_demo.model.vocabulary import Vocabulary, porter_stem
from hri_demo.model.word_neighbours import may_read_as
from hri_demo.vocab.keyboard import KEYBOARD_NEIGHBOURS
from hri_demo.vocab.text import tokenize

#: Filled pauses: sounds a speaker makes while thinking, never a word of the request.
FILLED_PAUSES = frozenset("um umm uh uhh uhm er erm ah hmm mm".split())
#: Phrases used as fillers: left out unless a word of :data:`PHRASE_AFTER` comes just before
#: ("do you know where ...", "what I mean is ...").
FILLER_PHRASES: tuple[tuple[str, ...], ...] = (("you", "know"), ("i", "mean"))
PHRASE_AFTER = frozenset(
    "do does did don't didn't if as would will what whether so that how".split()
)
#: Words after which "like" is a word of the sentence ("I'd like", "feel like", "looks like");
#: after any other word, or first, it is a filler ("the, like, big mug").
LIKE_AFTER = frozenset(
    "i i'd you you'd we we'd they they'd he she would 'd don't doesn't didn't do does"
    " not really also just feel feels felt look looks looked seem seems sound sounds more much"
    " something anything nothing".split()
)
#: Heard words shorter than this are not read as misspellings (too many words lie one edit away).
MIN_LETTERS = 3


def _bare(word: str) -> str:
    """``word`` as the project's tokenization reads it (for comparing words): lower case, its
    punctuation and typographic apostrophe as :func:`~hri_demo.vocab.text.tokenize` has them."""
    return " ".join(tokenize(word))


def _fragment(word: str) -> bool:
    """Whether ``word`` is a cut-off start of a word: letters, then a dash at its end ("b-")."""
    body = word.rstrip(".,;:!?")
    return len(body) >= 2 and body.endswith("-") and body[:-1].replace("'", "").isalpha()


def _filler_like(words: list[str], i: int) -> bool:
    """Whether ``words[i]`` is "like" used as a filler (not after a word of :data:`LIKE_AFTER`,
    or after a word ending a clause: "..., like")."""
    if _bare(words[i]) != "like":
        return False
    if i == 0:
        return True
    before = words[i - 1]
    return before[-1:] in ",;:" or _bare(before) not in LIKE_AFTER


def without_fillers(words: list[str]) -> list[str]:
    """``words`` without :data:`FILLED_PAUSES`, :data:`FILLER_PHRASES` and "like" as a filler."""
    out: list[str] = []
    i = 0
    while i < len(words):
        phrase = next(
            (p for p in FILLER_PHRASES if tuple(map(_bare, words[i : i + len(p)])) == p), None
        )
        if phrase is not None and (i == 0 or _bare(words[i - 1]) not in PHRASE_AFTER):
            i += len(phrase)
        elif _bare(words[i]) in FILLED_PAUSES or _filler_like(words, i):
            i += 1
        else:
            out.append(words[i])
            i += 1
    return out


def without_false_starts(words: list[str]) -> list[str]:
    """``words`` with each fragment left out, and with it the longest run of words just before
    it that is said again just after it."""
    out: list[str] = []
    for i, word in enumerate(words):
        if not _fragment(word):
            out.append(word)
            continue
        after = [_bare(w) for w in words[i + 1 :]]
        repeat = 0
        for n in range(min(len(out), len(after)), 0, -1):
            if [_bare(w) for w in out[-n:]] == after[:n]:
                repeat = n
                break
        del out[len(out) - repeat :]
    return out


def without_disfluencies(text: str) -> str:
    """``text`` with filled pauses, filler phrases and false starts left out (module docstring);
    text without any comes back unchanged."""
    words = text.split()
    kept = without_false_starts(without_fillers(words))
    return text if kept == words else " ".join(kept)


class Misspellings:
    """``read(word)`` -> the id ``word`` is read as: a slip (module docstring) is read as the word
    it slipped from, through the vocabulary, its stem or ``then``; any other word through
    ``then`` alone (a reader word -> id or ``None``, e.g. ``word_neighbours.NearestWords``). A
    word of ``dictionary()`` (called at the first word that needs it, so that a policy whose
    words are all known never loads it) is no slip. Each heard word's result is remembered."""

    def __init__(self, vocab: Vocabulary, dictionary=frozenset, then=None) -> None:
        self.vocab, self.dictionary, self.then = vocab, dictionary, then
        self._seen: dict[str, int | None] = {}

    def __call__(self, word: str) -> int | None:
        if word not in self._seen:
            meant = self.meant(word)
            if meant is None:
                self._seen[word] = None if self.then is None else self.then(word)
            else:
                self._seen[word] = self.vocab.word_id(meant, stems=True, near=self.then)
        return self._seen[word]

    def meant(self, word: str) -> str | None:
        """The word ``word`` is a slip of, or ``None`` when it is no slip (or an ambiguous one)."""
        if len(word) < MIN_LETTERS or word in self.dictionary():
            return None
        stems = self.vocab.stem_ids
        meant = _one_edit_away(word, self.vocab.ids)  # the specials are never one edit away
        if meant is None:
            stem = _one_edit_away(porter_stem(word), stems)
            meant = None if stem is None else self.vocab.words[stems[stem]]
        if meant is None:
            meant = _one_edit_away(word, self.dictionary())
        return meant if meant is not None and may_read_as(word, meant, places=True) else None


_LETTERS = "abcdefghijklmnopqrstuvwxyz'"


def one_edit(word: str) -> set[str]:
    """Every string one edit from ``word``: a letter left out, two neighbours swapped, a letter
    replaced or a letter added (Damerau-Levenshtein distance 1; letters a-z and the apostrophe)."""
    splits = _splits(word)
    out = {a + b[1:] for a, b in splits if b}
    out |= {a + c + b[1:] for a, b in splits if b for c in _LETTERS}
    out |= _swapped_or_added(splits)
    out.discard(word)
    return out


def _splits(word: str) -> list[tuple[str, str]]:
    """``word`` cut in two at every position, ends included."""
    return [(word[:i], word[i:]) for i in range(len(word) + 1)]


def _swapped_or_added(splits: list[tuple[str, str]]) -> set[str]:
    """The word of ``splits`` with two neighbouring letters swapped, or with one letter added."""
    out = {a + b[1] + b[0] + b[2:] for a, b in splits if len(b) > 1}
    return out | {a + c + b for a, b in splits for c in _LETTERS}


def _one_edit_away(word: str, candidates) -> str | None:
    """The one member of ``candidates`` (a set or a dict's keys) one edit from ``word``;
    ``None`` when there is none or more than one."""
    found = [c for c in one_edit(word) if c in candidates]
    return found[0] if len(found) == 1 else None


def typing_slips(word: str) -> set[str]:
    """The words a typist who wrote ``word`` may have meant by one slip of the finger
    (:data:`~hri_demo.vocab.keyboard.KEYBOARD_NEIGHBOURS`): a letter hit on a neighbouring key
    ("iam" <- "jam"), a letter left out ("mil" <- "milk"), a letter doubled ("jamm" <- "jam") or
    two neighbouring letters swapped ("mlik" <- "milk")."""
    splits = _splits(word)
    out = {a + c + b[1:] for a, b in splits if b for c in KEYBOARD_NEIGHBOURS.get(b[0], "")}
    out |= {a + b[1:] for a, b in splits if len(b) > 1 and b[0] == b[1]}
    out |= _swapped_or_added(splits)
    out.discard(word)
    return out


def typing_slip_of(word: str, words) -> str | None:
    """The one member of ``words`` (a set or a dict's keys) that ``word`` is one typing slip of
    (:func:`typing_slips`), English word or not ("eight" <- "right"); ``None`` when there is none
    or more than one, or ``word`` is shorter than :data:`MIN_LETTERS` letters."""
    if len(word) < MIN_LETTERS:
        return None
    found = [w for w in typing_slips(word) if w in words]
    return found[0] if len(found) == 1 else None
