"""The paired bootstrap of two policies' F1 gap (hri_demo.harness.paired, python -m
hri_demo.compare) on hand-made results rows."""

import json

import numpy as np
import pytest

from hri_demo.cli.compare import main as compare
from hri_demo.harness.paired import paired_gap, shared_episodes


def _row(policy, seed, correct, interventions, helped, opportunities, split="test", task="t"):
    counts = dict(
        correct=correct, interventions=interventions, helped=helped, opportunities=opportunities
    )
    return {
        "policy": policy,
        "seed": seed,
        "split": split,
        "task": task,
        "status": "ok",
        "counts": counts,
    }


def _pair(n, a_counts, b_counts):
    return [_row("a", s, *a_counts(s)) for s in range(n)], [
        _row("b", s, *b_counts(s)) for s in range(n)
    ]


def test_the_observed_f1s_are_the_micro_averages_and_a_policy_against_itself_has_no_gap():
    a, _ = _pair(3, lambda s: (s, 3, s, 4), lambda s: (0, 0, 0, 0))
    g = paired_gap(a, a, np.random.default_rng(0), resamples=500)
    p, r = 3 / 9, 3 / 12  # 0 + 1 + 2 correct of 9 moves, helped of 12 windows
    assert g.f1_a == g.f1_b == pytest.approx(2 * p * r / (p + r))
    assert (g.gap, g.low, g.high, g.share_not_above) == (0.0, 0.0, 0.0, 1.0)


def test_a_policy_better_in_every_episode_has_an_interval_above_zero():
    a, b = _pair(40, lambda s: (4, 4, 4, 4), lambda s: (3, 4, 3, 4))
    g = paired_gap(a, b, np.random.default_rng(0), resamples=2000)
    assert g.gap == pytest.approx(1 - 0.75) and 0 < g.low <= g.gap <= g.high
    assert g.share_not_above == 0.0


def test_a_gap_from_one_episode_is_not_told_from_noise_and_the_draw_is_seeded():
    # the same in 39 episodes; in one, b misses all four windows
    a, b = _pair(40, lambda s: (4, 4, 4, 4), lambda s: (4, 4, 4, 4) if s else (0, 0, 0, 4))
    g = paired_gap(a, b, np.random.default_rng(0), resamples=2000)
    assert g.gap > 0 and g.low == 0.0 and g.share_not_above > 0.2
    assert g == paired_gap(a, b, np.random.default_rng(0), resamples=2000)


def test_only_the_episodes_both_ran_in_the_split_are_paired():
    rows = [
        _row("a", 1, 1, 1, 1, 1),
        _row("a", 2, 1, 1, 1, 1),
        _row("b", 2, 0, 1, 0, 1),
        _row("b", 2, 0, 1, 0, 1, split="shifted"),
        {**_row("b", 1, 0, 1, 0, 1), "status": "error"},
    ]
    rows_a, rows_b = shared_episodes(rows, "a", "b", "test")
    assert [r["seed"] for r in rows_a] == [r["seed"] for r in rows_b] == [2]


def _write(folder, rows):
    folder.mkdir()
    (folder / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_compare_prints_each_split_from_several_folders(tmp_path, capsys):
    a, b = _pair(20, lambda s: (4, 4, 4, 4), lambda s: (3, 4, 3, 4))
    _write(tmp_path / "new", a)
    _write(tmp_path / "old", b)
    args = ["--eval", str(tmp_path / "new"), "--eval", str(tmp_path / "old")]
    assert compare([*args, "--policies", "a,b", "--split", "test"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[-1].startswith("| test | 20 | 1.000 | 0.750 | +0.250 |")


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--policies", "a"], "--policies 'a': expected two names, A,B"),
        (["--policies", "a,c"], "--policies a,c: no test episodes of both (there: ['a', 'b'])"),
        (["--policies", "a,b", "--resamples", "5"], "--resamples: must be at least 100"),
    ],
    ids=["one-name", "unknown-policy", "too-few-resamples"],
)
def test_bad_flags_are_one_line_errors(tmp_path, capsys, flags, message):
    a, b = _pair(2, lambda s: (1, 1, 1, 1), lambda s: (1, 1, 1, 1))
    _write(tmp_path / "e", a + b)
    with pytest.raises(SystemExit) as err:
        compare(["--eval", str(tmp_path / "e"), "--split", "test", *flags])
    assert err.value.code == 2
    assert capsys.readouterr().err.strip() == f"error: {message}"


def test_a_folder_without_results_is_named(tmp_path, capsys):
    with pytest.raises(SystemExit):
        compare(["--eval", str(tmp_path), "--policies", "a,b"])
    message = f"error: --eval {tmp_path}: no results.jsonl there (not an evaluate --out folder)"
    assert capsys.readouterr().err.strip() == message


def test_without_split_every_split_both_ran_is_compared_and_a_bad_split_is_named(tmp_path, capsys):
    a, b = _pair(4, lambda s: (2, 2, 2, 2), lambda s: (1, 2, 1, 2))
    _write(tmp_path / "e", a + b)  # test only: the old default, test and shifted, failed here
    (tmp_path / "e" / "summary.json").write_text("{}")  # a finished evaluate: no warning
    assert compare(["--eval", str(tmp_path / "e"), "--policies", "a,b"]) == 0
    out, err = capsys.readouterr()
    assert [line.split(" |")[0] for line in out.splitlines() if line.startswith("| ")][1:] == [
        "| test"
    ]
    assert err == ""
    for flags, message in [
        (["--split", "tset"], "error: --split: unknown tset (known: train, val, test,"),
        (["--policies", "a,a"], "error: --policies a,a: the same policy twice"),
    ]:
        with pytest.raises(SystemExit):
            compare(["--eval", str(tmp_path / "e"), "--policies", "a,b", *flags])
        assert capsys.readouterr().err.startswith(message)


def test_an_unfinished_evaluation_is_compared_with_a_warning(tmp_path, capsys):
    a, b = _pair(4, lambda s: (2, 2, 2, 2), lambda s: (1, 2, 1, 2))
    _write(tmp_path / "e", a + b)  # rows, and no summary.json: evaluate was stopped
    with (tmp_path / "e" / "results.jsonl").open("a") as f:
        f.write('{"task": "make_t')  # and its last line torn
    assert compare(["--eval", str(tmp_path / "e"), "--policies", "a,b"]) == 0
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("warning: --eval ") and "has not finished" in line and "8 rows" in line
