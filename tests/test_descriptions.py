"""Reference scene descriptions (hri_demo.scoring.descriptions)."""

from __future__ import annotations

import dataclasses
import random

import pytest

from hri_demo.scoring.descriptions import (
    ACTIVITIES,
    SceneState,
    oracle_description,
    readable,
    references,
)
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS
from hri_demo.vocab.text import NEUTRAL_INTENT, tokenize

TEA = SceneState(
    t=12.5,
    at_places={"stove": ("kettle",), "counter_left": ("cup",), "tray": ("mug", "teabag")},
    person_activity="reaching",
    person_object="sugar",
    person_destination=None,
    robot_object="coffee_jar",
    intent="making tea",
)
EMPTY = SceneState(0.0, {}, "idle", None, None, None, None)

# Intent phrases that name no catalog object (an intent like "pouring juice" does, by design).
INTENTS = (None, "", "making tea", "making coffee", "setting the table", "making toast")


def _contains(tokens: list[str], phrase: list[str]) -> bool:
    n = len(phrase)
    return any(tokens[i : i + n] == phrase for i in range(len(tokens) - n + 1))


def _mentions(text: str, obj: str) -> bool:
    return _contains(tokenize(text), tokenize(readable(obj)))


def _random_state(rng: random.Random) -> SceneState:
    objects = list(OBJECTS)
    rng.shuffle(objects)
    at_places: dict[str, tuple[str, ...]] = {}
    for place in DESTINATIONS:
        k = rng.choice((0, 0, 1, 2, 3, 4))
        taken, objects = objects[:k], objects[k:]
        if taken or rng.random() < 0.2:  # sometimes an explicit empty tuple
            at_places[place] = tuple(sorted(taken))
    activity = rng.choice(ACTIVITIES)
    person_object = None if activity == "idle" else rng.choice(objects + [None])
    destination = rng.choice(DESTINATIONS) if activity == "carrying" else None
    robot_object = rng.choice(objects + [None, None])
    return SceneState(
        t=rng.uniform(0, 100),
        at_places=at_places,
        person_activity=activity,
        person_object=person_object,
        person_destination=destination,
        robot_object=robot_object,
        intent=rng.choice(INTENTS),
    )


RANDOM_STATES = [_random_state(random.Random(seed)) for seed in range(300)]
ALL_STATES = [TEA, EMPTY, *RANDOM_STATES]


def test_five_distinct_strings_and_deterministic():
    refs = references(TEA)
    assert isinstance(refs, tuple) and len(refs) == 5
    assert all(isinstance(r, str) and r for r in refs)
    assert len(set(refs)) == 5
    assert references(TEA) == refs
    # an equal state built separately (different dict objects) gives the same strings
    copy = dataclasses.replace(TEA, at_places={k: tuple(v) for k, v in TEA.at_places.items()})
    assert references(copy) == refs
    assert oracle_description(copy) == oracle_description(TEA)


def test_references_have_real_variety():
    refs = references(TEA)
    openings = {tuple(tokenize(r)[:3]) for r in refs}
    assert len(openings) == 5
    # different wordings for the same place
    assert sum("the left counter" in r for r in refs) >= 1
    assert sum("the counter on the left" in r for r in refs) >= 1


def test_one_or_two_sentences():
    for state in ALL_STATES:
        for r in references(state):
            assert r.endswith(".")
            assert 1 <= r.count(".") <= 2, r
            assert r[0].isupper()


def test_readable_names():
    text = " ".join(references(TEA))
    assert "coffee jar" in text
    assert "coffee_jar" not in text and "counter_left" not in text
    assert readable("cereal_box") == "cereal box"


def test_changing_the_work_area_changes_every_reference():
    before = references(TEA)
    moved = dataclasses.replace(
        TEA, at_places={"stove": ("kettle",), "counter_right": ("cup",), "tray": ("mug", "teabag")}
    )
    added = dataclasses.replace(TEA, at_places={**TEA.at_places, "sink": ("glass",)})
    for other in (moved, added, dataclasses.replace(TEA, at_places={})):
        after = references(other)
        assert all(a != b for a, b in zip(before, after, strict=True))


