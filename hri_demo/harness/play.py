"""An episode in which a human plays the person: the scripted person's body, arm controller and
physical rules, with each next step (or any object -> place move) and each sentence chosen by
someone at a web page instead of drawn from the seed.

:class:`HumanPerson` is the scripted :class:`~hri_demo.sim.person.Person` whose next choice comes
from a queue. It carries out a chosen step exactly as the scripted person does (waits while the
robot holds the object, skips it when it is done, up to three grasps), at the seed's hand and
walking speeds, with no thinking pause: a human thinks while the simulation is paused.
:class:`PlaySession` runs one such episode with a robot policy, one decision interval at a time:
the simulation runs while the person or the robot is busy and pauses at a decision step while the
person decides. The human's commands are kept with the simulation time they were given at, so a
saved session can be replayed with another policy (:func:`replay`). Times are simulation seconds;
wall-clock time only paces the page's view and measures latency.
"""

from __future__ import annotations

import functools
import json
import math
import os
import queue
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2

from hri_demo.envs.collab import CollabEnv
from hri_demo.envs.state import EpisodeConfig, Event
from hri_demo.harness.episode import (
    DEFAULT_VIDEO_FPS,
    DecisionLog,
    add_speedup,
    caption_of,
    episode_record,
    policy_rng,
    run_episode,
    visible_objects,
    write_policy_frames,
)
from hri_demo.harness.timeline import format_event, format_summary, format_timeline
from hri_demo.harness.video import VideoWriter
from hri_demo.policies.base import Decision, Policy
from hri_demo.policies.registry import make_policy
from hri_demo.policies.requests import parse_request, sentences
from hri_demo.scoring.splits import SPLITS, uses_heldout_references
from hri_demo.sim.person import Person, PersonEvent
from hri_demo.tasks.loader import load_tasks
from hri_demo.tasks.schema import Step, Task
from hri_demo.vocab.actions import encode
from hri_demo.vocab.catalog import DESTINATIONS
from hri_demo.vocab.errors import HriError

MAX_MESSAGE_CHARS = 4096  # a message from the page longer than this is refused
MAX_TEXT_CHARS = 200  # one sentence the human says
MAX_WAIT_S = 10.0  # the longest "wait" one message may ask for, s
MAX_QUEUED = 8  # steps the person may have queued before more are refused
MAX_INBOX = 64  # messages waiting for the simulation before more are refused
SAY_RUN_S = 1.0  # a sentence lets the simulation run this long: the robot hears it at the next
# decision and may act on it at the one after
DEFAULT_WAIT_S = 2.0
COMMAND_KINDS = ("step", "move", "say", "wait", "no", "end")
JPEG_QUALITY = 85


class PlayMessageError(HriError):
    """A message from the page (or a command of a saved session) that cannot be carried out."""


class SessionFileError(HriError):
    """A saved human session cannot be replayed; the message names the file and field."""


@dataclass(frozen=True)
class Command:
    """One choice of the human's."""

    kind: str  # one of COMMAND_KINDS
    step: str | None = None  # "step": the task's step id
    object: str | None = None  # "move": the object ...
    place: str | None = None  # ... and where it goes (a destination of vocab.catalog)
    text: str = ""  # "say": the sentence, as typed
    seconds: float = 0.0  # "wait": how long the simulation runs with the person idle, s
    at: float = 0.0  # simulation time from which it may be carried out, s
    # wall-clock time (time.perf_counter) the message arrived: latency only, never simulated
    received: float = field(default=0.0, compare=False)

    def to_json(self) -> dict:
        keys = {"step": ("step",), "move": ("object", "place"), "say": ("text",)}
        keys["wait"] = ("seconds",)
        return {"type": self.kind, **{k: getattr(self, k) for k in keys.get(self.kind, ())}}

    def label(self) -> str:
        if self.kind == "move":
            return f"move({self.object}, {self.place})"
        return self.step or self.kind


