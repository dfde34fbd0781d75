"""Tests for the task files in tasks/ and their loader (hri_demo.tasks)."""

import json
import re
import shutil
from pathlib import Path

import pytest

from hri_demo.tasks import limits
from hri_demo.tasks.loader import (
    TASK_FILES_VAR,
    add_task_file,
    load_task,
    load_tasks,
    scan_tasks,
    task_files,
    task_names,
)
from hri_demo.tasks.schema import TaskFileError
from hri_demo.vocab import catalog
from hri_demo.vocab import paths as locations

SHIPPED = task_files()
SHIPPED_NAMES = [p.stem for p in SHIPPED]

# ------------------------------------------------------------------------------ shipped tasks


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_task_loads(path):
    task = load_task(path)
    assert task.name == path.stem
    assert 4 <= len(task.steps) <= 8
    assert len(task.objects) + len(task.distractors) <= len(catalog.STORAGE_SLOTS)
    assert 2 <= len(task.distractors) <= 3
    assert task.time_limit_s == 150


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_task_steps_follow_design_rules(path):
    task = load_task(path)
    assert not task.steps[0].helpable, "the person does the shared first step"
    assert len(task.helpable_steps) >= 2
    for step in task.steps:
        assert 2 <= len(step.utterances) <= 4, step.id
        assert 1 <= len(step.test_utterances) <= 2, step.id
        assert len(step.val_utterances) == (0 if step.request else 1), step.id


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_helpable_steps_leave_the_robot_a_window(path):
    """Each helpable step is ready at least one person step before the person reaches it."""
    task = load_task(path)
    index = {step.id: i for i, step in enumerate(task.steps)}
    for step in task.helpable_steps:
        last_ready = max((index[r] for r in step.ready_after), default=-1)
        assert last_ready <= index[step.id] - 2, step.id


def test_registry_is_the_folder_listing():
    tasks = load_tasks()
    assert list(tasks) == [p.stem for p in SHIPPED] == list(task_names())
    assert len(tasks) >= 6
    assert {"make_tea", "make_coffee", "make_cereal", "set_table"} <= set(tasks)


def test_tea_and_coffee_share_their_opening():
    tasks = load_tasks()
    tea, coffee = tasks["make_tea"].steps[0], tasks["make_coffee"].steps[0]
    assert (tea.object, tea.destination) == (coffee.object, coffee.destination)
    assert (tea.object, tea.destination) == ("kettle", "stove")


def test_every_task_shares_its_opening_with_another():
    tasks = load_tasks()
    opening = {name: (t.steps[0].object, t.steps[0].destination) for name, t in tasks.items()}
    for name, first in opening.items():
        others = [other for other, o in opening.items() if o == first and other != name]
        assert others, f"{name} opens with {first}, like no other task"


def test_make_tea_offers_three_interventions():
    tea = load_tasks()["make_tea"]
    assert len(tea.helpable_steps) >= 3
    assert tea.step("get_cup").ready_after == ("boil_water",)
    assert tea.intent == "making tea"


def test_new_file_appears_in_the_registry(tmp_path):
    text = (locations.TASKS_DIR / "make_tea.toml").read_text()
    (tmp_path / "brew_tea.toml").write_text(text.replace('"make_tea"', '"brew_tea"'))
    shutil.copy(locations.TASKS_DIR / "make_coffee.toml", tmp_path)
    assert list(load_tasks(tmp_path)) == ["brew_tea", "make_coffee"]
    assert load_tasks(tmp_path)["brew_tea"].path == tmp_path / "brew_tea.toml"


