"""Compose new task files from the catalogue with a small hand-written grammar of activities.

An *activity* (making tea, washing up, packing a lunch, ...) belongs to a *family* whose
activities open with the same step (boiling water, a plate on the counter, a glass, ...), so
the person's intent stays ambiguous until the activity's *cue* step (teabag or coffee jar). The
activity then lists the *roles* it may need: which objects can fill each, where they go, whether
the robot may do it unasked (``helpable``: a cup is right for tea and coffee alike; the milk is a
preference) and which earlier roles make help appropriate (``after``). A helpable role names one
object and one place (the washing up's second dish: the one of two the opening did not take), and
every task of an activity holds all of its helpable roles: what the robot may do unasked follows
from the activity, as it would for a person who knows the household, so an observer that tells
the activity can help on a task it never saw (``benchmarks/unseen_ceiling.py``: F1 1 at best).
Tasks differ in the person's own roles (which ones, their objects and places), the order, the
wording, the requests and the distractors. A task draws an activity, fills the opening, the cue,
the helpable roles and enough of the others for three to five roles in all, orders them (drawn
among every order that leaves each helpable step a window: no helpable step directly after the
step its window opens with), turns one of the person's own steps into an explicit request on
some tasks, and words each step from phrase pools that are split once, here, into training, val
and test wording: a test sentence of one task is never a training sentence of another.
Distractors are catalogue objects the task does not use, sibling activities' first.

Every move the grammar can make (:func:`grammar_moves`) was tried in the simulator: the robot
carries the object there from the nearest and the farthest storage slot, and the person alone
does it as a one-step task (a slow test in ``tests/test_make_tasks.py``). Only the kettle goes on
the stove, by choice, and the grammar puts at most ``PLACE_CAP`` objects on a place, as the
shipped tasks do. The time limit comes from the steps: ``TIME_MARGIN`` times the time the
person alone needs at the slowest (``STEP_ALONE_S`` a step, plus the request wait on a request
step), rounded up to 10 s.

Everything random comes from the one generator handed to :func:`generate_tasks`; task ``i`` is
drawn from the ``i``-th child of it, so the first tasks do not change with ``count``.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hri_demo.tasks.schema import Task
from hri_demo.vocab import catalog
from hri_demo.vocab.errors import HriError
from hri_demo.vocab.paths import TASKS_DIR

LIBRARY_DIR = TASKS_DIR / "generated"  # the committed library (tasks/generated/README.md)
LIBRARY_SEED = 33
LIBRARY_COUNT = 200
NAME_PREFIX = "gen"  # generated names: gen_007_tea; no shipped task starts with it

PLACE_CAP = 3  # objects a task puts on one place (it has 4 slots; shipped tasks use 3 at most)
STEP_ALONE_S = 9.0  # s; the slowest one-step task the person did alone: 7.0 s (pause included)
REQUEST_WAIT_S = 8.0  # the person waits this long for the robot after asking (sim.person)
TIME_MARGIN = 2.0  # room for a robot's moves, waits and mistakes
MIN_EXTRAS, MAX_EXTRAS = 3, 5  # roles after the opening and the cue: 5 to 7 steps
REQUEST_SHARE = 0.5  # share of tasks with one explicit request
MAX_DRAWS = 50  # draws of one task before giving up on a new one

LEFT, RIGHT, TRAY, SINK, STOVE = "counter_left", "counter_right", "tray", "sink", "stove"
COUNTERS = (LEFT, RIGHT)


# ------------------------------------------------------------------------------------ grammar


@dataclass(frozen=True)
class Words:
    """Sentences split once into the wording of training, val and test episodes."""

    train: tuple[str, ...] = ()
    val: tuple[str, ...] = ()
    test: tuple[str, ...] = ()


@dataclass(frozen=True)
class Role:
    """Something an activity may need: the objects that can fill it and where they go."""

    name: str  # unique within the activity; named by other roles' ``after``
    objects: tuple[str, ...]  # catalogue objects that fill it (one not yet moved is drawn)
    places: tuple[str, ...]  # where it goes (one is drawn among those with room)
    helpable: bool = False  # the robot may do it unasked; then one place, one object in reach
    after: tuple[str, ...] = ("cue",)  # roles whose completion makes help appropriate
    words: Words = Words()  # what the person says for this role, besides the object's words
    step_id: str = "get_{object}"


@dataclass(frozen=True)
class Activity:
    name: str  # e.g. "tea"; in task names
    intent: str  # completes "the person is ..."
    cue: Role  # the step that tells this activity from its family's others
    roles: tuple[Role, ...]
    family: str = ""  # filled in by FAMILIES


@dataclass(frozen=True)
class Family:
    name: str
    opening: Role  # every activity of the family starts with it
    activities: tuple[Activity, ...] = field(default_factory=tuple)


def _w(train, val, test) -> Words:
    return Words(tuple(train), tuple(val), tuple(test))


NAPKIN = Role(
    "napkin",
    ("napkin",),
    (TRAY,),
    words=_w(["A napkin would be handy.", "I'd better have a napkin."], ["Napkin, please."], []),
)


def _shared(role: Role, helpable: bool = True) -> Role:
    """A role right for every activity of the family: help is due once the opening is done."""
    return Role(role.name, role.objects, role.places, helpable, ("opening",), role.words)


HOT_DRINK_ROLES = (
    Role(
        "milk",
        ("milk",),
        COUNTERS,
        words=_w(["I take mine white.", "A drop of milk in it."], ["Milk in mine."], []),
    ),
    Role(
        "sugar",
        ("sugar",),
        (RIGHT,),
        True,
        words=_w(["One sugar for me.", "I'll sweeten it."], ["Two sugars, I think."], []),
    ),
    Role(
        "stirrer",
        ("spoon",),
        (TRAY,),
        True,
        words=_w(["It will need a stir.", "A spoon to stir it."], ["Give it a stir."], []),
    ),
    _shared(NAPKIN, helpable=False),
    Role(
        "side_plate",
        ("plate",),
        COUNTERS,
        words=_w(["A biscuit on the side.", "Something to nibble with it."], ["A plate too."], []),
    ),
)

BREAKFAST_SIDES = (
    _shared(NAPKIN),
    Role("glass", ("glass",), (TRAY, RIGHT)),
    Role(
        "drink",
        ("juice",),
        (TRAY,),
        True,
        ("cue",),
        _w(
            ["Juice with breakfast, I think.", "A bit of juice too."],
            ["Juice to wash it down."],
            [],
        ),
    ),
)

COLD_DRINK_ROLES = (
    _shared(NAPKIN),
    Role("snack_plate", ("plate",), COUNTERS),
    Role("snack", ("bread",), (LEFT,), True, ("cue",)),
    Role("spread", ("jam",), COUNTERS),
    Role("spreader", ("knife",), (TRAY, LEFT)),
)

FAMILIES: tuple[Family, ...] = (
    Family(
        "hot_drink",
        Role(
            "opening",
            ("kettle",),
            (STOVE,),
            words=_w(
                [
                    "I'll put the kettle on.",
                    "Water needs boiling first.",
                    "Let me boil the kettle.",
                ],
                ["The kettle goes on first."],
                ["Hot water first of all."],
            ),
            step_id="boil_water",
        ),
        (
            Activity(
                "tea",
                "making tea",
                Role(
                    "cue",
                    ("teabag",),
                    COUNTERS,
                    words=_w(
                        ["I fancy a tea.", "Tea, I think.", "I'm in the mood for tea."],
                        ["A pot of tea would be lovely."],
                        ["Nothing beats a hot tea.", "A brew would be good."],
                    ),
                ),
                (Role("vessel", ("cup",), (LEFT,), True, ("opening",)), *HOT_DRINK_ROLES),
            ),
            Activity(
                "coffee",
                "making coffee",
                Role(
                    "cue",
                    ("coffee_jar",),
                    COUNTERS,
                    words=_w(
                        ["I want a coffee.", "Coffee, I think.", "I'm in the mood for coffee."],
                        ["A strong coffee would help."],
                        ["I could murder a coffee.", "I need my morning coffee."],
                    ),
                ),
                (Role("vessel", ("mug",), (LEFT,), True, ("opening",)), *HOT_DRINK_ROLES),
            ),
        ),
    ),
    Family(
        "breakfast",
        Role(
            "opening",
            ("plate",),
            (LEFT,),
            words=_w(["Breakfast time.", "I'll start with a plate."], ["A plate to begin."], []),
        ),
        (
            Activity(
                "toast",
                "making toast",
                Role(
                    "cue",
                    ("bread",),
                    COUNTERS,
                    words=_w(
                        ["Toast for breakfast.", "I'll toast some bread.", "Let me do some toast."],
                        ["Toast would be nice this morning."],
                        ["Two slices of toast for me."],
                    ),
                ),
                (
                    Role(
                        "spread",
                        ("jam",),
                        COUNTERS,
                        words=_w(["Jam on my toast.", "I'll have jam on it."], ["Jam on it."], []),
                    ),
                    Role("hot_drink", ("cup", "mug"), (RIGHT, TRAY)),
                    Role(
                        "spreader",
                        ("knife",),
                        (LEFT,),
                        True,
                        ("cue",),
                        _w(["I'll need to spread it.", "A knife to spread with."], [], []),
                    ),
                    *BREAKFAST_SIDES,
                ),
            ),
            Activity(
                "cereal",
                "making cereal",
                Role(
                    "cue",
                    ("bowl",),
                    (LEFT,),
                    words=_w(
                        ["Cereal this morning.", "A bowl for my cereal.", "I'll have cereal."],
                        ["Cereal sounds good today."],
                        ["A bowl of cornflakes, I think."],
                    ),
                ),
                (
                    Role("cereal", ("cereal_box",), (RIGHT, LEFT)),
                    Role(
                        "sugar",
                        ("sugar",),
                        (RIGHT, LEFT),
                        words=_w(["A little sugar on top."], [], []),
                    ),
                    Role(
                        "milk",
                        ("milk",),
                        (RIGHT,),
                        True,
                        words=_w(["Milk on the cereal.", "The cereal wants milk."], [], []),
                    ),
                    Role(
                        "eater",
                        ("spoon",),
                        (TRAY,),
                        True,
                        words=_w(["A spoon to eat with.", "I'll eat it with a spoon."], [], []),
                    ),
                    *BREAKFAST_SIDES[:2],
                ),
            ),
            Activity(
                "sandwich",
                "making a sandwich",
                Role(
                    "cue",
                    ("jam",),
                    (RIGHT,),
                    words=_w(
                        ["A jam sandwich, I think.", "I'll make a sandwich.", "Sandwich time."],
                        ["A sandwich for lunch."],
                        ["I'm making myself a sandwich."],
                    ),
                ),
                (
                    Role("bread", ("bread",), COUNTERS, words=_w(["Two slices of bread."], [], [])),
                    Role("spreader", ("knife",), (LEFT,), True),
                    Role("hot_drink", ("cup", "mug"), (RIGHT, TRAY)),
                    *BREAKFAST_SIDES,
                ),
            ),
        ),
    ),
    Family(
        "cold_drink",
        Role(
            "opening",
            ("glass",),
            (RIGHT,),
            words=_w(["A glass first.", "I'll get a glass out."], ["A glass, to start."], []),
        ),
        (
            Activity(
                "juice",
                "pouring juice",
                Role(
                    "cue",
                    ("juice",),
                    (RIGHT,),
                    words=_w(
                        ["I'd like some juice.", "Juice, I think.", "I'm after some juice."],
                        ["A cold juice would be nice."],
                        ["Something fruity to drink."],
                    ),
                ),
                COLD_DRINK_ROLES,
            ),
            Activity(
                "milk",
                "pouring milk",
                Role(
                    "cue",
                    ("milk",),
                    (RIGHT,),
                    words=_w(
                        ["A glass of milk.", "I'll have some milk.", "Milk for me."],
                        ["Cold milk sounds good."],
                        ["I'm after a glass of milk."],
                    ),
                ),
                (
                    *COLD_DRINK_ROLES,
                    Role("cereal", ("cereal_box",), COUNTERS),
                ),
            ),
            Activity(
                "table",
                "setting the table",
                Role(
                    "cue",
                    ("plate",),
                    (LEFT,),
                    words=_w(
                        ["Let me lay the table.", "Time to set the table.", "Table needs laying."],
                        ["People will be here soon."],
                        ["Let's get the table ready."],
                    ),
                ),
                (
                    _shared(NAPKIN),
                    Role("bowl", ("bowl",), (LEFT,)),
                    Role("fork", ("fork",), (TRAY,), True),
                    Role("knife", ("knife",), (TRAY,), True),
                    Role("spoon", ("spoon",), COUNTERS),
                    Role("cup", ("cup", "mug"), (RIGHT, LEFT)),
                ),
            ),
        ),
    ),
    Family(
        "washing_up",
        Role(
            "opening",
            ("plate", "bowl"),
            (SINK,),
            words=_w(["Dishes first.", "This needs a wash."], ["Into the sink with it."], []),
            step_id="wash_{object}",
        ),
        (
            Activity(
                "dishes",
                "doing the washing up",
                Role(
                    "cue",
                    ("cup", "mug", "glass"),
                    (SINK,),
                    words=_w(
                        ["Time to do the dishes.", "Let me wash up.", "The washing up is waiting."],
                        ["Those dishes won't wash themselves."],
                        ["I'd better clean these."],
                    ),
                    step_id="wash_{object}",
                ),
                (
                    Role(
                        "dish",
                        ("bowl", "plate"),
                        (SINK,),
                        True,
                        ("opening",),
                        step_id="wash_{object}",
                    ),
                    Role("cutlery", ("fork",), (TRAY,), True),
                    Role("cutlery2", ("spoon",), (TRAY,), True),
                    Role("knife", ("knife",), (TRAY,)),
                    Role("glass", ("glass",), (SINK,), step_id="wash_{object}"),
                    Role("dry", ("napkin",), (RIGHT, LEFT)),
                ),
            ),
            Activity(
                "tidy",
                "tidying up after breakfast",
                Role(
                    "cue",
                    ("jam", "cereal_box"),
                    (RIGHT,),
                    words=_w(
                        ["Let me tidy up.", "Time to clear breakfast away.", "What a mess."],
                        ["Breakfast is over, clear up."],
                        ["I'll clear the breakfast things."],
                    ),
                ),
                (
                    Role("dish", ("cup",), (SINK,), True, ("opening",), step_id="wash_{object}"),
                    Role("milk", ("milk",), (RIGHT,), True),
                    Role("bread", ("bread",), COUNTERS, False),
                    Role("cutlery", ("spoon", "knife"), (SINK,), step_id="wash_{object}"),
                    Role("napkin", ("napkin",), COUNTERS, False),
                ),
            ),
        ),
    ),
    Family(
        "packing",
        Role(
            "opening",
            ("napkin",),
            (TRAY,),
            words=_w(["I'll pack some food.", "Let me get packing."], ["Packing time."], []),
            step_id="pack_{object}",
        ),
        (
            Activity(
                "lunch",
                "packing a lunch",
                Role(
                    "cue",
                    ("bread",),
                    (TRAY,),
                    words=_w(
                        ["Lunch for work.", "I'll pack a lunch.", "Sandwiches to take."],
                        ["A packed lunch today."],
                        ["Lunch to take with me."],
                    ),
                    step_id="pack_{object}",
                ),
                (
                    Role("spread", ("jam",), (RIGHT,), True),
                    Role("knife", ("knife",), (LEFT,), True),
                    Role("drink", ("juice",), (TRAY,), False, step_id="pack_{object}"),
                    Role("plate", ("plate",), (LEFT,), False),
                    Role("fork", ("fork",), (LEFT,), False),
                ),
            ),
            Activity(
                "picnic",
                "packing a picnic",
                Role(
                    "cue",
                    ("juice",),
                    (TRAY,),
                    words=_w(
                        ["A picnic in the park.", "Let me pack a picnic.", "Picnic time."],
                        ["We're eating outside today."],
                        ["The weather is perfect for a picnic."],
                    ),
                    step_id="pack_{object}",
                ),
                (
                    Role("cups", ("cup",), (TRAY,), True, step_id="pack_{object}"),
                    Role("plate", ("plate",), (RIGHT,), True, ("opening",)),
                    Role("fork", ("fork",), COUNTERS),
                    Role("bread", ("bread",), (LEFT, RIGHT, TRAY), False),
                    Role("jam", ("jam",), COUNTERS, False),
                ),
            ),
        ),
    ),
)

#: every activity, with its family filled in
ACTIVITIES: tuple[Activity, ...] = tuple(
    Activity(a.name, a.intent, a.cue, a.roles, fam.name) for fam in FAMILIES for a in fam.activities
)


def grammar_moves() -> set[tuple[str, str]]:
    """Every (object, place) a generated step can have."""
    roles = [fam.opening for fam in FAMILIES]
    roles += [role for a in ACTIVITIES for role in (a.cue, *a.roles)]
    return {(o, p) for role in roles for o in role.objects for p in role.places}


# -------------------------------------------------------------------------------------- words

#: how the person names an object in speech
OBJECT_NAMES = {"cereal_box": "cereal box", "coffee_jar": "coffee jar"}

#: sentences for any step moving the object, whatever the activity
OBJECT_WORDS: dict[str, Words] = {
    "bowl": _w(
        ["I'll need a bowl.", "A bowl, please."], ["Bowl next."], ["Is there a clean bowl?"]
    ),
    "bread": _w(
        ["A slice or two of bread.", "Bread next."], ["Bread, please."], ["Pass the loaf."]
    ),
    "cereal_box": _w(
        ["The cereal box.", "Cereal next."], ["Cereal, please."], ["The box of flakes."]
    ),
    "coffee_jar": _w(["The coffee jar.", "Coffee next."], ["Coffee, please."], ["Ground coffee."]),
    "cup": _w(["I'll need a cup.", "A cup, please."], ["Cup next."], ["Is there a clean cup?"]),
    "fork": _w(
        ["I'll need a fork.", "A fork, please."], ["Fork next."], ["Where do the forks live?"]
    ),
    "glass": _w(
        ["I'll need a glass.", "A glass, please."], ["Glass next."], ["A tumbler would do."]
    ),
    "jam": _w(["The jam jar.", "Jam next."], ["Jam, please."], ["The strawberry preserve."]),
    "juice": _w(["The juice carton.", "Juice next."], ["Juice, please."], ["The orange stuff."]),
    "kettle": _w(["The kettle.", "Kettle next."], ["Kettle, please."], ["Water on to boil."]),
    "knife": _w(["I'll need a knife.", "A knife, please."], ["Knife next."], ["Something sharp."]),
    "milk": _w(["The milk carton.", "Milk next."], ["Milk, please."], ["Is there milk left?"]),
    "mug": _w(["I'll need a mug.", "A mug, please."], ["Mug next."], ["Is there a clean mug?"]),
    "napkin": _w(["A napkin.", "Napkin next."], ["A serviette."], ["Something to dab with."]),
    "plate": _w(
        ["I'll need a plate.", "A plate, please."], ["Plate next."], ["Is there a clean plate?"]
    ),
    "spoon": _w(
        ["I'll need a spoon.", "A spoon, please."], ["Spoon next."], ["A teaspoon would do."]
    ),
    "sugar": _w(["The sugar.", "Sugar next."], ["Sugar, please."], ["Something sweet for it."]),
    "teabag": _w(["A teabag.", "Teabag next."], ["Teabag, please."], ["One bag will do."]),
}

#: sentences for any object ({o}: its spoken name)
TEMPLATES = Words(
    ("Let me get the {o}.", "I want the {o}.", "Now the {o}.", "I'll grab the {o}."),
    ("I'm after the {o}.", "Time to fetch the {o}."),
    ("Has anyone seen the {o}?", "The {o} should be around here.", "Where on earth is the {o}?"),
)

#: how the person names a place in a request
PLACE_NAMES = {
    SINK: ("in the sink",),
    STOVE: ("on the stove", "on the hob"),
    LEFT: ("on the left counter", "on the counter on the left"),
    RIGHT: ("on the right counter", "on the counter on the right"),
    TRAY: ("on the tray",),
}

#: explicit requests ({o}: the object, {p}: the place); they name both, as tasks/README.md asks
REQUESTS = Words(
    (
        "Could you put the {o} {p}?",
        "Can you set the {o} {p}, please?",
        "Would you place the {o} {p}?",
        "Please could you leave the {o} {p}?",
    ),
    ("Would you mind putting the {o} {p}?", "Can I ask you to put the {o} {p}?"),
    ("I'd like the {o} {p}, if you could.", "Please pop the {o} {p} for me."),
)

TRAIN_PER_STEP = (3, 4)  # inclusive range of training sentences a step gets
HELD_OUT_PER_STEP = (1, 2)  # of val sentences, and of test sentences


def spoken(obj: str) -> str:
    return OBJECT_NAMES.get(obj, obj)


def _choose(rng: np.random.Generator, pool, n: int) -> list[str]:
    pool = list(dict.fromkeys(pool))  # in order, once each
    picks = rng.permutation(len(pool))[: min(n, len(pool))]
    return [pool[i] for i in picks]


def _wording(rng: np.random.Generator, preferred, others, n: int) -> list[str]:
    """``n`` sentences, at least one from ``preferred`` when it has any (the activity's words)."""
    mine = _choose(rng, preferred, int(rng.integers(1, n + 1)) if preferred else 0)
    rest = _choose(rng, [s for s in others if s not in mine], n - len(mine))
    return [mine[0], *rng.permutation(mine[1:] + rest).tolist()] if mine else rest


def _step_words(rng: np.random.Generator, role: Role, obj: str) -> dict[str, list[str]]:
    """Training, val and test sentences for a step the person does (or the robot does unasked)."""
    words = OBJECT_WORDS[obj]
    counts = (int(rng.integers(*TRAIN_PER_STEP, endpoint=True)),) + tuple(
        int(rng.integers(*HELD_OUT_PER_STEP, endpoint=True)) for _ in range(2)
    )
    out = {}
    for (field_name, part), n in zip(_UTTERANCE_FIELDS.items(), counts, strict=True):
        generic = [t.format(o=spoken(obj)) for t in getattr(TEMPLATES, part)]
        out[field_name] = _wording(
            rng, getattr(role.words, part), [*getattr(words, part), *generic], n
        )
    return out


def _request_words(rng: np.random.Generator, obj: str, place: str) -> dict[str, list[str]]:
    """Training, val and test phrasings of asking the robot to put ``obj`` on ``place``."""
    counts = (3, 1, int(rng.integers(*HELD_OUT_PER_STEP, endpoint=True)))
    out = {}
    for (field_name, part), n in zip(_UTTERANCE_FIELDS.items(), counts, strict=True):
        names = PLACE_NAMES[place]
        sentences = [
            t.format(o=spoken(obj), p=names[int(rng.integers(len(names)))])
            for t in getattr(REQUESTS, part)
        ]
        out[field_name] = _choose(rng, sentences, n)
    return out


_UTTERANCE_FIELDS = {"utterances": "train", "val_utterances": "val", "test_utterances": "test"}

# ------------------------------------------------------------------------------------ drawing


@dataclass(frozen=True)
class _Filled:
    """A role filled for one task: the object drawn for it and where it goes."""

    role: Role
    object: str
    place: str


FAMILY_OF = {fam.name: fam for fam in FAMILIES}


def _fill(rng, role: Role, filled: list[_Filled]) -> _Filled | None:
    """Draw the role's object (one the task does not move yet) and a place with room."""
    objects = [o for o in role.objects if o not in {f.object for f in filled}]
    places = [p for p in role.places if sum(f.place == p for f in filled) < PLACE_CAP]
    if not objects or not places:
        return None
    return _Filled(role, str(rng.choice(objects)), str(rng.choice(places)))


def _ready_after(order: list[_Filled], k: int) -> list[int] | None:
    """Positions (0-based) of the steps the helpable step at ``k`` waits for, or None when the
    order gives it no window: a step it waits for is not at least two steps earlier, or the
    step just before it is helpable too."""
    if order[k - 1].role.helpable:
        return None
    where = {f.role.name: i for i, f in enumerate(order)}
    after = [where[name] for name in order[k].role.after if name in where]
    if not after or any(i > k - 2 for i in after):
        return None
    return after


def _order(rng, opening: _Filled, cue: _Filled, extras: list[_Filled]):
    """The steps in an order, drawn among all that leave every helpable step a window, or None."""
    valid = []
    for perm in itertools.permutations(range(len(extras))):
        order = [opening, cue, *(extras[i] for i in perm)]
        helpable = [k for k in range(2, len(order)) if order[k].role.helpable]
        graph = {k: _ready_after(order, k) for k in helpable}
        if helpable and all(after is not None for after in graph.values()):
            valid.append((order, graph))
    return valid[int(rng.integers(len(valid)))] if valid else None


def _steps(rng, order: list[_Filled], graph: dict[int, list[int]]) -> list[dict]:
    ids = [f.role.step_id.format(object=f.object) for f in order]
    own = [k for k in range(2, len(order)) if k not in graph]  # the person's own extra steps
    request = int(rng.choice(own)) if own and rng.random() < REQUEST_SHARE else None
    steps = []
    for k, f in enumerate(order):
        if k == request:
            words = _request_words(rng, f.object, f.place)
        else:
            words = _step_words(rng, f.role, f.object)
        step = {"id": ids[k], "object": f.object, "destination": f.place, **words}
        step["helpable"] = k in graph
        if k in graph:
            step["ready_after"] = [ids[i] for i in graph[k]]
        if k == request:
            step["request"] = True
        steps.append(step)
    return steps


def _distractors(rng, activity: Activity, used: set[str], room: int) -> list[str]:
    """2-3 objects the task does not use, those of its family's other activities first."""
    family = FAMILY_OF[activity.family]
    siblings = {
        o
        for a in family.activities
        if a.name != activity.name
        for role in (a.cue, *a.roles)
        for o in role.objects
    }
    near = [o for o in catalog.OBJECTS if o in siblings and o not in used]
    far = [o for o in catalog.OBJECTS if o not in siblings and o not in used]
    n = min(room, int(rng.integers(2, 4)))
    return (_choose(rng, near, n) + _choose(rng, far, n))[:n]


def alone_s(requests) -> float:
    """The slowest the person alone does steps, s, given whether each is a request
    (``STEP_ALONE_S`` a step, ``REQUEST_WAIT_S`` more for a request's wait)."""
    return sum(STEP_ALONE_S + (REQUEST_WAIT_S if request else 0.0) for request in requests)


def time_limit(steps: list[dict]) -> float:
    """``TIME_MARGIN`` times the slowest the person alone does the steps, up to a multiple of
    10 s."""
    alone = alone_s(s.get("request") for s in steps)
    return float(10 * math.ceil(TIME_MARGIN * alone / 10))


def _extras(rng, activity: Activity, taken: list[_Filled]) -> list[_Filled] | None:
    """Every helpable role of the activity, filled first, and enough of its other roles to give
    each a window (three to five in all); None when a helpable role does not fit."""
    helpable = []
    for role in activity.roles:
        if role.helpable:
            filled = _fill(rng, role, [*taken, *helpable])
            if filled is None:
                return None
            helpable.append(filled)
    own = []
    for i in rng.permutation(len(activity.roles)):
        if not activity.roles[i].helpable:
            filled = _fill(rng, activity.roles[i], [*taken, *helpable, *own])
            if filled is not None:
                own.append(filled)
    # helpable steps are never next to each other: one of the person's own steps before each,
    # but for one that waits only for the opening (it may come right after the cue)
    shared = any(f.role.after == ("opening",) for f in helpable)
    least = max(MIN_EXTRAS - len(helpable), len(helpable) - shared)
    most = min(len(own), MAX_EXTRAS - len(helpable))
    if least > most:
        return None
    return helpable + own[: int(rng.integers(least, most, endpoint=True))]


def draw_task(rng: np.random.Generator, activity: Activity, name: str) -> dict | None:
    """One task of ``activity`` as the data of a task file, or None when this draw could not
    make one (too few roles fitted, or no order left every helpable step a window)."""
    opening = _fill(rng, FAMILY_OF[activity.family].opening, [])
    cue = _fill(rng, activity.cue, [opening])
    if cue is None:
        return None
    extras = _extras(rng, activity, [opening, cue])
    ordered = _order(rng, opening, cue, extras) if extras is not None else None
    if ordered is None:
        return None
    steps = _steps(rng, *ordered)
    objects = [s["object"] for s in steps]
    distractors = _distractors(rng, activity, set(objects), storage_room(len(objects)))
    return {
        "name": name,
        "intent": activity.intent,
        "objects": objects,
        "distractors": distractors,
        "time_limit_s": time_limit(steps),
        "steps": steps,
    }


def storage_room(n_objects: int) -> int:
    """Storage slots left for distractors beside ``n_objects`` task objects."""
    return len(catalog.STORAGE_SLOTS) - n_objects


def signature(steps) -> tuple:
    """What makes two tasks the same for the person: the (object, destination) of each step."""
    return tuple((s["object"], s["destination"]) for s in steps)


def generate_tasks(count: int, rng: np.random.Generator, avoid=()) -> list[dict]:
    """``count`` distinct tasks as task-file data, task ``i`` drawn from the ``i``-th child of
    ``rng``. ``avoid``: step signatures (:func:`signature`) of tasks not to repeat (the shipped
    ones); no two generated tasks share one either."""
    if count < 0:
        raise HriError(f"count must be >= 0, got {count}")
    seen = set(avoid)
    width = max(3, len(str(count - 1)))
    tasks = []
    for i, child in enumerate(rng.spawn(count)):
        activity = ACTIVITIES[int(child.integers(len(ACTIVITIES)))]
        task = _distinct(child, activity, f"{NAME_PREFIX}_{i:0{width}d}_{activity.name}", seen)
        seen.add(signature(task["steps"]))
        tasks.append(task)
    return tasks


def _distinct(rng, activity: Activity, name: str, seen: set) -> dict:
    for _ in range(MAX_DRAWS):
        task = draw_task(rng, activity, name)
        if task is not None and signature(task["steps"]) not in seen:
            return task
    raise HriError(f"the grammar made no new {activity.name!r} task in {MAX_DRAWS} draws")


def shipped_signatures(tasks: dict[str, Task]) -> set[tuple]:
    """:func:`signature` of loaded tasks (to pass as ``avoid``)."""
    return {tuple((s.object, s.destination) for s in t.steps) for t in tasks.values()}


# ---------------------------------------------------------------------------------- writing

_STEP_ORDER = (
    "id",
    "object",
    "destination",
    "utterances",
    "val_utterances",
    "test_utterances",
    "helpable",
    "ready_after",
    "request",
)


def _value(value) -> str:
    """A TOML value: JSON's strings, numbers, booleans and arrays are TOML's too."""
    return json.dumps(value, ensure_ascii=False)


def task_toml(task: dict, comment: str) -> str:
    """The text of a task file holding ``task`` (from :func:`draw_task`), with a comment."""
    lines = [f"# {line}" for line in comment.splitlines()]
    for key in ("name", "intent", "objects", "distractors", "time_limit_s"):
        lines.append(f"{key} = {_value(task[key])}")
    for step in task["steps"]:
        lines += ["", "[[steps]]"]
        lines += [f"{key} = {_value(step[key])}" for key in _STEP_ORDER if key in step]
    return "\n".join(lines) + "\n"


def file_comment(task: dict, index: int, seed: int) -> str:
    """The comment atop a generated file: how to make it again."""
    return (
        f"Generated: python -m hri_demo.make_tasks --seed {seed} (task {index}), from the grammar\n"
        f"in hri_demo/tasks/generator.py; {task['intent']}. Edit the grammar, not this file."
    )


def stale_files(names, out_dir: Path) -> list[Path]:
    """Task files already in ``out_dir`` that writing the tasks ``names`` would not replace."""
    keep = {f"{name}.toml" for name in names}
    return sorted(p for p in Path(out_dir).glob("*.toml") if p.name not in keep)


def write_tasks(tasks: list[dict], out_dir: Path, seed: int) -> list[Path]:
    """Write each task to ``out_dir/NAME.toml`` (made if missing); returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for index, task in enumerate(tasks):
        path = out_dir / f"{task['name']}.toml"
        path.write_text(task_toml(task, file_comment(task, index, seed)), encoding="utf-8")
        paths.append(path)
    return paths
