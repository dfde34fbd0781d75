"""The decoder's one output sequence and its parser (SPEC §5.5).

The decoder writes, as word tokens (:func:`hri_demo.scoring.captions.tokenize`)::

    <description words> <sep> <intent words> <sep> <suggestion words>

* description: the scene description, e.g. "the cup is on the left counter ...";
* intent: "the person is making tea" once it can be known, else the words of
  :data:`~hri_demo.scoring.descriptions.NEUTRAL_INTENT` ("it is not yet clear what the person
  is doing"), whose words the references already use;
* suggestion: ``move <object words> to <destination words>`` with the catalogue's names in words
  (``coffee_jar`` -> "coffee jar", ``counter_left`` -> "counter left"), e.g.
  "move coffee jar to counter left", or the single word "none".

``<sep>`` is the vocabulary's special token (``hri_demo.data.dataset.SPECIALS``), one token of its
own. :func:`target_words` gives the sequence as a list of words with "<sep>" kept as a word;
:func:`format_target` joins them with spaces, so ``text.split()`` gives the words back. Neither may
go through ``tokenize`` / ``Vocabulary.encode``, which would turn "<sep>" into "sep": encode with
:func:`encode_words`. :func:`decode_words` turns decoder ids back into words for
:func:`parse_output`.

Parsing is strict: the words must hold exactly two ``<sep>``, and the suggestion must be exactly
"none" (``move=None, parse_ok=True``) or ``move O to D`` with O a catalogue object and D a
destination. Anything else (unknown object or place, missing part, extra words, missing
separators) gives ``move=None, parse_ok=False``, which callers count as "no action".
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from hri_demo.vocab.actions import Move
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS
from hri_demo.vocab.text import NEUTRAL_INTENT, tokenize

# The special tokens of hri_demo.data.dataset.SPECIALS (not imported: that module loads the
# simulator); tests check that they agree.
PAD, BOS, EOS, UNK, SEP = "<pad>", "<bos>", "<eos>", "<unk>", "<sep>"
NONE = "none"
INTENT_PREFIX = ("the", "person", "is")

OBJECT_BY_WORDS: dict[tuple[str, ...], str] = {tuple(tokenize(o)): o for o in OBJECTS}
PLACE_BY_WORDS: dict[tuple[str, ...], str] = {tuple(tokenize(d)): d for d in DESTINATIONS}
assert len(OBJECT_BY_WORDS) == len(OBJECTS) and len(PLACE_BY_WORDS) == len(DESTINATIONS)
assert not {"to", "move", NONE} & {w for k in (*OBJECT_BY_WORDS, *PLACE_BY_WORDS) for w in k}


@dataclass(frozen=True)
class ParsedOutput:
    description: str  # the description's words joined by spaces
    intent: str  # intent phrase, e.g. "making tea"; "" for "not yet known"
    move: Move | None  # None: "none", or a suggestion that did not parse
    parse_ok: bool  # False: malformed (no action, counted by callers)


def as_move(suggestion: str | Move | None) -> Move | None:
    """A target suggestion as a Move: a Move, ``"move(cup, counter_left)"`` (``str(Move)``, the
    records' form), or None / "" / "none" for no suggestion. ValueError for anything else."""
    if suggestion is None or isinstance(suggestion, Move):
        return suggestion
    if suggestion.strip().lower() in ("", NONE):
        return None
    m = re.fullmatch(r"\s*move\(\s*(\w+)\s*,\s*(\w+)\s*\)\s*", suggestion)
    if not m or m[1] not in OBJECTS or m[2] not in DESTINATIONS:
        raise ValueError(f"not a suggestion of the skill vocabulary: {suggestion!r}")
    return Move(m[1], m[2])


def suggestion_words(suggestion: str | Move | None) -> list[str]:
    """["none"] or ["move", *object words, "to", *destination words]."""
    move = as_move(suggestion)
    if move is None:
        return [NONE]
    return ["move", *tokenize(move.object), "to", *tokenize(move.destination)]


def intent_words(intent: str | None) -> list[str]:
    """Words of an intent: "making tea" -> "the person is making tea"; "" or None -> neutral."""
    words = tokenize(intent or "")
    if not words or words == tokenize(NEUTRAL_INTENT):
        return tokenize(NEUTRAL_INTENT)
    if tuple(words[:3]) != INTENT_PREFIX:
        words = [*INTENT_PREFIX, *words]
    return words


def target_words(description: str, intent: str | None, suggestion: str | Move | None) -> list[str]:
    """The decoder's target as words, "<sep>" included (see the module docstring)."""
    return [
        *tokenize(description),
        SEP,
        *intent_words(intent),
        SEP,
        *suggestion_words(suggestion),
    ]


def format_target(description: str, intent: str | None, suggestion: str | Move | None) -> str:
    """The target as text: :func:`target_words` joined by spaces (``.split()`` inverts it)."""
    return " ".join(target_words(description, intent, suggestion))


def encode_words(words: Iterable[str], vocab) -> list[int]:
    """Word -> id with ``vocab.ids`` (a ``Vocabulary``); unknown words -> ``<unk>``."""
    unk = vocab.ids[UNK]
    return [vocab.ids.get(w, unk) for w in words]


def decode_words(ids: Iterable[int], vocab) -> list[str]:
    """Ids -> words (``vocab.words``) up to the first ``<eos>``, without ``<bos>``/``<pad>``."""
    words = []
    for i in ids:
        w = vocab.words[int(i)]
        if w == EOS:
            break
        if w not in (BOS, PAD):
            words.append(w)
    return words


def parse_suggestion(words: Sequence[str]) -> tuple[Move | None, bool]:
    """(move, parse_ok) of the suggestion's words (see the module docstring)."""
    words = list(words)
    if words == [NONE]:
        return None, True
    if len(words) < 4 or words[0] != "move" or words.count("to") != 1:
        return None, False
    k = words.index("to")
    obj = OBJECT_BY_WORDS.get(tuple(words[1:k]))
    place = PLACE_BY_WORDS.get(tuple(words[k + 1 :]))
    if obj is None or place is None:
        return None, False
    return Move(obj, place), True


def parse_intent(words: Sequence[str]) -> str:
    """Intent words -> phrase ("making tea"), "" for the neutral phrase or no words."""
    words = list(words)
    if not words or words == tokenize(NEUTRAL_INTENT):
        return ""
    if tuple(words[:3]) == INTENT_PREFIX:
        words = words[3:]
    return " ".join(words)


def parse_output(words: Sequence[str]) -> ParsedOutput:
    """Parse decoder words (as :func:`decode_words` gives; "<eos>" ends, "<bos>"/"<pad>" skip)."""
    clean = []
    for w in words:
        if w == EOS:
            break
        if w not in (BOS, PAD):
            clean.append(w)
    parts: list[list[str]] = [[]]
    for w in clean:
        if w == SEP:
            parts.append([])
        else:
            parts[-1].append(w)
    description = " ".join(parts[0])
    intent = parse_intent(parts[1]) if len(parts) > 1 else ""
    if len(parts) != 3:
        return ParsedOutput(description, intent, None, False)
    move, ok = parse_suggestion(parts[2])
    return ParsedOutput(description, intent, move, ok)
