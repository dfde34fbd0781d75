"""Train a PPO agent (Stable-Baselines3) on ``hri_demo/Collab-v0`` in one command.

    pip install -e '.[rl]'
    python examples/ppo.py --task make_tea --steps 4096 --envs 2 --out runs/ppo

``--task`` is a task's name or the path of a task file anywhere, as ``run --task`` takes.

``--obs image`` (default) gives the agent what the learned policy sees: the camera image, the
utterances as token ids and whether the robot is busy (``MultiInputPolicy``: a CNN on the image,
an MLP on the rest). ``--obs state`` renders nothing: the token ids, the busy flag and where each
object is (``state=True``; ground truth), several times faster per step. With ``--envs`` above 1
the envs step in worker processes (``SubprocVecEnv``), each seeded from ``--seed``. Writes
``OUT/ppo.zip`` (the agent: ``PPO.load``), ``OUT/progress.csv`` (SB3's training log) and
``OUT/N.monitor.csv``, one per env N (a row per finished episode); prints the mean return.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hri_demo  # noqa: F401  (registers the env)
from hri_demo.cli.errors import ArgumentParser, fail
from hri_demo.cli.tasks import resolve_task, scan_or_fail
from hri_demo.tasks.loader import user_path
from hri_demo.vocab.paths import RUNS_DIR

ENV_ID = "hri_demo:hri_demo/Collab-v0"  # "module:id": each env worker process imports hri_demo
OBSERVATIONS = {
    "image": {"text": "tokens"},
    "state": {"text": "tokens", "image": False, "state": True},
}


def parse_args(argv):
    scan = scan_or_fail()
    ap = ArgumentParser(prog="python examples/ppo.py", description=__doc__.splitlines()[0])
    names = ", ".join(scan.tasks)
    ap.add_argument(
        "--task", default="make_tea", metavar="TASK", help=f"one of: {names}; or a task file"
    )
    ap.add_argument("--steps", type=int, default=4096, help="env steps in all (default 4096)")
    ap.add_argument("--envs", type=int, default=2, help="envs stepped in parallel (default 2)")
    ap.add_argument("--obs", choices=list(OBSERVATIONS), default="image")
    ap.add_argument("--n-steps", type=int, default=256, help="steps per env per PPO update")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    ap.add_argument("--out", type=Path, default=RUNS_DIR / "ppo")
    args = ap.parse_args(argv)
    # a task file goes to each env as its absolute path: a worker process may have started
    # before the file joined this process's registry, in another folder (a forkserver keeps the
    # environment and folder it began with)
    name = resolve_task(args.task, scan, "--task")
    args.env_task = str(user_path(args.task).resolve()) if args.task.endswith(".toml") else name
    args.task = name
    for flag in ("steps", "envs", "n_steps", "threads"):
        if getattr(args, flag) < 1:
            fail(f"--{flag.replace('_', '-')}: must be >= 1")
    if args.n_steps * args.envs < 2:
        fail("--n-steps: --n-steps x --envs must be at least 2 (one PPO minibatch)")
    return args


def train(args) -> Path:
    """Train and save the agent; returns the path of ``ppo.zip``."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    env = make_vec_env(
        ENV_ID,
        n_envs=args.envs,
        seed=args.seed,
        env_kwargs={"task": args.env_task, **OBSERVATIONS[args.obs]},
        monitor_dir=str(args.out),
        vec_env_cls=SubprocVecEnv if args.envs > 1 else DummyVecEnv,
    )
    batch = min(64, args.n_steps * args.envs)
    agent = PPO(
        "MultiInputPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=batch,
        seed=args.seed,
        device="cpu",
    )
    agent.set_logger(configure(str(args.out), ["csv"]))
    try:
        agent.learn(total_timesteps=args.steps)
    finally:
        env.close()
    agent.save(args.out / "ppo.zip")
    return args.out / "ppo.zip"


def mean_return(out: Path) -> tuple[int, float | None]:
    """Episodes finished during training and their mean return (from the monitor files)."""
    returns = []
    for path in sorted(out.glob("*monitor.csv")):
        lines = path.read_text().splitlines()[2:]  # a JSON comment line, then the header
        returns += [float(line.split(",")[0]) for line in lines if line]
    return len(returns), (sum(returns) / len(returns) if returns else None)


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        fail("examples/ppo.py needs Stable-Baselines3: pip install -e '.[rl]'")
    path = train(args)
    episodes, mean = mean_return(args.out)
    said = f"mean return {mean:.2f}" if mean is not None else "no episode finished yet"
    print(
        f"trained PPO on {args.task} for {args.steps} steps -> {path} ({episodes} episodes, {said})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