# --- messages -----------------------------------------------------------------------------------
def parse_message(raw) -> dict:
    """The JSON object of one WebSocket message (text or UTF-8 bytes), size-checked."""
    if isinstance(raw, bytes | bytearray):
        try:
            raw = bytes(raw).decode("utf-8")
        except UnicodeDecodeError:
            raise PlayMessageError("message is not UTF-8 text") from None
    if not isinstance(raw, str):
        raise PlayMessageError("message is empty")
    if len(raw) > MAX_MESSAGE_CHARS:
        raise PlayMessageError(
            f"message of {len(raw)} characters is longer than the {MAX_MESSAGE_CHARS} allowed"
        )
    try:
        msg = json.loads(raw)
    except json.JSONDecodeError as err:
        raise PlayMessageError(f"message is not JSON ({err.msg} at character {err.pos})") from None
    except RecursionError:
        raise PlayMessageError("message is nested too deeply") from None
    if not isinstance(msg, dict):
        raise PlayMessageError('message must be a JSON object with a "type"')
    return msg


def _choice(msg: dict, name: str, allowed) -> str:
    value = msg.get(name)
    if not isinstance(value, str) or value not in allowed:
        shown = repr(value)[:40] if name in msg else "nothing"
        raise PlayMessageError(
            f"{msg['type']}: {name} is {shown}, not one of: {', '.join(allowed)}"
        )
    return value


def _text(msg: dict) -> str:
    text = msg.get("text")
    if not isinstance(text, str):
        raise PlayMessageError('say: "text" must be a string')
    text = " ".join("".join(ch if ch.isprintable() else " " for ch in text).split())
    if not text:
        raise PlayMessageError("say: nothing to say (the text is empty)")
    if len(text) > MAX_TEXT_CHARS:
        raise PlayMessageError(
            f"say: {len(text)} characters, more than the {MAX_TEXT_CHARS} one sentence may have"
        )
    return text


def _seconds(msg: dict) -> float:
    value = msg.get("seconds", DEFAULT_WAIT_S)
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or not 0 < value <= MAX_WAIT_S:
        raise PlayMessageError(f"wait: seconds must be a number in (0, {MAX_WAIT_S:g}]")
    return float(value)


def command_from(msg: dict, task: Task, objects) -> Command:
    """The :class:`Command` a message asks for, checked against the task and the world's objects;
    :class:`PlayMessageError` naming the field otherwise."""
    kind = msg.get("type")
    if not isinstance(kind, str) or kind not in COMMAND_KINDS:
        shown = repr(kind)[:40]
        raise PlayMessageError(f"unknown message type {shown} (known: {', '.join(COMMAND_KINDS)})")
    if kind == "step":
        return Command(kind, step=_choice(msg, "step", [s.id for s in task.steps]))
    if kind == "move":
        obj = _choice(msg, "object", objects)
        return Command(kind, object=obj, place=_choice(msg, "place", DESTINATIONS))
    if kind == "say":
        return Command(kind, text=_text(msg))
    if kind == "wait":
        return Command(kind, seconds=_seconds(msg))
    return Command(kind)


