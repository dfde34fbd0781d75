"""Batch evaluation: resumable results, error rows, summaries recomputed from the rows."""

import hashlib
import json
import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from hri_demo.cli.breakdown import main as breakdown_main
from hri_demo.cli.evaluate import main as evaluate
from hri_demo.cli.evaluate import parse_policies
from hri_demo.cli.results import commands, targets_table
from hri_demo.harness import batch
from hri_demo.harness.batch import read_rows
from hri_demo.harness.summary import summarize
from hri_demo.policies.registry import policy_names
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.scoring.splits import split_task_files
from hri_demo.tasks.loader import TASK_FILES_VAR, add_task_file
from hri_demo.vocab.paths import TASKS_DIR

ARGS = [
    "--tasks",
    "make_tea,pour_juice",
    "--policies",
    "oracle,reactive",
    "--seeds",
    "0",
    "--split",
    "test",
]


def _run(out, workers=1, extra=()):
    assert evaluate([*ARGS, "--workers", str(workers), "--out", str(out), *extra]) == 0
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    return out, _run(out)


def test_summary_equals_a_recomputation_from_the_rows(full):
    out, summary = full
    rows = read_rows(out / "results.jsonl")
    assert len(rows) == 6  # 2 tasks x 1 seed x (oracle, reactive, none)
    assert summarize(rows) == summary
    for policy in ("oracle", "reactive", "none"):
        mine = [r for r in rows if r["policy"] == policy]
        counts = Counts.of_rows(mine)
        metrics = decision_metrics(counts)
        s = summary["test"][policy]
        assert (s["precision"], s["recall"], s["f1"]) == (
            metrics.precision,
            metrics.recall,
            metrics.f1,
        )
        assert s["completion_rate"] == sum(r["completed"] for r in mine) / len(mine)
    markdown = (out / "summary.md").read_text()
    assert markdown.count("| oracle |") == 1
    assert "(paper" not in markdown  # the paper's ViLing-MMT rows come beside a learned row only
    assert (out / "outcomes.png").stat().st_size > 5000


