"""Training throughput of ViLing-MMT: samples per second in each stage, on generated data.

python benchmarks/train_throughput.py --data runs/data [--config default] [--batches 5]
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from hri_demo.cli.errors import ArgumentParser, counts_or_fail, fail
from hri_demo.data.dataset import SimDataset
from hri_demo.model.vilingmmt import ViLingMMT
from hri_demo.training.recipes import CONFIGS
from hri_demo.training.stages import (
    cache_split,
    detect_split,
    prior_from,
    train_detector,
    train_encoder_decoder,
)
from hri_demo.training.train import build_vocabulary


class Subset:
    """The first ``n`` frames of a SimDataset, with what ``cache_split`` reads of it (the
    frame index and the episodes' records)."""

    def __init__(self, data, n):
        self.data, self.n = data, n
        self.index = data.index[:n]
        self.episodes = data.episodes

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        return self.data[i]


def dataset_or_fail(folder: Path) -> SimDataset:
    """``folder``'s train split (``generate_data --out``), or a one-line error naming ``--data``
    (no such folder, or no episodes in it)."""
    try:
        return SimDataset(folder, "train")
    except FileNotFoundError as err:  # the loader's words: the folder and what to run
        fail(f"--data: {err}")


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=Path("runs/data"))
    ap.add_argument("--config", choices=list(CONFIGS), default="default")
    ap.add_argument("--batches", type=int, default=5)
    args = ap.parse_args(argv)
    counts_or_fail({"--batches": args.batches})
    torch.set_num_threads(2)
    cfg = CONFIGS[args.config]
    full = dataset_or_fail(args.data)
    vocab = build_vocabulary(full)
    model = ViLingMMT(replace(cfg.model, vocab_size=len(vocab)))
    rng = np.random.default_rng(0)
    n_det = cfg.detector_batch * args.batches
    t0 = time.perf_counter()
    train_detector(
        model, Subset(full, n_det), 1, 1, cfg.detector_batch, cfg.detector_lr, rng, lambda row: None
    )
    det_rate = n_det / (time.perf_counter() - t0)
    n_enc = cfg.batch * args.batches
    sub = Subset(full, n_enc)
    t0 = time.perf_counter()
    detected = detect_split(model, sub)
    cached = cache_split(model, sub, vocab, prior_from(detected), detected)
    cache_rate = n_enc / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    train_encoder_decoder(
        model,
        cached,
        1,
        cfg.batch,
        cfg.lr,
        rng,
        lambda row: None,
        word_dropout=cfg.word_dropout,
    )
    enc_rate = n_enc / (time.perf_counter() - t0)
    print(
        f"config {args.config}: detector training {det_rate:.1f} samples/s, feature caching "
        f"{cache_rate:.1f} frames/s, encoder-decoder training {enc_rate:.1f} samples/s"
    )


if __name__ == "__main__":
    main()