def test_changing_the_person_or_robot_changes_the_references():
    base = references(TEA)
    carrying = dataclasses.replace(
        TEA, person_activity="carrying", person_object="sugar", person_destination="tray"
    )
    idle_robot = dataclasses.replace(TEA, robot_object=None)
    for other in (carrying, idle_robot):
        assert all(a != b for a, b in zip(base, references(other), strict=True))


def test_no_reference_mentions_an_absent_object():
    for state in ALL_STATES:
        present = {o for objs in state.at_places.values() for o in objs}
        present |= {o for o in (state.person_object, state.robot_object) if o}
        for text in (*references(state), oracle_description(state)):
            for obj in OBJECTS:
                if obj not in present:
                    assert not _mentions(text, obj), (obj, text)


def test_every_object_present_is_mentioned_in_every_reference():
    for state in ALL_STATES:
        named = [o for objs in state.at_places.values() for o in objs]
        named += [o for o in (state.person_object, state.robot_object) if o]
        for text in (*references(state), oracle_description(state)):
            for obj in named:
                assert _mentions(text, obj), (obj, text)


def test_places_are_named_where_objects_are():
    for state in ALL_STATES:
        used = {p for p, objs in state.at_places.items() if objs}
        if state.person_destination:
            used.add(state.person_destination)
        for text in (*references(state), oracle_description(state)):
            tokens = tokenize(text)
            for place, word in (("counter_left", "left"), ("counter_right", "right")):
                assert (word in tokens) == (place in used), (place, text)
            for place in ("sink", "stove", "tray"):
                assert (place in tokens) == (place in used), (place, text)


def test_places_in_catalog_order():
    state = dataclasses.replace(
        TEA, at_places={"tray": ("plate",), "sink": ("glass",), "stove": ("kettle",)}
    )
    for text in references(state):
        i_sink, i_stove, i_tray = (text.index(w) for w in ("sink", "stove", "tray"))
        assert i_sink < i_stove < i_tray, text


def test_empty_work_area_is_said_to_be_empty():
    for text in references(EMPTY):
        tokens = tokenize(text)
        assert {"empty", "nothing", "no"} & set(tokens), text
        assert not any(_mentions(text, o) for o in OBJECTS)


def test_intent_phrase_once_known_neutral_before():
    for text in references(TEA):
        assert "making tea" in text
        assert NEUTRAL_INTENT not in text.lower()
    for intent in (None, ""):
        unknown = dataclasses.replace(TEA, intent=intent)
        for text in references(unknown):
            assert NEUTRAL_INTENT in text.lower(), text
            assert "tea" not in tokenize(text)
    for state in RANDOM_STATES:
        for text in (*references(state), oracle_description(state)):
            if state.intent:
                assert state.intent in text
            else:
                assert NEUTRAL_INTENT in text.lower()


def test_person_activities_are_described():
    words = {
        "reaching": "sugar",
        "carrying": "sugar",
        "waiting": "sugar",
    }
    for activity, obj in words.items():
        state = dataclasses.replace(
            TEA,
            person_activity=activity,
            person_object=obj,
            person_destination="tray" if activity == "carrying" else None,
        )
        for text in references(state):
            assert _mentions(text, obj)
            if activity == "carrying":
                assert "to the tray" in text
    # every activity, with and without an object, gives five distinct references
    for activity in ACTIVITIES:
        for obj in (None, "sugar"):
            state = dataclasses.replace(
                TEA, person_activity=activity, person_object=obj, person_destination=None
            )
            assert len(set(references(state))) == 5


def test_oracle_description_is_a_sixth_template():
    for state in ALL_STATES:
        oracle = oracle_description(state)
        assert oracle not in references(state)
        assert tokenize(oracle) not in [tokenize(r) for r in references(state)]


def test_bad_states_are_rejected():
    with pytest.raises(ValueError, match="storage"):
        references(dataclasses.replace(TEA, at_places={"storage": ("milk",)}))
    with pytest.raises(ValueError, match="person_activity"):
        references(dataclasses.replace(TEA, person_activity="dancing"))
    with pytest.raises(ValueError, match="person_activity"):
        oracle_description(dataclasses.replace(TEA, person_activity="dancing"))
