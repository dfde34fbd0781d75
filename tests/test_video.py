import cv2
import numpy as np

from hri_demo.harness.video import SCALE, VideoWriter


def test_video_is_webm_that_reads_back(tmp_path):
    path = tmp_path / "v.webm"
    writer = VideoWriter(path, fps=4, size=(32, 24))
    rng = np.random.default_rng(0)
    for _ in range(8):
        writer.write(rng.integers(0, 255, (24, 32, 3), dtype=np.uint8), ("hello", "robot: -"))
    writer.close()
    assert path.read_bytes()[:4] == b"\x1a\x45\xdf\xa3"  # EBML magic: Matroska/WebM
    cap = cv2.VideoCapture(str(path))
    ok, frame = cap.read()
    assert ok and frame.shape[1] == 32 * SCALE
