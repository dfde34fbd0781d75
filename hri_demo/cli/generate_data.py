"""``python -m hri_demo.generate_data``: record simulator episodes as training data.

Episode ``i`` of a split runs task ``i mod (number of tasks)`` with the split's seed for ``i``;
episodes already on disk are skipped (resumable); a dataset card is written at the end.
"""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from hri_demo.cli.backend import add_backend_flags, map_jobs_or_fail
from hri_demo.cli.errors import ArgumentParser, checkpoint_or_fail, fail
from hri_demo.data.card import write_card
from hri_demo.data.generate import (
    GENERATOR_VERSION,
    Learner,
    draw_episode_behaviour,
    episode_name,
    learner_of,
    look_of,
    version_of,
    write_episode,
)
from hri_demo.scoring.splits import SPLITS, episode_seed
from hri_demo.tasks.loader import load_tasks
from hri_demo.tasks.schema import TaskFileError
from hri_demo.vocab.paths import RUNS_DIR

#: default --randomise-look per split (the default training recipe's data); 0 for the others
DEFAULT_RANDOMISE_LOOK = {"train": 0.5}
DEFAULT_EPISODES = {"train": 240, "val": 24, "test": 48, "shifted": 48, "val_shifted": 24}


def _write(args) -> Path:
    return write_episode(*args)


def _learner(args) -> Learner | None:
    """--learner/--learner-share as a :class:`Learner`, or a one-line error naming the flag."""
    if args.learner is None:
        if args.learner_only:
            fail("--learner-only needs --learner")
        return None
    if not 0 < args.learner_share <= 1:
        fail("--learner-share must be above 0 and at most 1")
    checkpoint_or_fail(args.learner, "--learner")
    return Learner(args.learner, args.learner_share, args.learner_only)


def _drives(learner: Learner, split: str, index: int) -> bool:
    """Whether ``learner`` drives episode ``index`` of ``split``."""
    return draw_episode_behaviour(episode_seed(split, index), learner)[0] == "learner"


def main(argv=None) -> int:
    ap = ArgumentParser(prog="python -m hri_demo.generate_data", description=__doc__)
    ap.add_argument("--split", required=True, choices=SPLITS)
    ap.add_argument(
        "--episodes",
        type=int,
        help="number of episodes (default per split: "
        + ", ".join(f"{k} {v}" for k, v in DEFAULT_EPISODES.items())
        + ")",
    )
    ap.add_argument("--out", type=Path, default=RUNS_DIR / "data", help="dataset root folder")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--randomise-look",
        type=float,
        metavar="P",
        help="share of episodes whose look (colours, light, camera) is randomised: domain"
        " randomisation of training data, the shift family at wider ranges (sim/appearance.py;"
        " default 0.5 for the train split, 0 for the others)",
    )
    ap.add_argument(
        "--learner",
        type=Path,
        metavar="CHECKPOINT",
        help="a ViLing-MMT checkpoint that drives the robot in a share of the oracle episodes"
        " (behaviour 'learner': DAgger's first round, still labelled by the oracle)",
    )
    ap.add_argument(
        "--learner-share",
        type=float,
        default=0.5,
        metavar="P",
        help="share of the oracle episodes the --learner drives (default 0.5)",
    )
    ap.add_argument(
        "--learner-only",
        action="store_true",
        help="write only the episodes the --learner drives (a DAgger round's new data, for"
        " train --dagger; the others are as without a learner)",
    )
    add_backend_flags(ap)
    args = ap.parse_args(argv)
    learner = _learner(args)
    if args.randomise_look is None:
        args.randomise_look = DEFAULT_RANDOMISE_LOOK.get(args.split, 0.0)
    episodes = args.episodes if args.episodes is not None else DEFAULT_EPISODES[args.split]
    if episodes < 1 or args.workers < 1:
        fail("--episodes and --workers must be >= 1")
    map_jobs = map_jobs_or_fail(args, threads=1)
    if not 0 <= args.randomise_look <= 1:
        fail("--randomise-look must be between 0 and 1")
    try:
        tasks = list(load_tasks())
    except TaskFileError as err:
        fail(str(err))
    folder = args.out / args.split / "episodes"
    earlier = look_of(folder)
    if earlier is not None and earlier != args.randomise_look:
        fail(
            f"--randomise-look {args.randomise_look}: {folder} holds episodes generated with"
            f" {earlier} (use another --out)"
        )
    version = version_of(folder)
    if version not in (None, GENERATOR_VERSION):
        fail(
            f"--out {args.out}: {folder} holds episodes of generator version {version}, this"
            f" checkout writes {GENERATOR_VERSION} (use another --out)"
        )
    earlier_learner = learner_of(folder)
    if version is not None and earlier_learner != learner:  # version None: no episodes yet
        fail(
            f"--learner {args.learner}: {folder} holds episodes generated with"
            f" {earlier_learner or 'no learner'} (use another --out)"
        )
    jobs = [
        (args.out, tasks[i % len(tasks)], args.split, i, args.randomise_look, learner)
        for i in range(episodes)
        if not (learner and learner.only) or _drives(learner, args.split, i)
    ]
    todo = [j for j in jobs if not (folder / f"{episode_name(j[1], j[3])}.json").exists()]
    with tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=args.split, unit="ep") as bar:
        for _ in map_jobs(_write, todo):
            bar.update()
    card = write_card(args.out / args.split)
    print(
        f"{args.split}: {card['episodes']} episodes, {card['frames']} frames -> "
        f"{args.out / args.split}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
