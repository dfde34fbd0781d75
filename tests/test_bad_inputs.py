"""Bad input at the command line, each measured case by name: one line on stderr naming the
flag or file, exit code 2, no traceback, and nothing computed or written first.

Entry points are called in-process (``main(argv)``) with the work itself replaced by a stub
that raises :class:`Reached`, so a test shows where a command stops; two cases run a real
process to show that no traceback or library banner reaches a terminal.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import (
    Reached,
    stop,
    stub_the_work,
    write_frames,
    write_renamed,
    write_tiny_checkpoint,
)

from hri_demo.cli import describe, evaluate, run
from hri_demo.cli import tasks as tasks_cli
from hri_demo.harness.batch import read_rows
from hri_demo.scoring.splits import LIBRARY_DIR
from hri_demo.tasks.loader import load_tasks
from hri_demo.vocab import paths as locations

ROOT = Path(__file__).resolve().parent.parent
UNWRITABLE = Path("/sys/hri_demo_cannot_write_here")  # EPERM even for root
needs_sys = pytest.mark.skipif(not Path("/sys").is_dir(), reason="needs Linux /sys")


def call(main, argv, capsys):
    """(exit code, stdout, stderr) of ``main(argv)``; :class:`Reached` gives code ``"work"``."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exit_:
        code = exit_.code
    except Reached:
        code = "work"
    out, err = capsys.readouterr()
    return code, out, err


def one_line(code, err: str, *names: str) -> str:
    lines = err.splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (code, err)
    assert "Traceback" not in err
    for name in names:
        assert name in lines[0], (name, lines[0])
    return lines[0]


@pytest.fixture
def stubs(monkeypatch):
    stub_the_work(monkeypatch)


@pytest.fixture
def tiny_checkpoint(tmp_path) -> Path:
    return write_tiny_checkpoint(tmp_path / "tiny.pt", width=0.0625)


@pytest.fixture
def images(tmp_path) -> Path:
    return write_frames(tmp_path / "images")


# ----------------------------------------------------------------------------- output folders


@needs_sys
@pytest.mark.parametrize(
    ("main", "argv"),
    [
        (run.main, ["--task", "make_tea", "--policy", "oracle"]),
        (evaluate.main, ["--tasks", "make_tea", "--policies", "none", "--seeds", "0"]),
    ],
    ids=["run", "evaluate"],
)
def test_out_on_an_unwritable_folder_is_one_line_before_any_work(stubs, capsys, main, argv):
    """Was a PermissionError traceback after the episode had run."""
    code, out, err = call(main, [*argv, "--out", UNWRITABLE], capsys)
    one_line(code, err, "--out", str(UNWRITABLE), "cannot write there")
    assert out == ""


@needs_sys
def test_describe_out_in_an_unwritable_folder_is_one_line_before_any_work(
    stubs, capsys, tiny_checkpoint, images
):
    argv = ["--images", images, "--checkpoint", tiny_checkpoint, "--out", UNWRITABLE / "d.json"]
    one_line(*call(describe.main, argv, capsys)[::2], "--out", "cannot write there")


def test_describe_out_naming_a_folder_is_one_line_before_any_work(
    stubs, capsys, tiny_checkpoint, images, tmp_path
):
    """Was an IsADirectoryError after every frame was described."""
    argv = ["--images", images, "--checkpoint", tiny_checkpoint, "--out", tmp_path]
    one_line(*call(describe.main, argv, capsys)[::2], "--out", "is a folder")


def test_out_that_is_a_file_is_one_line(stubs, capsys, tmp_path):
    (tmp_path / "file").write_text("x")
    argv = ["--task", "make_tea", "--policy", "oracle", "--out", tmp_path / "file"]
    one_line(*call(run.main, argv, capsys)[::2], "--out", "exists and is not a folder")


def test_a_bad_flag_after_out_leaves_no_folder_behind(stubs, capsys, tmp_path):
    argv = ["--task", "make_tea", "--policy", "bogus", "--out", tmp_path / "new"]
    one_line(*call(run.main, argv, capsys)[::2], "--policy")
    assert not (tmp_path / "new").exists()


def test_good_arguments_reach_the_work_with_the_folder_made(stubs, capsys, tmp_path):
    argv = ["--task", "make_tea", "--policy", "oracle", "--out", tmp_path / "new"]
    assert call(run.main, argv, capsys)[0] == "work"
    assert (tmp_path / "new").is_dir()


# -------------------------------------------------------------------------------- checkpoints


