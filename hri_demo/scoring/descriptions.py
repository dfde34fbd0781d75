"""Reference scene descriptions, written from the *true* simulator state (SPEC §6 "Captions").

The references never look at a policy: the harness snapshots the simulator at a decision step into
a :class:`SceneState` and :func:`references` turns it into five descriptions, the way Flickr8K gives
five captions per image. The five differ in sentence structure, word choice and order, but each one
says the same four things:

1. which objects rest in the work area and where: every object in ``at_places``, none other,
   grouped by place, places in the catalog's ``DESTINATIONS`` order (sink, stove, left counter,
   right counter, tray); an empty work area is said to be empty;
2. what the person is doing (idle, reaching for, carrying to, waiting for an object);
3. what the robot is doing, if anything (the object its current skill handles);
4. the person's intent: "the person is making tea" (with the task's intent phrase, which completes
   "the person is ...") once it can be known, the fixed :data:`NEUTRAL_INTENT` before.

Each reference is one or two sentences. Names are made readable: ``coffee_jar`` -> "the coffee
jar", ``counter_left`` -> "the left counter" / "the counter on the left" / "the left side of the
counter". Everything is deterministic: the same state always gives the same five strings.

:func:`oracle_description` is a sixth template, different from all five, used as the oracle
policy's caption (the ceiling of the caption score): an oracle that copied a reference would score
a meaningless BLEU of 1.0.

:func:`heldout_references` writes five more, the **held-out family**: the same facts in other
sentence shapes (place first with colons, passive "has been put on", "you can see ...", "the hob
holds ...", "things in view: ..., which is on ..."), other place names ("the hob", "the basin",
"the left-hand counter"), other verbs for the person, and the intent said first, last or in the
middle. They are the references of the held-out splits only (``uses_heldout_references`` in
:mod:`hri_demo.scoring.splits`); training targets and model selection never see them, so a score
on them tells a describer from a recaller of the training templates. The wordings of both
families are exported (``PLACE_WORDINGS``, ``PERSON_WORDINGS``, ``ROBOT_WORDINGS``,
``NEUTRAL_WORDINGS``) for :mod:`hri_demo.scoring.facts`, which parses descriptions back into facts.

The only objects a description names are those in ``at_places``, ``person_object`` and
``robot_object``. Note that an intent phrase may itself contain an object's name ("pouring juice").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from hri_demo.vocab.catalog import DESTINATIONS
from hri_demo.vocab.text import NEUTRAL_INTENT

#: The intent clause used while the person's intent cannot be known yet.

#: What the simulated person can be doing at a decision step.
ACTIVITIES: tuple[str, ...] = ("idle", "reaching", "carrying", "waiting")


@dataclass(frozen=True)
class SceneState:
    """The facts a description is written from, read off the simulator (not off a policy)."""

    t: float  # simulation time, s
    #: place name -> objects resting there, each tuple sorted. Only places in the camera's work
    #: area (``DESTINATIONS``); storage is excluded. Empty tuples are allowed and ignored.
    at_places: dict[str, tuple[str, ...]]
    person_activity: str  # one of ACTIVITIES
    person_object: str | None  # object the person reaches for / carries / waits for
    person_destination: str | None  # where the person carries it (carrying only)
    robot_object: str | None  # object the robot's current skill is handling (None if idle)
    intent: str | None  # e.g. "making tea" once it can be known, else None (or "")


# --- readable names ------------------------------------------------------------------------------

#: Three ways to name each place: style 0, 1 and 2 ("left counter", "counter on the left", ...).
_PLACE_NAMES: dict[str, tuple[str, str, str]] = {
    "sink": ("the sink", "the sink", "the sink"),
    "stove": ("the stove", "the stove", "the stove"),
    "counter_left": ("the left counter", "the counter on the left", "the left side of the counter"),
    "counter_right": (
        "the right counter",
        "the counter on the right",
        "the right side of the counter",
    ),
    "tray": ("the tray", "the tray", "the tray"),
}
#: Preposition for "X is ... <place>".
_PLACE_PREP: dict[str, str] = {"sink": "in"}


def readable(name: str) -> str:
    """A catalog name as words: ``"coffee_jar"`` -> ``"coffee jar"``."""
    return name.replace("_", " ").replace("-", " ").strip()


def _obj(name: str) -> str:
    return "the " + readable(name)


def _place(name: str, style: int) -> str:
    if name in _PLACE_NAMES:
        return _PLACE_NAMES[name][style]
    return "the " + readable(name)


def _at(name: str, style: int) -> str:
    """``"on the stove"``, ``"in the sink"``."""
    return f"{_PLACE_PREP.get(name, 'on')} {_place(name, style)}"


def _and_list(items: Sequence[str]) -> str:
    """``a``; ``a and b``; ``a, b and c``."""
    if len(items) == 1:
        return items[0]
    return ", ".join(items[:-1]) + " and " + items[-1]


def _join_groups(clauses: Sequence[str]) -> str:
    """Joins per-place clauses: ``A``; ``A, and B``; ``A, B, and C`` (the comma keeps groups apart
    when a group is itself a list "the mug and the teabag")."""
    if len(clauses) == 1:
        return clauses[0]
    return ", ".join(clauses[:-1]) + ", and " + clauses[-1]


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


_NUMBERS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def _count(n: int) -> str:
    return _NUMBERS[n] if n < len(_NUMBERS) else str(n)


# --- the state, checked and ordered ---------------------------------------------------------------


def _groups(state: SceneState) -> list[tuple[str, list[str]]]:
    """``[(place, [readable objects])]`` in ``DESTINATIONS`` order, empty places dropped."""
    unknown = sorted(set(state.at_places) - set(DESTINATIONS))
    if unknown:
        raise ValueError(
            f"SceneState.at_places: unknown place(s) {unknown} (work-area places: "
            f"{', '.join(DESTINATIONS)}; storage is not part of the work area)"
        )
    out = []
    for place in DESTINATIONS:
        objects = state.at_places.get(place, ())
        if objects:
            out.append((place, [_obj(o) for o in sorted(objects)]))
    return out


def _check(state: SceneState) -> None:
    if state.person_activity not in ACTIVITIES:
        raise ValueError(
            f"SceneState.person_activity: {state.person_activity!r} is not one of {ACTIVITIES}"
        )


def _intent_known(state: SceneState) -> bool:
    return bool(state.intent and state.intent.strip())


# --- the five ways to say where things are -------------------------------------------------------


def _scene_1(groups: list[tuple[str, list[str]]]) -> str:
    # "The kettle is on the stove, and the mug and the teabag are on the tray."
    if not groups:
        return "The counter is empty"
    clauses = [
        f"{_and_list(objs)} {'is' if len(objs) == 1 else 'are'} {_at(p, 0)}" for p, objs in groups
    ]
    return _cap(_join_groups(clauses))


def _scene_2(groups: list[tuple[str, list[str]]]) -> str:
    # "On the stove there is the kettle, and on the tray there are the mug and the teabag."
    if not groups:
        return "There is nothing in the work area"
    clauses = [
        f"{_at(p, 1)} there {'is' if len(objs) == 1 else 'are'} {_and_list(objs)}"
        for p, objs in groups
    ]
    return _cap(_join_groups(clauses))


def _scene_3(groups: list[tuple[str, list[str]]]) -> str:
    # "The stove has the kettle, and the tray has the mug and the teabag."
    if not groups:
        return "No objects are on the counter"
    clauses = [f"{_place(p, 2)} has {_and_list(objs)}" for p, objs in groups]
    return _cap(_join_groups(clauses))


def _scene_4(groups: list[tuple[str, list[str]]]) -> str:
    # "There are three objects in the work area: the kettle on the stove, and the mug and ..."
    if not groups:
        return "There are no objects in the work area"
    n = sum(len(objs) for _, objs in groups)
    head = "There is one object" if n == 1 else f"There are {_count(n)} objects"
    clauses = [f"{_and_list(objs)} {_at(p, 0)}" for p, objs in groups]
    return f"{head} in the work area: {_join_groups(clauses)}"


def _scene_5(groups: list[tuple[str, list[str]]]) -> str:
    # "Resting on the stove is the kettle, and on the tray are the mug and the teabag."
    if not groups:
        return "The work area is empty"
    clauses = []
    for i, (p, objs) in enumerate(groups):
        verb = "is" if len(objs) == 1 else "are"
        lead = "resting " if i == 0 else ""
        clauses.append(f"{lead}{_at(p, 1)} {verb} {_and_list(objs)}")
    return _cap(_join_groups(clauses))


# --- what the person is doing, five ways ----------------------------------------------------------

# Each entry: activity -> (with object, without object). "{o}" is the object, "{d}" the destination
# phrase "to the stove" (empty when unknown).
_PERSON: tuple[dict[str, tuple[str, str]], ...] = (
    {
        "idle": ("is idle", "is idle"),
        "reaching": ("is reaching for {o}", "is reaching out"),
        "carrying": ("is carrying {o}{d}", "is carrying something"),
        "waiting": ("is waiting for {o}", "is waiting"),
    },
    {
        "idle": ("stands still", "stands still"),
        "reaching": ("reaches for {o}", "reaches out"),
        "carrying": ("carries {o} over{d}", "carries something"),
        "waiting": ("waits for {o}", "waits"),
    },
    {
        "idle": ("is not doing anything", "is not doing anything"),
        "reaching": ("is about to pick up {o}", "is about to pick something up"),
        "carrying": ("is bringing {o}{d}", "is bringing something over"),
        "waiting": ("is waiting to get {o}", "is waiting"),
    },
    {
        "idle": ("is standing at the counter", "is standing at the counter"),
        "reaching": ("is going for {o}", "is reaching out"),
        "carrying": ("is taking {o}{d}", "is holding something"),
        "waiting": ("is holding off until {o} is free", "is holding still"),
    },
    {
        "idle": ("pauses", "pauses"),
        "reaching": ("stretches out to grab {o}", "stretches out a hand"),
        "carrying": ("moves {o}{d}", "moves something"),
        "waiting": ("pauses and waits for {o}", "pauses and waits"),
    },
)
#: Place-name style each template uses for the person's destination.
_DEST_STYLE = (0, 1, 2, 0, 1)


def _person(state: SceneState, variant: int) -> str:
    with_obj, without = _PERSON[variant][state.person_activity]
    if state.person_activity != "idle" and state.person_object is None:
        return without
    dest = ""
    if state.person_destination is not None:
        dest = " to " + _place(state.person_destination, _DEST_STYLE[variant])
    obj = _obj(state.person_object) if state.person_object is not None else ""
    return with_obj.format(o=obj, d=dest)


# --- the five references --------------------------------------------------------------------------


def _ref_1(state: SceneState, groups: list[tuple[str, list[str]]]) -> str:
    robot = (
        f" while the robot is moving {_obj(state.robot_object)}"
        if state.robot_object is not None
        else " and the robot is idle"
    )
    intent = f"the person is {state.intent}" if _intent_known(state) else NEUTRAL_INTENT
    return f"{_scene_1(groups)}. The person {_person(state, 0)}{robot}; {intent}."


def _ref_2(state: SceneState, groups: list[tuple[str, list[str]]]) -> str:
    intent = (
        f"It looks like the person is {state.intent}"
        if _intent_known(state)
        else _cap(NEUTRAL_INTENT)
    )
    robot = (
        f" and the robot handles {_obj(state.robot_object)}"
        if state.robot_object is not None
        else ""
    )
    return f"{intent}: the person {_person(state, 1)}{robot}. {_scene_2(groups)}."


def _ref_3(state: SceneState, groups: list[tuple[str, list[str]]]) -> str:
    lead = (
        f"The robot is busy with {_obj(state.robot_object)}, and the person"
        if state.robot_object is not None
        else "The person"
    )
    intent = f"the person seems to be {state.intent}" if _intent_known(state) else NEUTRAL_INTENT
    return f"{_scene_3(groups)}. {lead} {_person(state, 2)}; {intent}."


def _ref_4(state: SceneState, groups: list[tuple[str, list[str]]]) -> str:
    intent = f"The person is busy {state.intent}" if _intent_known(state) else _cap(NEUTRAL_INTENT)
    robot = (
        f"the robot takes care of {_obj(state.robot_object)}"
        if state.robot_object is not None
        else "the robot stands by"
    )
    return f"{intent}, {robot}, and the person {_person(state, 3)}. {_scene_4(groups)}."


def _ref_5(state: SceneState, groups: list[tuple[str, list[str]]]) -> str:
    robot = (
        f" while the robot is working on {_obj(state.robot_object)}"
        if state.robot_object is not None
        else ""
    )
    intent = f"apparently the person is {state.intent}" if _intent_known(state) else NEUTRAL_INTENT
    return f"{_scene_5(groups)}. Meanwhile the person {_person(state, 4)}{robot}; {intent}."


_TEMPLATES: tuple[Callable[[SceneState, list[tuple[str, list[str]]]], str], ...] = (
    _ref_1,
    _ref_2,
    _ref_3,
    _ref_4,
    _ref_5,
)


def references(state: SceneState) -> tuple[str, str, str, str, str]:
    """The five reference descriptions of ``state`` (deterministic; see the module docstring).

    Raises ``ValueError`` for a place outside the work area or an unknown person activity.
    """
    _check(state)
    groups = _groups(state)
    r1, r2, r3, r4, r5 = (template(state, groups) for template in _TEMPLATES)
    return r1, r2, r3, r4, r5


def oracle_description(state: SceneState) -> str:
    """The oracle policy's caption: a sixth template, never equal to any of the five references.

    It says the same facts in the references' most common wording, so it scores high but not a
    trivial 1.0 against them.
    """
    _check(state)
    groups = _groups(state)
    if groups:
        clauses = [
            f"{_and_list(objs)} {'is' if len(objs) == 1 else 'are'} {_at(p, 0)}"
            for p, objs in groups
        ]
        scene = "In the work area, " + _join_groups(clauses)
    else:
        scene = "The work area is empty for now"
    robot = (
        f", the robot is moving {_obj(state.robot_object)}"
        if state.robot_object is not None
        else ", the robot is idle"
    )
    intent = f"the person is {state.intent}" if _intent_known(state) else NEUTRAL_INTENT
    return f"{scene}. The person {_person(state, 0)}{robot}, and {intent}."


# --- the held-out family ----------------------------------------------------------------------
# Five more references for the same facts, in other sentence shapes and words: the references of
# the held-out splits only (test, shifted, unseen and their noisy twins). Training targets come
# from the five above, so a model scored on these cannot have learned their wording.

#: Two ways to name each place in the held-out family (style 0 and 1).
_HELDOUT_PLACE_NAMES: dict[str, tuple[str, str]] = {
    "sink": ("the sink", "the basin"),
    "stove": ("the hob", "the stove"),
    "counter_left": ("the left-hand counter", "the counter's left end"),
    "counter_right": ("the right-hand counter", "the counter's right end"),
    "tray": ("the serving tray", "the tray"),
}

#: Every wording of each place in either family (for parsing descriptions back into facts).
PLACE_WORDINGS: dict[str, tuple[str, ...]] = {
    p: tuple(dict.fromkeys((*_PLACE_NAMES[p], *_HELDOUT_PLACE_NAMES[p]))) for p in DESTINATIONS
}


def _hplace(name: str, style: int) -> str:
    return _HELDOUT_PLACE_NAMES[name][style]


def _hat(name: str, style: int) -> str:
    return f"{_PLACE_PREP.get(name, 'on')} {_hplace(name, style)}"


# What the person is doing in the held-out family: activity -> (with object, without).
_HELDOUT_PERSON: tuple[dict[str, tuple[str, str]], ...] = (
    {
        "idle": ("has empty hands", "has empty hands"),
        "reaching": ("goes to get {o}", "goes to get something"),
        "carrying": ("is walking {o} over{d}", "is walking something over"),
        "waiting": ("is holding on for {o}", "is holding on"),
    },
    {
        "idle": ("is taking a break", "is taking a break"),
        "reaching": ("is fetching {o}", "is fetching something"),
        "carrying": ("hauls {o}{d}", "hauls something"),
        "waiting": ("is expecting {o}", "is expecting something"),
    },
    {
        "idle": ("does nothing at the moment", "does nothing at the moment"),
        "reaching": ("puts out a hand for {o}", "puts out a hand"),
        "carrying": ("transports {o}{d}", "transports something"),
        "waiting": ("cannot go on without {o}", "cannot go on yet"),
    },
    {
        "idle": ("is resting", "is resting"),
        "reaching": ("tries to take {o}", "tries to take something"),
        "carrying": ("walks {o}{d}", "walks with something"),
        "waiting": ("is kept waiting for {o}", "is kept waiting"),
    },
    {
        "idle": ("stays put", "stays put"),
        "reaching": ("grabs at {o}", "grabs at something"),
        "carrying": ("is on the way with {o}{d}", "is on the way with something"),
        "waiting": ("needs {o} back first", "needs something back first"),
    },
)
#: The held-out family's subject word for the person in each template.
_HELDOUT_SUBJECT = ("person", "human", "person", "human", "person")

#: The phrases each family says the person's activity with, as ``(subject, with object, without
#: object)`` per template: the parser (:mod:`hri_demo.scoring.facts`) reads them back.
PERSON_WORDINGS: tuple[tuple[str, dict[str, tuple[str, str]]], ...] = (
    *(("person", table) for table in _PERSON),
    *zip(_HELDOUT_SUBJECT, _HELDOUT_PERSON, strict=True),
)

#: What the robot is doing, in every template of both families (the oracle's is the first's):
#: ``(with object "{o}", idle or None when the template says nothing of an idle robot)``.
ROBOT_WORDINGS: tuple[tuple[str, str | None], ...] = (
    ("the robot is moving {o}", "the robot is idle"),
    ("the robot handles {o}", None),
    ("the robot is busy with {o}", None),
    ("the robot takes care of {o}", "the robot stands by"),
    ("the robot is working on {o}", None),
    ("the arm is handling {o}", "the arm waits"),
    ("the robot has hold of {o}", "the robot has nothing to do"),
    ("the robotic arm moves {o}", None),
    ("{o} is being moved by the robot", "the robot is not moving"),
    ("the robot works on {o}", "the robot is free"),
)

#: The held-out family's ways to say that the intent cannot be known yet.
HELDOUT_NEUTRAL: tuple[str, ...] = (
    "the goal is not clear yet",
    "the task at hand is unknown so far",
    "there is no telling yet what the person wants",
    "the person's aim cannot be told yet",
    "it is too early to tell the task",
)
#: Every phrase of either family that says the intent is not known yet.
NEUTRAL_WORDINGS: tuple[str, ...] = (NEUTRAL_INTENT, *HELDOUT_NEUTRAL)


def _hperson(state: SceneState, variant: int) -> str:
    with_obj, without = _HELDOUT_PERSON[variant][state.person_activity]
    if state.person_activity != "idle" and state.person_object is None:
        return without
    dest = ""
    if state.person_destination is not None:
        dest = " towards " + _hplace(state.person_destination, variant % 2)
    obj = _obj(state.person_object) if state.person_object is not None else ""
    return with_obj.format(o=obj, d=dest)


def _hrobot(state: SceneState, variant: int) -> str:
    """The robot clause of held-out template ``variant`` ("" when it says nothing)."""
    busy, idle = ROBOT_WORDINGS[5 + variant]
    if state.robot_object is not None:
        return busy.format(o=_obj(state.robot_object))
    return idle or ""


def _hscene_1(groups: list[tuple[str, list[str]]]) -> str:
    # "Sitting on the hob: the kettle; on the serving tray: the mug and the teabag."
    if not groups:
        return "Nothing sits in the work area yet"
    clauses = [f"{_hat(p, 0)}: {_and_list(objs)}" for p, objs in groups]
    return "Sitting " + "; ".join(clauses)


def _hscene_2(groups: list[tuple[str, list[str]]]) -> str:
    # "The kettle has been put on the stove, and the mug and the teabag have been put on ..."
    if not groups:
        return "Nothing has been put out yet"
    clauses = [
        f"{_and_list(objs)} {'has' if len(objs) == 1 else 'have'} been put {_hat(p, 1)}"
        for p, objs in groups
    ]
    return _cap(_join_groups(clauses))


def _hscene_3(groups: list[tuple[str, list[str]]]) -> str:
    # "You can see the kettle on the hob and the mug and the teabag on the serving tray."
    if not groups:
        return "You can see no objects out on the counter"
    return "You can see " + "; ".join(f"{_and_list(objs)} {_hat(p, 0)}" for p, objs in groups)


def _hscene_4(groups: list[tuple[str, list[str]]]) -> str:
    # "The stove holds the kettle; the tray holds the mug and the teabag."
    if not groups:
        return "Every place on the counter is free"
    return _cap("; ".join(f"{_hplace(p, 1)} holds {_and_list(objs)}" for p, objs in groups))


def _hscene_5(groups: list[tuple[str, list[str]]]) -> str:
    # "Things in view: the kettle, which is on the hob; the mug and the teabag, which are ..."
    if not groups:
        return "No things are in view"
    clauses = [
        f"{_and_list(objs)}, which {'is' if len(objs) == 1 else 'are'} {_hat(p, 0)}"
        for p, objs in groups
    ]
    return "Things in view: " + "; ".join(clauses)


def _hintent(state: SceneState, known: str, variant: int) -> str:
    return known.format(i=state.intent) if _intent_known(state) else HELDOUT_NEUTRAL[variant]


def _href_1(state: SceneState, groups) -> str:
    robot = _hrobot(state, 0)
    robot = f"; {robot}" if robot else ""
    intent = _hintent(state, "the goal seems to be {i}", 0)
    return f"{_hscene_1(groups)}. Right now the person {_hperson(state, 0)}{robot}. {_cap(intent)}."


def _href_2(state: SceneState, groups) -> str:
    intent = _hintent(state, "{i} is the task at hand", 1)
    robot = f" while {_hrobot(state, 1)}"
    return f"{_cap(intent)}. The human {_hperson(state, 1)}{robot}. {_hscene_2(groups)}."


def _href_3(state: SceneState, groups) -> str:
    intent = _hintent(state, "by all signs the person is {i}", 2)
    robot = _hrobot(state, 2)
    robot = f", and {robot}" if robot else ""
    person = f"At the moment the person {_hperson(state, 2)}{robot}"
    return f"{_cap(intent)}. {_hscene_3(groups)}. {person}."


def _href_4(state: SceneState, groups) -> str:
    intent = _hintent(state, "the person's aim: {i}", 3)
    return (
        f"{_cap(_hrobot(state, 3))}. {_hscene_4(groups)}. The human {_hperson(state, 3)}; {intent}."
    )


def _href_5(state: SceneState, groups) -> str:
    known = _intent_known(state)
    lead = f"This looks like {state.intent}" if known else _cap(HELDOUT_NEUTRAL[4])
    robot = _hrobot(state, 4)
    return f"{lead}: the person {_hperson(state, 4)}, and {robot}. {_hscene_5(groups)}."


_HELDOUT_TEMPLATES: tuple[Callable[[SceneState, list[tuple[str, list[str]]]], str], ...] = (
    _href_1,
    _href_2,
    _href_3,
    _href_4,
    _href_5,
)


def heldout_references(state: SceneState) -> tuple[str, str, str, str, str]:
    """The held-out family's five references of ``state`` (deterministic), for the held-out
    splits only; raises ``ValueError`` as :func:`references` does."""
    _check(state)
    groups = _groups(state)
    r1, r2, r3, r4, r5 = (template(state, groups) for template in _HELDOUT_TEMPLATES)
    return r1, r2, r3, r4, r5
