"""Caption scores (hri_demo.scoring.captions): tokenization, corpus BLEU, intent accuracy."""

from __future__ import annotations

import random

import pytest
from nltk.translate.bleu_score import SmoothingFunction, corpus_bleu

from hri_demo.scoring.captions import (
    BLEU_WEIGHTS,
    CaptionScores,
    caption_scores,
    corpus_bleu_scores,
    intent_accuracy,
    normalize_intent,
)
from hri_demo.scoring.descriptions import SceneState, oracle_description, references
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS
from hri_demo.vocab.text import NEUTRAL_INTENT, tokenize

KEYS = ("bleu1", "bleu2", "bleu3", "bleu4")


@pytest.mark.parametrize(
    ("text", "tokens"),
    [
        ("The kettle is on the stove.", ["the", "kettle", "is", "on", "the", "stove"]),
        (
            "Put the coffee_jar on counter_left!",
            ["put", "the", "coffee", "jar", "on", "counter", "left"],
        ),
        ("a well-known, half-full cup", ["a", "well", "known", "half", "full", "cup"]),
        ("The person's cup", ["the", "person's", "cup"]),
        ("The person\u2019s cup", ["the", "person's", "cup"]),
        ("'quoted' words' and 'tea'", ["quoted", "words", "and", "tea"]),
        ("MAKING Tea", ["making", "tea"]),
        ("it's 2 o'clock: (really?) yes;no", ["it's", "2", "o'clock", "really", "yes", "no"]),
        ("  spaces\tand\nnewlines  ", ["spaces", "and", "newlines"]),
        ("'' - _ ...", []),
        ("", []),
    ],
)
def test_tokenize(text, tokens):
    assert tokenize(text) == tokens


# --- BLEU ----------------------------------------------------------------------------------------

CANDIDATES = [
    "The kettle is on the stove and the person reaches for the cup.",
    "A mug sits on the tray; the robot moves the sugar.",
    "The counter is empty.",
]
REFERENCES = [
    [
        "The kettle is on the stove. The person is reaching for the cup.",
        "On the stove there is the kettle; the person reaches for the cup.",
        "The person grabs the cup while the kettle sits on the stove.",
    ],
    [
        "The mug is on the tray and the robot is moving the sugar.",
        "On the tray there is the mug, and the robot handles the sugar.",
    ],
    ["There is nothing on the counter.", "The counter is empty.", "No objects are in view."],
]


def _direct(candidates, references, weights):
    return corpus_bleu(
        [[tokenize(r) for r in refs] for refs in references],
        [tokenize(c) for c in candidates],
        weights=weights,
        smoothing_function=SmoothingFunction().method1,
    )


def test_bleu_agrees_exactly_with_nltk():
    scores = corpus_bleu_scores(CANDIDATES, REFERENCES)
    assert set(scores) == set(KEYS)
    expected = {
        "bleu1": (1, 0, 0, 0),
        "bleu2": (0.5, 0.5, 0, 0),
        "bleu3": (1 / 3, 1 / 3, 1 / 3),
        "bleu4": (0.25, 0.25, 0.25, 0.25),
    }
    for key, weights in expected.items():
        assert scores[key] == _direct(CANDIDATES, REFERENCES, weights)
        assert 0.0 < scores[key] < 1.0
    assert scores["bleu1"] >= scores["bleu2"] >= scores["bleu3"] >= scores["bleu4"]
    assert BLEU_WEIGHTS["bleu3"] == (1 / 3,) * 3


def test_bleu_is_corpus_level_not_a_mean_of_sentences():
    scores = corpus_bleu_scores(CANDIDATES, REFERENCES)
    singles = [
        corpus_bleu_scores([c], [r])["bleu4"] for c, r in zip(CANDIDATES, REFERENCES, strict=True)
    ]
    assert scores["bleu4"] != pytest.approx(sum(singles) / len(singles))


def test_candidate_equal_to_a_reference_scores_one():
    for i, refs in enumerate(REFERENCES):
        for ref in refs:
            scores = corpus_bleu_scores([ref], [refs])
            assert all(scores[k] == pytest.approx(1.0) for k in KEYS), (i, ref, scores)
    # case and punctuation do not matter: they go in tokenization
    scores = corpus_bleu_scores(["the COUNTER, is empty"], [["The counter is empty."]])
    assert all(scores[k] == pytest.approx(1.0) for k in KEYS)


