"""Noisy speech (hri_demo.scoring.noise), the noisy splits, and how the policy reads words."""

import json
import string

import numpy as np
import pytest

from hri_demo.cli.evaluate import main as evaluate
from hri_demo.envs.state import EpisodeConfig, EpisodeState
from hri_demo.policies.learned import CHECKPOINTS, ViLingPolicy
from hri_demo.scoring import noise
from hri_demo.scoring.captions import COCO_METRICS
from hri_demo.scoring.noise import (
    CLEAN,
    FILLERS,
    KEYBOARD_NEIGHBOURS,
    NoiseRates,
    noisy_utterance,
)
from hri_demo.scoring.splits import NOISY_OF, SPLITS, clean_split, episode_seed
from hri_demo.vocab.text import tokenize

SENTENCES = (
    "I'll boil some water.",
    "Could you put the milk on the right side of the counter, please?",
    "Where did I put the cups?",
    "It needs some sweetening.",
    "Something to wipe with.",
    "I fancy something cold!",
)


def _sample(rates: NoiseRates, n: int = 4000, seed: int = 0):
    rng = np.random.default_rng(seed)
    texts = [SENTENCES[i % len(SENTENCES)] for i in range(n)]
    return texts, [noisy_utterance(t, rng, rates) for t in texts]


def _only(**rate) -> NoiseRates:
    return NoiseRates(**{**vars(CLEAN), **rate})


def test_the_same_seed_gives_the_same_noisy_text_and_another_seed_other_text():
    assert _sample(NoiseRates(), 300, seed=1) == _sample(NoiseRates(), 300, seed=1)
    assert _sample(NoiseRates(), 300, seed=1)[1] != _sample(NoiseRates(), 300, seed=2)[1]


def test_no_noise_leaves_every_utterance_as_it_was():
    texts, noisy = _sample(CLEAN, 200)
    assert noisy == texts


def _eligible_words(texts):
    return [w for t in texts for w in t.split() if sum(c.isalpha() for c in w) >= 3]


def _word_pairs(rates: NoiseRates):
    """(clean, noisy) word pairs of eligible words; only letter noise keeps the word count."""
    texts, noisy = _sample(rates)
    pairs = [
        (a, b)
        for t, u in zip(texts, noisy, strict=True)
        for a, b in zip(t.split(), u.split(), strict=True)
    ]
    return [(a, b) for a, b in pairs if sum(c.isalpha() for c in a) >= noise.MIN_LETTERS]


def _one_substitution(a: str, b: str) -> bool:
    diff = [(x, y) for x, y in zip(a, b, strict=True) if x != y]
    return len(diff) == 1 and diff[0][1].lower() in KEYBOARD_NEIGHBOURS[diff[0][0].lower()]


@pytest.mark.parametrize(
    ("kind", "rate", "changed"),
    [
        ("typo", noise.TYPO_RATE, lambda a, b: len(a) == len(b) and _one_substitution(a, b)),
        ("drop", noise.DROP_RATE, lambda a, b: len(b) == len(a) - 1),
        ("double", noise.DOUBLE_RATE, lambda a, b: len(b) == len(a) + 1),
    ],
)
def test_letter_noise_hits_words_at_its_documented_rate(kind, rate, changed):
    pairs = _word_pairs(_only(**{kind: rate}))
    assert len(pairs) > 15_000
    hit = [changed(a, b) for a, b in pairs]
    assert all(h == (a != b) for h, (a, b) in zip(hit, pairs, strict=True))  # no other change
    assert abs(np.mean(hit) - rate) < 0.01


def test_fillers_come_before_words_at_their_documented_rate():
    texts, noisy = _sample(_only(filler=noise.FILLER_RATE))
    words = sum(len(t.split()) for t in texts)
    added = sum(len(u.split()) - len(t.split()) for t, u in zip(texts, noisy, strict=True))
    fillers = sum(sum(u.count(f"{f} ") for f in FILLERS if " " in f) for u in noisy)
    assert abs((added - fillers) / words - noise.FILLER_RATE) < 0.01  # "you know" is two words


