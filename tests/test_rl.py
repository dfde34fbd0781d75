"""The env as RL libraries take it: token ids for the words, no frames for state-only agents,
Stable-Baselines3's own checker, vector envs, and the PPO example."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from helpers import write_renamed

import hri_demo  # noqa: F401  (registers the env)
from hri_demo.envs.collab import LOCATION_CODES, TOKEN_IDS, token_id, utterance_tokens
from hri_demo.sim.world import World
from hri_demo.tasks.loader import TASK_FILES_VAR, load_tasks, task_names
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS
from hri_demo.vocab.text import tokenize

TASK_NAMES = task_names()
EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "ppo.py"
ENV_ID = "hri_demo:hri_demo/Collab-v0"  # importing hri_demo first: a fresh worker process knows it
STATE_ONLY = {"text": "tokens", "image": False, "state": True}


def _example():
    spec = importlib.util.spec_from_file_location("ppo_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_token_ids_are_the_projects_tokens_hashed_in_order_and_zero_padded():
    said = [(1.0, "I'll boil some water."), (4.5, "Now the tea_bag, please!")]
    words = tokenize("I'll boil some water. Now the tea_bag, please!")
    ids = utterance_tokens(said, 12)
    assert ids.tolist() == [token_id(w) for w in words] + [0] * (12 - len(words))
    assert all(1 <= i < TOKEN_IDS for i in ids[: len(words)])


def test_token_ids_keep_the_most_recent_words_when_too_many_were_said():
    said = [(0.0, "one two three"), (1.0, "four five")]
    assert utterance_tokens(said, 2).tolist() == [token_id("four"), token_id("five")]


def test_the_shipped_words_and_catalogue_names_get_distinct_token_ids():
    words = set()
    for task in load_tasks().values():
        for step in task.steps:
            for text in (*step.utterances, *step.val_utterances, *step.test_utterances):
                words.update(tokenize(text))
    for name in (*OBJECTS, *DESTINATIONS):
        words.update(tokenize(name))
    ids = {token_id(w) for w in words}
    assert len(ids) == len(words)


@pytest.mark.parametrize("task", TASK_NAMES, ids=TASK_NAMES)
def test_stable_baselines3_check_env_passes_with_token_text(task):
    env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make("hri_demo/Collab-v0", task=task, text="tokens")
    try:
        env_checker.check_env(env)
    finally:
        env.close()


def test_stable_baselines3_check_env_passes_state_only():
    env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make("hri_demo/Collab-v0", task="make_tea", **STATE_ONLY)
    try:
        env_checker.check_env(env)
    finally:
        env.close()


def test_without_the_image_no_frame_is_rendered_and_the_rest_is_the_same(monkeypatch):
    with_image = gym.make("hri_demo/Collab-v0", task="make_tea", text="tokens", state=True)
    seen = [with_image.reset(seed=0)[0]] + [with_image.step(0)[0] for _ in range(14)]
    with_image.close()
    renders = []
    original = World.render
    monkeypatch.setattr(World, "render", lambda self, **kw: renders.append(1) or original(self))
    env = gym.make("hri_demo/Collab-v0", task="make_tea", **STATE_ONLY)
    got = [env.reset(seed=0)[0]] + [env.step(0)[0] for _ in range(14)]
    env.close()
    assert not renders
    for a, b in zip(seen, got, strict=True):
        assert "image" not in b and a.keys() - b.keys() == {"image"}
        assert all(np.array_equal(a[k], b[k]) for k in b)
    assert seen[-1]["utterances"].any()  # the person has said something by then


def test_objects_say_where_each_catalogue_object_is():
    env = gym.make("hri_demo/Collab-v0", task="make_tea", **STATE_ONLY)
    obs, _ = env.reset(seed=0)
    task = env.unwrapped.task
    env.close()
    codes = dict(zip(OBJECTS, (LOCATION_CODES[c] for c in obs["objects"]), strict=True))
    in_episode = {*task.objects, *task.distractors}
    assert {o for o, c in codes.items() if c == "storage"} == in_episode
    assert all(c == "absent" for o, c in codes.items() if o not in in_episode)


def test_a_bad_text_option_is_a_clear_error():
    with pytest.raises(ValueError, match="text must be one of raw, tokens"):
        gym.make("hri_demo/Collab-v0", task="make_tea", text="bytes")


def test_make_vec_sync_steps_two_envs():
    envs = gym.make_vec(
        "hri_demo/Collab-v0", num_envs=2, vectorization_mode="sync", task="make_tea", **STATE_ONLY
    )
    try:
        obs, _ = envs.reset(seed=[0, 1])
        for _ in range(3):
            obs, reward, terminated, truncated, _ = envs.step(np.zeros(2, np.int64))
    finally:
        envs.close()
    assert obs["utterances"].shape == (2, 64) and obs["objects"].shape == (2, len(OBJECTS))
    assert reward.shape == (2,) and not terminated.any() and not truncated.any()


def test_stable_baselines3_subproc_vec_env_steps_two_envs():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    kwargs = {"task": "pour_juice", "text": "tokens"}
    envs = make_vec_env(ENV_ID, 2, seed=0, env_kwargs=kwargs, vec_env_cls=SubprocVecEnv)
    try:
        obs = envs.reset()
        for _ in range(3):
            obs, reward, done, _ = envs.step(np.zeros(2, np.int64))
    finally:
        envs.close()
    assert obs["image"].shape == (2, 128, 128, 3) and obs["utterances"].shape == (2, 64)
    assert reward.shape == (2,) and not done.any()
    assert not np.array_equal(obs["image"][0], obs["image"][1])  # seeds 0 and 1


def test_the_ppo_example_trains_and_saves_an_agent(tmp_path):
    ppo = pytest.importorskip("stable_baselines3").PPO
    argv = ["--steps", "64", "--n-steps", "32", "--envs", "2", "--obs", "state"]
    assert _example().main([*argv, "--out", str(tmp_path)]) == 0
    agent = ppo.load(tmp_path / "ppo.zip", device="cpu")
    assert agent.num_timesteps == 64
    assert (tmp_path / "progress.csv").exists()


def test_the_ppo_example_takes_a_task_file_anywhere_or_names_the_bad_one(
    tmp_path, capsys, monkeypatch
):
    pytest.importorskip("stable_baselines3")
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the file added to the registry: undone after
    task = write_renamed(tmp_path, "make_tea", "brew_tea")
    argv = ["--steps", "8", "--n-steps", "4", "--envs", "2", "--obs", "state", "--task", str(task)]
    assert _example().main([*argv, "--out", str(tmp_path / "ppo")]) == 0  # envs in 2 workers
    assert "trained PPO on brew_tea" in capsys.readouterr().out
    task.write_text('name = "brew_tea"\nsteps = 3\n')
    with pytest.raises(SystemExit):
        _example().main([*argv, "--out", str(tmp_path / "again")])
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: argument --task: ") and "brew_tea.toml" in err, err
    assert len(err.splitlines()) == 1 and not (tmp_path / "again").exists()


@pytest.mark.slow
def test_the_ppo_example_trains_for_a_few_thousand_steps_and_finishes_episodes(tmp_path):
    ppo = pytest.importorskip("stable_baselines3").PPO
    argv = ["--steps", "2048", "--n-steps", "256", "--envs", "2", "--obs", "state"]
    assert _example().main([*argv, "--out", str(tmp_path)]) == 0
    agent = ppo.load(tmp_path / "ppo.zip", device="cpu")
    assert agent.num_timesteps == 2048
    episodes, mean = _example().mean_return(tmp_path)
    assert episodes >= 2 and mean is not None


def test_the_ppo_example_without_stable_baselines3_names_the_extra(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import fails
    with pytest.raises(SystemExit):
        _example().main(["--out", str(tmp_path)])
    assert capsys.readouterr().err.strip() == (
        "error: examples/ppo.py needs Stable-Baselines3: pip install -e '.[rl]'"
    )