# --- the person ---------------------------------------------------------------------------------
class HumanPerson(Person):
    """The scripted person whose next step and words come from queues a human fills.

    ``actions`` holds step and move commands, carried out one after the other, each once its
    ``at`` time has come and the body is free; ``speech`` holds sentences, said at their ``at``
    time even while the body works. A sentence that asks the robot for a step of the task
    (:func:`~hri_demo.policies.requests.parse_request`) is a request, as the scripted person's
    request steps are; any other is said as it is. ``on_start`` is called with each command as
    the body starts it; ``poll``, if given, at the start of every physics tick (to fill the
    queues from outside the simulation at once, not only between decision intervals).
    """

    def __init__(
        self,
        scripted: Person,
        on_start: Callable[[Command], None] | None = None,
        poll: Callable[[], None] | None = None,
    ):
        plans = {
            st.id: replace(
                scripted.plans[st.id],
                pause_s=0.0,
                utterance=scripted.plans[st.id].utterance if st.request else None,
            )
            for st in scripted.steps
        }
        super().__init__(
            scripted.body, scripted.steps, plans, scripted.is_done, scripted.request_wait_s
        )
        self._move_plan = replace(next(iter(plans.values())), utterance=None)
        self.actions: deque[Command] = deque()
        self.speech: deque[Command] = deque()
        self.current: Command | None = None
        self.on_start, self.poll = on_start, poll

    @property
    def busy(self) -> bool:
        """Whether the body is doing, or is about to start, a chosen step."""
        return self.current is not None or self._due(self.actions)

    def _due(self, commands: deque) -> bool:
        return bool(commands) and commands[0].at <= self.sim.time

    def tick(self) -> None:
        if self.poll is not None:
            self.poll()
        while self._due(self.speech):
            self._say(self.speech.popleft().text)
        super().tick()

    def _say(self, text: str) -> None:
        step = self._requested_step(text)
        kind = "requests" if step else "says"
        self.events.append(PersonEvent(self.sim.time, kind, step.id if step else None, text))

    def _requested_step(self, text: str) -> Step | None:
        for sentence in sentences(text):
            move = parse_request(sentence)
            if move is None:
                continue
            for st in self.steps:
                asked = (st.object, st.destination) == (move.object, move.destination)
                if asked and not self.is_done(st):
                    return st
        return None

    def _work(self):
        while True:
            if not self._due(self.actions):
                yield
                continue
            self.current = self.actions.popleft()
            if self.on_start is not None:
                self.on_start(self.current)
            yield from self._do_step(self._step_of(self.current))
            self.current = None

    def _step_of(self, command: Command) -> Step:
        """The task's step a command names, or matches (same object and place); otherwise a
        one-off step that is no part of the task."""
        if command.kind == "step":
            return next(s for s in self.steps if s.id == command.step)
        for st in self.steps:
            if (st.object, st.destination) == (command.object, command.place):
                return st
        step = Step(
            id=f"move_{command.object}_to_{command.place}",
            object=command.object,
            destination=command.place,
            utterances=(),
            test_utterances=(),
            helpable=False,
            ready_after=(),
        )
        self.plans.setdefault(step.id, self._move_plan)
        return step


# --- the session --------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlayOptions:
    task: str = "make_tea"
    policy: str = "oracle"  # a registry name (policies.registry.make_policy)
    seed: int = 0  # the episode seed: layout and the person's pace
    split: str = "test"  # paraphrases, layouts and looks (scoring.splits)
    video_fps: float = DEFAULT_VIDEO_FPS
    speed: float = 1.0  # simulated seconds per wall-clock second while running (0: no pacing)
    baseline: bool = True  # run the scripted person alone for the speedup
    idle_timeout_s: float = 1800.0  # wall-clock s with no message while paused: the session ends


def _jpeg(rgb) -> bytes:
    ok, data = cv2.imencode(
        ".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]
    )
    return data.tobytes() if ok else b""


@functools.lru_cache(maxsize=32)
def alone_record(task: str, seed: int, split: str) -> dict:
    """The same task and seed with the scripted person alone (``none`` policy): the speedup's
    baseline (SPEC §6)."""
    return run_episode(task, "none", seed, split).record


def display_events(events: list[dict]) -> list[dict]:
    """Events with the human's sentences and refusals written into the field the timeline
    shows (``harness.timeline`` knows the scripted person's kinds only)."""
    shown = []
    for e in events:
        if e["actor"] == "person" and e["kind"] == "says":
            e = {**e, "step": f'"{e["text"]}"'}
        elif e["actor"] == "person" and e["kind"] == "refuses":
            e = {**e, "kind": "says no to", "step": e["text"]}
        shown.append(e)
    return shown


