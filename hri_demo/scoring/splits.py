"""Data splits (SPEC §7): disjoint episode seeds, held-out paraphrases and held-out layouts.

A split's episode ``i`` runs with seed ``SPLIT_SEED_BASE[split] + i``, so no two splits share a
seed. The ``test`` and ``shifted`` splits' person says the task files' ``test_utterances``
(never used in training or model selection), and their storage layouts come from a family
training never sees; the ``val`` split, on which models are chosen, says the ``val_utterances``
(held out from training too, and from test) with training layouts; the
``shifted`` split also changes what the camera sees (:mod:`hri_demo.sim.appearance`), and
``val_shifted`` is val with that same change, so a remedy for the shifted look is chosen without
the shifted split's episodes. ``test_noisy`` and ``val_noisy`` are test and val with noisy
speech (:data:`NOISY_OF`). A layout (the
storage slot of each task object and distractor, in task-file order) belongs to the test family
when the CRC-32 of its slot list is divisible by ``TEST_LAYOUT_MODULUS``; other splits only draw
layouts outside that family.

Those five splits run the registry's tasks (``tasks/*.toml``). The generated library
(``tasks/generated/``, :mod:`hri_demo.tasks.generator`) is split by *task*, stratified by
intent (:func:`task_splits`: of every ten tasks of an activity, in the order of the CRC-32 of
their names, one is ``unseen``, one ``val``, the rest ``train``). Two more episode
splits run library tasks: ``val_unseen`` the ``val`` tasks, with val paraphrases and training
layouts, for choosing recipes and decision rules; ``unseen`` the ``unseen`` tasks, with test
paraphrases and held-out layouts, for the final figure only. Training data may use the registry's
tasks and the library's ``train`` tasks (:func:`library_files`), never the other two.
"""

from __future__ import annotations

import zlib
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path

from hri_demo.tasks.generator import LIBRARY_DIR
from hri_demo.tasks.loader import load_tasks, task_files
from hri_demo.tasks.schema import Task
from hri_demo.vocab.paths import TASKS_DIR

SPLITS = ("train", "val", "test", "shifted", "val_shifted")  # episodes of the registry's tasks
UNSEEN_SPLITS = ("val_unseen", "unseen")  # episodes of library tasks no training run sees
SPLIT_SEED_BASE = {
    "train": 0,
    "val": 1_000_000,
    "test": 2_000_000,
    "shifted": 3_000_000,
    "val_shifted": 4_000_000,
    "val_unseen": 5_000_000,
    "unseen": 6_000_000,
}
HELD_OUT = ("test", "shifted", "unseen")  # splits with held-out paraphrases and layouts
VALIDATION = ("val", "val_shifted", "val_unseen")  # splits that say the val paraphrases
SHIFTED = ("shifted", "val_shifted")  # splits whose camera sees the appearance shift
TEST_LAYOUT_MODULUS = 5
SEEDS_PER_SPLIT = 1_000_000


# --- noisy speech ---------------------------------------------------------------------------
#: Each noisy split and the clean split it copies: the same episodes (seeds, layouts, looks,
#: references and scoring), with the person's utterances passed through
#: :func:`hri_demo.scoring.noise.noisy_utterance` before the policy hears them. They are the one
#: exception to "no two splits share a seed": they share their clean twin's, on purpose.
NOISY_OF = {"test_noisy": "test", "val_noisy": "val"}
SPLITS = (*SPLITS, *NOISY_OF)
#: every split an episode can run in: the registry's tasks' and the generated library's
EPISODE_SPLITS = (*SPLITS, *UNSEEN_SPLITS)
SPLIT_SEED_BASE.update({noisy: SPLIT_SEED_BASE[clean] for noisy, clean in NOISY_OF.items()})
# a noisy split belongs to every group its twin belongs to (paraphrases, layouts, look)
HELD_OUT = (*HELD_OUT, *(n for n, c in NOISY_OF.items() if c in HELD_OUT))
VALIDATION = (*VALIDATION, *(n for n, c in NOISY_OF.items() if c in VALIDATION))
SHIFTED = (*SHIFTED, *(n for n, c in NOISY_OF.items() if c in SHIFTED))


