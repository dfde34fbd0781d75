"""Episode wall time over simulated time, and the env's overhead over bare PyBullet.

1. ``run --task make_tea`` with video on (run's default rate: the observed frames), for each
   of ``--policies`` (default: the learned ``vilingmmt`` and the ``oracle``, side by side): wall
   seconds / simulated seconds, median of ``--runs`` runs (SPEC §8 target, learned policy in the
   loop: <= 0.3).
2. The env's time per ``step`` divided by the time of the bare PyBullet work it wraps: the same
   number of ``stepSimulation`` calls and one camera render, measured in the same world.
3. In the same episode, one camera render with the robot's unseen links culled
   (``World.render``) against the full render (``Camera.render``), alternated: medians, ratio.
4. Env steps per second as an RL library steps it (no-op actions, ``text="tokens"``), with the
   image and without (``image=False, state=True``: no render), one env and ``--vec`` envs
   vectorized (``gym.make_vec``, sync: one process; async: a worker process each), side by side:
   the median of ``--repeats`` runs of ``--env-steps`` steps each (after a reset and one step).

5. The oracle's wall/sim time with no video, with the policy-view video and with the overview
   video (``run``'s default since the demo video), seeds alternated view by view: medians (target
   with video <= 0.3); and one overview render against one policy-camera render.

    python benchmarks/episode_speed.py [--runs 3] [--policies vilingmmt,oracle] [--env-only]
        [--env-steps 40] [--repeats 3] [--vec 2] [--views-only]
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from hri_demo.cli.errors import ArgumentParser, counts_or_fail
from hri_demo.cli.evaluate import policies_or_fail
from hri_demo.envs.collab import CollabEnv
from hri_demo.harness.episode import policy_rng, run_episode
from hri_demo.policies.registry import make_policy
from hri_demo.vocab.actions import encode


def episode_ratio(
    policy: str, seed: int, out: Path | None, view: str = "policy"
) -> tuple[float, float]:
    """Wall / simulated seconds of one make_tea episode (``out`` None: no video), and the wall."""
    video = None if out is None else out / f"s{seed}-{view}.webm"
    t0 = time.perf_counter()
    record = run_episode("make_tea", policy, seed, "test", video=video, view=view).record
    wall = time.perf_counter() - t0
    return wall / record["episode_time_s"], wall


def step_overhead(seed: int, steps: int = 40) -> tuple[float, float, float, float]:
    """Median seconds per env step (oracle acting), per bare physics+render interval, and per
    full and culled render (alternated before each step, so the arm is seen at home and at work).
    """
    env = CollabEnv("make_tea")
    obs, _ = env.reset(seed=seed)
    policy = make_policy("oracle")
    policy.reset(env.task, policy_rng(seed))
    world = env.state.world
    env_times, full, culled = [], [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        world.camera.render()
        t1 = time.perf_counter()
        world.render()
        culled.append(time.perf_counter() - t1)
        full.append(t1 - t0)
        action = encode(policy.act(obs, env.state).move)
        t0 = time.perf_counter()
        obs, _, term, trunc, _ = env.step(action)
        env_times.append(time.perf_counter() - t0)
        if term or trunc:
            break
    ticks = round(env.decision_interval / world.sim.time_step)
    bare = []
    for _ in range(len(env_times)):
        t0 = time.perf_counter()
        for _ in range(ticks):
            world.sim.client.stepSimulation()
        world.render()
        bare.append(time.perf_counter() - t0)
    env.close()
    medians = (statistics.median(x) for x in (env_times, bare, full, culled))
    return tuple(medians)


ENV_ID = "hri_demo:hri_demo/Collab-v0"  # "module:id": async workers import hri_demo first
OBSERVATIONS = {"image": {"text": "tokens"}, "no image": {"text": "tokens", "image": False}}


def steps_per_second(options: dict, mode: str, envs: int, steps: int) -> float:
    """Env steps per second (all envs together) over ``steps`` no-op steps of make_tea;
    ``mode``: "single" (one env, ``gym.make``) or a ``make_vec`` vectorization mode."""
    if mode == "single":
        env, envs = gym.make(ENV_ID, task="make_tea", **options), 1
        action = 0
    else:
        env = gym.make_vec(ENV_ID, envs, vectorization_mode=mode, task="make_tea", **options)
        action = np.zeros(envs, np.int64)
    try:
        env.reset(seed=0)
        env.step(action)  # (an async worker's first step also pays for its start)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(action)  # (an episode is 300 steps: none ends in a short run)
        return steps * envs / (time.perf_counter() - t0)
    finally:
        env.close()


def env_rates(steps: int, repeats: int, vec: int) -> None:
    modes = ["single", "sync", "async"]
    print(f"env steps/s, make_tea, median of {repeats} x {steps} steps ({vec} envs vectorized):")
    print(f"{'':>10}" + "".join(f"{m if m == 'single' else f'{m} x{vec}':>12}" for m in modes))
    for label, options in OBSERVATIONS.items():
        rates = [
            statistics.median(steps_per_second(options, m, vec, steps) for _ in range(repeats))
            for m in modes
        ]
        print(f"{label:>10}" + "".join(f"{r:12.1f}" for r in rates))


def view_ratios(runs: int) -> None:
    """Item 5 of the module docstring: the oracle without video, with each view's video."""
    ratios: dict[str, list[float]] = {"no video": [], "policy": [], "overview": []}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(runs):
            for view in ratios:
                out = None if view == "no video" else Path(tmp)
                ratios[view].append(episode_ratio("oracle", seed, out, view=_view(view))[0])
    for view, values in ratios.items():
        print(
            f"episode wall/sim time, make_tea oracle, {view}"
            f"{' video' if view != 'no video' else ''}, {runs} runs: median "
            f"{statistics.median(values):.3f} (runs: {', '.join(f'{r:.3f}' for r in values)})"
            f"{'  target <= 0.3' if view != 'no video' else ''}"
        )
    env = CollabEnv("make_tea")
    env.reset(seed=0)
    world, overview = env.state.world, None
    policy_s, overview_s = [], []
    for _ in range(10):
        env.step(0)
        t0 = time.perf_counter()
        world.render()
        t1 = time.perf_counter()
        overview = overview or world.overview_camera()
        overview.render()
        policy_s.append(t1 - t0)
        overview_s.append(time.perf_counter() - t1)
    env.close()
    policy_ms, overview_ms = (statistics.median(x[1:]) * 1e3 for x in (policy_s, overview_s))
    print(f"render: policy camera {policy_ms:.1f} ms, overview {overview_ms:.1f} ms (medians)")


