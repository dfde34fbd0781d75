"""Episode videos that play in a web browser: WebM with the VP8 codec, written by OpenCV."""

from __future__ import annotations

import queue
import threading
from pathlib import Path

import cv2
import numpy as np

SCALE = 2  # each camera pixel becomes SCALE x SCALE video pixels
CAPTION_HEIGHT = 44  # px of caption strip under the image


class VideoWriter:
    """Writes RGB frames, upscaled, with a caption strip of up to two text lines.

    Composing and encoding run on a background thread (OpenCV releases the GIL), so the
    simulation goes on meanwhile; frames are written in the order given. ``close`` waits for
    the last frame and re-raises an error the thread met.
    """

    def __init__(self, path: Path, fps: float, size: tuple[int, int]) -> None:
        """``size`` is the camera image's (width, height) in pixels."""
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.width, self.height = size[0] * SCALE, size[1] * SCALE + CAPTION_HEIGHT
        fourcc = cv2.VideoWriter_fourcc(*"VP80")
        self._writer = cv2.VideoWriter(str(self.path), fourcc, fps, (self.width, self.height))
        if not self._writer.isOpened():
            raise RuntimeError(f"{self.path}: OpenCV cannot write WebM/VP8 video here")
        self.frames = 0
        self._queue: queue.Queue = queue.Queue(maxsize=64)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._work, name="video-writer", daemon=True)
        self._thread.start()

    def write(self, rgb: np.ndarray, lines: tuple[str, ...] = ()) -> None:
        """Queue one RGB frame (H, W, 3) uint8 with its caption lines."""
        if self._error is not None:
            raise RuntimeError(f"{self.path}: writing video failed: {self._error}")
        self._queue.put((rgb.copy(), tuple(lines)))
        self.frames += 1

    def _work(self) -> None:
        while (item := self._queue.get()) is not None:
            if self._error is None:
                try:
                    self._encode(*item)
                except Exception as err:  # noqa: BLE001 - reported by write/close
                    self._error = err

    def _encode(self, rgb: np.ndarray, lines: tuple[str, ...]) -> None:
        big = cv2.resize(rgb, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
        strip = np.full((CAPTION_HEIGHT, self.width, 3), 24, np.uint8)
        for i, line in enumerate(lines[:2]):
            cv2.putText(
                strip,
                line[:52],
                (4, 17 + 20 * i),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.32,
                (235, 235, 235),
                1,
                cv2.LINE_AA,
            )
        frame = np.concatenate([big, strip], axis=0)
        self._writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        self._writer.release()
        if self._error is not None:
            raise RuntimeError(f"{self.path}: writing video failed: {self._error}")