def test_a_file_rewritten_in_place_is_read_anew(tmp_path):
    """Loading again is cached on the file's bytes, never on its name or time: the same size,
    written within one clock tick, still gives the new task, and a file broken since is refused."""
    path = tmp_path / "make_tea.toml"
    text = (locations.TASKS_DIR / "make_tea.toml").read_text()
    path.write_text(text)
    first = load_task(path)
    path.write_text(text.replace('"making tea"', '"making tee"'))
    assert (first.intent, load_task(path).intent) == ("making tea", "making tee")
    assert load_task(path) == load_task(tmp_path / "." / "make_tea.toml")
    path.write_text(text.replace('"making tea"', "making tea"))
    with pytest.raises(TaskFileError, match="not valid TOML"):
        load_task(path)


def test_readme_example_loads(tmp_path):
    readme = (locations.TASKS_DIR / "README.md").read_text()
    example = re.search(r"```toml\n(.*?)```", readme, re.DOTALL).group(1)
    (tmp_path / "make_tea.toml").write_text(example)
    assert len(load_tasks(tmp_path)["make_tea"].helpable_steps) == 2


def test_step_lookup():
    tea = load_tasks()["make_tea"]
    assert tea.step("boil_water").object == "kettle"
    with pytest.raises(KeyError, match="no step 'nope'"):
        tea.step("nope")


def test_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(TaskFileError, match="tasks folder not found"):
        load_tasks(tmp_path / "nowhere")


# ---------------------------------------------------------------------------- broken files


def base_task() -> dict:
    """A small valid task, as the data a TOML file holds."""
    return {
        "name": "demo",
        "intent": "making a demo",
        "objects": ["kettle", "cup", "teabag"],
        "distractors": ["milk"],
        "time_limit_s": 150,
        "steps": [
            {"id": "boil", "object": "kettle", "destination": "stove", "helpable": False},
            {
                "id": "cup",
                "object": "cup",
                "destination": "counter_left",
                "utterances": ["I need a cup."],
                "helpable": True,
                "ready_after": ["boil"],
            },
            {"id": "tea", "object": "teabag", "destination": "counter_left", "helpable": True},
        ],
    }


def to_toml(task: dict) -> str:
    """TOML text for ``task`` (JSON spells strings, booleans, numbers and arrays as TOML does)."""
    lines = [f"{key} = {json.dumps(value)}" for key, value in task.items() if key != "steps"]
    steps = task.get("steps")
    if isinstance(steps, list) and steps and all(isinstance(s, dict) for s in steps):
        for step in steps:
            lines += ["", "[[steps]]", *(f"{k} = {json.dumps(v)}" for k, v in step.items())]
    elif "steps" in task:
        lines.append(f"steps = {json.dumps(steps)}")
    return "\n".join(lines) + "\n"


def write_task(tmp_path: Path, task: dict) -> Path:
    path = tmp_path / "demo.toml"
    path.write_text(to_toml(task))
    return path


def step(number, **fields):
    """A mutation that sets fields of step ``number`` (1-based)."""
    return lambda task: task["steps"][number - 1].update(fields)


def step2(**fields):
    """A mutation that sets fields of step #2 ('cup')."""
    return step(2, **fields)


def top(**fields):
    """A mutation that sets top-level fields."""
    return lambda task: task.update(fields)


def drop(key, step=None):
    """A mutation that removes a key, top-level or of step number ``step`` (1-based)."""
    return lambda task: (task if step is None else task["steps"][step - 1]).pop(key)


def many_steps_to(place, count):
    objects = ["kettle", "cup", "teabag", "sugar", "spoon"][:count]

    def mutate(task):
        task["objects"] = objects
        task["steps"] = [
            {"id": f"s{i}", "object": obj, "destination": place, "helpable": False}
            for i, obj in enumerate(objects)
        ]

    return mutate


