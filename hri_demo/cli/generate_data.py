"""``python -m hri_demo.generate_data``: record simulator episodes as training data.

Episode ``i`` of a split runs task ``i mod (number of tasks)`` with the split's seed for ``i``;
episodes already on disk are skipped (resumable); a dataset card is written at the end
(:func:`hri_demo.data.split.generate`). ``--tasks`` names the tasks episodes cycle through
(names, task files anywhere, ``library:train`` for the generated library's training tasks); by
default every task in ``tasks/``. The train split refuses the library's val and unseen tasks.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hri_demo.cli.backend import add_backend_flags, map_jobs_or_fail
from hri_demo.cli.errors import RESUMES, ArgumentParser, fail, interruptible
from hri_demo.cli.tasks import resolve_tasks, scan_or_fail, trainable_or_fail
from hri_demo.data.split import DEFAULT_EPISODES, generate, learner_from
from hri_demo.scoring.splits import SPLITS
from hri_demo.vocab.errors import HriError
from hri_demo.vocab.paths import RUNS_DIR


def parser() -> ArgumentParser:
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
        "--tasks",
        help="the tasks episodes cycle through, comma-separated names, task files, folders of"
        " them and library:train|val|unseen (the generated library's tasks of that task split;"
        " the train split takes library:train only; default: every task in tasks/)",
    )
    ap.add_argument(
        "--randomise-look",
        type=float,
        metavar="P",
        help="share of episodes whose look (colours, light, camera) is randomised: domain"
        " randomisation of training data, the shift family at wider ranges (sim/appearance.py;"
        " default 0.5 for the train split, 0 for the others)",
    )
    _learner_flags(ap)
    return ap


def _learner_flags(ap: ArgumentParser) -> None:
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


@interruptible(RESUMES)
def main(argv=None) -> int:
    ap = parser()
    add_backend_flags(ap)
    args = ap.parse_args(argv)
    if args.learner_only and args.learner is None:
        ap.error("--learner-only needs --learner")
    tasks = None if args.tasks is None else resolve_tasks(args.tasks, scan_or_fail(), "--tasks")
    if tasks and args.split == "train":
        trainable_or_fail(tasks, "--tasks")
    map_jobs = map_jobs_or_fail(args, threads=1)
    try:
        learner = None
        if args.learner is not None:
            learner = learner_from(args.learner, args.learner_share, args.learner_only)
        card = generate(
            args.split,
            args.episodes,
            args.out,
            args.workers,
            args.randomise_look,
            learner,
            map_jobs,
            tasks,
        )
    except HriError as err:
        fail(str(err))
    print(
        f"{args.split}: {card['episodes']} episodes, {card['frames']} frames -> "
        f"{args.out / args.split}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
