"""The task generator (hri_demo.tasks.generator), its command, the committed library in
tasks/generated/ and its split by task (hri_demo.scoring.splits)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import Reached, stub_the_work

from hri_demo.cli import evaluate, generate_data, make_tasks
from hri_demo.cli.tasks import resolve_tasks, scan_or_fail, trainable_or_fail
from hri_demo.envs import collab
from hri_demo.envs.state import EpisodeConfig, EpisodeState
from hri_demo.harness.episode import run_episode
from hri_demo.scoring import splits
from hri_demo.sim.robot import Robot
from hri_demo.sim.world import World
from hri_demo.tasks import generator
from hri_demo.tasks.loader import TASK_FILES_VAR, load_task, load_tasks, task_files
from hri_demo.tasks.schema import Step, Task
from hri_demo.vocab.catalog import STORAGE_SLOTS
from hri_demo.vocab.paths import TASKS_DIR

LIBRARY = load_tasks(generator.LIBRARY_DIR)
SHIPPED = load_tasks()
FAMILY_OF_TASK = {
    name: next(a.family for a in generator.ACTIVITIES if name.endswith(f"_{a.name}"))
    for name in LIBRARY
}
#: the first task of three families (a request among them), for the default suite's episodes
SAMPLE = [
    next(name for name in sorted(LIBRARY) if FAMILY_OF_TASK[name] == family)
    for family in ("hot_drink", "washing_up", "packing")
]


def _make_tasks(*args):
    cmd = [sys.executable, "-m", "hri_demo.make_tasks", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _words(tasks, field):
    return {u.lower() for t in tasks.values() for s in t.steps for u in getattr(s, field)}


# ------------------------------------------------------------------------------- generator


def test_the_same_seed_gives_the_same_tasks_and_a_longer_run_keeps_the_first_ones():
    first = generator.generate_tasks(30, np.random.default_rng(5))
    assert first == generator.generate_tasks(30, np.random.default_rng(5))
    assert first == generator.generate_tasks(40, np.random.default_rng(5))[:30]
    assert first != generator.generate_tasks(30, np.random.default_rng(6))


def test_two_hundred_generated_files_pass_the_loader_and_are_all_different(tmp_path):
    shipped = generator.shipped_signatures(SHIPPED)
    tasks = generator.generate_tasks(200, np.random.default_rng(1), avoid=shipped)
    paths = generator.write_tasks(tasks, tmp_path, seed=1)
    loaded = [load_task(path) for path in paths]
    assert len({t.name for t in loaded}) == 200
    assert len({generator.signature(t["steps"]) for t in tasks}) == 200
    assert not {generator.signature(t["steps"]) for t in tasks} & shipped


def test_the_committed_library_is_what_the_command_writes(tmp_path, capsys):
    assert make_tasks.main(["--out", str(tmp_path)]) == 0  # the defaults remake the library
    out = capsys.readouterr().out
    assert "remakes the committed library's first 200 tasks" in out  # says it is no new library
    committed = sorted(generator.LIBRARY_DIR.glob("*.toml"))
    assert [p.name for p in committed] == sorted(p.name for p in tmp_path.glob("*.toml"))
    for path in committed:
        assert path.read_text() == (tmp_path / path.name).read_text(), path.name


def test_the_library_stays_out_of_the_registry_of_shipped_tasks():
    assert len(LIBRARY) >= 200
    assert not set(LIBRARY) & set(SHIPPED)
    assert all(p.parent == TASKS_DIR for p in task_files())
    assert not any(name.startswith(generator.NAME_PREFIX) for name in SHIPPED)


def _activity(task):
    return next(a for a in generator.ACTIVITIES if task.name.endswith(f"_{a.name}"))


@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_a_generated_task_is_one_coherent_activity(name):
    task = LIBRARY[name]
    activity = _activity(task)
    family = generator.FAMILY_OF[activity.family]
    assert task.intent == activity.intent
    assert task.steps[0].object in family.opening.objects
    assert task.steps[1].object in activity.cue.objects
    roles = {o for role in activity.roles for o in role.objects}
    assert {s.object for s in task.steps[2:]} <= roles
    assert all(s.object == "kettle" for s in task.steps if s.destination == "stove")


@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_the_activity_fixes_which_steps_are_helpable_and_their_moves(name):
    # every helpable role of the activity is in the task, at its one place, with its one object
    # (the washing up's second dish: the one the opening did not take), and nothing else is
    task = LIBRARY[name]
    activity = _activity(task)
    roles = [r for r in activity.roles if r.helpable]
    assert all(len(r.places) == 1 for r in roles)
    assert all(len(r.objects) == 1 or r.objects == ("bowl", "plate") for r in roles)
    used = {task.steps[0].object, task.steps[1].object}
    expected = {(next(o for o in r.objects if o not in used), r.places[0]) for r in roles}
    assert {(s.object, s.destination) for s in task.helpable_steps} == expected
    assert len(task.helpable_steps) == len(roles)


@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_a_generated_task_follows_the_design_rules(name):
    task = LIBRARY[name]
    ids = [s.id for s in task.steps]
    assert 5 <= len(task.steps) <= 7
    assert not task.steps[0].helpable and not task.steps[1].helpable  # opening and cue
    assert task.helpable_steps
    for k, step in enumerate(task.steps):
        assert len(step.utterances) >= 3 and step.val_utterances and step.test_utterances
        if step.helpable:  # a window: what it waits for is two steps back or more
            assert not task.steps[k - 1].helpable
            assert step.ready_after and all(ids.index(r) <= k - 2 for r in step.ready_after)
    for place in {s.destination for s in task.steps}:
        assert sum(s.destination == place for s in task.steps) <= generator.PLACE_CAP
    assert 2 <= len(task.distractors) <= 3
    steps = [{"request": s.request} for s in task.steps]
    assert task.time_limit_s == generator.time_limit(steps)


def test_the_cue_step_tells_the_intent_apart_and_the_opening_does_not():
    """The second step of a generated task is its cue: no task of another intent (generated or
    shipped) opens with the same two moves, while some task of another intent shares the first."""
    every = {**SHIPPED, **LIBRARY}
    pairs = {n: [(s.object, s.destination) for s in t.steps] for n, t in every.items()}
    for name, task in LIBRARY.items():
        others = [pairs[n] for n, t in every.items() if t.intent != task.intent]
        assert pairs[name][:2] not in [p[:2] for p in others], name
        assert pairs[name][:1] in [p[:1] for p in others], name


def test_requests_name_the_object_and_the_place():
    requests = [s for t in LIBRARY.values() for s in t.steps if s.request]
    assert len(requests) >= len(LIBRARY) // 3
    for step in requests:
        places = generator.PLACE_NAMES[step.destination]
        for said in (*step.utterances, *step.val_utterances, *step.test_utterances):
            assert generator.spoken(step.object) in said, said
            assert any(place in said for place in places), said


def test_the_library_covers_every_activity_and_most_of_the_catalogue():
    activities = {_activity(t).name for t in LIBRARY.values()}
    assert activities == {a.name for a in generator.ACTIVITIES}
    moves = {(s.object, s.destination) for t in LIBRARY.values() for s in t.steps}
    assert len({o for o, _ in moves}) == 18 and len(moves) >= 40


def test_held_out_wording_is_never_training_wording():
    """Across the library and the shipped tasks: no val or test sentence of one task is a
    training sentence of another, and no library sentence is a shipped held-out one."""
    train = _words(LIBRARY, "utterances") | _words(SHIPPED, "utterances")
    val, test = _words(LIBRARY, "val_utterances"), _words(LIBRARY, "test_utterances")
    assert not train & (val | test)
    assert not val & test
    shipped_held_out = _words(SHIPPED, "val_utterances") | _words(SHIPPED, "test_utterances")
    assert not (_words(LIBRARY, "utterances") | val | test) & shipped_held_out


# ----------------------------------------------------------------------------------- command


def _refused(capsys, *args) -> str:
    """The one line ``make_tasks`` exits 2 with."""
    with pytest.raises(SystemExit) as exit_:
        make_tasks.main([str(a) for a in args])
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    return lines[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--count", "0"], "argument --count: must be >= 1"),
        (["--seed", "-1"], "argument --seed: must be >= 0"),
        (["--count", "x"], "argument --count: invalid int value"),
    ],
    ids=["count", "seed", "non-int"],
)
def test_make_tasks_rejects_bad_flags_with_one_line(args, message, tmp_path, capsys):
    assert message in _refused(capsys, *args, "--out", tmp_path)


def test_python_m_hri_demo_make_tasks_runs_the_command(tmp_path):
    proc = _make_tasks("--count", "0", "--out", tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "error: argument --count: must be >= 1" in proc.stderr


def test_make_tasks_refuses_an_out_that_is_a_file(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    assert "argument --out:" in _refused(capsys, "--out", tmp_path / "f")


def test_make_tasks_refuses_a_folder_with_other_task_files(tmp_path, capsys):
    (tmp_path / "my_task.toml").write_text('name = "my_task"\n')
    line = _refused(capsys, "--count", 3, "--out", tmp_path)
    assert "my_task.toml" in line and "--out" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my_task.toml"]


def test_make_tasks_writes_count_files_that_load(tmp_path, capsys):
    args = ["--count", "4", "--seed", "9", "--out", str(tmp_path / "new")]
    assert make_tasks.main(args) == 0
    assert len(load_tasks(tmp_path / "new")) == 4
    assert make_tasks.main(args) == 0  # its own files are remade, not refused
    assert "wrote 4 task files" in capsys.readouterr().out


# ------------------------------------------------------------------------- splits by task


def test_the_task_splits_are_disjoint_and_cover_the_library():
    parts = {split: splits.library_files(split) for split in splits.TASK_SPLITS}
    names = [p.stem for files in parts.values() for p in files]
    assert sorted(names) == sorted(LIBRARY)  # each task in exactly one split
    assert len(parts["unseen"]) >= 20 and len(parts["val"]) >= 15
    assert splits.split_task_files("unseen") == parts["unseen"]
    assert splits.split_task_files("val_unseen") == parts["val"]
    assert splits.split_task_files("test") == task_files()
    with pytest.raises(ValueError, match="unknown task split"):
        splits.library_files("test")


def test_a_task_list_names_a_library_split_and_training_refuses_the_held_out_ones(
    monkeypatch, tmp_path, capsys
):
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the library's files join this test's registry only
    names = resolve_tasks("library:val,make_tea", scan_or_fail(), "--tasks")
    val = [p.stem for p in splits.library_files("val")]
    assert names == [*val, "make_tea"] and len(val) == 20
    trainable_or_fail(resolve_tasks("library:train", scan_or_fail(), "--tasks"), "--tasks")
    for split in ("val", "unseen"):
        out = tmp_path / split
        with pytest.raises(SystemExit) as exit_:
            generate_data.main(
                ["--split", "train", "--tasks", f"library:{split}", "--out", str(out)]
            )
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert (
            exit_.value.code == 2 and line.startswith("error: --tasks: ") and f"({split})" in line
        )
        assert not out.exists()


def test_a_task_list_takes_a_folder_of_task_files(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the folder's files join this test's registry only
    mine = tmp_path / "mine"
    make_tasks.main(["--count", "2", "--seed", "7", "--out", str(mine)])
    (mine / "notes.txt").write_text("not a task")
    written = sorted(p.stem for p in mine.glob("*.toml"))
    assert resolve_tasks(f"{mine},make_tea", scan_or_fail(), "--tasks") == [*written, "make_tea"]
    assert resolve_tasks(f"{mine}/", scan_or_fail(), "--tasks") == written
    empty = tmp_path / "empty"
    empty.mkdir()
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        resolve_tasks(str(empty), scan_or_fail(), "--tasks")
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2
    assert line == f"error: --tasks {empty}: a folder without task files (*.toml)"


def test_an_unseen_split_of_tasks_training_saw_is_warned(monkeypatch, tmp_path, capsys):
    stub_the_work(monkeypatch)
    trained_on = splits.library_files("train")[0]  # as make_tasks' default seed remakes it
    copy = tmp_path / trained_on.name
    copy.write_bytes(trained_on.read_bytes())
    new = tmp_path / "new"
    make_tasks.main(["--count", "1", "--seed", "7", "--out", str(new)])
    (mine,) = new.glob("*.toml")
    capsys.readouterr()
    for tasks, warned in [(f"{copy},make_tea", [trained_on.stem, "make_tea"]), (str(mine), [])]:
        argv = ["--tasks", tasks, "--split", "unseen", "--policies", "none", "--seeds", "0"]
        with pytest.raises(Reached):
            evaluate.main([*argv, "--out", str(tmp_path / "e")])
        err = capsys.readouterr().err
        assert err.startswith("warning: --split unseen: ") == bool(warned), err
        assert all(name in err for name in warned)


def test_every_activity_is_in_every_task_split():
    of = splits.task_splits(LIBRARY)
    for split in splits.TASK_SPLITS:
        assert {LIBRARY[n].intent for n in of if of[n] == split} == {
            a.intent for a in generator.ACTIVITIES
        }, split


def test_a_tasks_split_does_not_depend_on_the_order_tasks_are_listed_in():
    backwards = dict(reversed(list(LIBRARY.items())))
    assert splits.task_splits(backwards) == splits.task_splits(LIBRARY)


def test_unseen_seeds_never_meet_another_splits():
    every = (*splits.SPLITS, *splits.UNSEEN_SPLITS)
    seeds = {s: {splits.episode_seed(s, i) for i in range(0, 1_000_000, 997)} for s in every}
    for a in splits.UNSEEN_SPLITS:
        for b in every:
            if a != b:
                assert not seeds[a] & seeds[b], (a, b)


@pytest.mark.parametrize(("split", "field"), [("unseen", "test"), ("val_unseen", "val")])
def test_unseen_splits_say_held_out_wording(split, field):
    task = LIBRARY[SAMPLE[0]]
    said = set()
    for seed in range(4):
        s = EpisodeState(task, np.random.default_rng(seed), EpisodeConfig(split=split))
        said |= {p.utterance for p in s.person.plans.values() if p.utterance}
        s.close()
    own = {u for st in task.steps for u in getattr(st, f"{field}_utterances")}
    assert said and said <= own


# ---------------------------------------------------------------------------------- episodes

MOVES = sorted(generator.grammar_moves())
FAR_SLOTS = (0, len(STORAGE_SLOTS) - 1)  # the storage slots nearest and farthest from the places


def test_the_library_makes_only_moves_of_the_grammar():
    made = {(s.object, s.destination) for t in LIBRARY.values() for s in t.steps}
    assert made <= set(MOVES)


@pytest.mark.slow
@pytest.mark.parametrize(("obj", "place"), MOVES, ids=[f"{o}-{p}" for o, p in MOVES])
def test_every_move_of_the_grammar_works_for_the_robot_and_the_person(obj, place):
    for slot in FAR_SLOTS:
        world = World({obj: slot})
        robot = Robot(world)
        robot.start_move(obj, place)
        result = None
        for _ in range(round(30 / world.sim.time_step)):
            if (result := robot.tick()) is not None:
                break
            world.sim.step()
        assert result is not None and result.ok, (slot, result)
        for _ in range(round(1.0 / world.sim.time_step)):  # it comes to rest
            world.sim.step()
        assert world.location(obj) == place, slot
        world.close()
        step = Step("s", obj, place, (), (), False, ())
        alone = Task("one_move", "moving", (obj,), (), 60.0, (step,), Path("one_move.toml"))
        state = EpisodeState(alone, np.random.default_rng(slot))
        while not state.completed and state.time < 30:
            state.advance(0.5)
        state.close()
        assert state.completed, slot


@pytest.fixture
def library_registry(monkeypatch):
    """The env looks tasks up in the registry: give it the library beside the shipped tasks."""
    every = {**SHIPPED, **LIBRARY}
    monkeypatch.setattr(collab, "load_tasks", lambda: every)


def _alone_and_helped(name, seed):
    alone = run_episode(name, "none", seed, split="unseen").record
    helped = run_episode(name, "oracle", seed, split="unseen").record
    assert alone["completed"], alone["steps"]  # within the time limit, by the person alone
    assert alone["counts"]["interventions"] == 0
    assert helped["completed"], helped["steps"]
    assert helped["metrics"]["precision"] == 1.0
    return alone, helped


@pytest.mark.parametrize("name", SAMPLE)
def test_a_sample_of_generated_tasks_is_done_alone_and_with_the_oracle(name, library_registry):
    alone, helped = _alone_and_helped(name, seed=0)
    assert helped["completion_time_s"] < alone["completion_time_s"]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_every_generated_task_is_done_alone_and_with_the_oracle(name, library_registry):
    _alone_and_helped(name, seed=0)
