"""Which part of the shifted look the detector fails on: colour, light or camera, one at a time.

Records one ``val_shifted`` episode per task (never the ``shifted`` split) with only one of the
appearance factors shifted (``hri_demo.sim.appearance.FACTORS``; ``none`` and ``all`` too, each
drawn from the same stream, so a factor looks the same alone as among the others), and prints
per checkpoint the detector's recall and precision at its score threshold on every ``--every``-th
frame (a detection is correct by the rule mAP counts, ``detector.true_positives``).

    python benchmarks/shift_factors.py --checkpoints policies/vilingmmt.pt,runs/x.pt
        [--episodes 6] [--every 3]
"""

from __future__ import annotations

import argparse

import torch

from hri_demo.data.boxes import Box
from hri_demo.data.generate import record_episode
from hri_demo.envs.session import SessionConfig
from hri_demo.model.detector import target_tensor, true_positives
from hri_demo.model.vilingmmt import load_checkpoint
from hri_demo.sim.appearance import FACTORS
from hri_demo.tasks.loader import load_tasks
from hri_demo.training.stages import CLASS_INDEX, images_tensor

VARIANTS = {"none": (), **{f: (f,) for f in FACTORS}, "all": FACTORS}


@torch.no_grad()
def score(model, episodes, every: int) -> tuple[float, float]:
    """(recall, precision) of ``model``'s detector over the frames of ``episodes``."""
    tp = fp = n = 0
    for episode, frames in episodes:
        for k in range(0, len(frames), every):
            boxes = [Box(**b) for b in episode["records"][k]["boxes"]]
            gt = target_tensor(boxes, CLASS_INDEX)
            x = images_tensor([frames[k]], model.config.image_size)
            ((det_boxes, scores, classes),), _ = model.detector.detect(x)
            scale = model.config.image_size / frames[k].shape[0]
            correct = true_positives(
                det_boxes, scores, classes, gt * torch.tensor([1, *[scale] * 4])
            )
            tp, fp, n = tp + int(correct.sum()), fp + int((~correct).sum()), n + len(gt)
    return tp / max(n, 1), tp / max(tp + fp, 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--checkpoints", default="policies/vilingmmt.pt")
    ap.add_argument("--episodes", type=int, default=6, help="val_shifted episodes (task i mod 6)")
    ap.add_argument("--every", type=int, default=3, help="score every n-th frame")
    args = ap.parse_args()
    paths = args.checkpoints.split(",")
    models = [load_checkpoint(p)[0] for p in paths]
    tasks = sorted(load_tasks())
    print(f"{'shifted':<8}" + "".join(f" [{i}] R    P    " for i in range(len(paths))))
    for name, factors in VARIANTS.items():
        config = SessionConfig(shift_factors=factors)
        episodes = [
            record_episode(tasks[i % len(tasks)], "val_shifted", i, config=config)
            for i in range(args.episodes)
        ]
        row = [score(m, episodes, args.every) for m in models]
        print(f"{name:<8}" + "".join(f"     {r:.3f} {p:.3f}" for r, p in row), flush=True)
    for i, p in enumerate(paths):
        print(f"[{i}] {p}")


if __name__ == "__main__":
    main()