class PlaySession:
    """One episode with a human in the person's place, run by :meth:`run` in one thread.

    Other threads hand it the page's messages with :meth:`submit` and end it with
    :meth:`close`; it reports to the page through ``emit`` (called from its own thread with a
    JSON-able dict, or with ``bytes``: a JPEG camera frame). Each session has its own world
    (its own PyBullet client). With ``interactive=False`` (a replay) it never pauses and takes
    its commands from ``commands``, each at its ``at`` time.
    """

    def __init__(
        self,
        options: PlayOptions,
        out: Path,
        emit: Callable | None = None,
        commands: tuple[Command, ...] = (),
        interactive: bool = True,
    ) -> None:
        self.options, self.out, self.interactive = options, Path(out), interactive
        self.emit = emit or (lambda message: None)
        config = EpisodeConfig()
        self.env = CollabEnv(
            task=options.task, split=options.split, video_fps=options.video_fps, config=config
        )
        self.task = self.env.task
        self.objects = (*self.task.objects, *self.task.distractors)
        self.agent: Policy = make_policy(options.policy)
        self.inbox: queue.Queue = queue.Queue()
        self.preloaded = tuple(commands)
        self.commands: list[dict] = []  # what the human did, with simulation times
        self.unwanted: list[dict] = []  # robot moves the human said no to
        self.latencies_ms: list[float] = []  # message arrival -> the body starting the step
        self.events: list[dict] = []
        self.decisions: list[DecisionLog] = []
        self.captions: list[dict] = []
        self.run_for = 0.0  # s the simulation runs on although nobody is busy (wait, say)
        self.stopped, self.ended_by = False, "completed"
        self.finished = False  # the episode is over (saved, or stopped by an error)
        self.writer: VideoWriter | None = None
        self.person: HumanPerson | None = None
        self._shown = 0  # events already sent to the page

    # --- other threads -------------------------------------------------------------------------
    def submit(self, raw) -> str | None:
        """Check one message from the page and queue it; the error's one line if it is bad."""
        try:
            command = command_from(parse_message(raw), self.task, self.objects)
        except PlayMessageError as err:
            return str(err)
        if self.finished:
            return "the episode is over: reload the page for a new one"
        if self.inbox.qsize() >= MAX_INBOX:
            return "too many messages at once: wait for the simulation to catch up"
        self.inbox.put(replace(command, received=time.perf_counter()))
        return None

    def close(self) -> None:
        """End the episode (it is scored and saved by :meth:`run`'s thread)."""
        self.inbox.put(Command("end"))

    # --- the session's thread ------------------------------------------------------------------
    def run(self) -> dict:
        """Play the episode to its end (completed, timed out or closed), score and save it;
        the ``episode.json`` record."""
        try:
            self._start()
            self._loop()
            self.env.state.finish()
            return self._save()
        finally:
            self.finished = True
            if self.writer is not None:
                self.writer.close()
            self.env.close()

    def _start(self) -> None:
        o = self.options
        self.obs, info = self.env.reset(seed=o.seed)
        s = self.env.state
        poll = self._poll if self.interactive else None
        self.person = s.person = HumanPerson(s.person, self._started, poll)
        for command in self.preloaded:
            (self.person.speech if command.kind == "say" else self.person.actions).append(command)
        self.agent.reset(self.task, policy_rng(o.seed))
        self.out.mkdir(parents=True, exist_ok=True)
        cam = self.env.config.world.camera
        self.writer = VideoWriter(self.out / "video.webm", o.video_fps, (cam.width, cam.height))
        self.events = list(info["events"])
        self._env_events = len(info["events"])  # how many of the env's events it has handed on
        self.commands = [{"t": c.at, **c.to_json()} for c in self.preloaded]
        self.emit(self._hello())
        self._frames()

    def _hello(self) -> dict:
        o = self.options
        return {
            "type": "hello",
            "task": self.task.name,
            "intent": self.task.intent,
            "policy": o.policy,
            "seed": o.seed,
            "time_limit_s": self.task.time_limit_s,
            "steps": [
                {"id": s.id, "object": s.object, "destination": s.destination}
                for s in self.task.steps
            ],
            "objects": list(self.objects),
            "places": list(DESTINATIONS),
            "out": str(self.out),
        }

    def _loop(self) -> None:
        env = self.env
        while True:
            decision = self._decide()
            self._state(decision)
            self._take(block=self._should_pause(decision), decision=decision)
            if self.stopped:
                return
            began = time.perf_counter()
            self.obs, _, terminated, truncated, info = env.step(encode(decision.move))
            self.events += info["events"]
            self._env_events += len(info["events"])
            self.run_for = max(0.0, self.run_for - env.decision_interval)
            self._frames()
            if terminated or truncated:
                self.ended_by = "completed" if terminated else "time limit"
                return
            self._pace(began)

    def _decide(self) -> Decision:
        s = self.env.state
        obs = self.obs
        if self.agent.needs_detections:
            obs = {**obs, "visible": visible_objects(s.world)}
        decision = self.agent.act(obs, s if self.agent.privileged else None)
        move = str(decision.move) if decision.move else None
        self.decisions.append(DecisionLog(s.time, s.robot.busy, move))
        heldout = uses_heldout_references(self.options.split)
        self.captions.append(caption_of(s, decision, heldout))
        return decision

    def _should_pause(self, decision: Decision) -> bool:
        """Nobody is busy and the robot will not start a move: the person decides."""
        s = self.env.state
        acting = decision.move is not None and not s.robot.busy
        busy = acting or s.robot.busy or self.person.busy or self.run_for > 0
        return self.interactive and not busy

    def _take(self, block: bool, decision: Decision) -> None:
        """Carry out the messages waiting; while ``block``, wait for one that sets someone
        busy (or ends the session)."""
        while not self.stopped:
            try:
                command = self.inbox.get(block=block, timeout=self.options.idle_timeout_s)
            except queue.Empty:
                if block:
                    self.stopped, self.ended_by = True, "idle"
                return
            self._apply(command)
            block = block and self._should_pause(decision)

    def _poll(self) -> None:
        """Carry out the messages that arrived meanwhile (called every physics tick)."""
        while not self.inbox.empty():
            try:
                command = self.inbox.get_nowait()
            except queue.Empty:
                return
            self._apply(command)

    def _pace(self, began: float) -> None:
        """Hold the view to ``speed`` times real time; a step the human picks starts at once."""
        if self.options.speed <= 0 or not self.interactive:
            return
        deadline = began + self.env.decision_interval / self.options.speed
        while not self.stopped and (left := deadline - time.perf_counter()) > 0:
            try:
                command = self.inbox.get(timeout=left)
            except queue.Empty:
                return
            self._apply(command)
            if command.kind in ("step", "move"):
                return

    def _apply(self, command: Command) -> None:
        s = self.env.state
        if command.kind == "end":
            self.stopped, self.ended_by = True, "closed"
            return
        error = self._carry_out(replace(command, at=s.time))
        if error:
            self.emit({"type": "error", "message": error})
            return
        self.commands.append({"t": s.time, **command.to_json()})

    def _carry_out(self, command: Command) -> str | None:
        if command.kind in ("step", "move"):
            if len(self.person.actions) >= MAX_QUEUED:
                return f"{command.label()}: {MAX_QUEUED} steps are queued already"
            self.person.actions.append(command)
        elif command.kind == "say":
            self.person.speech.append(command)
            self.run_for = max(self.run_for, SAY_RUN_S)
        elif command.kind == "wait":
            self.run_for = min(MAX_WAIT_S, self.run_for + command.seconds)
        elif command.kind == "no":
            return self._refuse(command.at)
        return None

    def _refuse(self, t: float) -> str | None:
        """Record the robot's current (or last) move of its own as unwanted."""
        s = self.env.state
        if s.current_skill is not None and s.current_skill[3] is None:
            move_t, obj, dest = s.current_skill[:3]
        elif s.interventions:
            iv = s.interventions[-1]
            move_t, obj, dest = iv.t, iv.object, iv.destination
        else:
            return "no: the robot has made no move of its own to refuse"
        self.unwanted.append({"t": t, "move_t": move_t, "object": obj, "destination": dest})
        self.events.append(asdict(Event(t, "person", "refuses", None, f"move({obj}, {dest})")))
        return None

    def _started(self, command: Command) -> None:
        latency = None
        if command.received:
            latency = (time.perf_counter() - command.received) * 1000.0
            self.latencies_ms.append(latency)
        self.emit({"type": "started", "command": command.label(), "latency_ms": latency})

    # --- to the page ---------------------------------------------------------------------------
    def _frames(self) -> None:
        if self.env.frames:
            self.emit(_jpeg(self.env.frames[-1]))
        write_policy_frames(self.writer, self.env, self.env.state)

    def _state(self, decision: Decision) -> None:
        s = self.env.state
        new = display_events(self.events[self._shown :])
        self._shown = len(self.events)
        current = self.person.current
        self.emit(
            {
                "type": "state",
                "t": round(s.time, 2),
                "paused": self._should_pause(decision),
                "description": decision.description or "",
                "intent": decision.intent or "",
                "suggestion": str(decision.move) if decision.move else "",
                "robot_doing": f"move({s.current_skill[1]}, {s.current_skill[2]})"
                if s.current_skill
                else "",
                "person_doing": current.label() if current else "",
                "queued": [c.label() for c in self.person.actions],
                "done": sorted(s.done),
                "timeline": [format_event(e, {}) for e in new],
            }
        )

    # --- the record ----------------------------------------------------------------------------
    def _save(self) -> dict:
        o, s = self.options, self.env.state
        record = episode_record(self.env, o.policy, o.seed, o.split, self.decisions, self.captions)
        record["person"] = "human" if self.interactive else "replayed human"
        refused = {(u["move_t"], u["object"], u["destination"]) for u in self.unwanted}
        for iv in record["interventions"]:
            iv["unwanted"] = (iv["t"], iv["object"], iv["destination"]) in refused
        record["human"] = {
            "commands": self.commands,
            "unwanted": self.unwanted,
            "ended_by": self.ended_by,
            "latency_ms": self.latencies_ms,
        }
        if o.baseline:
            add_speedup(record, alone_record(o.task, o.seed, o.split))
        self.writer.close()
        unseen = [asdict(e) for e in s.events[self._env_events :]]  # closed between steps
        events = display_events(self.events + unseen)
        lines = format_timeline(events, record)
        (self.out / "timeline.txt").write_text("\n".join(lines) + "\n")
        _write_json(self.out / "episode.json", record)
        summary = format_summary(record)
        self.emit(
            {
                "type": "ended",
                "ended_by": self.ended_by,
                "t": round(s.time, 2),
                "done": sorted(s.done),
                "summary": summary,
                "out": str(self.out),
                "timeline": lines,
            }
        )
        return record


