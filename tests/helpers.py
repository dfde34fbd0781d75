"""What several test files share: the fuzzing cases' time bound, the browser's launch, the
stub that stands for a command's work in the bad-input tests, and a model's cached inputs."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import torch
from hypothesis import HealthCheck, settings

from hri_demo.cli import evaluate, run
from hri_demo.model.config import ModelConfig
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.vilingmmt import ViLingMMT, save_checkpoint
from hri_demo.model.vocabulary import SPECIALS
from hri_demo.policies.learned import ViLingPolicy
from hri_demo.tasks.loader import TASK_FILES_VAR
from hri_demo.vocab import paths as locations

#: the distribution's Chromium, which Playwright's client drives (``playwright install`` cannot
#: download here); without it the browser tests skip
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

LIMIT_S = 2.0  # no fuzzing case may take longer: a hang in a check is a bug


def timed(run, stats: dict) -> object:
    """``run()``'s result, its time kept in ``stats``; a case over :data:`LIMIT_S` is run up to
    twice more and fails only if it is slow every time (a hang repeats; a stall of this shared
    machine, as when other processes hold its cores, does not). hypothesis's own ``deadline``
    would fail a case on one slow run, so it is off and this takes its place with the same 2 s."""
    for _ in range(3):
        started = time.perf_counter()
        result = run()
        seconds = time.perf_counter() - started
        if seconds <= LIMIT_S:
            break
        stats["stalls"] = stats.get("stalls", 0) + 1
    assert seconds <= LIMIT_S, f"a case took {seconds:.2f} s three times"
    stats["max_s"] = max(stats["max_s"], seconds)
    return result


def fuzz_settings(examples: int, *health_checks: HealthCheck) -> settings:
    """hypothesis's settings of every fuzzing test: ``examples`` cases, drawn the same way each
    run (no example database), no ``deadline`` (:func:`timed` bounds each case), the too-slow
    health check off and ``health_checks`` with it."""
    return settings(
        max_examples=examples,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow, *health_checks],
    )


class Reached(Exception):
    """The command got past its checks to the work (the stub that stands for it)."""


def stop(*args, **kwargs):
    raise Reached


def write_renamed(folder: Path, source: str, name: str) -> Path:
    """The shipped task ``source``'s file as ``folder/NAME.toml``, renamed ``name``: a valid task
    file outside ``tasks/``."""
    text = (locations.TASKS_DIR / f"{source}.toml").read_text()
    path = folder / f"{name}.toml"
    path.write_text(text.replace(f'"{source}"', f'"{name}"'))
    return path


def stub_the_work(monkeypatch) -> None:
    """The work of run, evaluate and describe replaced by :func:`stop`; no task files added."""
    monkeypatch.setattr(run, "run_episode", stop)
    monkeypatch.setattr(evaluate, "run_jobs", stop)
    monkeypatch.setattr(ViLingPolicy, "describe", stop)
    monkeypatch.setenv(TASK_FILES_VAR, "")


def model_inputs(cfg, b: int = 2) -> tuple:
    """Stage two's cached inputs for ``b`` frames of a tiny model of ``cfg``, and a target: per
    frame three regions (16 pooled channels), relation matrices, 7 words, 9 target tokens."""
    torch.manual_seed(1)
    pooled = [torch.randn(3, 16) for _ in range(b)]
    boxes = [torch.tensor([[1.0, 2, 20, 30], [5, 5, 9, 9], [30, 30, 60, 50]])] * b
    classes = [torch.tensor([0, 4, 18])] * b
    rel = torch.rand(b, cfg.num_classes, cfg.num_classes)
    words = torch.randint(1, cfg.vocab_size, (b, 7))
    target = torch.randint(1, cfg.vocab_size, (b, 9))
    return pooled, boxes, classes, rel, words, target


def write_tiny_checkpoint(path: Path, width: float = 0.02) -> Path:
    """A tiny untrained ViLing-MMT checkpoint (32 px, words ``a`` and ``cup``) at ``path``."""
    words = [*SPECIALS, "a", "cup"]
    model = ViLingMMT(ModelConfig.tiny(vocab_size=len(words), image_size=32, width=width))
    save_checkpoint(path, model, words, CooccurrenceCounts.zeros(19).to_dict())
    return path


def write_frames(folder: Path) -> Path:
    """``folder`` made with one black 40 x 40 PNG frame in it."""
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), np.zeros((40, 40, 3), np.uint8))
    return folder
