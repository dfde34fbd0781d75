"""``python -m hri_demo.run``: watch one episode.

Prints the timeline and a summary; writes episode.json, timeline.txt and a video.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail, folder_or_fail, interruptible
from hri_demo.cli.tasks import resolve_task, scan_or_fail
from hri_demo.harness.batch import set_threads
from hri_demo.harness.episode import DEFAULT_VIDEO_FPS, VIEWS, add_speedup, run_episode
from hri_demo.harness.timeline import format_summary, format_timeline
from hri_demo.policies.options import UnknownPolicyError
from hri_demo.policies.registry import DEFAULT_POLICY, make_policy, policy_names
from hri_demo.scoring.splits import EPISODE_SPLITS, SEEDS_PER_SPLIT, episode_seed
from hri_demo.vocab.paths import RUNS_DIR


def add_seed_flags(ap: ArgumentParser) -> None:
    """``--seed S`` or ``--episode N`` (episode N of ``--split``); :func:`resolve_seed` after
    parsing sets ``args.seed``."""
    which = ap.add_mutually_exclusive_group()
    which.add_argument(
        "--seed",
        type=int,
        help="episode seed (default 0; evaluate's rows name theirs: seed 2000003 is episode 3 of"
        " test)",
    )
    which.add_argument(
        "--episode",
        type=int,
        metavar="N",
        help="episode N of --split, the one evaluate --seeds N runs (seed = the split's base + N)",
    )


def resolve_seed(ap: ArgumentParser, args: argparse.Namespace) -> None:
    """``args.seed``: the one given, episode ``args.episode``'s of ``args.split``, or 0."""
    if args.episode is not None:
        if not 0 <= args.episode < SEEDS_PER_SPLIT:
            ap.error(f"argument --episode: must be >= 0 and < {SEEDS_PER_SPLIT}")
        args.seed = episode_seed(args.split, args.episode)
    args.seed = 0 if args.seed is None else args.seed
    if not 0 <= args.seed < 2**63:
        ap.error("argument --seed: must be >= 0 and < 2**63")


def parse_args(argv, task_names) -> argparse.Namespace:
    ap = ArgumentParser(prog="python -m hri_demo.run", description=__doc__)
    ap.add_argument(
        "--task",
        required=True,
        metavar="TASK",
        help="one of: " + ", ".join(task_names) + "; or the path of a task file anywhere"
        " (python -m hri_demo.tasks list shows every file of tasks/, broken ones too)",
    )
    ap.add_argument(
        "--policy",
        default=DEFAULT_POLICY,
        metavar="POLICY",
        help="one of: " + ", ".join(policy_names()) + f" (default {DEFAULT_POLICY}); "
        "vilingmmt=PATH runs a learned checkpoint, vilingmmt:OPTION=V[+…] sets its decision rules"
        " (an unknown OPTION is answered with the list)",
    )
    add_seed_flags(ap)
    ap.add_argument(
        "--split",
        choices=list(EPISODE_SPLITS),
        default="test",
        help="paraphrases, layouts and looks the episode uses (scoring/splits.py; default test)",
    )
    ap.add_argument("--out", type=Path, help="output folder (default runs/TASK-POLICY-sSEED)")
    ap.add_argument("--gui", action="store_true", help="open the PyBullet window")
    ap.add_argument("--no-video", action="store_true", help="do not write video.webm")
    ap.add_argument(
        "--view",
        choices=VIEWS,
        default="overview",
        help="video: overview (wide camera and a panel of what is said, described and scored; a"
        " frame a decision) or policy (the policy's own camera; --video-fps) (default overview)",
    )
    ap.add_argument(
        "--video-fps",
        type=float,
        default=DEFAULT_VIDEO_FPS,
        help=f"video frame rate (default {DEFAULT_VIDEO_FPS:g}: the frames the policy sees, no"
        " extra rendering; a higher rate renders frames in between and slows the episode)",
    )
    ap.add_argument(
        "--no-baseline", action="store_true", help="skip the person-alone run (no speedup)"
    )
    args = ap.parse_args(argv)
    if args.policy not in policy_names() and not args.policy.startswith("vilingmmt"):
        ap.error(
            f"argument --policy: invalid choice: {args.policy!r} "
            f"(choose from {', '.join(policy_names())})"
        )
    resolve_seed(ap, args)
    if not 0 < args.video_fps <= 30:
        ap.error("argument --video-fps: must be > 0 and <= 30")
    if args.gui and not os.environ.get("DISPLAY"):
        ap.error("argument --gui: no display here (DISPLAY is not set); run headless instead")
    return args


@interruptible()
def main(argv=None) -> int:
    scan = scan_or_fail()
    args = parse_args(argv, list(scan.tasks))
    task = resolve_task(args.task, scan, "--task")
    try:
        make_policy(args.policy)
    except UnknownPolicyError as err:
        fail(f"--policy: {err}")
    out = folder_or_fail(args.out or RUNS_DIR / f"{task}-{args.policy}-s{args.seed}", "--out")
    set_threads(1)  # more threads oversubscribe a shared machine (benchmarks/decision_latency.py)
    video = None if args.no_video else out / "video.webm"
    for earlier in ("attention.json", "video.webm"):  # this run writes its own, or none
        (out / earlier).unlink(missing_ok=True)
    shutil.rmtree(out / "attention", ignore_errors=True)
    result = run_episode(
        task,
        args.policy,
        args.seed,
        args.split,
        video=video,
        video_fps=args.video_fps,
        gui=args.gui,
        view=args.view,
        attention=out,
    )
    record = result.record
    if not args.no_baseline:
        alone = run_episode(task, "none", args.seed, args.split).record
        add_speedup(record, alone)
    lines = format_timeline(result.events, record)
    (out / "episode.json").write_text(json.dumps(record, indent=2) + "\n")
    (out / "timeline.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print()
    print("\n".join(format_summary(record)))
    written = ["episode.json", "timeline.txt", "attention.json", "attention/", "video.webm"]
    written = [w for w in written if (out / w).exists()]  # attention: a learned policy's
    print(f"wrote {out}/: {', '.join(written)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