@pytest.mark.parametrize("content", [b"", b"plain text\n"], ids=["zero-bytes", "text"])
def test_broken_checkpoint_through_run_and_describe_is_one_line(
    stubs, capsys, tmp_path, images, content
):
    """Were EOFError and IndexError tracebacks."""
    path = tmp_path / "broken.pt"
    path.write_bytes(content)
    argv = ["--task", "make_tea", "--policy", f"vilingmmt={path}", "--out", tmp_path / "o"]
    one_line(*call(run.main, argv, capsys)[::2], "--policy", str(path))
    argv = ["--images", images, "--checkpoint", path, "--out", tmp_path / "d.json"]
    one_line(*call(describe.main, argv, capsys)[::2], "--checkpoint", str(path))
    assert not (tmp_path / "o").exists() and not (tmp_path / "d.json").exists()


def test_describe_checks_every_image_before_loading_the_model(stubs, capsys, tmp_path, images):
    (images / "b.png").write_bytes(b"not a png")
    argv = ["--images", images, "--checkpoint", tmp_path / "missing.pt"]
    one_line(*call(describe.main, argv, capsys)[::2], "--images", "b.png", "cannot read")


# ------------------------------------------------------------------------------------- resume


@pytest.mark.parametrize(
    ("last", "says"),
    [
        ('{"task": "make_tea"}', "'status' missing"),
        ("[1, 2]", "a JSON list, not an object"),
        ("7" * 5000, "not a results row"),
        ("[" * 100_000 + "]" * 100_000, "not a results row"),
    ],
    ids=["no-status", "list", "huge-number", "deep"],
)
def test_results_line_that_is_json_but_not_a_row_is_named(tmp_path, last, says):
    """A last line without 'status' stopped the resume with KeyError: 'status'."""
    path = tmp_path / "results.jsonl"
    row = {"status": "ok", "split": "test", "task": "make_tea", "policy": "none", "seed": 1}
    path.write_text(json.dumps(row) + "\n" + last + "\n")
    with pytest.raises(ValueError, match=f"{path}: line 2 is not a results row") as info:
        read_rows(path)
    assert says in str(info.value) and "\n" not in str(info.value)


def test_resume_from_a_bad_results_file_stops_before_any_work(stubs, capsys, tmp_path):
    (tmp_path / "results.jsonl").write_text('{"task": "make_tea"}\n')
    argv = ["--tasks", "make_tea", "--policies", "none", "--seeds", "0", "--out", tmp_path]
    one_line(*call(evaluate.main, argv, capsys)[::2], "--out", "line 1 is not a results row")


def test_torn_last_line_is_still_dropped(tmp_path):
    row = {"status": "ok", "split": "test", "task": "make_tea", "policy": "none", "seed": 1}
    (tmp_path / "r.jsonl").write_text(json.dumps(row) + '\n{"status": "o')
    assert read_rows(tmp_path / "r.jsonl") == [row]


# ---------------------------------------------------------------------- tasks by name or path


@pytest.fixture
def task_folder(tmp_path, monkeypatch) -> Path:
    """A copy of tasks/ with one broken file in it, standing in for tasks/."""
    folder = tmp_path / "tasks"
    shutil.copytree(locations.TASKS_DIR, folder)
    (folder / "wip.toml").write_text('name = "wip"\nintent = "work in progress"\n')
    monkeypatch.setattr(locations, "TASKS_DIR", folder)
    return folder


def test_one_broken_file_stops_only_its_own_task(stubs, capsys, task_folder, tmp_path):
    """A malformed file in tasks/ stopped `run --task make_tea`."""
    argv = ["--task", "make_tea", "--policy", "oracle", "--out", tmp_path / "o"]
    assert call(run.main, argv, capsys)[0] == "work"
    argv = ["--task", "wip", "--policy", "oracle", "--out", tmp_path / "o2"]
    one_line(*call(run.main, argv, capsys)[::2], "--task", "wip.toml", "'objects'")
    argv = ["--tasks", "all", "--policies", "none", "--seeds", "0", "--out", tmp_path / "e"]
    assert call(evaluate.main, argv, capsys)[0] == "work"


def test_task_listing_shows_the_broken_file_and_its_reason(stubs, capsys, task_folder):
    code, out, err = call(tasks_cli.main, ["list"], capsys)
    assert code == 0 and err == ""
    assert "make_tea: 7 steps, 'making tea'" in out
    assert f"BROKEN {task_folder / 'wip.toml'}: field 'objects': missing required field" in out