def _view(name: str) -> str:
    return "policy" if name == "no video" else name


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--policies", default="vilingmmt,oracle")
    ap.add_argument("--env-only", action="store_true", help="only the env steps/s (part 4)")
    ap.add_argument("--env-steps", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--vec", type=int, default=2, help="envs of the vectorized runs")
    ap.add_argument("--views-only", action="store_true", help="only item 5 (the video views)")
    args = ap.parse_args(argv)
    counts = {"--runs": args.runs, "--env-steps": args.env_steps, "--repeats": args.repeats}
    counts["--vec"] = args.vec
    counts_or_fail(counts)  # each a count: never a median of nothing, nor no env
    policies = [] if args.env_only or args.views_only else policies_or_fail(args.policies)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if args.env_only:
        env_rates(args.env_steps, args.repeats, args.vec)
        return
    view_ratios(args.runs)
    if args.views_only:
        return
    for policy in policies:
        with tempfile.TemporaryDirectory() as tmp:
            ratios = [episode_ratio(policy, seed, Path(tmp))[0] for seed in range(args.runs)]
        print(
            f"episode wall/sim time, make_tea {policy}, video on, {args.runs} runs: "
            f"median {statistics.median(ratios):.3f} "
            f"(runs: {', '.join(f'{r:.3f}' for r in ratios)})  target <= 0.3"
        )
    env_s, bare_s, full_s, culled_s = step_overhead(seed=0)
    print(
        f"env step {env_s * 1e3:.1f} ms vs bare PyBullet stepping+render {bare_s * 1e3:.1f} ms "
        f"per 0.5 s decision interval: ratio {env_s / bare_s:.2f}"
    )
    print(
        f"camera render {full_s * 1e3:.1f} ms full vs {culled_s * 1e3:.1f} ms with the robot's "
        f"unseen links culled: ratio {culled_s / full_s:.2f}"
    )
    env_rates(args.env_steps, args.repeats, args.vec)
    print(f"numpy {np.__version__}")


if __name__ == "__main__":
    main()
