"""Description facts (hri_demo.scoring.facts): descriptions parsed, scored against the state."""

import json
from dataclasses import asdict

import numpy as np
import pytest

from hri_demo.scoring.descriptions import (
    ACTIVITIES,
    SceneState,
    heldout_references,
    oracle_description,
    references,
)
from hri_demo.scoring.facts import (
    KINDS,
    fact_kinds,
    fact_scores,
    parse_facts,
    parsed_facts,
    person_misses,
    person_object_pairs,
    person_object_timing,
    scene_state_from_json,
    state_facts,
)
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS
from hri_demo.vocab.text import tokenize

INTENTS = ("making tea", "making coffee", "pouring juice", "setting the table")
STATE = SceneState(
    t=3.0,
    at_places={"stove": ("kettle",), "counter_left": ("cup", "teabag")},
    person_activity="carrying",
    person_object="milk",
    person_destination="counter_right",
    robot_object="sugar",
    intent="making tea",
)
TRUTH = {
    ("at", "kettle", "stove"),
    ("at", "cup", "counter_left"),
    ("at", "teabag", "counter_left"),
    ("person", "carrying", "milk"),
    ("robot", "sugar"),
    ("intent", ("making", "tea")),
}


def test_the_true_state_becomes_its_facts():
    assert state_facts(STATE) == TRUTH


def test_a_right_description_in_new_words_states_the_true_facts():
    text = (
        "The kettle is on the stove, and the cup and the teabag are on the left counter. The "
        "person is carrying the milk to the right counter while the robot is moving the sugar; "
        "the person is making tea."
    )
    assert parse_facts(text, INTENTS) == TRUTH
    bare = " ".join(tokenize(text))  # the model writes words without punctuation
    assert parse_facts(bare, INTENTS) == TRUTH
    assert fact_scores([text], [STATE], INTENTS).f1 == 1.0


def test_a_wrong_place_costs_one_fact_of_precision_and_of_recall():
    text = (
        "The kettle is on the stove, and the cup and the teabag are on the right counter. The "
        "person is carrying the milk while the robot is moving the sugar; the person is making tea."
    )
    got = parse_facts(text, INTENTS)
    assert got - TRUTH == {("at", "cup", "counter_right"), ("at", "teabag", "counter_right")}
    scores = fact_scores([text], [STATE], INTENTS)
    assert scores.precision == pytest.approx(4 / 6) and scores.recall == pytest.approx(4 / 6)


def test_an_object_that_is_not_there_is_a_false_fact():
    text = (
        "The kettle and the bowl are on the stove, and the cup and the teabag are on the left "
        "counter. The person is carrying the milk and the robot is moving the sugar; the person "
        "is making tea."
    )
    assert parse_facts(text, INTENTS) - TRUTH == {("at", "bowl", "stove")}
    scores = fact_scores([text], [STATE], INTENTS)
    assert (scores.right, scores.said, scores.true) == (6, 7, 6)
    assert scores.recall == 1.0 and scores.precision == pytest.approx(6 / 7)


def test_a_wrong_intent_and_activity_are_false_facts():
    text = "The person is reaching for the milk; it is not yet clear what the person is doing."
    assert parse_facts(text, INTENTS) == {("person", "reaching", "milk"), ("intent", None)}
    text = "The person reaches for the milk. It looks like the person is making coffee."
    assert ("intent", ("making", "coffee")) in parse_facts(text, INTENTS)


def test_facts_by_kind_add_up_to_the_whole_and_show_which_part_is_wrong():
    right = (
        "The kettle is on the stove, and the cup and the teabag are on the left counter. The "
        "person is carrying the milk while the robot is moving the sugar; the person is making tea."
    )
    reaching = right.replace("carrying", "reaching for")  # the person clause wrong, all else right
    texts, states = [right, reaching, None], [STATE, STATE, STATE]
    kinds = fact_kinds(parsed_facts(texts, states, INTENTS))
    assert list(kinds) == list(KINDS)
    assert [(k.said, k.true, k.right) for k in kinds.values()] == [
        (6, 9, 6),  # at: three true facts a step, the third step says nothing
        (2, 3, 1),  # person: one right of two said
        (2, 3, 2),
        (2, 3, 2),
    ]
    assert kinds["person"].precision == 0.5 and kinds["at"].recall == pytest.approx(6 / 9)
    whole = fact_scores(texts, states, INTENTS)
    assert sum(k.right for k in kinds.values()) == whole.right
    assert sum(k.said for k in kinds.values()) == whole.said
    assert sum(k.true for k in kinds.values()) == whole.true
    assert fact_kinds(parsed_facts([None], [STATE], INTENTS)) == {}
    silent = "The kettle is on the stove."
    misses = person_misses(parsed_facts([right, reaching, silent, None], [STATE] * 4, INTENTS))
    assert misses == {("carrying", "reaching", True): 1, ("carrying", None, False): 1}


