"""Generating a split of training data (:func:`generate`, ``python -m hri_demo.generate_data``).

Episode ``i`` of a split runs task ``i mod (number of tasks)`` with the split's seed for ``i``;
episodes already on disk are skipped (resumable), and a dataset card is written at the end. A
folder never mixes episodes of two looks, generator versions, learners or task lists. Errors are
:class:`~hri_demo.vocab.errors.DataError` with a one-line message naming the flag at fault.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from tqdm import tqdm

from hri_demo.data.card import write_card
from hri_demo.data.generate import (
    GENERATOR_VERSION,
    Learner,
    draw_episode_behaviour,
    episode_name,
    learner_of,
    look_of,
    parse_episode_name,
    version_of,
    write_episode,
)
from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS, load_checkpoint
from hri_demo.scoring.splits import SPLITS, episode_seed
from hri_demo.tasks.loader import load_tasks
from hri_demo.tasks.schema import TaskFileError
from hri_demo.vocab.errors import DataError, reason
from hri_demo.vocab.paths import RUNS_DIR
from hri_demo.vocab.processes import worker_pool

#: default randomise_look per split (the default training recipe's data); 0 for the others
DEFAULT_RANDOMISE_LOOK = {"train": 0.5}
DEFAULT_EPISODES = {"train": 240, "val": 24, "test": 48, "shifted": 48, "val_shifted": 24}


def generate(
    split: str,
    episodes: int | None = None,
    out: Path = RUNS_DIR / "data",
    workers: int = 2,
    randomise_look: float | None = None,
    learner: Learner | None = None,
    map_jobs: Callable[[Callable, Iterable], Iterator] | None = None,
    tasks: list[str] | None = None,
    label: str | None = None,
) -> dict:
    """Write the first ``episodes`` episodes of ``split`` (default :data:`DEFAULT_EPISODES`)
    under ``out/split/episodes`` with ``workers`` processes, those of ``learner.only`` alone;
    ``randomise_look``: the share of episodes whose look is randomised (default
    :data:`DEFAULT_RANDOMISE_LOOK`); ``map_jobs(fn, jobs)``: where the episodes run (by default
    ``workers`` worker processes here; ``hri_demo.harness`` has a Ray one); ``tasks``: the tasks
    episodes cycle through (default: every task of the registry); ``label``: the progress bar's
    name (default the split's). Returns the split's dataset card."""
    if split not in SPLITS:
        raise DataError(f"--split {split!r}: use one of {', '.join(SPLITS)}")
    look = DEFAULT_RANDOMISE_LOOK.get(split, 0.0) if randomise_look is None else randomise_look
    episodes = DEFAULT_EPISODES[split] if episodes is None else episodes
    check_sizes(episodes, workers, look)
    tasks = task_names() if tasks is None else list(tasks)
    if not tasks:
        raise DataError("--tasks: no task given")
    folder = out / split / "episodes"
    check_folder(folder, out, look, learner)
    check_tasks(folder, tasks)
    jobs = [
        (out, tasks[i % len(tasks)], split, i, look, learner)
        for i in range(episodes)
        if not (learner and learner.only) or drives(learner, split, i)
    ]
    run_jobs(jobs, folder, label or split, workers, map_jobs)
    return write_card(out / split)


def learner_from(checkpoint: Path, share: float = 0.5, only: bool = False) -> Learner:
    """A :class:`Learner` of ``checkpoint`` (``--learner``) driving ``share`` of the oracle
    episodes, or a :class:`DataError` when the share is out of range or the file not a
    readable checkpoint."""
    if not 0 < share <= 1:
        raise DataError("--learner-share must be above 0 and at most 1")
    try:
        load_checkpoint(Path(checkpoint))
    except CHECKPOINT_ERRORS as err:
        raise DataError(
            f"--learner {checkpoint}: not a readable ViLing-MMT checkpoint ({reason(err)})"
        ) from None
    return Learner(checkpoint, share, only)


def check_sizes(episodes: int, workers: int, look: float) -> None:
    for flag, value in (("--episodes", episodes), ("--workers", workers)):
        if value < 1:
            raise DataError(f"{flag}: must be >= 1, got {value}")
    if not 0 <= look <= 1:
        raise DataError("--randomise-look must be between 0 and 1")


def task_names() -> list[str]:
    """The tasks' names, in the order episodes cycle through them."""
    try:
        return list(load_tasks())
    except TaskFileError as err:
        raise DataError(str(err)) from None


def check_folder(folder: Path, out: Path, look: float, learner: Learner | None) -> None:
    """A :class:`DataError` when the episodes already in ``folder`` were generated with another
    look, generator version or learner than these."""
    earlier = look_of(folder)
    if earlier is not None and earlier != look:
        raise DataError(
            f"--randomise-look {look}: {folder} holds episodes generated with {earlier}"
            " (use another --out)"
        )
    version = version_of(folder)
    if version not in (None, GENERATOR_VERSION):
        raise DataError(
            f"--out {out}: {folder} holds episodes of generator version {version}, this"
            f" checkout writes {GENERATOR_VERSION} (use another --out)"
        )
    earlier_learner = learner_of(folder)
    if version is not None and earlier_learner != learner:  # version None: no episodes yet
        named = learner.checkpoint if learner else None
        raise DataError(
            f"--learner {named}: {folder} holds episodes generated with"
            f" {earlier_learner or 'no learner'} (use another --out)"
        )


def check_tasks(folder: Path, tasks: list[str]) -> None:
    """A :class:`DataError` when an episode already in ``folder`` ran another task than the one
    ``tasks`` gives its index (it was generated with another task list)."""
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
        if (named := parse_episode_name(path.stem)) is None:
            continue
        task, index = named
        if task != (want := tasks[index % len(tasks)]):
            raise DataError(
                f"--tasks: {folder} holds episode {index} of {task}, these tasks give it"
                f" {want}: it was generated with another task list (use another --out)"
            )


def drives(learner: Learner, split: str, index: int) -> bool:
    """Whether ``learner`` drives episode ``index`` of ``split``."""
    return draw_episode_behaviour(episode_seed(split, index), learner)[0] == "learner"


def _write(job: tuple) -> Path:
    return write_episode(*job)


def run_jobs(jobs: list[tuple], folder: Path, label: str, workers: int, map_jobs=None) -> None:
    """Write the episodes of ``jobs`` not yet in ``folder``, with a progress bar over all named
    ``label``."""
    todo = [j for j in jobs if not (folder / f"{episode_name(j[1], j[3])}.json").exists()]
    with tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=label, unit="ep") as bar:
        if map_jobs is not None:
            for _ in map_jobs(_write, todo):
                bar.update()
        elif workers == 1:
            for job in todo:
                _write(job)
                bar.update()
        else:
            with worker_pool(workers) as pool:
                for _ in pool.map(_write, todo):
                    bar.update()
