"""The README's two stills: ``docs/video_still.png`` (a frame of ``run``'s demo video) and
``docs/report.png`` (the HTML report in headless Chromium).

Makes what it needs in a temporary folder (an evaluation of the learned policy and the oracle on
make_tea, one seed, and a ``run`` of the learned policy on that episode), or reuses folders given:

    python benchmarks/stills.py [--eval DIR --runs DIR] [--frame 30]

Needs Playwright's Python client, the optional extra ``pip install -e '.[browser]'``, and the
distribution's Chromium (``apt-get install -y chromium``: /usr/bin/chromium).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2

from hri_demo.cli import evaluate, report, run
from hri_demo.cli.errors import ArgumentParser, fail
from hri_demo.scoring.splits import episode_seed
from hri_demo.vocab.paths import ROOT

DOCS = ROOT / "docs"
POLICY = "vilingmmt"
CHROMIUM = Path("/usr/bin/chromium")
BROWSER_EXTRA = "pip install -e '.[browser]'"


def playwright_or_fail():
    """Playwright's ``sync_playwright`` and the browser it drives, or a one-line error naming
    what to install: checked before any work, not after minutes of it."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        fail(f"benchmarks/stills.py photographs the report with Playwright: {BROWSER_EXTRA}")
    if not CHROMIUM.is_file():
        fail(f"benchmarks/stills.py drives {CHROMIUM}, not there: apt-get install -y chromium")
    return sync_playwright


def make_inputs(folder: Path) -> tuple[Path, Path]:
    out, runs = folder / "eval", folder / "runs"
    args = ["--tasks", "make_tea", "--policies", f"{POLICY},oracle", "--seeds", "0"]
    evaluate.main([*args, "--workers", "2", "--out", str(out)])
    seed = str(episode_seed("test", 0))
    argv = ["--task", "make_tea", "--policy", POLICY, "--seed", seed, "--split", "test"]
    run.main([*argv, "--out", str(runs / POLICY), "--no-baseline"])
    return out, runs


def video_still(video: Path, index: int, path: Path) -> None:
    cap = cv2.VideoCapture(str(video))
    cap.set(cv2.CAP_PROP_POS_FRAMES, index)
    ok, frame = cap.read()
    if not ok:
        raise SystemExit(f"{video}: no frame {index}")
    cv2.imwrite(str(path), frame, [cv2.IMWRITE_PNG_COMPRESSION, 9])


def report_still(sync_playwright, page_path: Path, path: Path) -> None:
    args = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=args)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(page_path.as_uri(), wait_until="load")
        page.wait_for_function(
            "() => [...document.querySelectorAll('video')].every(v => v.readyState >= 2)"
        )
        page.screenshot(path=str(path))
        browser.close()


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--eval", type=Path, help="an evaluate folder to reuse")
    ap.add_argument("--runs", type=Path, help="a folder of run folders to reuse")
    ap.add_argument("--frame", type=int, default=30, help="the video frame to keep")
    args = ap.parse_args(argv)
    if args.eval is not None and args.runs is None:
        fail("--eval: reused only with --runs (the run folders of its episode) beside it")
    if args.runs is not None and args.eval is None:
        fail("--runs: reused only with --eval (the evaluate folder of its episode) beside it")
    sync_playwright = playwright_or_fail()
    with tempfile.TemporaryDirectory() as tmp:
        out, runs = (args.eval, args.runs) if args.eval else make_inputs(Path(tmp))
        report.main(["--eval", str(out), "--runs", str(runs)])
        video_still(runs / POLICY / "video.webm", args.frame, DOCS / "video_still.png")
        report_still(sync_playwright, out / "report.html", DOCS / "report.png")
    for name in ("video_still.png", "report.png"):
        print(f"wrote {DOCS / name} ({(DOCS / name).stat().st_size // 1024} KB)")


if __name__ == "__main__":
    main()