def clean_split(split: str) -> str:
    """The split whose episodes ``split`` runs: itself, or a noisy split's clean twin."""
    return NOISY_OF.get(split, split)


# --- held-out reference phrasings -------------------------------------------------------------
#: Splits whose references are training data (stage two's targets, model selection): they are
#: written in the first family of templates only (:func:`hri_demo.scoring.descriptions.
#: references`); every other split's captions also carry the held-out family's five.
TRAINING_REFERENCES = ("train", *VALIDATION)


def uses_heldout_references(split: str) -> bool:
    """Whether ``split``'s captions carry the held-out family of references too."""
    return clean_split(split) not in TRAINING_REFERENCES


# ---------------------------------------------------------------------------------------------


def episode_seed(split: str, index: int) -> int:
    """The seed of episode ``index`` (0-based) of ``split``."""
    if split not in SPLIT_SEED_BASE:
        known = ", ".join(SPLIT_SEED_BASE)
        raise ValueError(f"unknown split {split!r} (known: {known})")
    if not 0 <= index < SEEDS_PER_SPLIT:
        raise ValueError(f"episode index {index} outside 0..{SEEDS_PER_SPLIT - 1}")
    return SPLIT_SEED_BASE[split] + index


def is_test_layout(slots: list[int]) -> bool:
    """Whether a storage layout belongs to the held-out (test) family."""
    return zlib.crc32(bytes(slots)) % TEST_LAYOUT_MODULUS == 0


def layout_allowed(slots: list[int], split: str) -> bool:
    return is_test_layout(slots) == (split in HELD_OUT)


# ------------------------------------------------------------------------- splits by task

TASK_SPLITS = ("train", "val", "unseen")  # of the generated library's tasks
TASK_SPLIT_EVERY = 10  # of every ten tasks of an intent, one is unseen and one val
TASK_SPLIT_AT = {0: "unseen", 5: "val"}  # position mod TASK_SPLIT_EVERY -> split; else train
TASKS_OF_SPLIT = {"val_unseen": "val", "unseen": "unseen"}  # episode split -> task split


def _name_order(name: str) -> tuple[int, str]:
    return zlib.crc32(name.encode("utf-8")), name


def task_splits(tasks: Mapping[str, Task]) -> dict[str, str]:
    """The task split (``train``, ``val`` or ``unseen``) of each library task, by name.

    Stratified by intent, so every activity is in every split: an intent's tasks in the order
    of the CRC-32 of their names, the ``TASK_SPLIT_AT`` positions of every ``TASK_SPLIT_EVERY``
    go to ``unseen`` and ``val``, the others to ``train``."""
    by_intent: dict[str, list[str]] = defaultdict(list)
    for name, task in tasks.items():
        by_intent[task.intent].append(name)
    splits = {}
    for names in by_intent.values():
        for i, name in enumerate(sorted(names, key=_name_order)):
            splits[name] = TASK_SPLIT_AT.get(i % TASK_SPLIT_EVERY, "train")
    return splits


def library_files(split: str, library_dir: Path = LIBRARY_DIR) -> tuple[Path, ...]:
    """The library's task files (``library_dir/*.toml``) in task split ``split``, sorted."""
    if split not in TASK_SPLITS:
        raise ValueError(f"unknown task split {split!r} (known: {', '.join(TASK_SPLITS)})")
    tasks = load_tasks(library_dir)
    of = task_splits(tasks)
    return tuple(task.path for name, task in tasks.items() if of[name] == split)


def split_task_files(
    split: str, tasks_dir: Path = TASKS_DIR, library_dir: Path = LIBRARY_DIR
) -> tuple[Path, ...]:
    """The task files episodes of ``split`` run: the library's ``val`` tasks for ``val_unseen``,
    its ``unseen`` tasks for ``unseen``, the registry's (``tasks_dir/*.toml``) for the others."""
    if split not in SPLIT_SEED_BASE:
        raise ValueError(f"unknown split {split!r} (known: {', '.join(SPLIT_SEED_BASE)})")
    if split in TASKS_OF_SPLIT:
        return library_files(TASKS_OF_SPLIT[split], library_dir)
    return task_files(tasks_dir)
