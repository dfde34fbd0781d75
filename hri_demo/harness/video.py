"""Episode videos that play in a web browser: WebM with the VP8 codec, written by OpenCV.

Two views. ``policy``: the frames the policy sees, upscaled, with a two-line caption strip.
``overview`` (the demo video): the wide camera :data:`hri_demo.sim.camera.OVERVIEW_CAMERA` with
the policy's own view inset in a corner and a side panel: the time, what the person said last,
the policy's description, intent and suggested move, what the robot does, each intervention's
outcome as it is scored, and the final score on the last frames. The overview is rendered once per
decision step (the video's frame rate), at the moment of the decision: the scene, the frame the
policy read and what it made of it belong together; an outcome shows from the next frame. It is
rendered only when a video is asked for, in a process of its own (:class:`OverviewRecorder`).
"""

from __future__ import annotations

import pickle
import queue
import subprocess
import sys
import textwrap
import threading
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hri_demo.sim import mirror
from hri_demo.sim.camera import OverviewCamera
from hri_demo.vocab.quiet import quiet_stderr

SCALE = 2  # policy view: each camera pixel becomes SCALE x SCALE video pixels
CAPTION_HEIGHT = 44  # px of caption strip under the policy view
PANEL_WIDTH = 360  # px of text panel right of the overview
INSET = 160  # px, side of the policy's view inset in the overview's top-left corner
SUMMARY_FRAMES = 6  # the last frame, with the final score, is held this many frames
FONT = cv2.FONT_HERSHEY_SIMPLEX
WHITE, GREY, PANEL_BG = (235, 235, 235), (150, 150, 150), (28, 30, 34)
OUTCOME_RGB = {  # RGB colours of scored outcomes in the panel
    "correct": (110, 210, 120),
    "request": (120, 170, 240),
    "too_early": (240, 180, 90),
    "late": (240, 180, 90),
    "wrong": (240, 100, 100),
}


class _WebmWriter:
    """Encodes composed RGB frames to WebM/VP8 on a background thread (OpenCV releases the GIL),
    so the simulation goes on meanwhile; frames are written in the order given. ``close`` waits
    for the last frame and re-raises an error the thread met."""

    def __init__(self, path: Path, fps: float, frame_size: tuple[int, int]) -> None:
        """``frame_size``: the video's (width, height) in pixels."""
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.width, self.height = frame_size
        fourcc = cv2.VideoWriter_fourcc(*"VP80")
        with quiet_stderr():  # OpenCV notes that WebM keeps no codec tag ("VP80"): noise
            self._writer = cv2.VideoWriter(str(self.path), fourcc, fps, (self.width, self.height))
        if not self._writer.isOpened():
            raise RuntimeError(f"{self.path}: OpenCV cannot write WebM/VP8 video here")
        self.frames = 0
        self._queue: queue.Queue = queue.Queue(maxsize=64)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._work, name="video-writer", daemon=True)
        self._thread.start()

    def _put(self, item: tuple) -> None:
        if self._error is not None:
            raise RuntimeError(f"{self.path}: writing video failed: {self._error}")
        self._queue.put(item)
        self.frames += 1

    def _compose(self, *item) -> np.ndarray:
        raise NotImplementedError

    def _work(self) -> None:
        while (item := self._queue.get()) is not None:
            if self._error is None:
                try:
                    frame = self._compose(*item)
                    self._writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
                except Exception as err:  # noqa: BLE001 - reported by write/close
                    self._error = err

    def close(self) -> None:
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        self._writer.release()
        if self._error is not None:
            raise RuntimeError(f"{self.path}: writing video failed: {self._error}")