CUP = r"step 'cup' \(#2\): "
SIX_MORE = ["milk", "sugar", "spoon", "bowl", "plate", "fork", "knife"]
#: (test id, how to break the base task, what the message says after "<file>: ")
BROKEN = [
    ("missing-top", drop("intent"), "field 'intent': missing required field"),
    ("missing-step", drop("destination", 2), CUP + "field 'destination': missing"),
    (
        "helpable-string",
        step2(helpable="yes"),
        CUP + "field 'helpable': expected true or false, got string 'yes'",
    ),
    ("request-int", step2(request=1), CUP + "field 'request': expected true or false"),
    (
        "utterances-string",
        step2(utterances="hi"),
        CUP + "field 'utterances': expected a list of strings",
    ),
    (
        "utterances-int",
        step2(utterances=["hi", 3]),
        CUP + "field 'utterances': expected a list of non-empty strings, got integer 3",
    ),
    (
        "test-utterance-empty",
        step2(test_utterances=[""]),
        CUP + "field 'test_utterances': expected",
    ),
    (
        "test-utterance-not-held-out",
        step2(test_utterances=["i need a cup."]),
        CUP + "field 'test_utterances': 'i need a cup.' is also in 'utterances'",
    ),
    (
        "val-utterance-not-held-out",
        step2(val_utterances=["I need a cup."]),
        CUP + "field 'val_utterances': 'I need a cup.' is also in 'utterances'",
    ),
    (
        "val-utterance-also-test",
        step2(test_utterances=["Cups, please."], val_utterances=["cups, please."]),
        CUP + "field 'val_utterances': 'cups, please.' is also in 'test_utterances'",
    ),
    (
        "time-limit-zero",
        top(time_limit_s=0),
        "field 'time_limit_s': expected a positive number, got integer 0",
    ),
    (
        "time-limit-negative",
        top(time_limit_s=-2.5),
        "field 'time_limit_s': expected a positive number",
    ),
    (
        "time-limit-string",
        top(time_limit_s="long"),
        "field 'time_limit_s': expected a positive number, got string 'long'",
    ),
    ("time-limit-bool", top(time_limit_s=True), "field 'time_limit_s': expected a positive number"),
    ("intent-empty", top(intent=""), "field 'intent': expected a non-empty string"),
    ("name-not-stem", top(name="other"), "field 'name': 'other' must equal the file name 'demo'"),
    (
        "unknown-object",
        step2(object="toaster"),
        CUP + r"field 'object': unknown object 'toaster' \(known: bowl, bread, ",
    ),
    (
        "unknown-place",
        step2(destination="shelf"),
        CUP + r"field 'destination': unknown place 'shelf' \(known: sink, stove, counter_left",
    ),
    (
        "object-not-listed",
        step2(object="sugar"),
        CUP + "field 'object': 'sugar' is not in the task's 'objects'",
    ),
    (
        "unknown-object-listed",
        top(objects=["kettle", "cup", "teabag", "toaster"]),
        "field 'objects': unknown object 'toaster'",
    ),
    (
        "object-listed-twice",
        top(objects=["kettle", "cup", "teabag", "cup"]),
        "field 'objects': object 'cup' is listed twice",
    ),
    (
        "object-and-distractor",
        top(distractors=["milk", "cup"]),
        "field 'distractors': 'cup' is also in 'objects'",
    ),
    (
        "object-never-moved",
        top(objects=["kettle", "cup", "teabag", "sugar"]),
        "field 'objects': 'sugar' is moved by no step",
    ),
    (
        "ready-after-unknown",
        step2(ready_after=["nope"]),
        CUP + r"field 'ready_after': unknown step 'nope' \(steps: boil, cup, tea\)",
    ),
    (
        "ready-after-later",
        step2(ready_after=["tea"]),
        CUP + r"field 'ready_after': step 'tea' \(#3\) comes later",
    ),
    (
        "ready-after-itself",
        step2(ready_after=["cup"]),
        CUP + "field 'ready_after': 'cup' is this step itself",
    ),
    (
        "ready-after-twice",
        step2(ready_after=["boil", "boil"]),
        CUP + "field 'ready_after': a step is named twice",
    ),
    ("ready-after-string", step2(ready_after="boil"), CUP + "field 'ready_after': expected a list"),
    (
        "duplicate-id",
        step(3, id="cup"),
        r"step 'cup' \(#3\): field 'id': duplicate step id \(also step #2\)",
    ),
    (
        "id-not-string",
        step2(id=7),
        "step #2: field 'id': expected a non-empty string, got integer 7",
    ),
    ("no-steps", top(steps=[]), "field 'steps': a task needs at least one step"),
    ("steps-not-tables", top(steps=["boil"]), "field 'steps': expected a list of"),
    (
        "unknown-top-key",
        top(time_limit=150),
        r"field 'time_limit': unknown key \(did you mean 'time_limit_s'",
    ),
    (
        "unknown-step-key",
        step2(helpabel=True),
        CUP + r"field 'helpabel': unknown key \(did you mean 'helpable'",
    ),
    (
        "same-object-and-destination",
        step(3, object="cup"),
        r"step 'tea' \(#3\): field 'object': step 'cup' \(#2\) already moves 'cup' "
        "to 'counter_left'",
    ),
    (
        "object-moved-twice",
        step(3, object="cup", destination="tray"),
        r"step 'tea' \(#3\): field 'object': step 'cup' \(#2\) already moves 'cup'; "
        "each object is moved by at most one step",
    ),
    (
        "storage-full",
        top(distractors=SIX_MORE),
        "field 'distractors': 10 objects and distractors, but storage has 9 slots",
    ),
    (
        "place-full",
        many_steps_to("tray", 5),
        r"step 's4' \(#5\): field 'destination': place 'tray' would hold 5 objects, it has 4 slots",
    ),
]