def test_smoothing_keeps_bleu4_above_zero_without_4gram_matches():
    cand = ["the kettle stove the cup tray"]
    refs = [["the kettle is on the stove and the cup on the tray"]]
    scores = corpus_bleu_scores(cand, refs)
    assert scores["bleu1"] > 0
    assert 0 < scores["bleu4"] < scores["bleu1"]
    with pytest.warns(UserWarning):  # NLTK warns that unsmoothed BLEU is 0
        unsmoothed = corpus_bleu([[tokenize(refs[0][0])]], [tokenize(cand[0])])
    assert unsmoothed == pytest.approx(0.0, abs=1e-12)


def test_bleu_without_descriptions_is_none():
    assert corpus_bleu_scores([None, None], REFERENCES[:2]) == dict.fromkeys(KEYS)
    assert corpus_bleu_scores([], []) == dict.fromkeys(KEYS)


def test_bleu_rejects_bad_input():
    with pytest.raises(ValueError, match="None"):
        corpus_bleu_scores([CANDIDATES[0], None], REFERENCES[:2])
    with pytest.raises(ValueError, match="reference"):
        corpus_bleu_scores(CANDIDATES, REFERENCES[:2])
    with pytest.raises(ValueError, match="step 0"):
        corpus_bleu_scores([CANDIDATES[0]], [[]])
    with pytest.raises(ValueError, match="step 0"):
        corpus_bleu_scores([CANDIDATES[0]], ["a bare string is not a list of references"])


def test_bleu_of_no_words_is_zero_not_none():
    scores = corpus_bleu_scores(["", "..."], REFERENCES[:2])
    assert scores == dict.fromkeys(KEYS, 0.0)


def _state(rng: random.Random) -> SceneState:
    objects = list(OBJECTS)
    rng.shuffle(objects)
    at_places = {}
    for place in DESTINATIONS:
        k = rng.choice((0, 1, 2))
        if k:
            at_places[place], objects = tuple(sorted(objects[:k])), objects[k:]
    activity = rng.choice(("idle", "reaching", "carrying", "waiting"))
    return SceneState(
        t=0.0,
        at_places=at_places,
        person_activity=activity,
        person_object=None if activity == "idle" else objects[0],
        person_destination=rng.choice(DESTINATIONS) if activity == "carrying" else None,
        robot_object=rng.choice((None, objects[1])),
        intent=rng.choice((None, "making tea", "setting the table")),
    )


def test_oracle_descriptions_score_high_but_not_perfect():
    states = [_state(random.Random(seed)) for seed in range(100)]
    scores = corpus_bleu_scores(
        [oracle_description(s) for s in states], [references(s) for s in states]
    )
    assert 0.7 < scores["bleu4"] < 1.0
    assert scores["bleu1"] > scores["bleu4"]


# --- intent --------------------------------------------------------------------------------------


def test_intent_accuracy_counts_matching_steps():
    truth = [None, None, "making tea", "making tea"]
    assert intent_accuracy(["", "", "making tea", "making tea"], truth) == 1.0
    assert intent_accuracy(["", "making tea", "making tea", "making coffee"], truth) == 0.5
    assert intent_accuracy(["making coffee"] * 4, truth) == 0.0


def test_not_known_spellings_are_equivalent():
    truth = [None, "", NEUTRAL_INTENT, "making tea"]
    predicted = [NEUTRAL_INTENT, "", "", "The person is making tea."]
    assert intent_accuracy(predicted, truth) == 1.0
    assert normalize_intent(None) is None
    assert normalize_intent("") is None
    assert normalize_intent(NEUTRAL_INTENT.upper()) is None
    assert normalize_intent("Making  Tea!") == ("making", "tea")
    assert normalize_intent("the person is making tea") == ("making", "tea")


def test_intent_accuracy_without_intents_is_none():
    assert intent_accuracy(None, ["making tea", None]) is None
    assert intent_accuracy([None, None], ["making tea", None]) is None
    assert intent_accuracy([], []) is None


def test_intent_accuracy_rejects_bad_input():
    with pytest.raises(ValueError, match="None"):
        intent_accuracy([None, "making tea"], ["making tea", "making tea"])
    with pytest.raises(ValueError, match="predictions"):
        intent_accuracy(["making tea"], ["making tea", None])


def test_caption_scores_bundle():
    scores = caption_scores(
        CANDIDATES, REFERENCES, ["", "making tea", ""], [None, "making tea", "x"]
    )
    assert isinstance(scores, CaptionScores)
    assert scores.n == 3
    direct = corpus_bleu_scores(CANDIDATES, REFERENCES)
    assert (scores.bleu1, scores.bleu2, scores.bleu3, scores.bleu4) == tuple(
        direct[k] for k in KEYS
    )
    assert scores.intent_accuracy == pytest.approx(2 / 3)
    silent = caption_scores([None] * 3, REFERENCES, None, [None] * 3)
    assert silent == CaptionScores(None, None, None, None, None, 3)
