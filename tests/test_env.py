"""The gymnasium env: API checks over the task registry, determinism, independent worlds."""

import re
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hri_demo  # noqa: F401  (registers the env)
from hri_demo.harness.episode import run_episode
from hri_demo.tasks.loader import TASK_FILES_VAR, task_names
from hri_demo.vocab.actions import ACTIONS, Move, decode, encode
from hri_demo.vocab.paths import ROOT

TASK_NAMES = task_names()


@pytest.mark.parametrize("task", TASK_NAMES, ids=TASK_NAMES)
def test_check_env_passes(task):
    env = gym.make("hri_demo/Collab-v0", task=task)
    try:
        check_env(env.unwrapped, skip_render_check=False)
    finally:
        env.close()


@pytest.mark.parametrize(
    "options",
    [{"text": "tokens"}, {"text": "tokens", "image": False, "state": True}],
    ids=["tokens", "state-only"],
)
def test_check_env_passes_with_the_rl_observation_options(options):
    env = gym.make("hri_demo/Collab-v0", task="make_toast", **options)
    try:
        check_env(env.unwrapped, skip_render_check=False)
    finally:
        env.close()


def test_actions_round_trip():
    assert decode(0) is None and encode(None) == 0
    for i, move in enumerate(ACTIONS):
        assert encode(move) == i
    with pytest.raises(ValueError, match="skill vocabulary"):
        encode(Move("teapot", "stove"))


def test_unknown_task_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown task 'teapot'.*or a task file's path"):
        gym.make("hri_demo/Collab-v0", task="teapot")


@pytest.mark.parametrize("flag", ["image", "state"])
def test_an_observation_flag_must_be_a_bool(flag):
    with pytest.raises(ValueError, match=f"{flag} must be True or False, not 'no'"):
        gym.make("hri_demo/Collab-v0", task="make_tea", **{flag: "no"})


def test_an_action_outside_the_space_is_refused_before_anything_moves():
    """-1 once indexed the last move from the end (a real, wrong move); 2.5 and "3" were taken."""
    env = gym.make("hri_demo/Collab-v0", task="make_tea", image=False)
    try:
        env.reset(seed=0)
        before = env.unwrapped.state.time
        last = len(ACTIONS) - 1
        for action in (-1, len(ACTIONS), 2.5, "3", None, np.array([1])):
            with pytest.raises(ValueError, match=rf"not an integer in 0\.\.{last} \(0: none\)"):
                env.step(action)
        assert env.unwrapped.state.time == before
        for action in (0, np.int64(0), np.array(0)):  # what agents and SB3 pass
            env.step(action)
    finally:
        env.close()


def test_a_task_file_anywhere_runs_by_its_path(tmp_path, monkeypatch):
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the file added to the registry: undone after
    path = tmp_path / "tea_again.toml"
    text = (ROOT / "tasks" / "make_tea.toml").read_text()
    path.write_text(text.replace('name = "make_tea"', 'name = "tea_again"', 1))
    env = gym.make("hri_demo/Collab-v0", task=str(path), image=False)
    try:
        env.reset(seed=0)
        assert env.unwrapped.task.name == "tea_again"
    finally:
        env.close()


def _rollout(env, actions):
    obs, _ = env.reset(seed=7)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return out


def test_same_seed_same_observations_side_by_side():
    a = gym.make("hri_demo/Collab-v0", task="make_tea").unwrapped
    b = gym.make("hri_demo/Collab-v0", task="make_tea").unwrapped
    cup = encode(Move("cup", "counter_left"))
    actions = [0] * 6 + [cup] + [0] * 8
    try:
        obs_a, obs_b = _rollout(a, actions), _rollout(b, actions)
    finally:
        a.close()
        b.close()
    for x, y in zip(obs_a, obs_b, strict=True):
        assert np.array_equal(x["image"], y["image"])
        assert x["utterances"] == y["utterances"]


def test_different_seeds_differ():
    env = gym.make("hri_demo/Collab-v0", task="make_tea").unwrapped
    try:
        first = _rollout(env, [0] * 12)[-1]
        env.reset(seed=8)
        for _ in range(12):
            second, *_ = env.step(0)
    finally:
        env.close()
    assert not np.array_equal(first["image"], second["image"])


def test_same_seed_same_episode_json():
    one = run_episode("make_tea", "oracle", seed=3).record
    two = run_episode("make_tea", "oracle", seed=3).record
    assert one == two


def test_two_worlds_in_one_process_do_not_interfere():
    """Interleaving two episodes step by step gives what each gives alone."""
    alone = gym.make("hri_demo/Collab-v0", task="make_coffee").unwrapped
    ref = _rollout(alone, [0] * 10)
    alone.close()
    a = gym.make("hri_demo/Collab-v0", task="make_coffee").unwrapped
    b = gym.make("hri_demo/Collab-v0", task="set_table").unwrapped
    a.reset(seed=7)
    b.reset(seed=1)
    try:
        for i in range(10):
            obs_a, *_ = a.step(0)
            b.step(encode(Move("plate", "tray")) if i == 0 else 0)
            assert np.array_equal(obs_a["image"], ref[i + 1]["image"])
    finally:
        a.close()
        b.close()


def test_the_readme_snippet_prints_nothing_on_stderr():
    """pybullet prints a build-time banner when imported; ``hri_demo.sim`` holds it back."""
    readme = (ROOT / "README.md").read_text()
    snippet = re.search(r"```python\n(import gymnasium.*?)```", readme, re.DOTALL).group(1)
    done = subprocess.run([sys.executable, "-c", snippet], capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr
