"""Record training data from the simulator: one episode -> frames and per-step records.

At every decision step of an episode the generator records the camera frame (JPEG), the
ground-truth boxes of the visible objects and the person (segmentation mask), the utterances
so far, the five reference descriptions, the intent ("" while it cannot be known yet), the
target suggestion (the oracle's choice at that moment, or None) and the classes visible in the
frame (from which co-occurrence counts are built). The robot meanwhile follows a behaviour of
the mix in :mod:`hri_demo.data.behaviours`. Everything flows from the episode seed.

Files per episode, under ``OUT/SPLIT/episodes/``: ``TASK-INDEX.json`` (meta and records) and
``TASK-INDEX.frames.npz`` (the JPEG bytes of all frames concatenated, with offsets).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from hri_demo.data.behaviours import Behaviour, draw_behaviour, draw_learner, learner_policy
from hri_demo.data.boxes import boxes_from_mask, detection_classes
from hri_demo.envs.collab import CollabEnv
from hri_demo.envs.state import EpisodeConfig
from hri_demo.policies.simple import OraclePolicy
from hri_demo.scoring.descriptions import references
from hri_demo.scoring.splits import episode_seed
from hri_demo.vocab.actions import encode

# 2: the robot re-grasps an object that slipped, and objects fallen off the counter go back to
# storage (episodes without a slip or a fall are as version 1 wrote them); 3: an object at rest
# where neither the robot nor the person can pick it up goes back to storage, and the robot's
# reach has an inner limit (episodes without such a drop are as version 2 wrote them); 4: the
# oracle teacher takes the first open step in task order, not the last (targets and the robot's
# behaviour change); 5: each record also says which object the robot's current move handles
# (``robot_object``, None while idle: what the policy knows of its own move; all else as 4 wrote);
# 7 (6 named a reverted experiment's data, commit ec563d9): an object at rest off its slot, in
# storage or outside every place, beyond the person's arm goes back to its slot (episodes without
# such a push are as 5 wrote them: 1 of data7's 240 and 2 of data8's 64 learner episodes);
# 8: the robot's pick aims again at an object that moved during its approach (episodes in which
# none did are as 7 wrote them); 9: and after a grasp that closed on nothing because the object
# moved (knocked over or aside by the fingers; episodes without such a grasp are as 8 wrote them)
GENERATOR_VERSION = "10"
DATA_STREAM = 3  # spawn key of the behaviour's random stream under the episode seed
JPEG_QUALITY = 95


@dataclass(frozen=True)
class Learner:
    """A trained policy that drives the robot in a share of the ``oracle`` episodes; ``only``:
    the folder holds those episodes alone (a DAgger round's new data, ``train --dagger``)."""

    checkpoint: Path
    share: float
    only: bool = False

    def to_meta(self) -> dict:
        meta = {"checkpoint": str(self.checkpoint), "share": self.share}
        return {**meta, "only": True} if self.only else meta


def draw_episode_behaviour(seed: int, learner: Learner | None) -> tuple[str, np.random.Generator]:
    """The behaviour of the episode of ``seed`` and the random stream it goes on drawing from."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(DATA_STREAM,)))
    kind = draw_behaviour(rng)
    if kind == "oracle" and learner is not None and draw_learner(seed, learner.share):
        kind = "learner"
    return kind, rng


def episode_name(task: str, index: int) -> str:
    return f"{task}-{index:06d}"


def parse_episode_name(name: str) -> tuple[str, int] | None:
    """The (task, index) of an :func:`episode_name`; None for a name it did not write."""
    task, _, index = name.rpartition("-")
    return (task, int(index)) if task and index.isdigit() else None


def _record_step(episode, obs, target, classes) -> tuple[dict, np.ndarray]:
    frame = episode.world.render(segmentation=True)
    boxes = boxes_from_mask(frame.segmentation, classes)
    scene = episode.scene_state()
    record = {
        "t": episode.time,
        "utterances": obs["utterances"],
        "robot_busy": bool(obs["robot_busy"]),
        "robot_object": episode.current_skill[1] if obs["robot_busy"] else None,
        "references": list(references(scene)),
        "intent": scene.intent or "",
        "suggestion": str(target) if target else None,
        "boxes": [asdict(b) for b in boxes],
        "classes": sorted({b.cls for b in boxes}),
    }
    return record, frame.rgb


def record_episode(
    task: str,
    split: str,
    index: int,
    seed: int | None = None,
    config: EpisodeConfig | None = None,
    learner: Learner | None = None,
) -> tuple[dict, list[np.ndarray]]:
    """Run one episode and return its meta+records and its RGB frames.

    ``seed`` overrides the split's seed for ``index`` (to compare splits on one seed); ``config``
    the state's settings (the split is always ``split``); ``learner``: a checkpoint that drives
    a share of the ``oracle`` episodes instead (behaviours.py).
    """
    seed = episode_seed(split, index) if seed is None else seed
    env = CollabEnv(task, split=split, config=config)
    try:
        obs, _ = env.reset(seed=seed)
        kind, rng = draw_episode_behaviour(seed, learner)
        policy = learner_policy(str(learner.checkpoint)) if kind == "learner" else None
        behaviour, oracle = Behaviour(kind, env.task, rng, policy), OraclePolicy()
        oracle.reset(env.task, rng)
        records, frames = _run(env, obs, behaviour, oracle)
        meta = {
            "task": task,
            "split": split,
            "index": index,
            "seed": seed,
            "behaviour": kind,
            "completed": env.state.completed,
            "generator_version": GENERATOR_VERSION,
            "image_size": list(frames[0].shape[:2]),
            "randomise_look": env.config.randomise_look,
            "look_scale": env.look_scale,
        }
        if learner is not None:
            meta["learner"] = learner.to_meta()
        return {"meta": meta, "records": records}, frames
    finally:
        env.close()


def _run(env: CollabEnv, obs: dict, behaviour: Behaviour, oracle: OraclePolicy):
    """The rest of ``env``'s episode from ``obs``: a record and a frame per decision step,
    the oracle's choice the target, ``behaviour``'s the robot's move."""
    classes = detection_classes(env.state.world)
    records, frames = [], []
    while True:
        s = env.state
        target = oracle.act(obs, s).move
        record, rgb = _record_step(s, obs, target, classes)
        records.append(record)
        frames.append(rgb)
        obs, _, terminated, truncated, _ = env.step(encode(behaviour.act(target, s, obs)))
        if terminated or truncated:
            return records, frames


def encode_frames(frames: list[np.ndarray]) -> dict[str, np.ndarray]:
    chunks = []
    for rgb in frames:
        ok, buf = cv2.imencode(
            ".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]
        )
        assert ok
        chunks.append(buf.ravel())
    offsets = np.cumsum([0] + [len(c) for c in chunks]).astype(np.int64)
    return {"data": np.concatenate(chunks).astype(np.uint8), "offsets": offsets}


def decode_frame(data: np.ndarray, offsets: np.ndarray, i: int) -> np.ndarray:
    buf = data[offsets[i] : offsets[i + 1]]
    return cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def write_episode(
    out: Path,
    task: str,
    split: str,
    index: int,
    randomise_look: float = 0.0,
    learner: Learner | None = None,
) -> Path:
    """Record and write one episode (atomically: a killed run leaves no half file);
    ``randomise_look``: the share of episodes whose look is randomised (``EpisodeConfig``);
    ``learner``: as for :func:`record_episode`."""
    folder = out / split / "episodes"
    folder.mkdir(parents=True, exist_ok=True)
    name = episode_name(task, index)
    config = EpisodeConfig(randomise_look=randomise_look)
    episode, frames = record_episode(task, split, index, config=config, learner=learner)
    tmp = folder / f".{name}.tmp.npz"
    np.savez(tmp, **encode_frames(frames))
    os.replace(tmp, folder / f"{name}.frames.npz")
    tmp_json = folder / f".{name}.tmp.json"
    tmp_json.write_text(json.dumps(episode))
    os.replace(tmp_json, folder / f"{name}.json")
    return folder / f"{name}.json"


def first_meta(folder: Path) -> dict | None:
    """The meta of the first episode in ``folder`` (None: none there)."""
    first = next(iter(sorted(folder.glob("*.json"))), None) if folder.is_dir() else None
    return None if first is None else json.loads(first.read_text())["meta"]


def look_of(folder: Path) -> float | None:
    """The ``--randomise-look`` the episodes in ``folder`` were generated with (None: none
    there; 0 for episodes written before the flag existed)."""
    meta = first_meta(folder)
    return None if meta is None else meta.get("randomise_look", 0.0)


def learner_of(folder: Path) -> Learner | None:
    """The ``--learner`` the episodes in ``folder`` were generated with (None: none, or no
    episodes there)."""
    found = (first_meta(folder) or {}).get("learner")
    if found is None:
        return None
    return Learner(Path(found["checkpoint"]), found["share"], found.get("only", False))


def version_of(folder: Path) -> str | None:
    """The ``GENERATOR_VERSION`` that wrote the episodes in ``folder`` (None: none there)."""
    meta = first_meta(folder)
    return None if meta is None else meta["generator_version"]