def test_false_starts_open_utterances_at_their_documented_rate():
    texts, noisy = _sample(_only(false_start=noise.FALSE_START_RATE))
    starts = [u != t for t, u in zip(texts, noisy, strict=True)]
    assert abs(np.mean(starts) - noise.FALSE_START_RATE) < 0.02
    for t, u in zip(texts, noisy, strict=True):
        if u != t:
            head, rest = u.split("- ", 1)
            assert rest == t and t.startswith(head) and 1 <= len(head.split()[-1]) <= 2


@pytest.mark.parametrize(
    ("kind", "rate", "changed"),
    [
        ("lowercase", noise.LOWERCASE_RATE, lambda t, u: u == t.lower()),
        ("punctuation_drop", noise.PUNCTUATION_DROP_RATE, lambda t, u: not set(u) & set("?.!,")),
    ],
)
def test_casing_and_punctuation_change_at_their_documented_rates(kind, rate, changed):
    texts, noisy = _sample(_only(**{kind: rate}))
    assert all(u == t or changed(t, u) for t, u in zip(texts, noisy, strict=True))
    assert abs(np.mean([u != t for t, u in zip(texts, noisy, strict=True)]) - rate) < 0.025


def test_the_keyboard_neighbours_are_symmetric_and_cover_every_letter():
    assert set(KEYBOARD_NEIGHBOURS) == set(string.ascii_lowercase)
    for key, near in KEYBOARD_NEIGHBOURS.items():
        assert near and key not in near
        assert all(key in KEYBOARD_NEIGHBOURS[n] for n in near)
    assert set(KEYBOARD_NEIGHBOURS["s"]) == set("adewxz")


def test_rates_outside_zero_to_one_are_refused():
    with pytest.raises(ValueError, match="NoiseRates.typo"):
        NoiseRates(typo=1.5)


# --- the noisy splits ------------------------------------------------------------------------


def test_noisy_splits_run_their_clean_twins_episodes():
    assert set(NOISY_OF) <= set(SPLITS)
    for noisy, clean in NOISY_OF.items():
        assert clean_split(noisy) == clean
        assert episode_seed(noisy, 7) == episode_seed(clean, 7)


def _episode(tasks, split, seed):
    s = EpisodeState(tasks["make_coffee"], np.random.default_rng(seed), EpisodeConfig(split=split))
    try:
        slots = {o: s.world.location(o) for o in s.world.objects}
        return slots, s.person.plans
    finally:
        s.close()


def test_the_noisy_split_has_the_same_layout_and_plans_with_other_words(tasks):
    changed = 0
    for seed in range(4):
        slots, plans = _episode(tasks, "test", seed)
        noisy_slots, noisy_plans = _episode(tasks, "test_noisy", seed)
        assert noisy_slots == slots
        for step, plan in plans.items():
            other = noisy_plans[step]
            assert (other.pause_s, other.hand_speed, other.walk_speed) == (
                plan.pause_s,
                plan.hand_speed,
                plan.walk_speed,
            )
            assert (other.utterance is None) == (plan.utterance is None)  # a request stays one
            changed += other.utterance != plan.utterance
    assert changed


