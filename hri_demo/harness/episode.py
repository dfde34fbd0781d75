"""Run one episode of a task with a policy; turn it into the ``episode.json`` record (SPEC §6)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from hri_demo.envs.collab import CollabEnv
from hri_demo.envs.state import EpisodeConfig
from hri_demo.harness.video import OverviewRecorder, VideoWriter
from hri_demo.policies.base import Policy
from hri_demo.policies.registry import make_policy
from hri_demo.scoring.captions import corpus_bleu_scores, intent_accuracy
from hri_demo.scoring.descriptions import heldout_references, references
from hri_demo.scoring.outcomes import decision_metrics, score_episode, speedup
from hri_demo.scoring.splits import uses_heldout_references
from hri_demo.sim.world import WorldConfig
from hri_demo.vocab.actions import encode

POLICY_STREAM = 1  # spawn key of the policy's random stream under the episode seed
# the decision rate: the video is the frames the policy sees, with no extra rendering (the
# camera render is most of an episode's time, and the Panda's meshes most of a render's)
DEFAULT_VIDEO_FPS = 2.0
VIEWS = (
    "overview",
    "policy",
)  # what the video shows (harness.video); overview: one frame a decision


ATTENTION_FRAMES = 12  # most decisions whose co-attention an episode keeps (AttentionLog)


class AttentionLog:
    """The co-attention of a learned policy's decisions worth showing: each one that started a
    move or changed the description or intent, up to :data:`ATTENTION_FRAMES`. ``write`` puts
    ``attention.json`` (a list of {t, frame, description, intent, move, regions, words}) and
    the policy's frame of each (``attention/t012.5.png``) in the folder."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.entries: list[dict] = []
        self._frames: list[np.ndarray] = []
        self._last: tuple | None = None

    def add(self, t: float, image: np.ndarray, decision) -> None:
        said = (decision.description, decision.intent)
        if decision.attention is None or len(self.entries) >= ATTENTION_FRAMES:
            return
        if decision.move is None and said == self._last:
            return
        self._last = said
        self.entries.append(
            {
                "t": t,
                "frame": f"attention/t{t:05.1f}.png",
                "description": decision.description,
                "intent": decision.intent,
                "move": str(decision.move) if decision.move else None,
                **decision.attention.to_json(),
            }
        )
        self._frames.append(image.copy())

    def write(self) -> None:
        frames = self.folder / "attention"
        frames.mkdir(parents=True, exist_ok=True)
        for entry, image in zip(self.entries, self._frames, strict=True):
            cv2.imwrite(str(self.folder / entry["frame"]), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        text = json.dumps(self.entries, indent=1) + "\n"
        (self.folder / "attention.json").write_text(text, encoding="utf-8")


@dataclass
class EpisodeResult:
    record: dict  # what episode.json holds
    events: list = field(default_factory=list)  # the timeline, as Event dicts


@dataclass(frozen=True)
class DecisionLog:
    t: float  # s
    robot_busy: bool
    move: str | None


def policy_rng(seed: int) -> np.random.Generator:
    """The policy's own stream, derived from the episode seed (independent of the env's)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(POLICY_STREAM,)))


def run_episode(
    task: str,
    policy: str | Policy,
    seed: int,
    split: str = "train",
    video: Path | None = None,
    video_fps: float = DEFAULT_VIDEO_FPS,
    gui: bool = False,
    view: str = "overview",
    attention: Path | None = None,
) -> EpisodeResult:
    """Run ``policy`` (a registry name, or a policy object) on ``task`` with ``seed`` until
    completion or the time limit. ``view`` picks the video's camera (:data:`VIEWS`); the overview
    is rendered once per decision, so ``video_fps`` applies to the ``policy`` view only.
    ``attention``: a folder for a policy that has co-attention (``has_attention``) to write
    ``attention.json`` and the frames of up to :data:`ATTENTION_FRAMES` decisions into
    (:class:`AttentionLog`); other policies write nothing there."""
    if view not in VIEWS:
        raise ValueError(f"view must be one of {', '.join(VIEWS)}, not {view!r}")
    overview = video is not None and view == "overview"
    config = EpisodeConfig(world=WorldConfig(gui=gui))
    policy_fps = video_fps if video and not overview else 0.0
    env = CollabEnv(task=task, split=split, video_fps=policy_fps, config=config)
    agent = make_policy(policy) if isinstance(policy, str) else policy
    policy = policy if isinstance(policy, str) else agent.name
    writer = None
    explained = AttentionLog(attention) if attention is not None and agent.has_attention else None
    agent.keep_attention = explained is not None
    try:
        obs, info = env.reset(seed=seed)
        agent.reset(env.task, policy_rng(seed))
        if overview:
            writer = OverviewRecorder(video, env)
        elif video:
            cam = env.config.world.camera
            writer = VideoWriter(video, video_fps, (cam.width, cam.height))
        events, decisions, captions = list(info["events"]), [], []
        while True:
            s = env.state
            if agent.needs_detections:
                obs = {**obs, "visible": visible_objects(s.world)}
            decision = agent.act(obs, s if agent.privileged else None)
            move = str(decision.move) if decision.move else None
            decisions.append(DecisionLog(s.time, s.robot.busy, move))
            captions.append(caption_of(s, decision, uses_heldout_references(split)))
            if explained:
                explained.add(s.time, obs["image"], decision)
            if overview:
                writer.record(decision, obs["image"])
            t = s.time
            started = time.perf_counter()
            obs, _, terminated, truncated, info = env.step(encode(decision.move))
            if gui:  # pace the window at about real time; the simulation itself never reads clocks
                time.sleep(max(0.0, env.decision_interval - (time.perf_counter() - started)))
            events += info["events"]
            if overview:
                writer.scored(t, decision.move, info["intervention_outcomes"])
            elif writer:
                write_policy_frames(writer, env, s)
            if terminated or truncated:
                break
        record = episode_record(env, policy, seed, split, decisions, captions)
        if explained:
            explained.write()
        if overview:
            writer.finish(record, obs["image"])
        return EpisodeResult(record, events)
    finally:
        agent.keep_attention = False
        if writer:
            writer.close()
        env.close()


def write_policy_frames(writer: VideoWriter, env: CollabEnv, s) -> None:
    """The policy-view frames of one decision interval, with their caption lines."""
    said = s.utterances[-1][1] if s.utterances else ""
    doing = (
        f"robot: move({s.current_skill[1]}, {s.current_skill[2]})"
        if s.current_skill
        else "robot: -"
    )
    for frame in env.frames:
        writer.write(frame, (f"t={s.time:5.1f}s  person: {said}", doing))
    env.frames.clear()


def visible_objects(world) -> list[str]:
    """Objects in the camera's segmentation mask (the handcrafted baseline's perfect detector)."""
    mask = world.render(segmentation=True).segmentation
    ids = set(np.unique(mask).tolist())
    return sorted(o for o in world.objects if world.sim.bodies[o] in ids)


def caption_of(s, decision, heldout: bool) -> dict:
    """One decision step's caption row: what the policy said, the five true references (the
    training family; the held-out family's five too on the held-out splits, under
    ``references_heldout``) and the true state they were written from (``state``: the
    :class:`~hri_demo.scoring.descriptions.SceneState`, for the description facts)."""
    state = s.scene_state()
    row = {
        "t": s.time,
        "generated": decision.description,
        "references": list(references(state)),
        "intent": state.intent or "",
        "predicted_intent": decision.intent,
    }
    if heldout:
        row["references_heldout"] = list(heldout_references(state))
    return {**row, "state": asdict(state)}


def caption_metrics(captions: list[dict]) -> dict:
    """BLEU-1..4 (corpus level over the rows) and intent accuracy; None where not given."""
    bleu = corpus_bleu_scores(
        [c["generated"] for c in captions], [c["references"] for c in captions]
    )
    intent = intent_accuracy(
        [c["predicted_intent"] for c in captions], [c["intent"] for c in captions]
    )
    return {**bleu, "intent_accuracy": intent}


def episode_record(env: CollabEnv, policy: str, seed: int, split: str, decisions, captions) -> dict:
    """What ``episode.json`` holds for an episode that has ended (SPEC §6)."""
    s = env.state
    score = score_episode(s.step_specs(), s.step_times(), s.interventions)
    metrics = decision_metrics(score.counts)
    scored = score.to_json()
    for iv, result in zip(scored["interventions"], s.skill_results, strict=True):
        iv["skill_result"] = result
    for opp in scored["opportunities"]:
        if opp["outcome"] == "missed":
            opp["why_missed"] = _why_missed(opp, decisions)
    return {
        "task": env.task.name,
        "policy": policy,
        "seed": seed,
        "split": split,
        "completed": s.completed,
        "completion_time_s": s.completion_time,
        "time_limit_s": env.task.time_limit_s,
        "episode_time_s": s.time,
        "interventions": scored["interventions"],
        "opportunities": scored["opportunities"],
        "counts": scored["counts"],
        "captions": captions,
        "requests": {
            "asked": len(s.requested),
            "fulfilled": len(s.requests_fulfilled),
        },
        "steps": [
            {
                "step": st.id,
                "started": s.started.get(st.id),
                "done": s.done.get(st.id),
                "done_by": s.done_by.get(st.id),
            }
            for st in env.task.steps
        ],
        "metrics": {
            "precision": metrics.precision,
            "recall": metrics.recall,
            "f1": metrics.f1,
            "execution_success": metrics.execution_success,
            **caption_metrics(captions),
            "speedup": None,
        },
    }


def _why_missed(opp: dict, decisions) -> str:
    """Why an opportunity was missed: the robot was busy for its whole window, or not."""
    t_open = opp["t_open"] if opp["t_open"] is not None else float("inf")
    inside = [d for d in decisions if t_open <= d.t < opp["t_close"]]
    if not inside:
        return "window shorter than one decision interval"
    if all(d.robot_busy for d in inside):
        return "robot busy with another move for the whole window (physically too slow)"
    return "policy did not act in the window"


def add_speedup(record: dict, alone: dict) -> None:
    """Fill ``metrics.speedup`` from the same task and seed run with the ``none`` policy."""
    record["alone_completion_time_s"] = alone["completion_time_s"]
    record["metrics"]["speedup"] = speedup(alone["completion_time_s"], record["completion_time_s"])