def test_killed_half_way_and_rerun_gives_the_same_summary(full, tmp_path):
    out, summary = full
    lines = (out / "results.jsonl").read_text().splitlines()
    (tmp_path / "results.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:40])
    assert _run(tmp_path) == summary
    assert len(read_rows(tmp_path / "results.jsonl")) == 6


def test_a_run_into_a_shared_folder_summarises_its_own_episodes_and_says_so(full, tmp_path, capsys):
    out, _ = full
    (tmp_path / "results.jsonl").write_text((out / "results.jsonl").read_text())
    one_task = ["--tasks", "make_tea", *ARGS[2:]]
    assert evaluate([*one_task, "--workers", "1", "--out", str(tmp_path)]) == 0
    mine = json.loads((tmp_path / "summary.json").read_text())
    tea = [r for r in read_rows(out / "results.jsonl") if r["task"] == "make_tea"]
    assert mine == summarize(tea)
    assert "also holds 3 episodes of other runs" in capsys.readouterr().out
    assert evaluate([*ARGS, "--workers", "1", "--out", str(tmp_path)]) == 0
    assert "also holds" not in capsys.readouterr().out  # the whole folder: nothing to add


def test_two_workers_give_the_same_rows_as_one(full, tmp_path):
    out, _ = full
    _run(tmp_path, workers=2)
    one = sorted(json.dumps(r, sort_keys=True) for r in read_rows(out / "results.jsonl"))
    two = sorted(json.dumps(r, sort_keys=True) for r in read_rows(tmp_path / "results.jsonl"))
    assert one == two


def test_an_episode_that_raises_leaves_an_error_row(full, tmp_path, monkeypatch):
    out, summary = full
    real = batch.run_episode

    def flaky(task, policy, seed, split):
        if task == "pour_juice" and policy == "oracle":
            raise RuntimeError("simulated crash")
        return real(task, policy, seed, split)

    monkeypatch.setattr(batch, "run_episode", flaky)
    partial = _run(tmp_path)
    rows = read_rows(tmp_path / "results.jsonl")
    errors = [r for r in rows if r["status"] == "error"]
    assert len(errors) == 1 and "simulated crash" in errors[0]["error"]
    assert partial["test"]["oracle"]["errors"] == 1
    assert partial["test"]["reactive"] == summary["test"]["reactive"]


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--tasks", "teapot", "--tasks: unknown teapot"),
        ("--policies", "psychic", "--policies"),
        ("--seeds", "a-b", "--seeds"),
        ("--split", "holdout", "--split: unknown holdout"),
    ],
    ids=["task", "policy", "seeds", "split"],
)
def test_bad_flags_give_one_line_errors(flag, value, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        evaluate([flag, value, "--out", str(tmp_path)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def _compact(task, f1_counts, completed=True, bleu=0.5):
    correct, wrong, missed = f1_counts
    counts = {
        "interventions": correct + wrong,
        "correct": correct,
        "wrong": wrong,
        "opportunities": correct + missed,
        "helped": correct,
        "missed": missed,
    }
    return {
        "split": "test",
        "task": task,
        "policy": "vilingmmt",
        "index": 0,
        "status": "ok",
        "completed": completed,
        "counts": counts,
        "bleu4": bleu,
    }


def test_regression_compare_flags_what_moved_beyond_tolerance():
    from hri_demo.harness.regression import compare

    then = {("test", t, "vilingmmt", 0): _compact(t, (3, 0, 0)) for t in ("a", "b")}
    same = [_compact("a", (3, 0, 0)), _compact("b", (3, 0, 0))]
    assert compare(same, then) == []
    assert compare([_compact("a", (3, 0, 0)), _compact("b", (2, 0, 1))], then) == []  # in tolerance
    worse = [_compact("a", (1, 2, 2)), _compact("b", (1, 2, 2))]
    assert any(p.startswith("F1") for p in compare(worse, then))
    assert any("BLEU" in p for p in compare([_compact("a", (3, 0, 0), bleu=0.3)], then))
    assert any("completed" in p for p in compare([_compact("a", (3, 0, 0), False)], then))
    assert "not in the recorded results" in compare([_compact("c", (3, 0, 0))], then)[0]


def test_breakdown_counts_each_bad_move_and_missed_window_by_task(tmp_path, capsys):

    def row(policy, seed, interventions, missed):
        return {
            "status": "ok", "split": "val", "task": "make_tea", "policy": policy, "seed": seed,
            "interventions": [{"object": o, "outcome": x} for o, x in interventions],
            "opportunities": [{"step": s, "outcome": "missed"} for s in missed]
            + [{"step": "get_spoon", "outcome": "helped"}],
        }  # fmt: skip

    rows = [
        row("vilingmmt", 0, [("mug", "wrong"), ("cup", "correct")], ["get_sugar"]),
        row("vilingmmt", 1, [("mug", "wrong")], []),
        row("none", 0, [], ["get_cup", "get_sugar"]),
    ]
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert breakdown_main(["--eval", str(tmp_path), "--policy", "vilingmmt"]) == 0
    text = (tmp_path / "breakdown.md").read_text()
    assert "## val: vilingmmt (2 episodes)" in text and "none (" not in text
    assert (
        "| make_tea | wrong | mug | 2 |" in text and "| make_tea | missed | get_sugar | 1 |" in text
    )
    assert "cup" not in text  # a correct move is no error
    assert "| pooled | vilingmmt | 0.333 | 0.667 | 0.444 |" in text  # 1 of 3 moves, 2 of 3 windows
    capsys.readouterr()
    with pytest.raises(SystemExit):
        breakdown_main(["--eval", str(tmp_path / "nowhere")])
    assert (
        capsys.readouterr().err.strip() == f"error: --eval {tmp_path / 'nowhere'}: no such folder"
    )
    with pytest.raises(SystemExit):
        breakdown_main(["--eval", str(tmp_path), "--policy", "oracle"])
    line = f"error: --policy oracle: no rows of it in {tmp_path} (there: none, vilingmmt)"
    assert capsys.readouterr().err.strip() == line
    with pytest.raises(SystemExit):
        breakdown_main(["--eval", str(tmp_path), "--exclude", "make_tea"])
    assert "--exclude 'make_tea': expected TASK:OBJECT" in capsys.readouterr().err


def test_breakdown_wrong_sorts_each_wrong_move_by_what_it_did_against_the_file_it_ran(
    tmp_path, capsys
):
    # gen_000_toast: plate counter_left, bread counter_right (the person's), napkin tray
    # (helpable), jam counter_left (asked for), ..., knife counter_left (helpable)
    text = (TASKS_DIR / "generated" / "gen_000_toast.toml").read_text()
    mine = tmp_path / "tasks" / "gen_000_toast.toml"
    mine.parent.mkdir()
    mine.write_text("# a copy outside tasks/: only --tasks finds it\n" + text)
    digest = hashlib.sha256(mine.read_bytes()).hexdigest()
    moves = [
        (5.0, "plate", "counter_left"),  # the person's step, its place
        (5.5, "bread", "counter_left"),  # the person's step, another place
        (6.0, "jam", "counter_right"),  # asked for at 20.0: before the ask
        (21.0, "jam", "counter_right"),  # after the ask, another place
        (7.0, "knife", "tray"),  # a helpable step's object, another place
        (8.0, "mug", "tray"),  # not in the task
        (9.0, "napkin", "tray"),  # correct: not a wrong move
    ]
    row = {
        "status": "ok", "split": "unseen", "task": "gen_000_toast", "policy": "p", "seed": 0,
        "task_sha256": digest, "opportunities": [],
        "steps": [{"step": "get_jam", "started": 20.0}, {"step": "get_plate", "started": None}],
        "interventions": [
            {"t": t, "object": o, "destination": d, "outcome": "correct" if o == "napkin"
             else "wrong"} for t, o, d in moves
        ],
    }  # fmt: skip
    (tmp_path / "results.jsonl").write_text(json.dumps(row) + "\n")
    assert breakdown_main(["--eval", str(tmp_path), "--wrong", "--tasks", str(mine.parent)]) == 0
    out = capsys.readouterr().out
    assert "| unseen | p | 6 | 1 | 1 | 1 | 1 | 1 | 1 |" in out
    assert "| split | policy | wrong | the person's step, its place |" in out
    assert breakdown_main(["--eval", str(tmp_path), "--wrong"]) == 0  # the copy is not found
    out = capsys.readouterr().out
    assert "| unseen | p | 6 | 6 |" in out and "give those outside tasks/ with --tasks" in out
    for argv, line in (
        (["--wrong", "--tasks", str(tmp_path / "no.toml")], "no such task file or folder"),
        (["--tasks", str(mine)], "--tasks: only with --wrong"),
    ):
        with pytest.raises(SystemExit):
            breakdown_main(["--eval", str(tmp_path), *argv])
        assert line in capsys.readouterr().err


def test_breakdown_facts_tabulates_each_kind_of_fact_per_policy(tmp_path):
    state = {
        "t": 0.0, "at_places": {"stove": ["kettle"]}, "person_activity": "carrying",
        "person_object": "milk", "person_destination": "counter_right", "robot_object": None,
        "intent": "making tea",
    }  # fmt: skip
    said = "the kettle is on the stove the person is reaching for the milk the person is making tea"
    row = {
        "status": "ok", "split": "val", "task": "make_tea", "policy": "vilingmmt", "seed": 0,
        "interventions": [], "opportunities": [],
        "captions": [{"generated": said, "intent": "making tea", "state": state}] * 2,
    }  # fmt: skip
    (tmp_path / "results.jsonl").write_text(json.dumps(row) + "\n")
    assert breakdown_main(["--eval", str(tmp_path), "--facts"]) == 0
    text = (tmp_path / "breakdown.md").read_text()
    assert "| val | vilingmmt | at | 2 | 2 | 2 | 1.000 | 1.000 |" in text
    assert (
        "| val | vilingmmt | person | 2 | 2 | 0 | 0.000 | 0.000 |" in text
    )  # reaching, not carrying
    assert "| val | vilingmmt | robot | 0 | 0 | 0 | — | — |" in text
    assert "| val | vilingmmt | intent | 2 | 2 | 2 | 1.000 | 1.000 |" in text
    assert "| val | vilingmmt | carrying | reaching | right | 2 |" in text  # the misses, counted
    assert "| val | vilingmmt | 0 | 0 | 0 | 0 |" in text  # the object was right: none counted


def test_decision_scores_leave_out_the_excluded_pairs_windows_and_moves():
    from hri_demo.harness.breakdown import POOLED, decision_scores

    def row(split, interventions, windows):
        return {
            "status": "ok", "split": split, "task": "make_tea", "policy": "p",
            "interventions": [{"object": o, "outcome": x} for o, x in interventions],
            "opportunities": [{"object": o, "outcome": x} for o, x in windows],
        }  # fmt: skip

    moves, windows = (
        [("mug", "wrong"), ("spoon", "correct")],
        [("cup", "missed"), ("spoon", "helped")],
    )
    rows = [
        row("val", moves, windows),
        row("val_shifted", [("sugar", "correct")], [("sugar", "helped"), ("spoon", "missed")]),
    ]
    found = decision_scores(rows)
    assert found[("val", "p")].precision == 0.5 and found[("val", "p")].recall == 0.5
    pooled = found[(POOLED, "p")]
    assert (pooled.precision, pooled.recall) == (2 / 3, 2 / 4)
    left = decision_scores(rows, frozenset({("make_tea", "mug"), ("make_tea", "cup")}))
    assert left[("val", "p")].f1 == 1.0  # the spoon alone: moved and helped
    assert (left[(POOLED, "p")].precision, left[(POOLED, "p")].recall) == (1.0, 2 / 3)
    other_task = decision_scores(rows, frozenset({("make_coffee", "mug")}))
    assert other_task == found


def test_move_timing_measures_each_matched_moves_lead_after_its_window_opened(tmp_path):
    from hri_demo.harness.breakdown import move_timing

    keys = ("t", "object", "outcome", "step")

    def row(seed, moves):
        return {
            "status": "ok", "split": "test", "task": "set_table", "policy": "p", "seed": seed,
            "interventions": [dict(zip(keys, m, strict=True)) for m in moves],
            "opportunities": [{"step": "get_napkin", "object": "napkin", "t_open": 5.0,
                               "outcome": "helped"}],
        }  # fmt: skip

    napkin = lambda t, outcome: (t, "napkin", outcome, "get_napkin")  # noqa: E731
    rows = [
        row(0, [napkin(4.5, "too_early"), napkin(6.0, "correct")]),
        row(1, [napkin(5.5, "correct"), (7.0, "mug", "wrong", None)]),  # a wrong move: no window
        {**row(2, [napkin(9.0, "correct")]), "status": "error"},
    ]
    assert move_timing(rows) == {("test", "p", "set_table", "napkin"): [-0.5, 1.0, 0.5]}
    never = row(3, [napkin(2.0, "too_early")])
    never["opportunities"][0]["t_open"] = None  # a prerequisite never done: stored as None
    assert move_timing([never]) == {("test", "p", "set_table", "napkin"): [-math.inf]}
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert breakdown_main(["--eval", str(tmp_path)]) == 0
    assert "# Move timing" not in (tmp_path / "breakdown.md").read_text()  # only when asked
    assert breakdown_main(["--eval", str(tmp_path), "--timing"]) == 0
    text = (tmp_path / "breakdown.md").read_text()
    assert "| test | p | set_table | napkin | 3 | +0.50 | -0.50 | 1 |" in text


@pytest.mark.parametrize(
    "command",
    [
        ["hri_demo.cli.results"],
        ["hri_demo.cli.breakdown"],
        ["hri_demo.cli.compare", "--policies", "a,b"],
    ],
    ids=["results", "breakdown", "compare"],
)
def test_an_evaluation_folder_with_a_broken_line_is_a_one_line_error(command, tmp_path, capsys):
    import importlib

    main = importlib.import_module(command[0]).main
    path = tmp_path / "results.jsonl"
    path.write_text('{"status": "ok"}\nnot json\n{"status": "ok"}\n')  # torn in the middle
    with pytest.raises(SystemExit) as exit_:
        main(["--eval", str(tmp_path), *command[1:]])
    assert exit_.value.code == 2
    assert capsys.readouterr().err == f"error: --eval: {path}: line 2 is not valid JSON\n"


def test_a_task_file_added_after_the_fork_server_started_reaches_new_workers(tmp_path, monkeypatch):
    from hri_demo.harness.batch import process_map
    from hri_demo.tasks.loader import TASK_FILES_VAR, add_task_file, task_names
    from hri_demo.vocab.paths import TASKS_DIR

    monkeypatch.setenv(TASK_FILES_VAR, "")  # restored after the test
    before = list(process_map(2)(task_names, [None, None]))  # starts the fork server
    text = (TASKS_DIR / "pour_juice.toml").read_text()
    path = tmp_path / "my_juice.toml"
    path.write_text(text.replace('name = "pour_juice"', 'name = "my_juice"', 1))
    add_task_file(path)
    after = list(process_map(2)(task_names, [None, None]))
    assert all("my_juice" not in names for names in before)
    assert all("my_juice" in names for names in after)


def test_results_targets_show_each_split_held_with_its_direction():
    family = {"bleu4": 0.45, "cider_d": 0.7, "ceiling": {"bleu4": 0.35, "cider_d": 0.9}}
    summary = {
        "test": {
            "vilingmmt": {"f1": 0.96, "fact_f1": 0.9, "heldout_family": family},
            "oracle": {"execution_success": 0.99},
        },
        "test_noisy": {"vilingmmt": {"f1_drop": 0.03}},
    }
    lines = targets_table(summary)
    v = "| test | {} | vilingmmt | {} |"
    assert v.format("proactive F1", "≥ 0.95 | 0.960 | yes") in lines
    assert v.format("fact F1", "≥ 0.95 | 0.900 | **no**") in lines
    assert (
        "| test_noisy | F1 drop under speech noise | vilingmmt | ≤ 0.02 | 0.030 | **no** |" in lines
    )
    assert v.format("held-out phrasings: BLEU-4 / ceiling", "≥ 0.90 | 1.286 | yes") in lines
    assert v.format("held-out phrasings: CIDEr-D / ceiling", "≥ 0.90 | 0.778 | **no**") in lines
    assert v.format("BLEU-4", "≥ 0.70 | — | —") in lines  # held but not measured
    assert "| test | execution success | oracle | ≥ 0.99 | 0.990 | yes |" in lines
    assert not [line for line in lines if line.startswith(("| shifted", "| unseen"))]


def test_results_commands_name_one_evaluate_per_group_of_splits():
    def rows(splits, tasks, seeds):
        return [
            {"split": sp, "task": t, "policy": p, "index": i}
            for sp in splits
            for t in tasks
            for p in ("none", "vilingmmt")
            for i in seeds
        ]

    unseen = [p.stem for p in split_task_files("unseen")]
    every = rows(("test", "shifted"), ("make_tea", "set_table"), range(16))
    every += rows(("unseen",), unseen, (0, 1))
    every += rows(("val_unseen",), [unseen[0], "my_task"], (0,))  # not the split's own tasks
    args = SimpleNamespace(split="test", map_episodes=24, data=Path("d"), eval=Path("e"))
    args.out = Path("e/results.md")  # the default: no --out in the command
    text = "\n".join(commands(every, args))
    one = "--tasks make_tea,set_table --policies none,vilingmmt --seeds 0-15 --split shifted,test"
    assert f"python -m hri_demo.evaluate {one} --out e" in text
    assert "--tasks all --policies none,vilingmmt --seeds 0-1 --split unseen --out e" in text
    mine = f"--tasks tasks/generated/{unseen[0]}.toml,my_task --policies none,vilingmmt --seeds 0"
    assert f"{mine} --split val_unseen --out e" in text
    assert text.count("hri_demo.evaluate") == 3
    assert "--split test\n" in text  # the results command, no --out
    args.out = Path("docs/results.md")
    assert "--split test --out docs/results.md" in "\n".join(commands(every, args))


def test_parse_policies_takes_learned_variants_and_names_options_of_a_rule_policy(capsys):
    assert parse_policies("all") == list(policy_names())
    text = "oracle, vilingmmt=runs/x.pt,vilingmmt:agree=1"
    assert parse_policies(text) == ["oracle", "vilingmmt=runs/x.pt", "vilingmmt:agree=1"]
    for bad, message in [
        ("none,oracle:agree=1", "--policies: 'oracle:agree=1': oracle takes no options"),
        ("oracle,psychic", "--policies: unknown psychic (known: "),
        (" , ", "--policies: unknown empty list"),
    ]:
        with pytest.raises(SystemExit):
            parse_policies(bad)
        assert message in capsys.readouterr().err


def test_rows_of_a_learned_policy_name_its_checkpoint_and_another_file_is_refused(tmp_path):
    import hashlib

    checkpoint = tmp_path / "c.pt"
    checkpoint.write_bytes(b"not a checkpoint")
    policy = f"vilingmmt={checkpoint}"
    row = batch.run_job(batch.Job("make_tea", policy, "test", 0))
    assert row["status"] == "error"  # the file loads no model; the row still names it
    assert row["checkpoint_sha256"] == hashlib.sha256(b"not a checkpoint").hexdigest()
    assert "checkpoint_sha256" not in batch.run_job(batch.Job("make_tea", "none", "test", 0))
    results = tmp_path / "results.jsonl"
    old = {**row, "status": "ok", "seed": 1}  # from before rows kept digests: still reused
    old.pop("checkpoint_sha256")
    results.write_text(json.dumps({**row, "status": "ok"}) + "\n" + json.dumps(old) + "\n")
    jobs = [batch.Job("make_tea", policy, "test", 0)]

    def nothing(fn, todo):  # the rows are reused: no episode may run
        assert not list(todo)
        return iter(())

    assert len(batch.run_jobs(jobs, results, 1, map_jobs=nothing)) == 2
    checkpoint.write_bytes(b"another checkpoint")
    with pytest.raises(ValueError, match=r"1 rows of 'vilingmmt=.*' ran another checkpoint"):
        batch.run_jobs(jobs, results, 1, map_jobs=nothing)
    assert len(read_rows(results)) == 2  # nothing lost


def test_rows_name_their_task_file_and_a_changed_file_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the file added to the registry: undone after
    path = tmp_path / "my_tea.toml"
    text = (TASKS_DIR / "make_tea.toml").read_text().replace('"make_tea"', '"my_tea"')
    path.write_text(text)
    add_task_file(path)
    row = batch.run_job(batch.Job("my_tea", "none", "test", 0))
    assert row["status"] == "ok" and row["task"] == "my_tea"
    assert row["task_sha256"] == hashlib.sha256(text.encode()).hexdigest()
    results = tmp_path / "results.jsonl"
    old = {**row, "seed": 1}  # from before rows kept digests: still reused
    old.pop("task_sha256")
    results.write_text(json.dumps(row) + "\n" + json.dumps(old) + "\n")
    jobs = [batch.Job("my_tea", "none", "test", 0)]

    def nothing(fn, todo):  # the rows are reused: no episode may run
        assert not list(todo)
        return iter(())

    assert len(batch.run_jobs(jobs, results, 1, map_jobs=nothing)) == 2
    path.write_text(text.replace("time_limit_s = 150", "time_limit_s = 140"))
    with pytest.raises(
        ValueError, match=r"1 rows of task 'my_tea' ran another version of .*my_tea"
    ):
        batch.run_jobs(jobs, results, 1, map_jobs=nothing)
    assert len(read_rows(results)) == 2  # nothing lost