def test_evaluate_runs_on_the_noisy_test_split_and_reports_its_f1_drop(tmp_path):
    argv = ["--tasks", "make_tea", "--policies", "oracle", "--seeds", "0", "--workers", "1"]
    assert evaluate([*argv, "--split", "test,test_noisy", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    clean, noisy = summary["test"]["oracle"], summary["test_noisy"]["oracle"]
    assert noisy["f1_clean"] == clean["f1"] and noisy["f1_drop"] == clean["f1"] - noisy["f1"]
    # the oracle reads no words and says every fact right, in both reference families' terms
    assert noisy["f1"] == clean["f1"] and noisy["fact_f1"] == clean["fact_f1"] == 1.0
    for family in ("training_family", "heldout_family"):
        scores = noisy[family]
        assert set(scores["ceiling"]) == set(COCO_METRICS)
        assert 0 < scores["bleu4"] < 1 and 0 < scores["ceiling"]["bleu4"] < 1
    assert noisy["bleu4"] == noisy["training_family"]["bleu4"]  # the rows' BLEU: family one
    assert "f1_clean" not in clean
    markdown = (tmp_path / "summary.md").read_text()
    assert "oracle, heldout family" in markdown and "F1 drop" in markdown


# --- reading words: no antonym or near miss merged ---------------------------------------------

#: Pairs that must never be read as one word (the first is outside the vocabulary; each of them
#: is merged by the nearest-word reading without its guard)
NOT_THE_SAME = [
    ("cold", "heat"),
    ("chilly", "heat"),
    ("cold", "hot"),
    ("later", "now"),
    ("can't", "can"),
    ("without", "with"),
    ("brew", "coffee"),
    ("gone", "left"),
]
#: In-vocabulary pairs whose words must keep their own ids.
DIFFERENT_WORDS = [("left", "right"), ("coffee", "tea"), ("cup", "mug"), ("now", "first")]
#: (sentence, word its reading must not contain)
SENTENCES_NOT_MERGED = [
    ("I fancy something cold.", "heat"),
    ("I think I will brew some tea.", "coffee"),
    ("I'll want a drink later.", "now"),
    ("Where has my mug gone?", "left"),
    ("I can't eat it without a spoon.", "with"),
]


@pytest.fixture(scope="module")
def shipped_reading():
    """The shipped checkpoint's vocabulary and near-word reading, as the learned policy has them."""
    policy = ViLingPolicy(CHECKPOINTS["vilingmmt"])
    return policy.vocab, policy.read


@pytest.mark.parametrize(("word", "other"), NOT_THE_SAME)
def test_the_policy_never_reads_a_word_as_its_opposite_or_a_near_miss(shipped_reading, word, other):
    vocab, read = shipped_reading
    assert word not in vocab.ids
    assert read(word) != read(other) or read(word) == [vocab.ids["<unk>"]]


@pytest.mark.parametrize(("a", "b"), DIFFERENT_WORDS)
def test_words_in_the_vocabulary_keep_their_own_ids(shipped_reading, a, b):
    vocab, read = shipped_reading
    assert read(a) == [vocab.ids[a]] and read(b) == [vocab.ids[b]]


@pytest.mark.parametrize(("sentence", "absent"), SENTENCES_NOT_MERGED)
def test_a_sentence_is_not_read_with_the_opposite_word(shipped_reading, sentence, absent):
    vocab, read = shipped_reading
    assert vocab.ids[absent] not in read(sentence)


def test_near_words_still_read_real_synonyms(shipped_reading):
    vocab, read = shipped_reading
    for word, near in (("caffeine", "coffee"), ("espresso", "coffee"), ("cornflakes", "cereal")):
        assert read(word) == [vocab.ids[near]]


def _slips(word: str) -> list[str]:
    """Every way the harness noise changes one letter of ``word``: a keyboard neighbour for a
    letter, a letter left out, a letter doubled."""
    out = set()
    for i, ch in enumerate(word):
        out |= {word[:i] + c + word[i + 1 :] for c in KEYBOARD_NEIGHBOURS.get(ch, "")}
        out |= {word[:i] + word[i + 1 :], word[: i + 1] + ch + word[i + 1 :]}
    return sorted(out - {word})


@pytest.mark.parametrize(("word", "other"), NOT_THE_SAME)
def test_no_slip_of_a_word_is_read_as_its_opposite_or_a_near_miss(shipped_reading, word, other):
    vocab, read = shipped_reading
    unk = [vocab.ids["<unk>"]]
    slips = [w for w in _slips(word) if tokenize(w) != tokenize(other)]  # "can'" is "can"
    assert len(slips) > 15
    assert [w for w in slips if read(w) == read(other) and read(w) != unk] == []


@pytest.mark.parametrize(
    ("heard", "meant"),
    [
        ("Where did I put the cpus?", "Where did I put the cups?"),
        ("um, so, I think I need a cup, you know", "So I think I need a cup."),
        ("I'll b- I'll boil some water", "I'll boil some water."),
        ("Coud you put the mlik on the rihgt side?", "Could you put the milk on the right side?"),
        ("i fancy smething cold", "I fancy something cold."),
    ],
)
def test_noisy_speech_is_read_as_the_clean_words(shipped_reading, heard, meant):
    _, read = shipped_reading
    assert read(heard) == read(meant)


def test_without_the_speech_rules_the_noisy_words_read_otherwise():
    plain = ViLingPolicy(CHECKPOINTS["vilingmmt"], clean_speech=False, typo_words=False)
    assert plain.read("Where did I put the cpus?") != plain.read("Where did I put the cups?")
    assert plain.read("I'll b- I'll boil some water") != plain.read("I'll boil some water.")
