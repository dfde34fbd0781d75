"""The grammar's ceiling on unseen tasks (hri_demo.tasks.ceiling, benchmarks/unseen_ceiling.py)."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hri_demo.scoring.splits import library_files
from hri_demo.tasks import ceiling
from hri_demo.tasks.ceiling import Odds, _left, best_f1, draw_check, guess_odds, one_guess_f1
from hri_demo.tasks.generator import Role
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


VESSEL = Role("vessel", ("cup", "mug"), ("counter_left", "tray"), helpable=True)
SPOON = Role("stirrer", ("spoon",), ("tray",), helpable=True)


def test_a_role_of_several_pairs_leaves_those_the_other_steps_allow():
    # the library's roles leave one pair each; a hand-made role of two objects and two places
    # keeps the counting for task files read by their family's roles covered
    assert sorted(_left((VESSEL,), [("cup", "counter_left"), ("spoon", "tray")], 0)) == [
        ("cup", "counter_left"),
        ("cup", "tray"),
        ("mug", "counter_left"),
        ("mug", "tray"),
    ]
    # an object another step moves is not left, nor a place the other steps filled
    full = [("cup", "counter_left"), ("mug", "counter_right")] + [(o, "tray") for o in "abc"]
    assert _left((VESSEL,), full, 0) == [("cup", "counter_left")]
    # a step two roles can draw reads as the one with fewer pairs; none: no role can draw it
    one = Role("cup only", ("cup",), ("counter_left",), helpable=True)
    assert _left((VESSEL, one), [("cup", "counter_left")], 0) == [("cup", "counter_left")]
    assert _left((VESSEL, SPOON), [("knife", "tray")], 0) is None


def test_chances_of_a_role_of_several_pairs(monkeypatch):
    monkeypatch.setattr(ceiling, "_roles", lambda intent, opening: (VESSEL, SPOON))
    steps = [
        SimpleNamespace(id="get_cup", object="cup", destination="counter_left", helpable=True),
        SimpleNamespace(id="get_spoon", object="spoon", destination="tray", helpable=True),
    ]
    odds = guess_odds(SimpleNamespace(name="t", intent="x", steps=steps))
    assert odds.pairs == (4, 1)
    assert odds.chances == {
        ("cup", "counter_left"): 0.25,
        ("cup", "tray"): 0.25,
        ("mug", "counter_left"): 0.25,
        ("mug", "tray"): 0.25,
        ("spoon", "tray"): 1.0,
    }
    assert one_guess_f1([odds]) == pytest.approx((1 / 4 + 1) / 2)
    # the sure guess gives 2 * 1 / (1 + 2); a chance of 1/4 is below half of that
    assert best_f1([odds]) == pytest.approx(brute_f1([odds])) == pytest.approx(2 / 3)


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
