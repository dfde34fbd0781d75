"""``python -m hri_demo.describe``: run ViLing-MMT on any image sequence (e.g. a real recording).

Prints per frame the description, the intent and the move the model proposes for that frame
(``model proposes: move(OBJECT, PLACE)`` or ``none``), and writes them as JSON (keys ``frame``,
``description``, ``intent``, ``suggestion``: that proposal, ``parsed``: whether the output
parsed). The proposal is the model's raw output, before the policy's decision rules
(``intent_first``, ``agree``, ``once_per_move``: policies/README.md): the robot would not make
every proposed move, e.g. none while the intent is not yet clear. Images of any size are
resized to the model's input size (under 32 px a side: a warning, the description is then
unreliable). A model that reads motion (``ModelConfig.motion``) reads it between consecutive
given frames; it was trained on frames 0.5 s apart.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

from hri_demo.cli.errors import ArgumentParser, fail, file_or_fail, interruptible, warn
from hri_demo.cli.loading import checkpoint_message
from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS
from hri_demo.model.word_neighbours import EmbeddingMissingError
from hri_demo.policies.learned import CHECKPOINTS, ViLingPolicy
from hri_demo.vocab.paths import RUNS_DIR
from hri_demo.vocab.quiet import quiet_stderr
from hri_demo.vocab.text import tokenize

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".webp"}
TINY_PX = 32  # a frame with a side under this is upscaled past what the model can read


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
    """(frame name, file, BGR image) per file."""
    for path in files:
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            fail(f"{path}: cannot read this image")
        yield path.name, path, bgr


def open_video(path: Path) -> cv2.VideoCapture:
    """The opened video, or a one-line error (FFmpeg's own lines on fd 2 held back)."""
    if path.is_dir():
        fail(f"--video {path}: is a folder, not a video file")
    if not path.is_file():
        fail(f"--video {path}: no such file")
    sys.stderr.flush()
    with quiet_stderr():
        cap = cv2.VideoCapture(str(path))
        opened = cap.isOpened()
    if not opened:
        fail(f"--video {path}: cannot open this video")
    return cap


def video_frames(cap: cv2.VideoCapture, path: Path):
    """(frame name, the video, BGR image) per frame read."""
    i = 0
    while True:
        sys.stderr.flush()
        with quiet_stderr():  # FFmpeg's decoding complaints; a bad frame ends the video
            ok, bgr = cap.read()
        if not ok:
            break
        i += 1
        yield f"frame {i}", path, bgr
    cap.release()
    if i == 0:
        fail(f"--video {path}: no frames could be read")


def load_policy(checkpoint: Path) -> ViLingPolicy:
    """The policy on ``checkpoint``, or one line ``--checkpoint FILE: reason``."""
    if not checkpoint.exists():
        fail(f"--checkpoint {checkpoint}: no such file (train with python -m hri_demo.train)")
    try:
        return ViLingPolicy(checkpoint)
    except EmbeddingMissingError as err:
        fail(str(err))
    except CHECKPOINT_ERRORS as err:
        fail(checkpoint_message(err, checkpoint, "--checkpoint"))


@interruptible()
def main(argv=None) -> int:
    ap = ArgumentParser(prog="python -m hri_demo.describe", description=__doc__)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--images", type=Path, help="folder of images, read in name order")
    src.add_argument("--video", type=Path, help="a video file")
    ap.add_argument(
        "--say",
        default="",
        help="words said so far, the same for every frame (the model reads the last"
        " max_utterance_tokens of them, 64 for the shipped checkpoints)",
    )
    ap.add_argument(
        "--checkpoint",
        type=Path,
        default=CHECKPOINTS["vilingmmt"],
        help="a ViLing-MMT checkpoint (default: the shipped policies/vilingmmt.pt)",
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=RUNS_DIR / "describe.json",
        help="the JSON file written (its 'suggestion': the model's proposal, not the robot's move;"
        " default runs/describe.json)",
    )
    args = ap.parse_args(argv)
    # a failure is our one line, not OpenCV's warnings before it
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    files = image_files(args.images) if args.images is not None else None
    cap = open_video(args.video) if args.video is not None else None
    policy = load_policy(args.checkpoint)
    file_or_fail(args.out, "--out")
    policy.reset(None, np.random.default_rng(0))
    size = policy.model.config.image_size
    limit = policy.model.config.max_utterance_tokens
    said = len(tokenize(policy.heard(args.say)))
    if said > limit:
        warn(f"--say: {said} words; the model reads only the last {limit}")
    frames = image_frames(files) if files else video_frames(cap, args.video)
    rows, warned = [], set()
    for name, source, bgr in frames:
        h, w = bgr.shape[:2]
        if min(h, w) < min(TINY_PX, size) and source not in warned:
            warned.add(source)
            warn(f"{source}: {w}x{h} px, upscaled to {size}x{size}; the description is unreliable")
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
                "suggestion": move,  # the model's proposal, before the policy's rules
                "parsed": out.parse_ok,
            }
        )
        print(f"{name}: {out.description} | intent: {out.intent or '-'} | model proposes: {move}")
    args.out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
