"""``python -m hri_demo.make_tasks``: compose new task files from the catalogue.

Activities (making tea, washing up, packing a lunch, ...) from the grammar in
``hri_demo/tasks/generator.py``; each file written is loaded back with the task loader. The same
``--seed`` and ``--count`` give the same files. The defaults remake the committed library
``tasks/generated/`` (``tasks/generated/README.md``), which ``tasks/`` does not list as tasks.
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import numpy as np

from hri_demo.cli.errors import ArgumentParser, fail, interruptible
from hri_demo.scoring.splits import task_splits
from hri_demo.tasks.generator import (
    LIBRARY_COUNT,
    LIBRARY_DIR,
    LIBRARY_SEED,
    generate_tasks,
    shipped_signatures,
    stale_files,
    write_tasks,
)
from hri_demo.tasks.loader import load_task, load_tasks
from hri_demo.tasks.schema import TaskFileError
from hri_demo.vocab.errors import HriError
from hri_demo.vocab.paths import shown


def parse_args(argv):
    ap = ArgumentParser(prog="python -m hri_demo.make_tasks", description=__doc__)
    ap.add_argument("--count", type=int, default=LIBRARY_COUNT, help="tasks to write")
    ap.add_argument("--seed", type=int, default=LIBRARY_SEED, help="the generator's seed")
    ap.add_argument("--out", type=Path, default=LIBRARY_DIR, help="folder to write them to")
    args = ap.parse_args(argv)
    if args.count < 1:
        ap.error("argument --count: must be >= 1")
    if args.seed < 0:
        ap.error("argument --seed: must be >= 0")
    if args.out.exists() and not args.out.is_dir():
        ap.error(f"argument --out: {args.out} is a file, not a folder")
    return args


@interruptible()
def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        avoid = shipped_signatures(load_tasks())
    except TaskFileError as err:
        fail(str(err))
    try:
        tasks = generate_tasks(args.count, np.random.default_rng(args.seed), avoid)
    except HriError as err:
        fail(str(err))
    stale = stale_files([t["name"] for t in tasks], args.out)
    if stale:
        fail(
            f"--out {args.out}: holds {len(stale)} task files this run would not write "
            f"(e.g. {stale[0].name}); remove them or choose another folder"
        )
    try:
        paths = write_tasks(tasks, args.out, args.seed)
        loaded = {task.name: task for task in map(load_task, paths)}
    except OSError as err:
        fail(f"--out {args.out}: cannot write ({err.strerror})")
    except TaskFileError as err:  # a grammar bug: name the file
        fail(f"generated a file the loader refuses: {err}")
    if args.out.resolve() == LIBRARY_DIR.resolve():
        splits = Counter(task_splits(loaded).values())
        shares = ", ".join(f"{name} {splits[name]}" for name in ("train", "val", "unseen"))
        print(f"wrote {len(paths)} task files to {args.out} (task splits: {shares})")
    elif args.seed == LIBRARY_SEED:
        print(
            f"wrote {len(paths)} task files to {args.out}: seed {LIBRARY_SEED} remakes the"
            f" committed library's first {len(paths)} tasks ({shown(LIBRARY_DIR)}; the shipped"
            " model trained on its train tasks); another --seed gives new ones"
        )
    else:
        print(f"wrote {len(paths)} task files to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
