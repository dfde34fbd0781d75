"""Memory over many episodes in one process: does anything grow?

Two loops in this process, each printing the resident set size (RSS, from ``psutil``) as it goes
and the least-squares slope of RSS against the iteration after a warm-up (the first
``--warmup`` iterations fill caches: the learned policy's word table, PyBullet's mesh cache):

1. ``--episodes`` episodes of ``--policy`` (default the learned ``vilingmmt``, loaded once, as an
   ``evaluate`` worker does), tasks and seeds taken in turn, each with its overview video written;
2. ``--cycles`` make/close cycles of the env (``gym.make("hri_demo/Collab-v0")``, one reset and
   ten steps each), as an RL library's vectorised env restarts do.

A leak shows as a slope that stays above zero as the loop grows; a flat process shows a slope of
a few KiB per iteration either way (allocator noise).

    python benchmarks/memory.py [--episodes 40] [--cycles 15] [--policy vilingmmt] [--warmup 5]

Needs ``psutil``, the optional extra ``pip install -e '.[bench]'`` (``--help`` runs without it).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import gymnasium as gym
import numpy as np

from hri_demo.cli.errors import ArgumentParser, counts_or_fail, fail
from hri_demo.harness.batch import policy_for
from hri_demo.harness.episode import run_episode
from hri_demo.tasks.loader import task_names

MIB = 2**20
BENCH_EXTRA = "pip install -e '.[bench]'"


def process_or_fail():
    """This process as ``psutil`` sees it, or a one-line error naming the extra to install."""
    try:
        import psutil
    except ImportError:
        fail(f"benchmarks/memory.py reads the resident memory with psutil: {BENCH_EXTRA}")
    return psutil.Process()


def rss(process) -> float:
    """The resident set size of ``process`` (a ``psutil.Process``), MiB."""
    return process.memory_info().rss / MIB


def slope(values: list[float], warmup: int) -> str:
    """Least-squares slope of ``values`` (MiB) per iteration after ``warmup``, in KiB per
    iteration; ``—`` with fewer than two values after the warm-up."""
    y = np.asarray(values[max(warmup, 0) :])
    if len(y) < 2:
        return "—"
    return f"{float(np.polyfit(np.arange(len(y)), y, 1)[0] * 1024):+.1f} KiB"


def report(name: str, values: list[float], warmup: int) -> None:
    start, end = values[min(warmup, len(values) - 1)], values[-1]
    print(
        f"{name}: RSS {values[0]:.0f} MiB after the first, {start:.0f} after warm-up ({warmup}),"
        f" {end:.0f} after the last ({len(values)}); slope after warm-up"
        f" {slope(values, warmup)} per iteration"
    )


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--cycles", type=int, default=15)
    ap.add_argument("--policy", default="vilingmmt")
    ap.add_argument("--warmup", type=int, default=5)
    args = ap.parse_args(argv)
    counts_or_fail({"--episodes": args.episodes, "--cycles": args.cycles})
    if args.warmup < 0:
        fail(f"--warmup: must be >= 0, got {args.warmup}")
    process = process_or_fail()
    tasks = task_names()
    print(f"RSS at start {rss(process):.0f} MiB")
    values = []
    with tempfile.TemporaryDirectory() as tmp:
        policy = policy_for(args.policy)
        for i in range(args.episodes):
            task, video = tasks[i % len(tasks)], Path(tmp) / "video.webm"
            run_episode(task, policy, 2_000_000 + i // len(tasks), "test", video=video)
            values.append(rss(process))
            print(f"  episode {i + 1} ({task}): {values[-1]:.1f} MiB", flush=True)
    report(f"{args.episodes} episodes of {args.policy}", values, args.warmup)
    cycles = []
    for i in range(args.cycles):
        env = gym.make("hri_demo/Collab-v0", task=tasks[i % len(tasks)])
        env.reset(seed=i)
        for _ in range(10):
            env.step(0)
        env.close()
        cycles.append(rss(process))
        print(f"  make/close cycle {i + 1}: {cycles[-1]:.1f} MiB", flush=True)
    report(f"{args.cycles} env make/close cycles", cycles, min(args.warmup, args.cycles - 2))


if __name__ == "__main__":
    main()
