"""The HTML report over a tiny evaluation, checked as HTML and, where Chromium and Playwright's
Python client are installed, in a real headless Chromium."""

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest
from helpers import CHROMIUM, CHROMIUM_ARGS

from hri_demo.cli import evaluate, report, run
from hri_demo.scoring.splits import episode_seed


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory):
    """oracle, the learned policy and none on make_tea, one seed; a run of each (overview,
    no video and policy view; the learned policy's run keeps its co-attention)."""
    out = tmp_path_factory.mktemp("eval")
    args = ["--tasks", "make_tea", "--policies", "oracle,vilingmmt", "--seeds", "0"]
    assert evaluate.main([*args, "--workers", "1", "--out", str(out)]) == 0
    seed = str(episode_seed("test", 0))
    views = (("oracle", "--view=overview"), ("vilingmmt", "--no-video"), ("none", "--view=policy"))
    for policy, view in views:
        folder = out / "runs" / policy
        argv = ["--task", "make_tea", "--policy", policy, "--seed", seed, "--split", "test"]
        assert run.main([*argv, view, "--out", str(folder), "--no-baseline"]) == 0
    assert report.main(["--eval", str(out), "--runs", str(out / "runs")]) == 0
    return out


def test_the_report_counts_the_videos_it_shows_and_names_the_runs_it_does_not(evaluation, capsys):
    assert report.main(["--eval", str(evaluation), "--runs", str(evaluation / "runs")]) == 0
    out, err = capsys.readouterr()
    assert "; 2 videos from --runs)" in out, out  # oracle's and none's; vilingmmt ran --no-video
    assert err.count("\n") == 1 and err.startswith("warning: --runs: 1 of 3 run folders"), err
    assert str(evaluation / "runs" / "vilingmmt") in err and "run --episode N" in err


class _Page(HTMLParser):
    """The summary cells (data-* attributes and text) and every src of a page."""

    def __init__(self):
        super().__init__()
        self.cells, self.sources, self._cell = [], [], None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "src" in attrs:
            self.sources.append(attrs["src"])
        if tag == "td" and "data-key" in attrs:
            self._cell = attrs

    def handle_data(self, data):
        if self._cell is not None:
            self.cells.append({**self._cell, "text": data})
            self._cell = None


def _parsed(folder: Path) -> _Page:
    page = _Page()
    page.feed((folder / "report.html").read_text())
    return page


def _shown(value) -> str:
    return "—" if value is None else f"{value:.3f}"


def test_report_table_shows_every_summary_number(evaluation):
    summary = json.loads((evaluation / "summary.json").read_text())
    cells = _parsed(evaluation).cells
    assert len(cells) == 8 * sum(len(by_policy) for by_policy in summary.values())
    for cell in cells:
        value = summary[cell["data-split"]][cell["data-policy"]][cell["data-key"]]
        assert cell["text"] == _shown(value)
        assert ("data-value" not in cell) if value is None else float(cell["data-value"]) == value


def test_report_loads_only_files_beside_it(evaluation):
    page = _parsed(evaluation)
    text = (evaluation / "report.html").read_text()
    assert not re.search(r"(src|href)=\"?(https?:)?//", text)
    assert any(s.endswith(".webm") for s in page.sources)
    assert any(s.endswith(".png") for s in page.sources)
    for src in page.sources:
        assert (evaluation / src).is_file(), src


def test_report_shows_the_learned_policys_co_attention_on_its_frames(evaluation):
    entries = json.loads((evaluation / "runs" / "vilingmmt" / "attention.json").read_text())
    assert entries and not (evaluation / "runs" / "oracle" / "attention.json").exists()
    for e in entries:
        assert e["regions"] and e["words"]
        for key in ("regions", "words"):
            assert abs(sum(x["weight"] for x in e[key]) - 1) < 1e-4
    page = (evaluation / "report.html").read_text()
    assert f"co-attention at {len(entries)} decisions" in page
    frames = [src for src in _parsed(evaluation).sources if "/attention-" in src]
    assert len(frames) == len(entries) and all((evaluation / f).is_file() for f in frames)
    first = entries[0]
    assert f"{first['regions'][0]['class']} {first['regions'][0]['weight']:.2f}" in page