def test_run_takes_a_task_file_anywhere(stubs, capsys, tmp_path, monkeypatch):
    path = write_renamed(tmp_path, "pour_juice", "my_juice")
    seen = []
    monkeypatch.setattr(run, "run_episode", lambda task, *a, **k: seen.append(task) or stop())
    argv = ["--task", path, "--policy", "oracle", "--out", tmp_path / "o"]
    assert call(run.main, argv, capsys)[0] == "work"
    assert seen == ["my_juice"] and load_tasks()["my_juice"].path == path.resolve()


def test_evaluate_takes_task_files_beside_names(stubs, capsys, tmp_path, monkeypatch):
    path = write_renamed(tmp_path, "pour_juice", "my_juice")
    jobs = []
    monkeypatch.setattr(evaluate, "run_jobs", lambda j, *a, **k: jobs.extend(j) or stop())
    argv = ["--tasks", f"{path},make_tea", "--policies", "none", "--seeds", "0", "--out", tmp_path]
    assert call(evaluate.main, argv, capsys)[0] == "work"
    assert {job.task for job in jobs} == {"my_juice", "make_tea"}


def test_task_file_reaches_worker_processes_through_the_environment(stubs, tmp_path):
    path = write_renamed(tmp_path, "pour_juice", "my_juice")
    tasks_cli.resolve_task(str(path), tasks_cli.scan_or_fail(), "--task")
    code = "from hri_demo.tasks.loader import load_tasks; print(sorted(load_tasks()))"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert "my_juice" in out.stdout


@pytest.mark.parametrize(
    ("content", "names"),
    [
        ('name = "x"\n', ["x.toml", "field 'intent': missing"]),
        ("time_limit_s = " + "9" * 500 + "\n", ["x.toml", "a number is longer than"]),
        ("a = " + "[" * 600 + "]" * 600 + "\n", ["x.toml", "nested more than"]),
    ],
    ids=["missing-field", "digits", "nesting"],
)
def test_broken_task_file_given_by_path_is_one_line(stubs, capsys, tmp_path, content, names):
    (tmp_path / "x.toml").write_text(content)
    argv = ["--task", tmp_path / "x.toml", "--policy", "oracle", "--out", tmp_path / "o"]
    one_line(*call(run.main, argv, capsys)[::2], "--task", *names)
    argv = ["--tasks", f"make_tea,{tmp_path / 'x.toml'}", "--out", tmp_path / "o"]
    one_line(*call(evaluate.main, argv, capsys)[::2], "--tasks", *names)
    one_line(*call(tasks_cli.main, ["check", tmp_path / "x.toml"], capsys)[::2], *names)
    assert not (tmp_path / "o").exists()


def test_task_file_with_a_shipped_name_is_refused(stubs, capsys, tmp_path):
    shutil.copy(locations.TASKS_DIR / "make_tea.toml", tmp_path)
    argv = ["--task", tmp_path / "make_tea.toml", "--policy", "oracle", "--out", tmp_path / "o"]
    one_line(*call(run.main, argv, capsys)[::2], "--task", "already the task of tasks/make_tea")


def test_tasks_check_prints_what_the_loader_found(capsys):
    code, out, err = call(tasks_cli.main, ["check", locations.TASKS_DIR / "make_tea.toml"], capsys)
    assert code == 0 and err == ""
    assert "make_tea: 'making tea', time limit 150 s" in out
    assert "cue step, from which the intent can be known: get_teabag" in out
    assert "3. get_cup     cup -> counter_left          helpable, ready after boil_water" in out


def test_tasks_check_says_a_split_without_its_own_utterances_says_the_training_ones(
    capsys, tmp_path
):
    source = (locations.TASKS_DIR / "make_tea.toml").read_text()
    file = tmp_path / "tea_no_val.toml"
    lines = [line for line in source.splitlines() if not line.startswith("val_utterances")]
    file.write_text("\n".join(lines).replace('name = "make_tea"', 'name = "tea_no_val"') + "\n")
    code, out, _ = call(tasks_cli.main, ["check", file], capsys)
    assert code == 0 and "(said 3/train's/1)" in out, out


def tea_file(tmp_path, name: str, edit=lambda text: text) -> Path:
    """make_tea's file as task ``name`` beside the tests, through ``edit`` (text -> text)."""
    source = (locations.TASKS_DIR / "make_tea.toml").read_text()
    file = tmp_path / f"{name}.toml"
    file.write_text(edit(source.replace('name = "make_tea"', f'name = "{name}"')))
    return file


