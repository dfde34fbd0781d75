"""The project's words: its one tokenization and the neutral intent phrase.

**Tokenization** (:func:`tokenize`, the one rule used everywhere: references, candidates, training
targets, the model's input words): lower case; ``_`` and ``-`` become spaces; the typographic
apostrophe ``\u2019`` becomes ``'``; every other character that is not a letter, digit, apostrophe
or whitespace becomes a space; split on whitespace; apostrophes are kept inside a word
("person's") and stripped at its edges ("'tea'" -> "tea"); a token that was only apostrophes is
dropped. So ``"The person's coffee_jar, please!"`` -> ``["the", "person's", "coffee", "jar",
"please"]``. NLTK's ``word_tokenize`` is not used: it needs the punkt data, which cannot be
downloaded here.
"""

from __future__ import annotations

from functools import lru_cache

#: The intent a description states while the person's goal cannot be known yet.
NEUTRAL_INTENT = "it is not yet clear what the person is doing"


def tokenize(text: str) -> list[str]:
    """The project's one tokenization (see the module docstring). A new list each call."""
    return list(_tokens(text))


@lru_cache(maxsize=1 << 16)
def _tokens(text: str) -> tuple[str, ...]:
    """:func:`tokenize`, remembered: scoring an evaluation tokenizes the same few thousand
    reference sentences hundreds of thousands of times."""
    text = text.lower().replace("\u2019", "'")
    chars = []
    for c in text:
        if c in "_-":
            chars.append(" ")
        elif c.isalpha() or c.isdigit() or c == "'" or c.isspace():
            chars.append(c)
        else:
            chars.append(" ")
    tokens = (w.strip("'") for w in "".join(chars).split())
    return tuple(w for w in tokens if w)