class VideoWriter(_WebmWriter):
    """The policy view: RGB frames upscaled, with a caption strip of up to two text lines."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int]) -> None:
        """``size`` is the camera image's (width, height) in pixels."""
        super().__init__(path, fps, (size[0] * SCALE, size[1] * SCALE + CAPTION_HEIGHT))

    def write(self, rgb: np.ndarray, lines: tuple[str, ...] = ()) -> None:
        """Queue one RGB frame (H, W, 3) uint8 with its caption lines."""
        self._put((rgb.copy(), tuple(lines)))

    def _compose(self, rgb: np.ndarray, lines: tuple[str, ...]) -> np.ndarray:
        big = cv2.resize(rgb, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
        strip = np.full((CAPTION_HEIGHT, self.width, 3), 24, np.uint8)
        for i, line in enumerate(lines[:2]):
            cv2.putText(strip, line[:52], (4, 17 + 20 * i), FONT, 0.32, WHITE, 1, cv2.LINE_AA)
        return np.concatenate([big, strip], axis=0)


@dataclass(frozen=True)
class Panel:
    """What the overview's side panel shows at one frame."""

    t: float  # simulated time, s
    time_limit: float  # s
    said: str  # the person's last sentence ("" before the first)
    person: str  # what the person is doing, e.g. "carrying cup to tray"
    robot: str  # what the robot is doing, e.g. "move(cup, tray)" or "-"
    description: str | None  # the policy's scene description (None: it gives none)
    intent: str | None  # the policy's inferred intent (None: it gives none)
    suggestion: str | None  # the move the policy chose at this decision, None for none
    outcomes: tuple[tuple[str, str], ...] = ()  # (line, outcome) of each scored intervention
    summary: tuple[str, ...] = ()  # the final score (last frames only)


class OverviewWriter(_WebmWriter):
    """The demo view: an overview frame, the policy's view inset, and the side panel."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int]) -> None:
        """``size`` is the overview camera's (width, height) in pixels."""
        self.view_width = size[0]
        super().__init__(path, fps, (size[0] + PANEL_WIDTH, size[1]))

    def write(self, overview: np.ndarray, inset: np.ndarray | None, panel: Panel) -> None:
        """Queue one frame: overview RGB (H, W, 3) uint8, the policy's RGB view (or None)."""
        self._put((overview.copy(), None if inset is None else inset.copy(), panel))

    def _compose(self, overview: np.ndarray, inset: np.ndarray | None, panel: Panel) -> np.ndarray:
        view = overview.copy()
        if inset is not None:
            small = cv2.resize(inset, (INSET, INSET), interpolation=cv2.INTER_NEAREST)
            view[8 : 8 + INSET, 8 : 8 + INSET] = small
            cv2.rectangle(view, (7, 7), (8 + INSET, 8 + INSET), (40, 40, 40), 1)
            _text(view, "robot's camera", (12, 22 + INSET), 0.42, (20, 20, 20))
        side = np.full((self.height, PANEL_WIDTH, 3), PANEL_BG, np.uint8)
        draw_panel(side, panel)
        return np.concatenate([view, side], axis=1)


def _text(img: np.ndarray, line: str, xy: tuple[int, int], scale: float, rgb) -> None:
    cv2.putText(img, line, xy, FONT, scale, rgb, 1, cv2.LINE_AA)


def draw_panel(img: np.ndarray, panel: Panel) -> None:
    """Draw ``panel`` onto the RGB image ``img`` (H, PANEL_WIDTH, 3) in place."""
    y = 26
    _text(img, f"t = {panel.t:5.1f} s", (12, y), 0.7, WHITE)
    frac = min(1.0, panel.t / panel.time_limit) if panel.time_limit > 0 else 0.0
    cv2.rectangle(img, (150, y - 12), (PANEL_WIDTH - 14, y - 2), GREY, 1)
    cv2.rectangle(img, (150, y - 12), (150 + int(frac * (PANEL_WIDTH - 164)), y - 2), WHITE, -1)
    sections = [
        ("person says", f'"{panel.said}"' if panel.said else "-"),
        ("person", panel.person),
        ("model's description", panel.description or "- (this policy gives none)"),
        ("model's intent", panel.intent or "-"),
        ("model's suggestion", panel.suggestion or "no move"),
        ("robot", panel.robot),
    ]
    y += 12
    for title, body in sections:
        y = _section(img, title, body, y)
    y += 16
    _text(img, "summary" if panel.summary else "outcomes as scored", (12, y), 0.42, GREY)
    y += 18
    if panel.summary:
        for line in panel.summary:
            _text(img, line, (12, y), 0.45, WHITE)
            y += 18
        return
    for line, outcome in panel.outcomes[-max(1, (img.shape[0] - y) // 18) :]:
        _text(img, line, (12, y), 0.45, OUTCOME_RGB.get(outcome, WHITE))
        y += 18


def _section(img: np.ndarray, title: str, body: str, y: int) -> int:
    y += 16
    _text(img, title, (12, y), 0.42, GREY)
    for line in textwrap.wrap(body, 40)[:5]:
        y += 17
        _text(img, line, (12, y), 0.45, WHITE)
    return y + 4


#: the overview renderer's program (the package holds back pybullet's build-time banner)
RENDERER = "from hri_demo.harness.video import _render\n_render()\n"


class OverviewRecorder:
    """Records an episode from the overview camera: one frame after each decision step.

    The frames are rendered, composed and encoded in a process of its own (:func:`_render`), from a
    visual copy of the episode's world (:mod:`hri_demo.sim.mirror`) that gets every body's pose
    at each frame, so the episode goes on while the overview renders: the frames are the pixels
    the overview camera sees in the episode's own world. ``close`` waits for the last frame and
    raises :class:`RuntimeError` with the renderer's error, if it met one.
    """

    def __init__(self, path: Path, env) -> None:
        """``env``: a :class:`hri_demo.envs.collab.CollabEnv` just reset."""
        self.env, self.path = env, Path(path)
        world = env.state.world
        self.path.parent.mkdir(parents=True, exist_ok=True)
        command = [sys.executable, "-c", RENDERER]
        self._process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._frames: queue.Queue = queue.Queue()
        self._feeder = threading.Thread(target=self._feed, name="overview-feeder", daemon=True)
        self._feeder.start()
        fps = 1.0 / env.decision_interval
        self._frames.put((mirror.describe(world.sim), world.static_bodies(), str(self.path), fps))
        self.outcomes: list[tuple[str, str]] = []
        self._decision = None  # the last decision recorded

    def record(self, decision, image: np.ndarray) -> None:
        """One frame of the state at a decision: ``decision`` is what the policy chose from
        ``image``, its view now (the step it starts has not run yet)."""
        self._decision = decision
        self._frames.put((mirror.poses(self.env.state.world.sim), image.copy(), self._panel()))

    def scored(self, t: float, move, outcomes: list[str]) -> None:
        """The outcomes the step of the decision at ``t`` scored for ``move`` (shown from the
        next frame on)."""
        for outcome in outcomes:
            line = f"{t:5.1f} s  {move.object} -> {move.destination}: {outcome}"
            self.outcomes.append((line, outcome))

    def finish(self, record: dict, image: np.ndarray) -> None:
        """Hold the episode's end, ``image`` the policy's last view, with the last decision and
        the final score (``episode.json``'s record)."""
        if self._decision is None:
            return
        c = record["counts"]
        done = (
            f"done in {record['completion_time_s']:.1f} s"
            if record["completed"]
            else ("not completed")
        )
        summary = (
            f"task {record['task']}: {done}",
            f"interventions {c['interventions']}: correct {c['correct']}",
            f"  too early {c['too_early']}, late {c['late']}, wrong {c['wrong']}",
            f"opportunities {c['opportunities']}: helped {c['helped']}",
            f"  pre-empted {c['pre_empted']}, missed {c['missed']}",
        )
        final, poses = self._panel(summary), mirror.poses(self.env.state.world.sim)
        image = image.copy()  # one copy: the held frames share it
        for i in range(SUMMARY_FRAMES):  # None: the scene as in the frame before
            self._frames.put((poses if i == 0 else None, image, final))

    def _panel(self, summary: tuple[str, ...] = ()) -> Panel:
        """The panel of the state now, with the last decision's outputs."""
        s, decision = self.env.state, self._decision
        move, skill = decision.move, s.current_skill
        return Panel(
            t=s.time,
            time_limit=self.env.task.time_limit_s,
            said=s.utterances[-1][1] if s.utterances else "",
            person=_activity(s.person.activity),
            robot=f"move({skill[1]}, {skill[2]})" if skill else "-",
            description=decision.description,
            intent=decision.intent,
            suggestion=str(move) if move else None,
            outcomes=tuple(self.outcomes),
            summary=summary,
        )

    def _feed(self) -> None:
        """Send the queued messages to the renderer (on a thread: a full pipe blocks only it)."""
        pipe = self._process.stdin
        try:
            while True:
                item = self._frames.get()
                pickle.dump(item, pipe, protocol=pickle.HIGHEST_PROTOCOL)
                if item is None:
                    break
        except (BrokenPipeError, OSError):
            pass  # the renderer stopped; close reports why
        finally:
            try:
                pipe.close()
            except OSError:
                pass

    def close(self) -> None:
        """Wait for the renderer to write the last frame; raise what it met."""
        self._frames.put(None)
        self._feeder.join()
        said = self._process.stdout.read().decode(errors="replace").strip()
        code = self._process.wait()
        if code != 0 or said:
            reason = said or f"the renderer exited with code {code}"
            raise RuntimeError(f"{self.path}: writing video failed: {reason}")


def _render() -> None:
    """The overview renderer's process: reads pickled messages from stdin (our own process writes
    them): the world's looks first, then each frame's poses, inset and panel, until ``None``.
    Builds the copy, renders, composes and encodes; prints nothing on success, else the error."""
    source = sys.stdin.buffer
    try:
        cv2.setNumThreads(1)
        looks, static, path, fps = pickle.load(source)
        copy = mirror.build(looks)
        camera = OverviewCamera(copy, static=static)
        writer = OverviewWriter(Path(path), fps, (camera.config.width, camera.config.height))
        try:
            overview = None
            while (item := pickle.load(source)) is not None:
                pose, inset, panel = item
                if pose is not None:
                    mirror.apply(copy, pose)
                    overview = camera.render()
                writer.write(overview, inset, panel)
        finally:
            writer.close()
            copy.close()
    except BaseException as err:  # noqa: BLE001 - told to the episode's process, which raises it
        print(f"{type(err).__name__}: {err}", flush=True)
        sys.exit(1)


def _activity(activity) -> str:
    kind, obj, destination = activity
    if kind == "carrying":
        return f"carrying {obj} to {destination}"
    return f"{kind} {obj}" if obj else kind
