"""Stage two of a two-member ensemble, the two ways ``train`` can lay it out on 2 cores.

python benchmarks/stage_two_layouts.py --data runs/data [--detector policies/vilingmmt.pt]
    [--batches 30] [--repeats 3]

*In turn* (``train --members-in-turn``): one member after the other, each on 2 torch threads.
*Side by side* (the default): both at once, each in a forked process on 1 thread. Each layout
trains two fresh encoder-decoders for ``--batches`` batches of the default recipe on the same
cached frames (``--detector``'s detections, so the boxes per frame are realistic); the layouts
alternate ``--repeats`` times and the medians of their wall times and the ratio are printed.
"""

from __future__ import annotations

import copy
import multiprocessing
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from train_throughput import Subset, dataset_or_fail  # benchmarks/ is the script's folder

from hri_demo.cli.errors import ArgumentParser, counts_or_fail
from hri_demo.cli.loading import checkpoint_or_fail
from hri_demo.model.vilingmmt import ViLingMMT
from hri_demo.training.recipes import CONFIGS, member_configs
from hri_demo.training.stages import cache_split, detect_split, prior_from, train_encoder_decoder
from hri_demo.training.train import build_vocabulary


def train_one(model, cached, cfg, threads: int) -> None:
    """One member's stage two over ``cached`` (one epoch) on ``threads`` torch threads."""
    torch.set_num_threads(threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    member = copy.deepcopy(model)
    train_encoder_decoder(
        member, cached, 1, cfg.batch, cfg.lr, rng, lambda row: None, word_dropout=cfg.word_dropout
    )


def in_turn(model, cached, members) -> float:
    start = time.perf_counter()
    for cfg in members:
        train_one(model, cached, cfg, 2)
    return time.perf_counter() - start


def side_by_side(model, cached, members) -> float:
    fork = multiprocessing.get_context("fork")
    jobs = [fork.Process(target=train_one, args=(model, cached, cfg, 1)) for cfg in members]
    start = time.perf_counter()
    for job in jobs:
        job.start()
    for job in jobs:
        job.join()
    if any(job.exitcode for job in jobs):
        raise SystemExit("a side-by-side process failed")
    return time.perf_counter() - start


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=Path("runs/data"))
    ap.add_argument("--detector", type=Path, default=Path("policies/vilingmmt.pt"))
    ap.add_argument("--batches", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    counts_or_fail({"--batches": args.batches, "--repeats": args.repeats})
    members = member_configs(CONFIGS["default"])
    torch.set_num_threads(2)
    full = dataset_or_fail(args.data)
    vocab = build_vocabulary(full)
    # its detector, a fresh rest for this vocabulary
    source, _ = checkpoint_or_fail(args.detector, "--detector")
    model = ViLingMMT(replace(source.config, vocab_size=len(vocab)))
    model.detector.load_state_dict(source.detector.state_dict())
    model.eval()
    sub = Subset(full, min(len(full), members[0].batch * args.batches))
    detected = detect_split(model, sub)
    cached = cache_split(model, sub, vocab, prior_from(detected), detected)
    times = {"in turn": [], "side by side": []}
    for _ in range(args.repeats):
        times["in turn"].append(in_turn(model, cached, members))
        times["side by side"].append(side_by_side(model, cached, members))
    medians = {k: statistics.median(v) for k, v in times.items()}
    samples = len(cached) * len(members)
    for name, seconds in medians.items():
        print(f"{name}: median {seconds:.1f} s for {samples} samples ({samples / seconds:.1f}/s)")
    print(f"side by side is {medians['in turn'] / medians['side by side']:.2f} times as fast")


if __name__ == "__main__":
    main()