def test_a_wrong_object_in_the_person_clause_is_counted_as_lagging_running_ahead_or_neither():
    from dataclasses import replace

    def holding(obj):  # the person carrying obj (None: idle)
        activity = "idle" if obj is None else "carrying"
        return replace(STATE, person_activity=activity, person_object=obj)

    true = ["cup", "cup", None, "milk", "milk", "sugar", "sugar", "bowl"]
    said = ["cup", "milk", "milk", "cup", "milk", "milk", "kettle", "cup"]
    # step 1: milk is next (ahead); 2: idle, milk next (ahead); 3: cup was before (lag); 5: milk
    # before (lag); 6: kettle never handled; 7: cup, handled but not the last before (sugar).
    # Steps 0 and 4 are right.
    texts = [f"The person is carrying the {o}." for o in said]
    parsed = parsed_facts(texts, [holding(o) for o in true], INTENTS)
    timing = person_object_timing(parsed)
    assert timing == {"next": 2, "previous": 2, "never": 1, "elsewhere": 1}
    pairs = person_object_pairs(parsed)
    assert pairs == {("cup", "milk"): 1, (None, "milk"): 1, ("milk", "cup"): 1,
                     ("sugar", "milk"): 1, ("sugar", "kettle"): 1, ("bowl", "cup"): 1}  # fmt: skip
    lag = parsed_facts([f"The person is carrying the {o}." for o in ("milk", "sugar", "milk")],
                       [holding(o) for o in ("milk", "sugar", "sugar")], INTENTS)  # fmt: skip
    assert person_object_timing(lag) == {"previous": 1}  # before step 2's sugar: milk
    idle = parsed_facts(["The person is idle.", None], [holding("cup")] * 2, INTENTS)
    assert person_object_timing(idle) == {} == person_object_pairs(idle)  # no object named


def _random_state(rng) -> SceneState:
    at: dict[str, list[str]] = {}
    for obj in rng.permutation(OBJECTS)[: rng.integers(0, 8)]:
        at.setdefault(str(rng.choice(DESTINATIONS)), []).append(str(obj))
    activity = str(rng.choice(ACTIVITIES))
    return SceneState(
        t=0.0,
        at_places={p: tuple(sorted(objs)) for p, objs in at.items()},
        person_activity=activity,
        person_object=str(rng.choice(OBJECTS)) if rng.random() < 0.8 else None,
        person_destination=str(rng.choice(DESTINATIONS)) if activity == "carrying" else None,
        robot_object=str(rng.choice(OBJECTS)) if rng.random() < 0.5 else None,
        intent=str(rng.choice(INTENTS)) if rng.random() < 0.6 else None,
    )


def test_every_reference_of_both_families_and_the_oracle_states_exactly_the_true_facts():
    rng = np.random.default_rng(0)
    for _ in range(400):
        state = _random_state(rng)
        texts = (*references(state), *heldout_references(state), oracle_description(state))
        for text in texts:
            assert parse_facts(text, INTENTS) == state_facts(state), text
            assert parse_facts(" ".join(tokenize(text)), INTENTS) == state_facts(state), text


def test_the_held_out_family_says_the_facts_in_other_words():
    state = _random_state(np.random.default_rng(3))
    first, held = set(references(state)), set(heldout_references(state))
    assert len(held) == 5 and not first & held


def test_a_policy_that_does_not_describe_has_no_fact_scores():
    scores = fact_scores([None, None], [STATE, STATE], INTENTS)
    assert (scores.precision, scores.recall, scores.f1) == (None, None, None)
    with pytest.raises(ValueError, match="2 descriptions, 1 states"):
        fact_scores(["a", "b"], [STATE], INTENTS)


def test_a_scene_state_survives_its_json_form():
    assert scene_state_from_json(json.loads(json.dumps(asdict(STATE)))) == STATE