def _write_json(path: Path, record: dict) -> None:
    """Write ``record`` whole or not at all (a reader polling for the file never sees half)."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=2) + "\n")
    os.replace(tmp, path)


# --- replay -------------------------------------------------------------------------------------
def read_session(path: Path) -> tuple[PlayOptions, tuple[Command, ...]]:
    """The options and the human's timed commands of a saved session's ``episode.json``;
    :class:`SessionFileError` naming the file and field otherwise."""
    path = Path(path)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise SessionFileError(f"{path}: cannot read it ({err.strerror})") from None
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
        raise SessionFileError(
            f"{path}: not a JSON episode record ({type(err).__name__})"
        ) from None
    if not isinstance(record, dict) or not isinstance(record.get("human"), dict):
        raise SessionFileError(f'{path}: no "human" field: not a saved human session')
    tasks = load_tasks()
    task, seed, split = record.get("task"), record.get("seed"), record.get("split")
    if not isinstance(task, str) or task not in tasks:
        raise SessionFileError(
            f"{path}: task: {str(task)[:40]!r} is not a known task (a task file's session: give"
            " that file as --task too)"
        )
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SessionFileError(f"{path}: seed: must be an integer >= 0")
    if split not in SPLITS:
        raise SessionFileError(f"{path}: split: must be one of {', '.join(SPLITS)}")
    entries = record["human"].get("commands")
    if not isinstance(entries, list):
        raise SessionFileError(f"{path}: human.commands: must be a list")
    objects = (*tasks[task].objects, *tasks[task].distractors)
    commands = tuple(_timed(path, i, e, tasks[task], objects) for i, e in enumerate(entries))
    replayed = tuple(c for c in commands if c.kind in ("step", "move", "say"))
    return PlayOptions(task=task, seed=seed, split=split, speed=0.0), replayed


def _timed(path: Path, i: int, entry, task: Task, objects) -> Command:
    where = f"{path}: human.commands[{i}]"
    if not isinstance(entry, dict):
        raise SessionFileError(f"{where}: must be an object")
    t = entry.get("t")
    if not isinstance(t, int | float) or isinstance(t, bool) or not 0 <= t < math.inf:
        raise SessionFileError(f"{where}: t: must be a time >= 0 in seconds")
    try:
        return replace(command_from(entry, task, objects), at=float(t))
    except PlayMessageError as err:
        raise SessionFileError(f"{where}: {err}") from None


def replay(path: Path, policy: str, out: Path, baseline: bool = True) -> tuple[dict, dict]:
    """Replay a saved human session with ``policy``: the same seed, and the human's steps and
    sentences given at the same simulation times (a step starts once the body is free, so
    "where still possible"). The saved record and the replay's, for a paired comparison."""
    options, commands = read_session(path)
    original = json.loads(Path(path).read_text(encoding="utf-8"))
    options = replace(options, policy=policy, baseline=baseline)
    session = PlaySession(options, out, commands=commands, interactive=False)
    return original, session.run()