@pytest.mark.parametrize(
    "text, problem",
    [
        ("{", "Expecting property name"),
        ('{"t": 1}', "a JSON dict, not a list"),
        ('[{"t": 1, "frame": "a.png", "regions": [], "words": 3}]', "'words' missing"),
        ('[{"t": 1, "frame": "../../x.png", "regions": [], "words": []}]', "outside the run"),
    ],
)
def test_report_names_a_broken_attention_json_in_one_line(
    evaluation, tmp_path, capsys, text, problem
):
    broken = tmp_path / "run"
    broken.mkdir()
    for name in ("episode.json", "timeline.txt"):
        (broken / name).write_bytes((evaluation / "runs" / "vilingmmt" / name).read_bytes())
    (broken / "attention.json").write_text(text)
    out = tmp_path / "eval"
    out.mkdir()
    for name in ("summary.json", "results.jsonl"):
        (out / name).write_bytes((evaluation / name).read_bytes())
    with pytest.raises(SystemExit) as exit_:
        report.main(["--eval", str(out), "--runs", str(broken)])
    err = capsys.readouterr().err
    assert exit_.value.code != 0 and len(err.strip().splitlines()) == 1
    assert "attention.json: not a run's attention.json" in err and problem in err


def test_report_of_a_folder_without_summary_fails_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit):
        report.main(["--eval", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "summary.json" in err and str(tmp_path) in err


def test_report_names_a_run_folder_whose_episode_json_is_broken(evaluation, tmp_path, capsys):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "episode.json").write_text("{not json")
    with pytest.raises(SystemExit):
        report.main(["--eval", str(evaluation), "--runs", str(broken)])
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(broken / "episode.json") in err


def test_report_names_an_unreadable_checkpoint_in_one_line(evaluation, tmp_path, capsys):
    bad = tmp_path / "x.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(SystemExit):
        report.main(["--eval", str(evaluation), "--checkpoint", str(bad)])
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--checkpoint" in err and str(bad) in err


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="Playwright's Python client is not installed"
    )
    if not CHROMIUM.exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install -y chromium)")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield browser
        browser.close()


def test_report_in_chromium_loads_cleanly_plays_every_video_and_shows_summary(evaluation, browser):
    page = browser.new_page()
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto((evaluation / "report.html").as_uri(), wait_until="load")
    videos = page.locator("video")
    assert videos.count() == 2
    page.wait_for_function(
        "() => [...document.querySelectorAll('video')].every(v => v.readyState >= 2)",
        timeout=60_000,
    )
    page.evaluate("() => Promise.all([...document.querySelectorAll('video')].map(v => v.play()))")
    page.wait_for_function(
        "() => [...document.querySelectorAll('video')].every(v => v.currentTime > 0)",
        timeout=60_000,
    )
    sizes = page.evaluate(
        "() => [...document.querySelectorAll('video')].map(v => [v.videoWidth, v.videoHeight])"
    )
    assert [640, 480] <= sorted(sizes)[-1]  # the overview video, panel beside
    images = page.evaluate("() => [...document.images].map(i => i.complete && i.naturalWidth > 0)")
    assert images and all(images)
    summary = json.loads((evaluation / "summary.json").read_text())
    shown = page.evaluate(
        "() => [...document.querySelectorAll('td[data-key]')].map(td =>"
        " [td.dataset.split, td.dataset.policy, td.dataset.key, td.textContent])"
    )
    assert shown and all(text == _shown(summary[s][p][k]) for s, p, k, text in shown)
    assert errors == []
    page.close()