@pytest.mark.parametrize(
    ("mutate", "expected"), [c[1:] for c in BROKEN], ids=[c[0] for c in BROKEN]
)
def test_broken_file_names_file_step_and_field(tmp_path, mutate, expected):
    task = base_task()
    mutate(task)
    path = write_task(tmp_path, task)
    with pytest.raises(TaskFileError, match=re.escape(str(path)) + ": " + expected) as info:
        load_task(path)
    assert "\n" not in str(info.value)


def test_base_task_is_valid(tmp_path):
    """The broken cases above each break one thing of a valid file."""
    assert load_task(write_task(tmp_path, base_task())).name == "demo"
    no_distractors = base_task() | {"distractors": []}
    assert load_task(write_task(tmp_path, no_distractors)).distractors == ()
    four_on_tray = base_task()
    many_steps_to("tray", 4)(four_on_tray)
    assert len(load_task(write_task(tmp_path, four_on_tray)).steps) == 4


def test_invalid_toml_reports_line_and_column(tmp_path):
    path = tmp_path / "demo.toml"
    path.write_text('name = "demo"\nintent = making tea\n')
    pattern = re.escape(str(path)) + r": not valid TOML: .*\(at line 2, column 10\)"
    with pytest.raises(TaskFileError, match=pattern) as info:
        load_task(path)
    assert "\n" not in str(info.value)


def test_not_utf8_is_a_clear_error(tmp_path):
    path = tmp_path / "demo.toml"
    path.write_bytes(b'name = "d\xffmo"\n')
    with pytest.raises(TaskFileError, match=re.escape(str(path)) + ": not valid"):
        load_task(path)


def test_broken_file_in_folder_takes_out_only_its_own_task(tmp_path):
    shutil.copy(locations.TASKS_DIR / "make_tea.toml", tmp_path)
    broken = base_task() | {"name": "zz_broken", "time_limit_s": "soon"}
    (tmp_path / "zz_broken.toml").write_text(to_toml(broken))
    scan = scan_tasks(tmp_path)
    assert list(scan.tasks) == ["make_tea"] == list(load_tasks(tmp_path))
    assert list(scan.broken) == ["zz_broken"]
    assert re.search(r"zz_broken\.toml: field 'time_limit_s'", scan.broken["zz_broken"])


