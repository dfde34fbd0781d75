"""The grammar's ceiling on unseen tasks (hri_demo.tasks.ceiling, benchmarks/unseen_ceiling.py)."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hri_demo.scoring.splits import library_files
from hri_demo.tasks.ceiling import Odds, best_f1, draw_check, guess_odds, one_guess_f1
from hri_demo.tasks.loader import load_task
from hri_demo.vocab.paths import ROOT


def brute_f1(odds: list[Odds]) -> float:
    """The best expected F1 over every subset of guesses: 2C / (G + N)."""
    chances = [c for o in odds for c in o.chances.values()]
    n = sum(o.opportunities for o in odds)
    best = 0.0
    for k in range(len(chances) + 1):
        for pick in itertools.combinations(chances, k):
            best = max(best, 2 * sum(pick) / (k + n))
    return best


chance = st.floats(0.01, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(1, 3), st.lists(chance, min_size=1, max_size=4)),
        min_size=1,
        max_size=3,
    )
)
def test_best_f1_is_the_best_subset(tasks):
    odds = [
        Odds(f"t{i}", n, {(f"o{j}", "tray"): c for j, c in enumerate(cs)}, (1,) * n)
        for i, (n, cs) in enumerate(tasks)
    ]
    assert best_f1(odds) == pytest.approx(brute_f1(odds))


def test_hand_counted_task():
    # a hand-written hot drink: its helpable steps read as the hot-drink family's roles, each
    # of which names one object and one place (coffee's vessel: the mug on the left counter;
    # the sugar on the right counter; the stirrer on the tray)
    task = load_task(ROOT / "examples/tasks/warm_milk.toml")
    odds = guess_odds(task)
    assert odds.pairs == (1, 1, 1)
    assert odds.chances == {
        ("mug", "counter_left"): 1.0,
        ("sugar", "counter_right"): 1.0,
        ("spoon", "tray"): 1.0,
    }
    assert one_guess_f1([odds]) == best_f1([odds]) == 1.0


def test_a_step_outside_the_grammar_is_named():
    with pytest.raises(ValueError, match="jam_sandwich: helpable step 'get_knife'"):
        guess_odds(load_task(ROOT / "examples/tasks/jam_sandwich.toml"))


def test_the_library_leaves_no_helpable_step_open():
    # the activity fixes every helpable step's object and place: an observer that knows the
    # grammar and tells the activity can reach F1 1 (issue #33's unseen target is 0.85)
    for split in ("train", "val", "unseen"):
        odds = [guess_odds(load_task(p)) for p in library_files(split)]
        assert sum(o.opportunities for o in odds) == sum(
            s.helpable for p in library_files(split) for s in load_task(p).steps
        )
        assert {m for o in odds for m in o.pairs} == {1}
        assert one_guess_f1(odds) == best_f1(odds) == 1.0


def test_uniform_reading_checked_on_fresh_draws():
    uniform, mode, steps = draw_check(np.random.default_rng(0), 1500)
    assert steps > 2500 and uniform == mode == 1.0  # one pair per helpable step, on any draw


def test_benchmark_writes_its_rows(tmp_path):
    out = tmp_path / "ceiling.json"
    cmd = [sys.executable, "benchmarks/unseen_ceiling.py", "--draws", "200", "--out", str(out)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = {r["tasks"]: r for r in json.loads(out.read_text())["rows"]}
    assert rows["library unseen"]["best_f1"] == 1.0
    assert rows["examples/tasks/jam_sandwich.toml"]["outside_grammar"]
    assert "| library unseen | 26 |" in done.stdout


def test_benchmark_names_a_task_file_it_cannot_read(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text('name = "broken"\nsteps = 3\n')
    cmd = [sys.executable, "benchmarks/unseen_ceiling.py", "--draws", "0", "--tasks", str(bad)]
    cmd += ["--out", str(tmp_path / "c.json")]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert done.stderr.startswith("error: --tasks: ") and "broken.toml" in done.stderr
