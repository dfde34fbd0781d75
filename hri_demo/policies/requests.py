"""Understanding an explicit request to the robot, e.g. "Could you put the milk on the tray?".

A sentence is a request when it contains one of :data:`REQUEST_MARKERS`; its object is the one
catalogue object named in it and its destination the one place named in it (place phrases in
:data:`PLACE_PHRASES`). Anything else, or a sentence naming two objects or two places, is not a
request the robot can act on.
"""

from __future__ import annotations

import re

from hri_demo.vocab.actions import Move
from hri_demo.vocab.catalog import OBJECTS
from hri_demo.vocab.text import tokenize

REQUEST_MARKERS = ("could you", "can you", "would you", "please", "ask you")
PLACE_PHRASES = {
    "sink": ("sink",),
    "stove": ("stove", "hob"),
    "counter_left": ("left counter", "counter on the left", "left side of the counter"),
    "counter_right": ("right counter", "counter on the right", "right side of the counter"),
    "tray": ("tray",),
}
_SENTENCE_END = re.compile(r"(?<=[.?!])\s+")


def _contains(words: str, phrase: str) -> bool:
    return f" {phrase} " in f" {words} "


def has_request_words(sentence: str) -> bool:
    """Whether ``sentence`` holds one of :data:`REQUEST_MARKERS` ("could you", "please", ...)."""
    words = " ".join(tokenize(sentence))
    return any(_contains(words, m) for m in REQUEST_MARKERS)


def parse_request(sentence: str, markers: bool = True) -> Move | None:
    """The move a sentence asks the robot for, or None if it asks for no single move
    (``markers=False``: any sentence naming one object and one place)."""
    if markers and not has_request_words(sentence):
        return None
    words = " ".join(tokenize(sentence))
    objects = [o for o in OBJECTS if _contains(words, " ".join(tokenize(o)))]
    places = [
        p for p, phrases in PLACE_PHRASES.items() if any(_contains(words, x) for x in phrases)
    ]
    if len(objects) != 1 or len(places) != 1:
        return None
    return Move(objects[0], places[0])


def sentences(utterances: str) -> list[str]:
    """Split the observation's utterance text into sentences."""
    return [s for s in _SENTENCE_END.split(utterances.strip()) if s]


def asked(move: Move, utterances: str) -> bool:
    """Whether the last sentence of ``utterances`` names ``move``'s object and its place, as a
    request does (with or without a request's words: "I'd like the jam on the left counter")."""
    said = sentences(utterances)
    return bool(said) and parse_request(said[-1], markers=False) == move
