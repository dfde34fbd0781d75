"""Speech noise: what a person's words look like after a speech-to-text engine and a hurried
speaker, applied by the harness to the ``*_noisy`` splits (:mod:`hri_demo.scoring.splits`).

:func:`noisy_utterance` rewrites one utterance with a :class:`NoiseRates` (defaults: the module
constants below), drawing everything from the one ``np.random.Generator`` it is handed (the
episode's stream; never the global one). In this order:

1. **letters**, per word of at least :data:`MIN_LETTERS` letters, three independent draws: a
   keyboard typo (one letter replaced by a QWERTY neighbour, :data:`KEYBOARD_NEIGHBOURS`,
   probability :data:`TYPO_RATE`), a dropped letter (:data:`DROP_RATE`), a doubled letter
   (:data:`DOUBLE_RATE`); the case of a replaced letter is kept;
2. **false start**, per utterance of two words or more (:data:`FALSE_START_RATE`): the first one
   or two words are said, the last cut off after one or two letters with a dash, then the whole
   utterance ("I'll b- I'll boil some water.");
3. **fillers**: before each word, with probability :data:`FILLER_RATE`, one of :data:`FILLERS`;
4. **casing**, per utterance (:data:`LOWERCASE_RATE`): all lower case;
5. **punctuation**, per utterance (:data:`PUNCTUATION_DROP_RATE`): every ``.,;:!?`` removed.

Each kind of noise draws from its own child of the generator (spawned per utterance), so
turning one kind off leaves the others' choices unchanged. Pure text functions: nothing here
knows a task or a policy. The words changed are meant to be read by the policy only; references
and scoring use the clean state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hri_demo.vocab.keyboard import KEYBOARD_NEIGHBOURS

#: Probability that a word of at least MIN_LETTERS letters gets one keyboard-adjacent typo.
TYPO_RATE = 0.05
#: Probability that such a word loses one letter.
DROP_RATE = 0.03
#: Probability that such a word has one letter doubled.
DOUBLE_RATE = 0.03
#: Probability of a filler before each word.
FILLER_RATE = 0.06
#: Probability that an utterance of at least two words opens with a false start.
FALSE_START_RATE = 0.15
#: Probability that an utterance is written all in lower case.
LOWERCASE_RATE = 0.3
#: Probability that an utterance loses its punctuation (apostrophes and dashes stay).
PUNCTUATION_DROP_RATE = 0.3
#: Words shorter than this (in letters) keep their letters: "a", "I", "of" are rarely misheard.
MIN_LETTERS = 3
FILLERS: tuple[str, ...] = ("um", "uh", "you know", "like")
PUNCTUATION = ".,;:!?"


@dataclass(frozen=True)
class NoiseRates:
    """The probabilities of each kind of noise (see the module docstring); all in [0, 1]."""

    typo: float = TYPO_RATE
    drop: float = DROP_RATE
    double: float = DOUBLE_RATE
    filler: float = FILLER_RATE
    false_start: float = FALSE_START_RATE
    lowercase: float = LOWERCASE_RATE
    punctuation_drop: float = PUNCTUATION_DROP_RATE

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"NoiseRates.{name}: {value} is not a probability in [0, 1]")


#: No noise at all (the clean splits' rates).
CLEAN = NoiseRates(0, 0, 0, 0, 0, 0, 0)


def _letter_positions(word: str) -> list[int]:
    return [i for i, ch in enumerate(word) if ch.isascii() and ch.isalpha()]


def typo(word: str, rng: np.random.Generator) -> str:
    """``word`` with one of its letters replaced by a keyboard neighbour (case kept)."""
    letters = _letter_positions(word)
    if not letters:
        return word
    i = letters[int(rng.integers(len(letters)))]
    near = KEYBOARD_NEIGHBOURS[word[i].lower()]
    ch = near[int(rng.integers(len(near)))]
    return word[:i] + (ch.upper() if word[i].isupper() else ch) + word[i + 1 :]


def drop_letter(word: str, rng: np.random.Generator) -> str:
    """``word`` without one of its letters."""
    letters = _letter_positions(word)
    if not letters:
        return word
    i = letters[int(rng.integers(len(letters)))]
    return word[:i] + word[i + 1 :]


def double_letter(word: str, rng: np.random.Generator) -> str:
    """``word`` with one of its letters said twice."""
    letters = _letter_positions(word)
    if not letters:
        return word
    i = letters[int(rng.integers(len(letters)))]
    return word[: i + 1] + word[i] + word[i + 1 :]


def noisy_word(word: str, rng: np.random.Generator, rates: NoiseRates) -> str:
    """Step 1 of the module docstring for one whitespace-separated word (punctuation attached)."""
    draws = rng.random(3)  # always three, so the stream does not depend on the word
    if len(_letter_positions(word)) < MIN_LETTERS:
        return word
    for draw, rate, change in zip(
        draws,
        (rates.typo, rates.drop, rates.double),
        (typo, drop_letter, double_letter),
        strict=True,
    ):
        if draw < rate:
            word = change(word, rng)
    return word


def with_fillers(words: list[str], rng: np.random.Generator, rate: float) -> list[str]:
    """``words`` with a filler (:data:`FILLERS`) before each word with probability ``rate``."""
    out = []
    for word in words:
        draw, pick = rng.random(), int(rng.integers(len(FILLERS)))
        if draw < rate:
            out.append(FILLERS[pick])
        out.append(word)
    return out


def false_start(words: list[str], rng: np.random.Generator) -> list[str]:
    """The first one or two words, the last cut to one or two letters and a dash, then all of
    ``words``: ``["I'll", "boil", ...]`` -> ``["I'll", "b-", "I'll", "boil", ...]``."""
    n = 1 + int(rng.integers(min(2, len(words) - 1))) if len(words) > 1 else 1
    cut = 1 + int(rng.integers(2))
    head = [*words[: n - 1], words[n - 1][:cut].rstrip(PUNCTUATION + "'") + "-"]
    return [*head, *words]


def noisy_utterance(text: str, rng: np.random.Generator, rates: NoiseRates = NoiseRates()) -> str:
    """``text`` as a noisy speech-to-text engine might give it (see the module docstring)."""
    letters, start, fillers, whole = rng.spawn(4)
    words = [noisy_word(w, letters, rates) for w in text.split()]
    if start.random() < rates.false_start and len(words) >= 2:
        words = false_start(words, start)
    words = with_fillers(words, fillers, rates.filler)
    out = " ".join(words)
    lower, bare = whole.random(2)
    if lower < rates.lowercase:
        out = out.lower()
    if bare < rates.punctuation_drop:
        out = " ".join(out.translate(str.maketrans("", "", PUNCTUATION)).split())
    return out
