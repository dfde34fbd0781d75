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
"""

from __future__ import annotations

import zlib

SPLITS = ("train", "val", "test", "shifted", "val_shifted")
SPLIT_SEED_BASE = {
    "train": 0,
    "val": 1_000_000,
    "test": 2_000_000,
    "shifted": 3_000_000,
    "val_shifted": 4_000_000,
}
HELD_OUT = ("test", "shifted")  # splits with held-out paraphrases and layouts
VALIDATION = ("val", "val_shifted")  # splits that say the val paraphrases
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
        raise ValueError(f"unknown split {split!r} (known: {', '.join(SPLITS)})")
    if not 0 <= index < SEEDS_PER_SPLIT:
        raise ValueError(f"episode index {index} outside 0..{SEEDS_PER_SPLIT - 1}")
    return SPLIT_SEED_BASE[split] + index


def is_test_layout(slots: list[int]) -> bool:
    """Whether a storage layout belongs to the held-out (test) family."""
    return zlib.crc32(bytes(slots)) % TEST_LAYOUT_MODULUS == 0


def layout_allowed(slots: list[int], split: str) -> bool:
    return is_test_layout(slots) == (split in HELD_OUT)
