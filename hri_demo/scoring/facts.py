"""Description facts: what a description says, scored against the true state, not its wording.

:func:`parse_facts` reads a description (a policy's, the oracle's, or a reference of either
family; with or without punctuation: the model writes bare words) into a set of facts, and
:func:`state_facts` writes the true :class:`~hri_demo.scoring.descriptions.SceneState` as the
same kind of set. A fact is a tuple:

* ``("at", object, place)``: the object rests on that work-area place;
* ``("person", activity, object)``: the person is idle (object ``None``), reaching for,
  carrying or waiting for the object (``None`` when no object is named);
* ``("robot", object)``: the robot's current skill handles the object (an idle robot is no
  fact: some templates say nothing of it);
* ``("intent", words)``: the person's intent as a tuple of tokens, ``None`` for "not yet known".

**Parsing** works on the tokens (:func:`hri_demo.vocab.text.tokenize`) with the wordings both
families of reference templates use (``PLACE_WORDINGS``, ``PERSON_WORDINGS``,
``ROBOT_WORDINGS``, ``NEUTRAL_WORDINGS`` of :mod:`hri_demo.scoring.descriptions`) and the
catalogue's object names, so a new template is read as soon as it is written. In this order,
each match's words taken out of the text before the next step:

1. the intent: a known intent phrase (``intents``, e.g. every task's), else a neutral phrase;
2. the robot: a robot wording and the object mention that fills its ``{o}``;
3. the person: a subject word ("person", "human") directly followed by an activity wording,
   then the object mention (and for carrying an optional "over", "to"/"towards" and place);
4. the scene: the object and place mentions left, in order. When the first of them is a place
   the scene is said place first ("on the stove there is the kettle"): each object is at the
   last place before it; else object first ("the kettle is on the stove"): each object is at the
   next place after it. An object with no such place is the fact ``("at", object, None)``,
   which is never true.

Longest matches win everywhere ("cereal box" over nothing shorter, "is holding off until" over
"is holding"). **Scores** (:func:`fact_scores`) are micro averages over all decision steps:
precision = true facts said / facts said, recall = true facts said / true facts, and F1.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from hri_demo.scoring.descriptions import (
    NEUTRAL_WORDINGS,
    PERSON_WORDINGS,
    PLACE_WORDINGS,
    ROBOT_WORDINGS,
    SceneState,
    readable,
)
from hri_demo.vocab.catalog import OBJECTS
from hri_demo.vocab.text import tokenize

Fact = tuple
SUBJECTS = ("person", "human")
_ARTICLES = {"the", "a", "an"}


def _words(text: str) -> tuple[str, ...]:
    """Tokens of a wording without a leading article ("the left counter" -> left counter)."""
    tokens = tokenize(text)
    while tokens and tokens[0] in _ARTICLES:
        tokens = tokens[1:]
    return tuple(tokens)


def _lexicon(names: dict[str, Iterable[str]]) -> list[tuple[tuple[str, ...], str]]:
    """``[(words, name)]``, longest wording first."""
    out = {(_words(w), name) for name, wordings in names.items() for w in wordings}
    return sorted(out, key=lambda e: (-len(e[0]), e))


_OBJECT_LEXICON = _lexicon({o: (readable(o),) for o in OBJECTS})
_PLACE_LEXICON = _lexicon(PLACE_WORDINGS)


def _person_cues() -> list[tuple[tuple[str, ...], str, bool]]:
    """``[(cue words, activity, an object follows)]``, longest first: "person reaches for"."""
    cues = set()
    for subject, table in PERSON_WORDINGS:
        for activity, (with_object, without) in table.items():
            takes = activity != "idle" and "{o}" in with_object
            head = with_object.split("{o}")[0] if takes else with_object
            cues.add(((subject, *tokenize(head)), activity, takes))
            cues.add(((subject, *tokenize(without)), activity, False))
    return sorted(cues, key=lambda c: (-len(c[0]), c))


def _robot_cues() -> list[tuple[tuple[str, ...], tuple[str, ...]]]:
    """``[(words before the object, words after it)]`` of the robot wordings that name one."""
    cues = set()
    for with_object, _idle in ROBOT_WORDINGS:
        before, after = with_object.split("{o}")
        cues.add((_words(before) if before.strip() else (), tuple(tokenize(after))))
    return sorted(cues, key=lambda c: (-len(c[0]) - len(c[1]), c))


_PERSON_CUES = _person_cues()
_ROBOT_CUES = _robot_cues()
_NEUTRAL = sorted({tuple(tokenize(n)) for n in NEUTRAL_WORDINGS}, key=len, reverse=True)


def _find(tokens: list, words: Sequence[str], start: int = 0) -> int:
    """First index >= ``start`` where ``words`` occur in ``tokens`` (``None`` marks taken
    words, which never match), or -1."""
    n = len(words)
    for i in range(start, len(tokens) - n + 1):
        if tokens[i : i + n] == list(words):
            return i
    return -1


def _mention_at(tokens: list, i: int, lexicon) -> tuple[str, int] | None:
    """``(name, length)`` of the longest lexicon entry starting at ``tokens[i]`` (an article
    before it is not needed), or ``None``."""
    for words, name in lexicon:
        if tokens[i : i + len(words)] == list(words):
            return name, len(words)
    return None


def _take(tokens: list, i: int, n: int) -> None:
    tokens[i : i + n] = [None] * n


def _object_after(tokens: list, i: int) -> tuple[str | None, int]:
    """The object mentioned at ``i`` (after an optional article) and the index after it."""
    j = i + (i < len(tokens) and tokens[i] in _ARTICLES)
    found = _mention_at(tokens, j, _OBJECT_LEXICON) if j < len(tokens) else None
    return (found[0], j + found[1]) if found else (None, i)


def _parse_intent(tokens: list, intents: Iterable[str]) -> set[Fact]:
    for words in sorted({tuple(tokenize(t)) for t in intents if t}, key=len, reverse=True):
        i = _find(tokens, words)
        if i >= 0:
            _take(tokens, i, len(words))
            return {("intent", words)}
    for words in _NEUTRAL:
        i = _find(tokens, words)
        if i >= 0:
            _take(tokens, i, len(words))
            return {("intent", None)}
    return set()


def _parse_robot(tokens: list) -> set[Fact]:
    facts = set()
    for before, after in _ROBOT_CUES:
        for i in range(len(tokens)):
            if tokens[i : i + len(before)] != list(before):
                continue
            obj, end = _object_after(tokens, i + len(before))
            if obj is not None and tokens[end : end + len(after)] == list(after):
                facts.add(("robot", obj))
                _take(tokens, i, end + len(after) - i)
    return facts


def _parse_person(tokens: list) -> set[Fact]:
    facts = set()
    for i in range(len(tokens)):
        if tokens[i] not in SUBJECTS:
            continue
        for cue, activity, takes in _PERSON_CUES:
            if tokens[i : i + len(cue)] != list(cue):
                continue
            end = i + len(cue)
            obj = None
            if takes:
                obj, end = _object_after(tokens, end)
                end = _destination_end(tokens, end) if activity == "carrying" else end
            facts.add(("person", activity, obj))
            _take(tokens, i, end - i)
            break
    return facts


def _destination_end(tokens: list, i: int) -> int:
    """After a carried object: skip "over", then "to"/"towards" and a place mention."""
    j = i + (i < len(tokens) and tokens[i] == "over")
    if j < len(tokens) and tokens[j] in ("to", "towards"):
        k = j + 1 + (j + 1 < len(tokens) and tokens[j + 1] in _ARTICLES)
        found = _mention_at(tokens, k, _PLACE_LEXICON) if k < len(tokens) else None
        if found:
            return k + found[1]
    return j


def _parse_scene(tokens: list) -> set[Fact]:
    mentions = []  # ("object" | "place", name) in order
    i = 0
    while i < len(tokens):
        for kind, lexicon in (("object", _OBJECT_LEXICON), ("place", _PLACE_LEXICON)):
            found = _mention_at(tokens, i, lexicon) if tokens[i] is not None else None
            if found:
                mentions.append((kind, found[0]))
                i += found[1]
                break
        else:
            i += 1
    if not mentions:
        return set()
    if mentions[0][0] == "place":
        facts, place = set(), None
        for kind, name in mentions:
            place = name if kind == "place" else place
            if kind == "object":
                facts.add(("at", name, place))
        return facts
    facts, pending = set(), []
    for kind, name in mentions:
        if kind == "object":
            pending.append(name)
        else:
            facts |= {("at", o, name) for o in pending}
            pending = []
    return facts | {("at", o, None) for o in pending}


def parse_facts(description: str, intents: Iterable[str]) -> set[Fact]:
    """The facts ``description`` states (module docstring); ``intents``: the intent phrases it
    may name (e.g. every task's ``intent``)."""
    tokens: list = tokenize(description)
    facts = _parse_intent(tokens, intents)
    facts |= _parse_robot(tokens)
    facts |= _parse_person(tokens)
    return facts | _parse_scene(tokens)


def state_facts(state: SceneState) -> set[Fact]:
    """The true facts of ``state``: what a right description says."""
    facts: set[Fact] = {("at", o, p) for p, objs in state.at_places.items() for o in objs}
    person = None if state.person_activity == "idle" else state.person_object
    facts.add(("person", state.person_activity, person))
    if state.robot_object is not None:
        facts.add(("robot", state.robot_object))
    intent = tuple(tokenize(state.intent)) if state.intent and state.intent.strip() else None
    return facts | {("intent", intent)}


@dataclass(frozen=True)
class FactScores:
    precision: float | None  # None when no fact was said
    recall: float | None  # None when there were no true facts (no steps)
    f1: float | None
    said: int  # facts said, summed over steps
    true: int  # true facts, summed over steps
    right: int  # facts said that are true


def parsed_facts(
    descriptions: Sequence[str | None], states: Sequence[SceneState], intents: Iterable[str]
) -> list[tuple[set[Fact] | None, set[Fact]]]:
    """Per step, the facts its description says (``None`` where the policy did not describe)
    and the true facts: what :func:`fact_scores`, :func:`fact_kinds` and :func:`person_misses`
    count, parsed once."""
    if len(descriptions) != len(states):
        raise ValueError(f"fact_scores: {len(descriptions)} descriptions, {len(states)} states")
    intents = tuple(intents)
    return [
        (None if text is None else parse_facts(text, intents), state_facts(state))
        for text, state in zip(descriptions, states, strict=True)
    ]


def fact_scores(
    descriptions: Sequence[str | None], states: Sequence[SceneState], intents: Iterable[str]
) -> FactScores:
    """Micro precision, recall and F1 of the descriptions' facts over all steps; all ``None``
    for a policy that does not describe (``None`` at every step)."""
    kinds = fact_kinds(parsed_facts(descriptions, states, intents))
    if not kinds:
        return FactScores(None, None, None, 0, 0, 0)
    return _scores(*(sum(getattr(k, n) for k in kinds.values()) for n in ("said", "true", "right")))


#: the kinds of fact, in the order :func:`fact_kinds` lists them (a fact's first element)
KINDS = ("at", "person", "robot", "intent")


def fact_kinds(parsed: list[tuple[set[Fact] | None, set[Fact]]]) -> dict[str, FactScores]:
    """:func:`fact_scores` for each kind of fact alone (:data:`KINDS`) over
    :func:`parsed_facts`' steps: where the scene part, the person clause, the robot clause or
    the intent goes wrong (a step without a description says nothing). Their counts add up to
    :func:`fact_scores`'; empty for a policy that does not describe."""
    if all(got is None for got, _ in parsed):
        return {}
    counts = {kind: [0, 0, 0] for kind in KINDS}  # said, true, right
    for got, want in parsed:
        got = got or set()
        for i, facts in enumerate((got, want, got & want)):
            for fact in facts:
                counts[fact[0]][i] += 1
    return {kind: _scores(*counts[kind]) for kind in KINDS}


def person_misses(parsed: list[tuple[set[Fact] | None, set[Fact]]]) -> Counter:
    """The :func:`parsed_facts` steps whose person clause is wrong, counted by (true activity,
    said activity, whether the object is the true one): ``("carrying", "reaching", True)``
    reads carrying as reaching the right object; a said activity of ``None`` is a description
    with no person clause. Steps without a description are left out; of two person clauses the
    first in sorted order counts (as in :func:`person_object_timing`, ``person_object_pairs``)."""
    out = Counter()
    for got, want in parsed:
        if got is None:
            continue
        (true,) = [f for f in want if f[0] == "person"]
        said = sorted((f for f in got if f[0] == "person"), key=repr)  # set order varies by run
        if said != [true]:
            first = said[0] if said else ("person", None, None)
            out[(true[1], first[1], first[2] == true[2])] += 1
    return out


def person_object_timing(parsed: list[tuple[set[Fact] | None, set[Fact]]]) -> Counter:
    """One episode's :func:`parsed_facts` steps whose person clause names an object that is not
    the one the person handles, counted by which object it is: ``"previous"``, the last other
    object the person handled before the step; ``"next"``, the first other one they handle
    after it; ``"elsewhere"``, one they handle at another time; ``"never"``, one they never
    handle in the episode. "previous" is a description that lags, "next" one that runs ahead
    (the task's order guessed before the person turns to it), "never" one that misreads."""
    true = [next(f[2] for f in want if f[0] == "person") for _, want in parsed]
    out = Counter()
    for i, (got, _) in enumerate(parsed):
        said = sorted(f[2] for f in got or () if f[0] == "person" and f[2] is not None)
        if not said or said[0] == true[i]:
            continue
        before = [o for o in true[:i] if o is not None and o != true[i]]
        after = [o for o in true[i + 1 :] if o is not None and o != true[i]]
        if before and said[0] == before[-1]:
            out["previous"] += 1
        elif after and said[0] == after[0]:
            out["next"] += 1
        else:
            out["elsewhere" if said[0] in true else "never"] += 1
    return out


def person_object_pairs(parsed: list[tuple[set[Fact] | None, set[Fact]]]) -> Counter:
    """The steps whose person clause names another object than the person's, counted by
    (the person's object, the one said); the person's is ``None`` while they are idle."""
    out = Counter()
    for got, want in parsed:
        (true,) = [f[2] for f in want if f[0] == "person"]
        said = sorted(f[2] for f in got or () if f[0] == "person" and f[2] is not None)
        if said and said[0] != true:
            out[(true, said[0])] += 1
    return out


def _scores(said: int, true: int, right: int) -> FactScores:
    p = right / said if said else None
    r = right / true if true else None
    f1 = None if p is None or r is None else (2 * p * r / (p + r) if p + r else 0.0)
    return FactScores(p, r, f1, said, true, right)


def scene_state_from_json(row: dict) -> SceneState:
    """A :class:`SceneState` back from its JSON form in a caption row (``state``)."""
    return SceneState(
        t=float(row["t"]),
        at_places={p: tuple(objs) for p, objs in row["at_places"].items()},
        person_activity=row["person_activity"],
        person_object=row["person_object"],
        person_destination=row["person_destination"],
        robot_object=row["robot_object"],
        intent=row["intent"],
    )
