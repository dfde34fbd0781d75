"""How stable the detector's anchor fit is: k-means++ restarts against the seed.

Fits the nine anchors from the training split's boxes (every 4th frame, as ``train`` does) with
``--restarts`` k-means++ runs each (default 5, the recipe's, and 20) under seeds 0-2, and prints
each fit's mean IoU (box to its best anchor) and the anchors' sizes (sqrt(w h), px, sorted: three
per head at strides 8, 16, 32). With ``--checkpoints``, the anchors stored in those checkpoints
are scored on the same boxes.

    python benchmarks/anchor_fit.py [--data runs/data] [--restarts 5,20]
        [--checkpoints policies/vilingmmt.pt,...]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from hri_demo.data.dataset import SimDataset
from hri_demo.model.detector import _shape_iou, fit_anchors
from hri_demo.training.train import anchor_boxes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="runs/data")
    ap.add_argument("--restarts", default="5,20")
    ap.add_argument("--checkpoints", default="")
    args = ap.parse_args()
    train = SimDataset(args.data, "train")
    boxes = [b for b in anchor_boxes(train) if b.x1 > b.x0 and b.y1 > b.y0]
    wh = np.array([(b.x1 - b.x0, b.y1 - b.y0) for b in boxes])  # (N, 2) px

    sizes = np.percentile(wh.prod(1) ** 0.5, [25, 50, 75, 95])
    print(f"{len(wh)} boxes; size percentiles 25/50/75/95: {sizes} px")
    for restarts in (int(r) for r in args.restarts.split(",")):
        for seed in range(3):
            anchors = np.array(fit_anchors(boxes, 9, np.random.default_rng(seed), n_init=restarts))
            fit = _shape_iou(wh, anchors).max(1).mean()
            sizes = anchors.prod(1) ** 0.5
            print(f"restarts {restarts:>2} seed {seed}: mean IoU {fit:.4f}, sizes {sizes}")
    for path in filter(None, args.checkpoints.split(",")):
        anchors = np.array(torch.load(path, weights_only=True)["config"]["anchors"])
        fit = _shape_iou(wh, anchors).max(1).mean()
        print(f"{path}: mean IoU {fit:.4f}, sizes {anchors.prod(1) ** 0.5}")


if __name__ == "__main__":
    np.set_printoptions(precision=1, suppress=True)
    main()
