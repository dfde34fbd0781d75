"""``python -m hri_demo.describe``: run ViLing-MMT on any image sequence (e.g. a real recording).

Prints per frame the description, the intent and the suggested move, and writes them as JSON.
Images of any size are resized to the model's input size. A model that reads motion
(``ModelConfig.motion``) reads it between consecutive given frames; it was trained on frames
0.5 s apart.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

from hri_demo.cli.errors import (
    ArgumentParser,
    checkpoint_message,
    fail,
    file_or_fail,
    interruptible,
)
from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS
from hri_demo.model.word_neighbours import EmbeddingMissingError
from hri_demo.policies.learned import CHECKPOINTS, ViLingPolicy
from hri_demo.vocab.paths import RUNS_DIR

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".webp"}


def image_files(folder: Path) -> list[Path]:
    """The folder's images in name order, each with a header OpenCV can read (checked before
    any work, so that no frame is described and then lost)."""
    if not folder.is_dir():
        fail(f"--images {folder}: not a folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        fail(f"--images {folder}: no image files ({', '.join(sorted(IMAGE_SUFFIXES))})")
    for path in files:
        if not path.is_file() or not cv2.haveImageReader(str(path)):
            fail(f"--images: {path}: cannot read this image")
    return files


def image_frames(files: list[Path]):
    for path in files:
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            fail(f"{path}: cannot read this image")
        yield path.name, bgr


def video_frames(path: Path):
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        fail(f"--video {path}: cannot open this video")
    i = 0
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        i += 1
        yield f"frame {i}", bgr
    if i == 0:
        fail(f"--video {path}: no frames could be read")


@interruptible()
def main(argv=None) -> int:
    ap = ArgumentParser(prog="python -m hri_demo.describe", description=__doc__)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--images", type=Path, help="folder of images, read in name order")
    src.add_argument("--video", type=Path, help="a video file")
    ap.add_argument("--say", default="", help="words said so far (the same for every frame)")
    ap.add_argument("--checkpoint", type=Path, default=CHECKPOINTS["vilingmmt"])
    ap.add_argument("--out", type=Path, default=RUNS_DIR / "describe.json")
    args = ap.parse_args(argv)
    # a failure is our one line, not OpenCV's warnings before it
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    files = image_files(args.images) if args.images is not None else None
    if args.video is not None and not args.video.is_file():
        fail(f"--video {args.video}: no such file")
    if not args.checkpoint.exists():
        fail(f"--checkpoint {args.checkpoint}: no such file (train with python -m hri_demo.train)")
    try:
        policy = ViLingPolicy(args.checkpoint)
    except EmbeddingMissingError as err:
        fail(str(err))
    except CHECKPOINT_ERRORS as err:
        fail(checkpoint_message(err, args.checkpoint, "--checkpoint"))
    file_or_fail(args.out, "--out")
    policy.reset(None, np.random.default_rng(0))
    size = policy.model.config.image_size
    frames = image_frames(files) if files else video_frames(args.video)
    rows = []
    for name, bgr in frames:
        rgb = cv2.cvtColor(
            cv2.resize(bgr, (size, size), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB
        )
        out = policy.describe(rgb, args.say)
        move = str(out.move) if out.move else "none"
        rows.append(
            {
                "frame": name,
                "description": out.description,
                "intent": out.intent,
                "suggestion": move,
                "parsed": out.parse_ok,
            }
        )
        print(f"{name}: {out.description} | intent: {out.intent or '-'} | {move}")
    args.out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
