"""Splits (SPEC §7): disjoint seeds, held-out paraphrases and layouts; when intent is knowable."""

import numpy as np
import pytest

from hri_demo.envs.state import EpisodeConfig, EpisodeState, draw_layout
from hri_demo.scoring.splits import HELD_OUT, SPLITS, clean_split, episode_seed, is_test_layout
from hri_demo.tasks.cues import cue_step


def test_split_seeds_never_overlap():
    """Except a noisy split's with its clean twin's: they are the same episodes on purpose."""
    seeds = {s: {episode_seed(s, i) for i in range(0, 1_000_000, 997)} for s in SPLITS}
    for a in SPLITS:
        for b in SPLITS:
            if clean_split(a) != clean_split(b):
                assert not seeds[a] & seeds[b]
    with pytest.raises(ValueError, match="unknown split"):
        episode_seed("holdout", 0)


def test_test_layouts_are_never_drawn_for_training(tasks):
    task = tasks["make_tea"]
    for split in SPLITS:
        rng = np.random.default_rng(0)
        for _ in range(200):
            layout = list(draw_layout(task, rng, split).values())
            assert is_test_layout(layout) == (split in HELD_OUT)


def _said(tasks, split, seed):
    s = EpisodeState(tasks["make_tea"], np.random.default_rng(seed), EpisodeConfig(split=split))
    try:
        return {text for plan in s.person.plans.values() if (text := plan.utterance)}
    finally:
        s.close()


def test_test_split_says_held_out_paraphrases(tasks):
    train = set().union(*(_said(tasks, "train", seed) for seed in range(5)))
    test = set().union(*(_said(tasks, "test", seed) for seed in range(5)))
    held_out = {u for st in tasks["make_tea"].steps for u in st.test_utterances}
    assert test <= held_out and test
    assert not train & held_out


@pytest.mark.parametrize("split", ["val", "val_shifted"])
def test_val_split_says_its_own_held_out_paraphrases(tasks, split):
    """Val selects models on sentences neither training nor the test split says."""
    val = set().union(*(_said(tasks, split, seed) for seed in range(5)))
    steps = tasks["make_tea"].steps
    own = {u for st in steps for u in st.val_utterances}
    assert val <= own and val
    assert not own & {u for st in steps for u in (*st.utterances, *st.test_utterances)}


def test_cue_steps(tasks):
    assert cue_step(tasks["make_tea"], tasks) == "get_teabag"
    assert cue_step(tasks["make_coffee"], tasks) == "get_coffee"


def test_intent_is_unknown_until_the_cue_starts(tasks):
    config = EpisodeConfig(cue_step="get_teabag")
    s = EpisodeState(tasks["make_tea"], np.random.default_rng(0), config)
    try:
        while "get_teabag" not in s.started:
            assert s.scene_state().intent is None
            s.advance(0.5)
        assert s.scene_state().intent == "making tea"
    finally:
        s.close()
