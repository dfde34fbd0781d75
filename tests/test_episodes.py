"""Whole episodes: every shipped task, with the person alone and with the oracle's help."""

import json
import subprocess
import sys

import pytest

from hri_demo.cli.run import parse_args
from hri_demo.harness.batch import Job
from hri_demo.harness.episode import run_episode
from hri_demo.tasks.loader import task_names

SEEDS = range(5)
CASES = [(t, s) for t in task_names() for s in SEEDS]


@pytest.mark.parametrize(("task", "seed"), CASES, ids=[f"{t}-s{s}" for t, s in CASES])
def test_task_completes_alone_and_with_the_oracle(task, seed):
    alone = run_episode(task, "none", seed).record
    helped = run_episode(task, "oracle", seed).record
    assert alone["completed"], alone["steps"]
    assert helped["completed"], helped["steps"]
    assert alone["counts"]["interventions"] == 0
    assert helped["metrics"]["precision"] == 1.0
    assert helped["metrics"]["recall"] >= 0.9
    for opp in helped["opportunities"]:
        if opp["outcome"] == "missed":
            assert "physically too slow" in opp["why_missed"]


def test_run_make_tea_with_the_oracle(tmp_path):
    """The demo: at least three correct interventions, skipped steps, faster than alone; nothing
    on stderr."""
    out = tmp_path / "tea"
    cmd = [
        sys.executable,
        "-m",
        "hri_demo.run",
        "--task",
        "make_tea",
        "--policy",
        "oracle",
        "--seed",
        "0",
        "--out",
        str(out),
    ]
    (out / "attention").mkdir(parents=True)  # a learned policy's run before, in the same folder
    (out / "attention" / "t001.0.png").write_bytes(b"")
    (out / "attention.json").write_text("[]\n")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no banner or codec note, from the video's processes either
    assert proc.stdout.splitlines()[-1] == f"wrote {out}/: episode.json, timeline.txt, video.webm"
    assert not (out / "attention").exists() and not (out / "attention.json").exists()
    record = json.loads((out / "episode.json").read_text())
    assert record["completed"]
    outcomes = [iv["outcome"] for iv in record["interventions"]]
    assert len(outcomes) >= 3 and set(outcomes) == {"correct"}
    assert record["completion_time_s"] < record["alone_completion_time_s"]
    assert record["metrics"]["speedup"] > 0
    for key in (
        "task",
        "policy",
        "seed",
        "completed",
        "completion_time_s",
        "interventions",
        "opportunities",
        "captions",
        "metrics",
    ):
        assert key in record
    helped = {o["step"] for o in record["opportunities"] if o["outcome"] == "helped"}
    assert helped and not any(f"starts {step}" in proc.stdout for step in helped)
    assert "person  skips" in proc.stdout  # the person passes over what the robot did
    assert "decides move(" in proc.stdout and "-> correct" in proc.stdout
    assert (out / "video.webm").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--task", "teapot"], "argument --task: invalid choice"),
        (["--task", "make_tea", "--policy", "psychic"], "argument --policy: invalid choice"),
        (["--task", "make_tea", "--seed", "-3"], "argument --seed: must be >= 0"),
        (["--task", "make_tea", "--seed", "x"], "argument --seed: invalid int value"),
        (["--task", "make_tea", "--video-fps", "0"], "argument --video-fps: must be > 0"),
        (["--task", "make_tea", "--episode", "-1"], "argument --episode: must be >= 0"),
        (["--task", "make_tea", "--seed", "1", "--episode", "2"], "not allowed with argument"),
    ],
    ids=["task", "policy", "negative-seed", "non-int-seed", "video-fps", "episode", "both"],
)
def test_run_rejects_bad_flags_with_one_line(args, message):
    proc = subprocess.run(
        [sys.executable, "-m", "hri_demo.run", *args], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize(("fps", "per_step"), [(2.0, 1), (4.0, 2)], ids=["decision-rate", "4fps"])
def test_video_at_the_decision_rate_renders_no_extra_frames(fps, per_step):
    """At 2 fps (run's default) the video is the observed frames themselves; 4 fps adds one."""
    from hri_demo.envs.collab import CollabEnv

    env = CollabEnv("make_tea", video_fps=fps)
    try:
        obs, _ = env.reset(seed=0)
        env.frames.clear()
        for _ in range(3):
            obs, *_ = env.step(0)
        assert len(env.frames) == 3 * per_step
        assert env.frames[-1] is obs["image"]  # the observed frame, not a second render
    finally:
        env.close()


def test_run_episode_n_is_the_episode_evaluate_runs_as_seeds_n():
    for split in ("test", "shifted", "test_noisy"):
        args = parse_args(["--task", "make_tea", "--episode", "3", "--split", split], ["make_tea"])
        assert args.seed == Job("make_tea", "vilingmmt", split, 3).seed
    assert parse_args(["--task", "make_tea"], ["make_tea"]).seed == 0
    assert parse_args(["--task", "make_tea", "--seed", "7"], ["make_tea"]).seed == 7
