"""``hri_demo/Collab-v0``: one episode of a task as a gymnasium env.

One ``step`` is one decision interval (default 0.5 s of simulation time). The observation holds
the camera image after the interval and the utterances heard so far; the action is an id of
:mod:`hri_demo.vocab.actions`. ``info`` carries the interval's timeline events. Ground truth
(``env.unwrapped.state``) is for the harness and the oracle only.

Observation options, for RL libraries such as Stable-Baselines3 that take only array spaces:

* ``text="tokens"``: the utterances as a fixed-length ``Box`` of token ids instead of a string.
  The words said so far are split by the project's one tokenization
  (:func:`hri_demo.vocab.text.tokenize`); the most recent ``max_tokens`` of them are kept, in
  order, padded with 0 at the end. A word's id is hashed (:func:`token_id`), not looked up in a
  word list, so it is the same in every process and run, for any word, and adding a task changes
  no id: 1 + BLAKE2b(word) mod (``TOKEN_IDS`` - 1); the shipped tasks' words and the catalogue's
  names get distinct ids (tested).
* ``image=False``: no ``image`` key and no camera render per step (state-only agents; physics
  alone). ``render()`` still renders a frame on demand.
* ``state=True``: adds ``objects``, where each catalogue object is now (:data:`LOCATION_CODES`):
  ground truth, for state-based agents; the learned and rule-based policies never read it.

    gym.make("hri_demo/Collab-v0", task="make_tea", text="tokens", image=False, state=True)
"""

from __future__ import annotations

import hashlib
import string
from dataclasses import asdict, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hri_demo.envs.state import EpisodeConfig, EpisodeState
from hri_demo.scoring.outcomes import Intervention, StepTimes, score_episode
from hri_demo.scoring.splits import SHIFTED
from hri_demo.sim.appearance import RANDOMISED_LOOK_SCALE, draw_shift
from hri_demo.sim.appearance import apply as apply_appearance
from hri_demo.sim.camera import Camera
from hri_demo.tasks.cues import cue_step
from hri_demo.tasks.loader import add_task_file, load_tasks
from hri_demo.vocab.actions import ACTIONS, decode
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS, STORAGE_NAME
from hri_demo.vocab.text import tokenize

UTTERANCE_CHARSET = frozenset(string.ascii_letters + string.digits + string.punctuation + " ")
MAX_UTTERANCE_CHARS = 2000
REWARDS = {"correct": 1.0, "request": 1.0, "too_early": -0.5, "late": -0.5, "wrong": -1.0}
TEXT_MODES = ("raw", "tokens")
TOKEN_IDS = 2**16  # ids 1 .. TOKEN_IDS - 1 are words, 0 pads
MAX_TOKENS = 64  # default token count (the learned model also reads the last 64)
#: ``objects`` codes: 0 not in this episode, 1 held, moving or resting outside every place
#: (``World.location`` None), 2 in storage, then each destination of the catalogue in order
LOCATION_CODES = ("absent", "moving", STORAGE_NAME, *DESTINATIONS)


def utterance_text(utterances) -> str:
    """The words said so far as one string, sentences separated by a space (most recent last)."""
    text = " ".join(u for _, u in utterances)
    text = "".join(ch if ch in UTTERANCE_CHARSET else "?" for ch in text)
    return text[-MAX_UTTERANCE_CHARS:]


def token_id(word: str) -> int:
    """A word's token id: 1 + its 8-byte BLAKE2b digest mod (``TOKEN_IDS`` - 1) (stable across
    processes, unlike Python's salted ``hash``)."""
    digest = hashlib.blake2b(word.encode(), digest_size=8).digest()
    return 1 + int.from_bytes(digest, "big") % (TOKEN_IDS - 1)


def utterance_tokens(utterances, length: int) -> np.ndarray:
    """The last ``length`` words said so far as token ids, in order, 0-padded at the end."""
    words = tokenize(" ".join(u for _, u in utterances))[-length:]
    ids = np.zeros(length, np.int64)
    ids[: len(words)] = [token_id(w) for w in words]
    return ids


class CollabEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        task: str = "make_tea",
        render_mode: str | None = None,
        decision_interval: float = 0.5,
        split: str = "train",
        config: EpisodeConfig | None = None,
        video_fps: float = 0.0,
        text: str = "raw",
        image: bool = True,
        state: bool = False,
        max_tokens: int = MAX_TOKENS,
    ) -> None:
        if str(task).endswith(".toml"):  # a task file anywhere (TaskFileError: one line)
            task = add_task_file(Path(task)).name
        tasks = load_tasks()
        if task not in tasks:
            known = ", ".join(tasks)
            raise ValueError(f"unknown task {task!r}; known: {known}, or a task file's path")
        for flag, value in (("image", image), ("state", state)):
            if not isinstance(value, bool | np.bool_):
                raise ValueError(f"{flag} must be True or False, not {value!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        if text not in TEXT_MODES:
            raise ValueError(f"text must be one of {', '.join(TEXT_MODES)}, not {text!r}")
        if max_tokens < 1:
            raise ValueError(f"max_tokens must be >= 1, not {max_tokens}")
        self.text, self.image, self.with_state, self.max_tokens = text, image, state, max_tokens
        self.task = tasks[task]
        self.render_mode = render_mode
        self.decision_interval = decision_interval
        cue = cue_step(self.task, tasks)
        self.config = replace(config or EpisodeConfig(), split=split, cue_step=cue)
        self.video_fps = video_fps
        self.observation_space = self._observation_space()
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.state: EpisodeState | None = None
        self.frames: list[np.ndarray] = []  # video frames not yet taken by the caller
        self._image: np.ndarray | None = None

    # --- gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if self.state is not None:
            self.state.close()
        self.state = EpisodeState(self.task, self.np_random, self.config)
        self._shift_appearance()
        self.frames = []
        self._event_cursor = 0
        obs = self._observe()
        return obs, self._info([])

    def step(self, action):
        if not self.action_space.contains(action):  # -1 would index a move from the end
            raise ValueError(
                f"action {action!r}: not an integer in 0..{self.action_space.n - 1} (0: none)"
            )
        s = self.state
        move = decode(action)
        outcome = None
        if move is not None and not s.robot.busy:
            if s.open_request(move.object, move.destination) is None:
                outcome = self._outcome_now(move)
            else:
                outcome = "request"
            s.start_intervention(move.object, move.destination)
        self._advance()
        obs = self._observe()
        terminated = s.completed
        truncated = not terminated and s.timed_out
        if terminated or truncated:
            s.finish()
        reward = REWARDS.get(outcome, 0.0)
        return obs, reward, terminated, truncated, self._info([outcome] if outcome else [])

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._image is None:  # no image in the observation: render on demand
            return self.state.world.render().rgb
        return self._image.copy()

    def close(self) -> None:
        if self.state is not None:
            self.state.close()
            self.state = None

    # --- internals ------------------------------------------------------------------------------
    def _observation_space(self) -> spaces.Dict:
        cam = self.config.world.camera
        keys: dict[str, spaces.Space] = {}
        if self.image:
            keys["image"] = spaces.Box(0, 255, (cam.height, cam.width, 3), np.uint8)
        if self.text == "tokens":
            keys["utterances"] = spaces.Box(0, TOKEN_IDS - 1, (self.max_tokens,), np.int64)
        else:
            keys["utterances"] = spaces.Text(
                MAX_UTTERANCE_CHARS, min_length=0, charset=UTTERANCE_CHARSET
            )
        keys["robot_busy"] = spaces.Discrete(2)  # 1 while the robot executes a skill
        if self.with_state:
            keys["objects"] = spaces.MultiDiscrete([len(LOCATION_CODES)] * len(OBJECTS))
        return spaces.Dict(keys)

    def _shift_appearance(self) -> None:
        """Re-colour the scene and move the camera: always on the shifted splits, on a share
        ``randomise_look`` of the others' episodes (wider ranges). Physics is untouched, and the
        visual stream is spawned after the episode state's, so states match the unshifted run."""
        world, cfg = self.state.world, self.config
        self.look_scale = 0.0  # the ranges this episode's look was drawn in (0: not shifted)
        shifted = cfg.split in SHIFTED
        if not shifted and cfg.randomise_look <= 0:
            return
        (visual_rng,) = self.np_random.spawn(1)
        if not shifted and visual_rng.random() >= cfg.randomise_look:
            return
        scale = 1.0 if shifted else RANDOMISED_LOOK_SCALE
        objects, factors = world.objects, cfg.shift_factors
        appearance, camera = draw_shift(visual_rng, objects, world.camera.config, factors, scale)
        apply_appearance(world.sim, appearance)
        world.camera = Camera(world.sim.client, camera)
        self.look_scale = scale

    def _advance(self) -> None:
        s = self.state
        if self.video_fps <= 0:
            s.advance(self.decision_interval)
            return
        n = max(1, round(self.decision_interval * self.video_fps))
        for i in range(n):
            s.advance(self.decision_interval / n)
            if i < n - 1 and not s.completed:
                self.frames.append(s.world.render().rgb)

    def _observe(self) -> dict:
        s, obs = self.state, {}
        if self.image or self.video_fps > 0:
            self._image = s.world.render().rgb
            if self.video_fps > 0:
                self.frames.append(self._image)
        if self.image:
            obs["image"] = self._image
        if self.text == "tokens":
            obs["utterances"] = utterance_tokens(s.utterances, self.max_tokens)
        else:
            obs["utterances"] = utterance_text(s.utterances)
        obs["robot_busy"] = int(s.robot.busy)
        if self.with_state:
            obs["objects"] = self._locations()
        return obs

    def _locations(self) -> np.ndarray:
        """Each catalogue object's :data:`LOCATION_CODES` index now."""
        world, codes = self.state.world, np.zeros(len(OBJECTS), np.int64)
        for i, name in enumerate(OBJECTS):
            if name in world.objects:
                codes[i] = LOCATION_CODES.index(world.location(name) or "moving")
        return codes

    def _outcome_now(self, move) -> str:
        """Outcome of an intervention starting now, from what is known now (SPEC §6)."""
        s = self.state
        times = StepTimes(dict(s.started), dict(s.done), float("inf"))
        new = Intervention(s.time, move.object, move.destination)
        score = score_episode(s.step_specs(), times, [*s.interventions, new])
        return score.interventions[-1].outcome

    def _info(self, outcomes: list[str]) -> dict:
        s = self.state
        new = s.events[self._event_cursor :]
        self._event_cursor = len(s.events)
        return {
            "time": s.time,
            "events": [asdict(e) for e in new],
            "robot_busy": s.robot.busy,
            "intervention_outcomes": outcomes,
        }
