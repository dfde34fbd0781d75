"""What the detector hands stage two: its detections at the model's score threshold, not its AP.

Stage two and the policy see only the detections above ``config.score_threshold`` (0.3), the
``max_regions`` best after NMS. mAP integrates over every threshold, so two detectors with the
same mAP can hand the encoder very different regions. For each checkpoint, on the frames of a
generated split, this prints per class the ground-truth boxes, the recall and precision at the
threshold (a detection is correct by the rule mAP counts, ``detector.true_positives``), the
detections that hit a box of another class, and the mean detections per frame.

    python benchmarks/detector_threshold.py --checkpoints policies/vilingmmt.pt,runs/x.pt
        [--data runs/data] [--split val] [--every 2]
"""

from __future__ import annotations

import argparse
from collections import Counter

import torch
from torchvision.ops import box_iou

from hri_demo.data.dataset import SimDataset
from hri_demo.model.detector import target_tensor, true_positives
from hri_demo.model.vilingmmt import load_checkpoint
from hri_demo.training.stages import CLASS_INDEX, CLASSES, images_tensor


def other_class_hits(boxes, classes, gt, correct) -> list[int | None]:
    """Per detection: the class of a box of another class it hits (IoU >= 0.5) when it is not
    correct, else None."""
    if not len(gt) or not len(boxes):
        return [None] * len(boxes)
    iou = box_iou(boxes, gt[:, 1:])  # (K, G)
    out = []
    for k in range(len(boxes)):
        hits = [j for j in range(len(gt)) if iou[k, j] >= 0.5 and gt[j, 0] != classes[k]]
        out.append(int(gt[hits[0], 0]) if hits and not correct[k] else None)
    return out


@torch.no_grad()
def measure(path: str, data: SimDataset, every: int) -> dict:
    model, _ = load_checkpoint(path)
    size, det = model.config.image_size, model.detector
    gt_n, tp, fp, confused, n_det, frames = Counter(), Counter(), Counter(), Counter(), 0, 0
    for i in range(0, len(data), every * 32):
        samples = [data[j] for j in range(i, min(i + every * 32, len(data)), every)]
        decoded, _ = det.detect(images_tensor([s.image for s in samples], size))
        for s, (boxes, scores, classes) in zip(samples, decoded, strict=True):
            scale = size / s.image.shape[0]
            gt = target_tensor(s.boxes, CLASS_INDEX) * torch.tensor([1, *[scale] * 4])
            gt_n.update(int(c) for c in gt[:, 0])
            correct = true_positives(boxes, scores, classes, gt).tolist()
            other = other_class_hits(boxes, classes, gt, correct)
            for c, ok, o in zip(classes.tolist(), correct, other, strict=True):
                (tp if ok else fp)[c] += 1
                if o is not None:
                    confused[(o, c)] += 1
            n_det += len(boxes)
            frames += 1
    return {"gt": gt_n, "tp": tp, "fp": fp, "confused": confused, "det": n_det / frames}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoints", required=True)
    ap.add_argument("--data", default="runs/data")
    ap.add_argument("--split", default="val")
    ap.add_argument("--every", type=int, default=2, help="use every n-th frame")
    args = ap.parse_args()
    data = SimDataset(args.data, args.split)
    paths = args.checkpoints.split(",")
    results = [measure(p, data, args.every) for p in paths]
    for k, p in enumerate(paths):
        print(f"[{k}] {p}: {results[k]['det']:.2f} detections per frame")
    print(f"{'class':<12} {'boxes':>6} " + " ".join(f"[{k}] R    P   " for k in range(len(paths))))
    for c, name in enumerate(CLASSES):
        n = results[0]["gt"][c]
        cells = []
        for r in results:
            d = r["tp"][c] + r["fp"][c]
            cells.append(f"{r['tp'][c] / max(1, n):.3f} {r['tp'][c] / max(1, d):.3f}")
        print(f"{name:<12} {n:>6} " + "  ".join(cells))
    for k, r in enumerate(results):
        top = ", ".join(
            f"{CLASSES[g]}->{CLASSES[c]} {n}" for (g, c), n in r["confused"].most_common(6)
        )
        tp, fp = sum(r["tp"].values()), sum(r["fp"].values())
        print(
            f"[{k}] all: R {tp / sum(r['gt'].values()):.3f} P {tp / max(1, tp + fp):.3f}; "
            f"confused (true->detected): {top}"
        )


if __name__ == "__main__":
    main()
