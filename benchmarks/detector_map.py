"""Detectors side by side: mAP@0.5 per class of each checkpoint's detector on generated splits.

The split to choose a detector on is ``val_shifted`` (and ``val``): their seeds, paraphrases and
layouts are val's, never held-out ones. A ``train --detector-only`` checkpoint works here as
well as a fully trained one. ``--data`` may name several folders, e.g. one of the six tasks' val
episodes and one of the task library's ``val`` tasks (``generate_data --split val --tasks``):
a column per checkpoint, folder and split.

    python benchmarks/detector_map.py --checkpoints policies/vilingmmt.pt,runs/x.pt
        [--data runs/data4[,runs/other]] [--splits val,val_shifted] [--out runs/detector_map.json]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail
from hri_demo.cli.loading import checkpoint_or_fail
from hri_demo.data.dataset import SimDataset
from hri_demo.model.inputs import CLASSES
from hri_demo.training.detection import detector_map


def table(results: dict, paths: list[str], splits: list[str]) -> str:
    """Markdown: a row per class (and mAP), a column per (checkpoint, split); ``splits`` are
    the keys of each checkpoint's results (``FOLDER:SPLIT`` with several folders)."""
    cols = [(k, s) for k in range(len(paths)) for s in splits]
    head = "| class | " + " | ".join(f"[{k}] {s}" for k, s in cols) + " |"
    rows = [head, "|---" * (len(cols) + 1) + "|"]
    for name in ("mAP", *CLASSES):
        cells = []
        for k, s in cols:
            r = results[paths[k]][s]
            v = r["mAP"] if name == "mAP" else r["ap"][name]
            cells.append("—" if v is None else f"{v:.3f}")
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    legend = "\n".join(f"[{k}] {p}" for k, p in enumerate(paths))
    return legend + "\n\n" + "\n".join(rows)


def main(argv=None) -> int:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoints", required=True, help="comma-separated checkpoint files")
    ap.add_argument(
        "--data", default="runs/data4", help="generate_data's --out (comma-separated: several)"
    )
    ap.add_argument("--splits", default="val,val_shifted", help="comma-separated splits")
    ap.add_argument("--out", type=Path, help="also write the results as JSON here")
    args = ap.parse_args(argv)
    paths, splits = args.checkpoints.split(","), args.splits.split(",")
    roots = args.data.split(",")
    data = {}
    for root in roots:
        for s in splits:
            try:
                data[f"{root}:{s}" if len(roots) > 1 else s] = SimDataset(Path(root), s)
            except FileNotFoundError as err:
                fail(f"--splits {s}: {err}")
    results = {}
    for p in paths:
        model, _ = checkpoint_or_fail(Path(p), "--checkpoints")
        results[p] = {s: detector_map(model, d) for s, d in data.items()}
    print(table(results, paths, list(data)))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
