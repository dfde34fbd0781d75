import itertools
import json
import types

import cv2
import numpy as np
import pytest

from hri_demo.envs.collab import CollabEnv
from hri_demo.harness.episode import run_episode
from hri_demo.harness.video import (
    PANEL_WIDTH,
    SCALE,
    SUMMARY_FRAMES,
    OverviewRecorder,
    OverviewWriter,
    Panel,
    VideoWriter,
)
from hri_demo.sim import mirror
from hri_demo.sim.camera import OVERVIEW_CAMERA, Camera, OverviewCamera

WEBM_MAGIC = b"\x1a\x45\xdf\xa3"  # EBML: Matroska/WebM


def test_video_is_webm_that_reads_back(tmp_path):
    path = tmp_path / "v.webm"
    writer = VideoWriter(path, fps=4, size=(32, 24))
    rng = np.random.default_rng(0)
    for _ in range(8):
        writer.write(rng.integers(0, 255, (24, 32, 3), dtype=np.uint8), ("hello", "robot: -"))
    writer.close()
    assert path.read_bytes()[:4] == WEBM_MAGIC
    cap = cv2.VideoCapture(str(path))
    ok, frame = cap.read()
    assert ok and frame.shape[1] == 32 * SCALE


def test_overview_video_has_the_panel_beside_the_view_and_reads_back(tmp_path):
    path = tmp_path / "o.webm"
    writer = OverviewWriter(path, fps=2, size=(640, 480))
    panel = Panel(
        t=3.5,
        time_limit=60.0,
        said="I'll have some tea.",
        person="reaching cup",
        robot="move(kettle, stove)",
        description="The kettle is on the stove. " * 6,
        intent="making tea",
        suggestion="move(cup, tray)",
        outcomes=(("  3.0 s  cup -> tray: correct", "correct"),),
    )
    view = np.full((480, 640, 3), 200, np.uint8)
    for _ in range(4):
        writer.write(view, np.zeros((128, 128, 3), np.uint8), panel)
    writer.close()
    assert path.read_bytes()[:4] == WEBM_MAGIC
    ok, frame = cv2.VideoCapture(str(path)).read()
    assert ok and frame.shape == (480, 640 + PANEL_WIDTH, 3)
    side = frame[:, 640:].astype(int)
    assert (side > 150).any(axis=2).sum() > 500  # text was drawn on the dark panel


@pytest.fixture
def env():
    env = CollabEnv("make_tea")
    env.reset(seed=0)
    for _ in range(4):
        env.step(0)
    yield env
    env.close()


def test_rendering_the_overview_leaves_the_policy_view_unchanged(env):
    world = env.state.world
    before = world.render().rgb
    world.overview_camera().render()
    assert np.array_equal(world.render().rgb, before)
    assert np.array_equal(world.camera.render().rgb, world.camera.render().rgb)


@pytest.mark.parametrize("steps", [0, 12])
def test_overview_is_at_least_640x480_and_matches_a_full_render(env, steps):
    for _ in range(steps):  # the robot and the person at work, over the plate
        env.step(0)
    world = env.state.world
    fast = world.overview_camera().render()
    full = Camera(world.sim.client, OVERVIEW_CAMERA).render().rgb
    assert fast.shape == (480, 640, 3) and OVERVIEW_CAMERA.width >= 640
    differs = np.abs(fast.astype(int) - full.astype(int)).max(axis=2) > 8  # (H, W)
    assert differs.mean() < 0.01  # the static plate stands in almost pixel for pixel


def test_the_plate_rebuilds_boxes_only(env):
    with pytest.raises(ValueError, match="'robot'.*boxes only"):
        OverviewCamera(env.state.world.sim, static=("floor", "robot")).render()


def test_a_visual_copy_renders_the_same_pixels_as_the_world_it_copies():
    env = CollabEnv("make_tea", split="shifted")  # re-coloured counter and objects
    env.reset(seed=1)
    world = env.state.world
    copy = mirror.build(mirror.describe(world.sim))
    camera = OverviewCamera(copy, static=world.static_bodies())
    try:
        for _ in range(3):
            for _ in range(8):  # the person and the robot at work
                env.step(0)
            mirror.apply(copy, mirror.poses(world.sim))
            assert np.array_equal(camera.render(), world.overview_camera().render())
    finally:
        copy.close()
        env.close()


def test_a_renderer_that_cannot_write_is_reported_when_the_recorder_closes(env, tmp_path):
    folder = tmp_path / "v.webm"
    folder.mkdir()  # a folder where the video file should be
    recorder = OverviewRecorder(folder, env)
    with pytest.raises(RuntimeError, match="v.webm.*writing video failed.*cannot write"):
        recorder.close()


@pytest.mark.slow
def test_an_episode_with_the_overview_video_scores_exactly_as_one_without(tmp_path):
    plain = run_episode("make_tea", "oracle", 3, "test").record
    video = tmp_path / "v.webm"
    filmed = run_episode("make_tea", "oracle", 3, "test", video=video, view="overview").record
    assert json.dumps(filmed, sort_keys=True) == json.dumps(plain, sort_keys=True)
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 640 + PANEL_WIDTH
    assert len(plain["captions"]) + SUMMARY_FRAMES == sum(
        1 for _ in iter(lambda: cap.read()[0], False)
    )


def test_each_overview_frame_is_the_moment_of_its_decision(tmp_path, monkeypatch):
    """A frame's panel shows the decision taken at its time, from the frame it inset (the state
    the policy read, not the one after the step), and an outcome from the next frame on."""
    sent = []

    def start(self, path, env):
        self.env, self.path, self.outcomes, self._decision = env, path, [], None
        self._frames = types.SimpleNamespace(put=sent.append)  # no renderer: what it would get

    monkeypatch.setattr(OverviewRecorder, "__init__", start)
    monkeypatch.setattr(OverviewRecorder, "close", lambda self: None)
    record = run_episode(
        "make_tea", "oracle", 3, "test", video=tmp_path / "v.webm", view="overview"
    )
    captions = record.record["captions"]
    frames, held = sent[: len(captions)], sent[len(captions) :]
    assert len(held) == SUMMARY_FRAMES and all(p.summary for _, _, p in held)
    assert [p.t for _, _, p in frames] == [c["t"] for c in captions]
    assert [p.description for _, _, p in frames] == [c["generated"] for c in captions]
    scored = [line for line, _ in held[-1][2].outcomes]
    assert scored and not frames[0][2].outcomes
    for (_, _, panel), (_, _, after) in itertools.pairwise(frames):
        for line, _ in after.outcomes[len(panel.outcomes) :]:
            assert float(line.split()[0]) == panel.t  # scored by the step this frame began
    assert all(pose is not None for pose, _, _ in frames) and held[0][0] is not None


def test_run_names_an_unknown_view_in_one_line(capsys):
    from hri_demo.cli import run

    with pytest.raises(SystemExit):
        run.main(["--task", "make_tea", "--view", "top"])
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--view" in err and "overview" in err