def test_shipped_file_is_named_relative_to_the_repository():
    path = locations.TASKS_DIR / "zz_no_such_task.toml"
    with pytest.raises(TaskFileError, match=r"^tasks/zz_no_such_task\.toml: cannot read the file"):
        load_task(path)


@pytest.mark.parametrize(
    ("extra", "field", "message"),
    [
        ("helpable = true\nrequest = true\n", "request", "cannot also be helpable"),
        ("helpable = false\nrequest = true\nutterances = []\n", "utterances", "needs at least one"),
    ],
    ids=["helpable-request", "silent-request"],
)
def test_broken_request_step(tmp_path, extra, field, message):
    path = tmp_path / "ask.toml"
    path.write_text(
        'name = "ask"\nintent = "asking"\nobjects = ["cup"]\ntime_limit_s = 60\n'
        f'[[steps]]\nid = "cup"\nobject = "cup"\ndestination = "tray"\n{extra}'
    )
    with pytest.raises(TaskFileError) as err:
        load_task(path)
    text = str(err.value)
    assert "ask.toml" in text and "step 'cup'" in text and f"field '{field}'" in text
    assert message in text and "\n" not in text


# ------------------------------------------------- hostile files: bounded before and after parsing


def write_text(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "demo.toml"
    path.write_text(text)
    return path


def refusal(path: Path) -> str:
    """The loader's one-line message for ``path``, which must be refused."""
    with pytest.raises(TaskFileError) as info:
        load_task(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path)), message
    assert len(message) < 400, message  # nothing huge is quoted back
    return message


def test_time_limit_of_400_digits_is_an_error_not_an_overflow(tmp_path):
    path = write_task(tmp_path, base_task())
    path.write_text(path.read_text().replace("time_limit_s = 150", f"time_limit_s = {10**400}"))
    assert "a number is longer than" in refusal(path)


@pytest.mark.parametrize("field", ["time_limit_s", "intent"])
def test_integer_of_5000_digits_is_refused_before_parsing(tmp_path, field):
    """tomllib raised ValueError "Exceeds the limit (4300 digits)"; _describe did too."""
    task = base_task()
    path = write_task(tmp_path, task)
    text = re.sub(rf"^{field} = .*$", f"{field} = {'7' * 5000}", path.read_text(), flags=re.M)
    assert "a number is longer than 20 characters" in refusal(write_text(tmp_path, text))


def test_time_limit_out_of_range_is_named(tmp_path):
    path = write_task(tmp_path, base_task() | {"time_limit_s": 1e30})
    assert "field 'time_limit_s': 1e+30 s is outside 1..3600 s" in refusal(path)


@pytest.mark.parametrize("opener", ["[", "{a = "], ids=["array", "inline-table"])
def test_value_nested_600_deep_is_refused_before_parsing(tmp_path, opener):
    """tomllib raised RecursionError."""
    closer = "]" if opener == "[" else "}"
    text = f"intent = {opener * 600}1{closer * 600}\n"
    assert "nested more than 8 deep" in refusal(write_text(tmp_path, text))


@pytest.mark.parametrize(
    ("depth", "message"),
    [(100_000, "larger than 64 KiB"), (10_000, "dotted key or table header has more than 8")],
)
def test_dotted_key_100000_deep_is_refused_before_parsing(tmp_path, depth, message):
    """tomllib took more than 5 s on one 100,000 deep."""
    text = "a" + ".a" * depth + " = 1\n"
    assert message in refusal(write_text(tmp_path, text))


@pytest.mark.parametrize(
    ("depth", "message"),
    [(100_000, "larger than 64 KiB"), (10_000, "dotted key or table header has more than 8")],
)
def test_table_header_100000_deep_is_refused_before_parsing(tmp_path, depth, message):
    text = "[" + ".".join(["a"] * depth) + "]\n"
    assert message in refusal(write_text(tmp_path, text))


