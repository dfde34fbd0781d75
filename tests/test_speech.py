"""Reading speech (hri_demo.model.speech): disfluencies left out, misspellings read."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hri_demo.model.speech import (
    Misspellings,
    one_edit,
    without_disfluencies,
)
from hri_demo.model.vocabulary import Vocabulary
from hri_demo.scoring.noise import CLEAN, FALSE_START_RATE, FILLER_RATE, NoiseRates, noisy_utterance
from hri_demo.tasks.loader import load_tasks

SENTENCES = (
    "I'll boil some water.",
    "Could you put the milk on the right side of the counter, please?",
    "Where did I put the cups?",
    "I'd like a glass of juice.",
    "Something to wipe with.",
    "I feel like a cup of tea.",
)


@pytest.mark.parametrize(
    ("heard", "meant"),
    [
        ("I'll b- I'll boil some water.", "I'll boil some water."),
        ("Where di- Where did the cereal go?", "Where did the cereal go?"),
        ("Or- Orange juice, please.", "Orange juice, please."),
        ("The sp- spoon.", "The spoon."),
        ("um, so, I think I need a cup, you know", "so, I think I need a cup,"),
        ("Milk like goes in next.", "Milk goes in next."),
        ("uh I mean the mug", "the mug"),
        ("um\u2026 the kettle", "the kettle"),  # a pause trailing off in one ellipsis character
    ],
)
def test_disfluencies_are_left_out(heard, meant):
    assert without_disfluencies(heard) == meant


@pytest.mark.parametrize(
    "text",
    [
        "I'd like a glass.",
        "I\u2019d like a glass.",  # a typographic apostrophe, as tokenize reads it
        "I don\u2019t like milk.",
        "I feel like a cup of tea.",
        "It looks like rain.",
        "Re-heat the milk.",
        "Put it on the left - no, the right.",
        "Do you know where the mug is?",
        "",
    ],
)
def test_fluent_speech_is_read_as_said(text):
    assert without_disfluencies(text) == text


def test_no_utterance_of_any_task_file_is_changed(tasks):
    everything = {**tasks, **load_tasks()}
    changed = [
        u
        for task in everything.values()
        for step in task.steps
        for u in (*step.utterances, *step.val_utterances, *step.test_utterances)
        if without_disfluencies(u) != u
    ]
    assert changed == []


def _restored(rates: NoiseRates, n: int = 3000) -> float:
    rng = np.random.default_rng(5)
    texts = [SENTENCES[i % len(SENTENCES)] for i in range(n)]
    noisy = [noisy_utterance(t, rng, rates) for t in texts]
    hit = [(t, u) for t, u in zip(texts, noisy, strict=True) if u != t]
    assert len(hit) > n * 0.1
    return np.mean([without_disfluencies(u) == t for t, u in hit])


def test_every_false_start_of_the_harness_noise_is_repaired():
    assert _restored(NoiseRates(**{**vars(CLEAN), "false_start": FALSE_START_RATE})) == 1.0


def test_the_harness_fillers_are_left_out_unless_like_reads_as_a_word():
    # "like" after "you" or "I'd" is a word of the sentence: those stay ("Could you like put")
    assert _restored(NoiseRates(**{**vars(CLEAN), "filler": FILLER_RATE})) > 0.9


# --- misspellings ----------------------------------------------------------------------------


@pytest.fixture
def vocab():
    return Vocabulary.build(["the water is in the cup", "a spoon and a bowl", "it is on the sink"])


@pytest.mark.parametrize("heard", ["warer", "watr", "watter", "waetr", "wster"])
def test_one_slip_from_a_vocabulary_word_reads_as_it(vocab, heard):
    assert Misspellings(vocab)(heard) == vocab.ids["water"]


def test_a_slip_may_be_read_as_a_place_word(vocab):
    assert Misspellings(vocab)("snik") == vocab.ids["sink"]


def test_a_plural_slip_is_read_through_its_stem(vocab):
    assert "cups" not in vocab.ids
    assert Misspellings(vocab)("cpus") == vocab.ids["cup"]


def test_an_ambiguous_slip_stays_unread():
    vocab = Vocabulary.build(["cat car"])
    assert Misspellings(vocab)("caz") is None  # "cat" or "car"


def test_a_word_english_has_is_no_slip(vocab):
    assert Misspellings(vocab, dictionary=lambda: frozenset({"bowls", "spoons"}))("bowls") is None
    assert Misspellings(vocab)("bowel") == vocab.ids["bowl"]
    assert Misspellings(vocab, dictionary=lambda: frozenset({"bowel"}))("bowel") is None


def test_a_short_word_is_no_slip(vocab):
    assert Misspellings(vocab)("og") is None  # "on" is one edit away, but two letters say little


def test_a_slip_of_a_dictionary_word_outside_the_vocabulary_is_read_by_the_next_reader(vocab):
    then = {"this": vocab.ids["it"]}.get
    assert Misspellings(vocab, lambda: frozenset({"this"}), then)("tthis") == vocab.ids["it"]
    assert Misspellings(vocab, lambda: frozenset({"this"}))("tthis") is None


def test_a_negation_is_not_read_without_it():
    vocab = Vocabulary.build(["i can do it"])
    assert Misspellings(vocab)("cant") is None
    assert Misspellings(vocab)("cam") == vocab.ids["can"]


def test_one_edit_is_every_string_at_distance_one():
    edits = one_edit("ab")
    assert {"a", "b", "ba", "xab", "axb", "abx", "xb", "ax"} <= edits
    assert "ab" not in edits and "abab" not in edits and "" not in edits


def test_a_word_that_is_no_slip_is_read_by_the_next_reader_and_a_slip_never_is(vocab):
    then = {"spon": 99, "bowls": 98}.get
    assert Misspellings(vocab, then=then)("spon") == vocab.ids["spoon"]  # a slip: "spoon"
    assert Misspellings(vocab, lambda: frozenset({"bowls"}), then)("bowls") == 98


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.sampled_from(
            [
                "um",
                "like",
                "you",
                "know",
                "I'd",
                "b-",
                "boil",
                "I'll",
                "the",
                "cup,",
                "mug",
                "-",
                "i",
                "mean",
                "re-heat",
                "x-",
            ]
        ),
        max_size=12,
    )
)
def test_leaving_out_disfluencies_only_ever_leaves_words_out(words):
    kept = without_disfluencies(" ".join(words)).split()
    rest = iter(words)
    assert all(any(w == r for r in rest) for w in kept)  # a subsequence of what was heard
