"""The user documentation: README's performance table, the documents' length limits, and no
project text that names a work session (the issue asks for documentation of today, not history)."""

from __future__ import annotations

import json
import re
import shutil
import statistics
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
MODEL_CARD = ROOT / "policies" / "README.md"
DECISIONS = ROOT / "docs" / "decisions.md"
RESULTS_JSON = ROOT / "docs" / "results.json"

#: README's performance table: this header line, then one row per (policy, split)
TABLE_HEADER = "| policy | split | F1 | BLEU-4 | completed | speedup |"
#: the table's number columns and the docs/results.json summary field each one shows
COLUMNS = {"F1": "f1", "BLEU-4": "bleu4", "completed": "completion_rate", "speedup": "mean_speedup"}
TABLE_ROWS = {
    (p, s) for p in ("vilingmmt", "vilingmmt_nograph") for s in ("test", "shifted", "unseen")
}


def cells(line: str) -> list[str]:
    """The cells of one markdown table row, stripped."""
    return [c.strip() for c in line.strip().strip("|").split("|")]


def performance_table() -> list[dict[str, str]]:
    """README's performance table as one dict per row, keyed by the header's names."""
    lines = README.read_text(encoding="utf-8").splitlines()
    assert TABLE_HEADER in lines, f"README has no line {TABLE_HEADER!r}"
    start = lines.index(TABLE_HEADER)
    header = cells(lines[start])
    rows = []
    for line in lines[start + 2 :]:  # past the header and its |---| line
        if not line.startswith("|"):
            break
        rows.append(dict(zip(header, cells(line), strict=True)))
    return rows


def line_count(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def test_readme_performance_table_matches_docs_results_json():
    summary = json.loads(RESULTS_JSON.read_text(encoding="utf-8"))["summary"]
    rows = performance_table()
    assert {(r["policy"], r["split"]) for r in rows} == TABLE_ROWS
    assert len(rows) == len(TABLE_ROWS)
    for row in rows:
        recorded = summary[row["split"]][row["policy"]]
        for column, key in COLUMNS.items():
            expected = f"{recorded[key]:.3f}"
            assert row[column] == expected, (row["policy"], row["split"], column)


def test_readme_seed_spread_matches_docs_results_json():
    """README's "Over N training (or adapt) seeds" line shows the mean ± sd of
    docs/results.json's retrains on each split they ran."""
    runs = json.loads(RESULTS_JSON.read_text(encoding="utf-8"))["retrains"]
    start = f"Over {len(runs)} {'adapt' if runs[0].get('adapted') else 'training'} seeds"
    line = next(x for x in README.read_text(encoding="utf-8").splitlines() if x.startswith("Over"))
    assert line.startswith(start), line
    splits = (("test", "test F1"), ("shifted", "shifted"), ("unseen", "unseen"))
    for split, label in (s for s in splits if s[0] in runs[0]["summary"]):
        f1 = [r["summary"][split]["f1"] for r in runs]
        shown = f"{label} {statistics.fmean(f1):.3f} ± {statistics.stdev(f1):.3f}"
        assert shown in line


def test_readme_is_at_most_150_lines():
    assert line_count(README) <= 150


def test_model_card_is_at_most_250_lines():
    assert line_count(MODEL_CARD) <= 250


def test_decisions_is_at_most_300_lines():
    assert line_count(DECISIONS) <= 300


def test_no_project_text_names_a_work_session():
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    inside = subprocess.run(
        ["git", "rev-parse", "--is-inside-work-tree"], cwd=ROOT, capture_output=True, text=True
    )
    if inside.returncode != 0 or inside.stdout.strip() != "true":
        pytest.skip("not a git checkout")
    pattern = "session [0-9]"
    paths = ["*.py", "*.md", "*.toml", ":(exclude)docs/results.json"]
    found = subprocess.run(
        ["git", "grep", "--untracked", "-i", "-n", "-E", pattern, "--", *paths],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert found.returncode in (0, 1), found.stderr  # 1: nothing found; more: git failed
    assert found.stdout == "", "project text names a work session:\n" + found.stdout


def adding_a_task_commands() -> list[list[str]]:
    """The ``python -m hri_demo.…`` commands of README's "Adding a task", as argument lists."""
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Adding a task") :]
    section = section[: section.index("\n## ", 3)]
    return [c.split() for c in re.findall(r"`(python -m hri_demo\.[^`]+)`", section)]


def test_every_command_of_adding_a_task_gets_past_its_checks(tmp_path, monkeypatch, capsys):
    """Each command of the section, FILE a copy of a shipped task under a new name, reaches its
    work (stubbed here: the slow test runs them) or, for the checks, finishes."""
    from helpers import Reached, stub_the_work

    from hri_demo.cli import evaluate, run, tasks, train

    stub_the_work(monkeypatch)
    monkeypatch.setattr(run, "RUNS_DIR", tmp_path / "runs")  # run's default --out: not the tree's

    def adapt(checkpoint, tasks, out, options):  # the checkpoint, as if taught: evaluate reads it
        shutil.copyfile(checkpoint, out)
        raise Reached

    monkeypatch.setattr(train, "adapt", adapt)
    file = tmp_path / "my_tea.toml"
    source = (ROOT / "tasks" / "make_tea.toml").read_text()
    file.write_text(source.replace('name = "make_tea"', 'name = "my_tea"'))
    mains = {"tasks": tasks.main, "run": run.main, "train": train.main, "evaluate": evaluate.main}
    commands = adding_a_task_commands()
    assert [c[2].removeprefix("hri_demo.") for c in commands] == [
        "tasks", "tasks", "run", "train", "evaluate"]  # fmt: skip
    for command in commands:
        argv = [str(file) if a == "FILE" else a.replace("FILE", str(file)) for a in command[3:]]
        argv = [a.replace("runs/", f"{tmp_path}/runs/") for a in argv]
        if command[2] == "hri_demo.evaluate":
            argv += ["--out", str(tmp_path / "eval")]
        try:
            code = mains[command[2].removeprefix("hri_demo.")](argv)
        except Reached:
            code = "work"
        assert code in (0, "work"), (command, capsys.readouterr().err)
    assert (tmp_path / "runs" / "my_tea-oracle-s0").is_dir()  # run's folder, outside the tree