def test_file_over_the_size_limit_is_refused_unread(tmp_path):
    text = to_toml(base_task() | {"intent": "x" * 10_000_000})
    assert "larger than 64 KiB" in refusal(write_text(tmp_path, text))


def test_long_intent_is_refused_and_quoted_shortened(tmp_path):
    message = refusal(write_task(tmp_path, base_task() | {"intent": "tea " * 1000}))
    assert "field 'intent': 'tea tea tea tea tea tea tea tea tea tea '… has 4000 characters" in (
        message
    )


@pytest.mark.parametrize(
    "char", ["\n", "\x00", "\t", "\u2028"], ids=["newline", "nul", "tab", "ls"]
)
def test_step_id_holding_a_control_character_is_refused(tmp_path, char):
    """Written raw into timeline.txt, such an id split its lines."""
    task = base_task()
    task["steps"][1]["id"] = f"cup{char}x"
    task["steps"][1]["ready_after"] = []
    message = refusal(write_task(tmp_path, task))
    assert "step #2: field 'id'" in message and "control character" in message


def test_utterance_holding_a_newline_is_refused(tmp_path):
    task = base_task()
    task["steps"][1]["utterances"] = ["I need\na cup."]
    assert "field 'utterances'" in refusal(write_task(tmp_path, task))


def test_too_many_steps_are_refused_before_the_checks_across_steps(tmp_path):
    task = base_task()
    task["steps"] = [dict(task["steps"][0], id=f"s{i}") for i in range(100)]
    assert "field 'steps': 100 steps, more than 32" in refusal(write_task(tmp_path, task))


def test_folder_named_like_a_task_file_is_refused(tmp_path):
    (tmp_path / "demo.toml").mkdir()
    assert "cannot read the file: it is a folder" in refusal(tmp_path / "demo.toml")


def test_limits_skip_strings_and_comments():
    deep = "[" * 50 + "]" * 50
    text = f"a = \"{deep} 1.2.3.4.5.6.7.8.9.10 {'9' * 50}\"\nb = '{deep}'\n# {deep}\n"
    text += f"c = \"\"\"\n{deep}\n\"\"\"\nd = '''{'9' * 50}'''\n"
    assert limits.text_problem(text) is None
    assert limits.text_problem(text + "e = " + "[" * 9 + "]" * 9) is not None


def test_shipped_files_are_well_inside_the_limits():
    for path in SHIPPED:
        assert path.stat().st_size < limits.MAX_FILE_BYTES / 10
        assert limits.text_problem(path.read_text()) is None


# ------------------------------------------------------------------ task files outside tasks/


@pytest.fixture
def no_added_tasks(monkeypatch):
    monkeypatch.setenv(TASK_FILES_VAR, "")


def test_task_file_anywhere_joins_the_registry(tmp_path, no_added_tasks):
    text = (locations.TASKS_DIR / "make_tea.toml").read_text()
    path = tmp_path / "brew_tea.toml"
    path.write_text(text.replace('"make_tea"', '"brew_tea"'))
    assert "brew_tea" not in load_tasks()
    assert add_task_file(path).name == "brew_tea"
    assert load_tasks()["brew_tea"].path == path.resolve()
    assert add_task_file(path).name == "brew_tea"  # twice is once
    assert load_tasks(locations.TASKS_DIR).keys() == set(SHIPPED_NAMES)


def test_task_file_anywhere_may_not_take_a_shipped_tasks_name(tmp_path, no_added_tasks):
    shutil.copy(locations.TASKS_DIR / "make_tea.toml", tmp_path)
    with pytest.raises(TaskFileError, match="its name 'make_tea' is already the task of tasks/"):
        add_task_file(tmp_path / "make_tea.toml")
    assert add_task_file(locations.TASKS_DIR / "make_tea.toml").name == "make_tea"
    assert load_tasks().keys() == set(SHIPPED_NAMES)
