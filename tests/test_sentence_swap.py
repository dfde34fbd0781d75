"""benchmarks/sentence_swap.py: a task's episodes again with one sentence changed."""

import importlib.util
import os
import re
import subprocess
import sys

import pytest

from hri_demo.tasks.loader import TASK_FILES_VAR, load_task
from hri_demo.vocab.paths import ROOT

WARM_MILK = ROOT / "examples" / "tasks" / "warm_milk.toml"
GLASS = "A glass of warm milk sounds perfect."


def bench():
    spec = importlib.util.spec_from_file_location("swap", ROOT / "benchmarks/sentence_swap.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_copy_says_the_new_sentence_under_a_name_of_its_own(tmp_path):
    new = 'A mug of warm milk, "warm" and sweet.'  # quotes survive the TOML string
    path = bench().swapped_file(WARM_MILK, [(GLASS, new)], tmp_path)
    original, copy = load_task(WARM_MILK), load_task(path)
    assert copy.name.startswith("warm_milk_swap_") and path.name == f"{copy.name}.toml"
    other = bench().swapped_file(WARM_MILK, [(GLASS, "Milk.")], tmp_path)
    assert load_task(other).name != copy.name  # another swap, another task: no stale rows
    assert [s.test_utterances for s in copy.steps if s.id == "get_milk"] == [(new,)]
    rest = [(s.id, s.utterances, s.val_utterances) for s in copy.steps]
    assert rest == [(s.id, s.utterances, s.val_utterances) for s in original.steps]
    assert (copy.objects, copy.time_limit_s) == (original.objects, original.time_limit_s)


def run(tmp_path, *args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "benchmarks/sentence_swap.py", "--task", str(WARM_MILK), *args]
    cmd += ["--out", str(tmp_path)]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_both_files_run_the_same_episodes(tmp_path):
    done = run(
        tmp_path, "--policy", "none", "--seeds", "1", "--workers", "1", "--swap", f"{GLASS}=>Milk."
    )
    assert done.returncode == 0, done.stderr
    assert "warm_milk: F1 0.000 (1 episodes)" in done.stdout
    assert re.search(r"warm_milk_swap_[0-9a-f]{8}: F1 0.000 \(1 episodes\)", done.stdout)
    assert "episode 0:" not in done.stdout  # the robot that never moves moves the same
    assert " reads " not in done.stdout  # no words to read: not a learned policy


def test_a_learned_policy_shows_how_it_reads_each_sentence(tmp_path):
    done = run(tmp_path, "--seeds", "1", "--workers", "1", "--swap", f"{GLASS}=>Hot milk, glasses.")
    assert done.returncode == 0, done.stderr
    assert f"vilingmmt reads {GLASS!r} as: a glass of heat milk <unk> <unk>" in done.stdout
    assert (
        "vilingmmt reads 'Hot milk, glasses.' as: heat milk glass" in done.stdout
    )  # meaning, stem


def test_a_swap_it_cannot_make_is_one_line(tmp_path, monkeypatch, capsys):
    main = bench().main
    monkeypatch.setenv(TASK_FILES_VAR, os.environ.get(TASK_FILES_VAR, ""))  # undone after
    for swap, flags, message in (
        ("Not in the file.=>x", [], "--swap 'Not in the file.': not a sentence of"),
        ("no arrow", [], "argument --swap: 'no arrow': give OLD=>NEW"),
        (f"{GLASS}=>Nothing beats hot milk at night.", [], "is also in"),  # its val sentence
        (f"{GLASS}=>x", ["--policy", "nope"], "error: --policy: "),
        (f"{GLASS}=>x", ["--seeds", "0"], "--seeds: must be >= 1, got 0"),
        (f"{GLASS}=>x", ["--split", "nope"], "argument --split: invalid choice"),
    ):
        argv = ["sentence_swap.py", "--task", str(WARM_MILK), "--swap", swap, *flags]
        argv += ["--out", str(tmp_path)]
        monkeypatch.setattr(sys, "argv", argv)
        with pytest.raises(SystemExit) as exit_:
            main()
        err = capsys.readouterr().err
        assert exit_.value.code == 2 and len(err.strip().splitlines()) == 1 and message in err, err
