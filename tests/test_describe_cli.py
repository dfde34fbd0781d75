"""``python -m hri_demo.describe`` as a new user meets it: what the printed move is, and one clear
line (or one warning) for a folder, a fake video, a file that is no checkpoint, a tiny image and
a long ``--say``. On a tiny checkpoint the test writes itself."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from helpers import write_frames, write_tiny_checkpoint

from hri_demo.cli import describe

REPO = Path(__file__).resolve().parents[1]
NOT_TORCH = "not a ViLing-MMT checkpoint (not a torch checkpoint file)"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    return write_tiny_checkpoint(tmp_path_factory.mktemp("ckpt") / "tiny.pt")


@pytest.fixture
def images(tmp_path) -> Path:
    return write_frames(tmp_path / "frames")


def call(argv, capsys) -> tuple[int, str, str]:
    """Exit code (0 for a return), stdout and stderr of ``describe.main(argv)``."""
    try:
        code = describe.main([str(a) for a in argv])
    except SystemExit as end:
        code = end.code
    out, err = capsys.readouterr()
    return code, out, err


def test_the_printed_move_is_labelled_the_models_proposal(tiny, images, tmp_path, capsys):
    """Was ``| move(mug, counter_left)``, called "the suggested move": read as the robot's."""
    code, out, _ = call(
        ["--images", images, "--checkpoint", tiny, "--out", tmp_path / "d.json"], capsys
    )
    assert code == 0
    assert out.splitlines()[0].startswith("a.png: ") and " | model proposes: " in out
    assert "suggestion" in json.loads((tmp_path / "d.json").read_text())[0]  # key kept


def test_help_says_the_move_is_the_models_proposal(capsys):
    code, out, _ = call(["--help"], capsys)
    text = " ".join(out.split())
    assert code == 0
    assert "before the policy's decision rules" in text and "not the robot's move" in text


def test_video_that_is_a_folder_says_so(tmp_path, capsys):
    """Was ``--video DIR: no such file``."""
    code, out, err = call(["--video", tmp_path, "--out", tmp_path / "d.json"], capsys)
    assert (code, out) == (2, "")
    assert err == f"error: --video {tmp_path}: is a folder, not a video file\n"


def test_fake_video_is_only_the_projects_line(tiny, tmp_path):
    """FFmpeg wrote ``[mov,mp4,... @ 0x...] moov atom not found`` on fd 2 before it."""
    fake = tmp_path / "fake.mp4"
    fake.write_text("not a video\n")
    argv = ["--video", fake, "--checkpoint", tiny, "--out", tmp_path / "d.json"]
    done = subprocess.run(
        [sys.executable, "-m", "hri_demo.describe", *map(str, argv)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert (done.returncode, done.stdout) == (2, "")
    assert done.stderr == f"error: --video {fake}: cannot open this video\n"


@pytest.mark.parametrize(
    "content",
    [
        bytes(range(200, 256)) * 20,  # torch: UnpicklingError "Weights only load failed"
        b"hello text\n",  # torch: KeyError: 101
        "zip",  # torch: RuntimeError "[enforce fail at inline_container.cc:180]"
    ],
    ids=["random-bytes", "text", "zip"],
)
def test_a_file_that_is_no_torch_file_is_named_plainly(tmp_path, images, capsys, content):
    """Read ``refused by torch.load(weights_only=True)`` (like a security refusal) or quoted
    torch's internals, after ``--checkpoint:``."""
    path = tmp_path / "model.pt"
    if content == "zip":
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("a.txt", "x")
    else:
        path.write_bytes(content)
    argv = ["--images", images, "--checkpoint", path, "--out", tmp_path / "d.json"]
    code, out, err = call(argv, capsys)
    assert (code, out) == (2, "")
    assert err == f"error: --checkpoint {path}: {NOT_TORCH}\n"
    assert not (tmp_path / "d.json").exists()


def test_checkpoint_errors_have_one_format(tmp_path, images, capsys):
    """Were ``--checkpoint X: no such file`` beside ``--checkpoint: X: ...``."""
    (tmp_path / "folder.pt").mkdir()
    (tmp_path / "empty.pt").write_bytes(b"")
    for name in ["missing.pt", "folder.pt", "empty.pt"]:
        path = tmp_path / name
        code, _, err = call(["--images", images, "--checkpoint", path], capsys)
        assert code == 2 and err.startswith(f"error: --checkpoint {path}: "), err
        assert len(err.splitlines()) == 1


def test_a_tiny_image_is_described_with_one_warning(tiny, images, tmp_path, capsys):
    """Was upscaled and described without a word."""
    cv2.imwrite(str(images / "b.png"), np.zeros((1, 1, 3), np.uint8))
    argv = ["--images", images, "--checkpoint", tiny, "--out", tmp_path / "d.json"]
    code, out, err = call(argv, capsys)
    assert code == 0 and out.count("model proposes") == 2  # both frames described
    warning = (
        f"warning: {images / 'b.png'}: 1x1 px, upscaled to 32x32; the description is unreliable"
    )
    assert err.splitlines() == [warning]


def test_a_long_say_warns_that_only_its_last_words_are_read(tiny, images, tmp_path, capsys):
    say = " ".join(["cup"] * 70)
    argv = ["--images", images, "--checkpoint", tiny, "--out", tmp_path / "d.json", "--say", say]
    code, _, err = call(argv, capsys)
    assert code == 0
    assert err.splitlines() == ["warning: --say: 70 words; the model reads only the last 64"]
    argv[-1] = " ".join(["cup"] * 64)
    assert call(argv, capsys)[2] == ""