@pytest.mark.parametrize(
    "name, edit, said",
    [
        ("tea_quick", lambda t: t.replace("time_limit_s = 150", "time_limit_s = 10"), "is under"),
        ("tea_alone", lambda t: t.replace("helpable = true", "helpable = false"), "nothing to do"),
        ("make_tea", lambda t: t, "already the task of tasks/make_tea.toml"),
    ],
    ids=["time-limit", "no-help", "name-taken"],
)
def test_tasks_check_warns_of_a_file_that_loads_but_may_not_be_meant(
    capsys, tmp_path, name, edit, said
):
    file = tea_file(tmp_path, name, edit)
    code, out, err = call(tasks_cli.main, ["check", file], capsys)
    assert code == 0 and out.startswith(f"{file}: loads"), out
    (line,) = err.strip().splitlines()
    assert line.startswith("warning: ") and said in line, err


def test_no_shipped_example_or_library_task_draws_a_warning(capsys):
    files = [*locations.TASKS_DIR.glob("*.toml"), *(ROOT / "examples" / "tasks").glob("*.toml")]
    files += sorted(LIBRARY_DIR.glob("*.toml"))
    for file in files:
        code, _, err = call(tasks_cli.main, ["check", file], capsys)
        assert code == 0 and err == "", (file, err)


def test_unknown_task_names_the_known_and_path_forms(stubs, capsys, tmp_path):
    argv = ["--task", "make_tae", "--policy", "oracle", "--out", tmp_path / "o"]
    line = one_line(
        *call(run.main, argv, capsys)[::2], "argument --task: invalid choice: 'make_tae'"
    )
    assert "PATH.toml" in line


# -------------------------------------------------------------------------- a real terminal


@pytest.mark.parametrize(
    "argv",
    [
        ["hri_demo.run", "--task", "make_tea", "--seed", "x"],
        ["hri_demo.tasks", "check", "/nonexistent/x.toml"],
    ],
    ids=["run", "tasks-check"],
)
def test_a_real_process_prints_one_line_and_no_banner(argv):
    """pybullet prints its build-time banner on stderr when imported; it must not come first."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", *argv], env=env, capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr


def test_task_path_in_an_unknown_users_home_is_one_line(stubs, capsys, tmp_path):
    """pathlib raised RuntimeError ("Could not determine home directory"); found by fuzzing."""
    argv = ["--tasks", "~no_such_user_hri/x.toml", "--out", tmp_path / "o"]
    one_line(*call(evaluate.main, argv, capsys)[::2], "--tasks", "no such user's home folder")


def test_argument_holding_a_nul_is_one_line(stubs, capsys, tmp_path):
    """pathlib raised ValueError ("embedded null byte"); found by fuzzing."""
    argv = ["--task", "make_tea", "--policy", "oracle", "--out", f"{tmp_path}/a\x00b"]
    one_line(*call(run.main, argv, capsys)[::2], "holds a NUL character")


@pytest.mark.parametrize(
    ("argv", "near"),
    [
        (["--task", "make_tea"], "--tasks"),
        (["--seed", "3"], "--seeds"),
        (["--polices", "x"], "--policies"),
    ],
    ids=["task", "seed", "misspelt"],
)
def test_a_flag_is_never_taken_by_its_start(stubs, capsys, tmp_path, argv, near):
    """``evaluate --task make_tea`` once ran as ``--tasks`` (argparse's abbreviations): the
    default 50 episodes of every task when a user meant one."""
    code, _, err = call(evaluate.main, [*argv, "--out", tmp_path], capsys)
    one_line(code, err, f"unrecognized arguments: {argv[0]}", f"(did you mean {near}?)")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["--policies", "oracle:agree=1"], ["--policies", "'oracle:agree=1'", "no options"]),
        (["--policies", "none", "--seeds", "5-2"], ["--seeds", "'5-2'", "low to high"]),
    ],
    ids=["options-on-a-rule-policy", "seeds-high-to-low"],
)
def test_evaluate_names_the_value_at_fault(stubs, capsys, tmp_path, argv, names):
    code, _, err = call(evaluate.main, ["--tasks", "make_tea", *argv, "--out", tmp_path], capsys)
    one_line(code, err, *names)


def test_output_cut_short_by_a_closed_pipe_ends_quietly():
    # `tasks check FILE | head -1`: the reader is gone before the command writes
    argv = [sys.executable, "-m", "hri_demo.tasks", "check", "tasks/make_tea.toml"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141 and err == "", err


def test_checking_a_task_file_loads_neither_torch_nor_the_policies():
    # cli.errors is imported by every command first: what it imports, each start pays
    heavy = "{'torch', 'hri_demo.policies'}"
    code = f"import sys, hri_demo.cli.tasks; print(sorted({heavy} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stderr
