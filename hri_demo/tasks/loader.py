"""Load and validate task files (TOML, see ``tasks/README.md``); loading a task runs no code.

The ``*.toml`` files in ``tasks/`` are the registry of tasks: :func:`load_tasks` lists the folder,
so a new file shows up everywhere (CLI, env, evaluation, tests) with no code change. Every problem
in a file is a :class:`TaskFileError` with one line naming the file, the step and the field, e.g.
``tasks/foo.toml: step 'cup' (#2): field 'destination': unknown place 'shelf' (known: sink, ...)``.
Steps are numbered from 1 in file order. Values are quoted shortened (:func:`quote`), and the
bounds of :mod:`hri_demo.tasks.limits` are checked on the raw text before it is parsed.

A broken file in the folder takes only its own task out: :func:`scan_tasks` returns the tasks
that load and, for each broken file, its one-line reason. Task files outside the folder join the
registry of this process and of the processes it starts through :func:`add_task_file` (the CLI's
``--task PATH.toml``): their paths are kept in the environment variable :data:`TASK_FILES_VAR`.
"""

import difflib
import functools
import math
import os
import tomllib
import unicodedata
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hri_demo.tasks import limits
from hri_demo.tasks.schema import Step, Task, TaskFileError
from hri_demo.vocab import catalog
from hri_demo.vocab import paths as locations

TASK_REQUIRED = ("name", "intent", "objects", "time_limit_s", "steps")
TASK_FIELDS = (*TASK_REQUIRED, "distractors")
STEP_REQUIRED = ("id", "object", "destination", "helpable")
STEP_FIELDS = (
    *STEP_REQUIRED,
    "utterances",
    "test_utterances",
    "val_utterances",
    "ready_after",
    "request",
)

_TOML_TYPES = {str: "string", bool: "boolean", int: "integer", float: "float", list: "array"}


class _Where:
    """Where in a task file a problem is: the file, and the step when there is one."""

    def __init__(self, file: str, step: str | None = None):
        self.file = file
        self.step = step

    def at_step(self, number: int, step_id: str | None = None) -> "_Where":
        label = f"step {quote(step_id)} (#{number})" if step_id else f"step #{number}"
        return _Where(self.file, label)

    def error(self, field: str | None, message: str) -> TaskFileError:
        parts = [self.file, self.step, f"field {quote(field)}" if field else None, message]
        line = ": ".join(p for p in parts if p)
        return TaskFileError(" ".join(line.split()))  # always one line


# ---------------------------------------------------------------------------------- public API


#: The environment variable holding task files outside the folder (``os.pathsep``-separated)
#: that belong to the registry: set by :func:`add_task_file`, read by :func:`scan_tasks`.
TASK_FILES_VAR = "HRI_DEMO_TASK_FILES"


@dataclass(frozen=True)
class TaskScan:
    """What a folder of task files holds: the tasks that load, and why each other file does not."""

    tasks: dict[str, Task]  # name -> task, sorted by name
    broken: dict[str, str]  # file stem -> its one-line reason


def scan_tasks(tasks_dir: Path | None = None) -> TaskScan:
    """Every ``*.toml`` file in ``tasks_dir`` loaded, the broken ones set apart.

    ``None``: the registry, ``tasks/`` and the files added by :func:`add_task_file`.
    """
    paths = list(task_files(tasks_dir or locations.TASKS_DIR))
    if tasks_dir is None:
        paths += added_task_files()
    tasks, broken = {}, {}
    for path in paths:
        try:
            task = load_task(path)
        except TaskFileError as err:
            broken[path.stem] = str(err)
            tasks.pop(path.stem, None)
        else:
            broken.pop(task.name, None)
            tasks[task.name] = task
    return TaskScan(dict(sorted(tasks.items())), dict(sorted(broken.items())))


def load_tasks(tasks_dir: Path | None = None) -> dict[str, Task]:
    """The tasks in ``tasks_dir`` (each ``*.toml`` file that loads), keyed by name, sorted by
    name; ``None``: the registry (see :func:`scan_tasks`, which also says why a file is left out).
    """
    return scan_tasks(tasks_dir).tasks


def task_files(tasks_dir: Path = locations.TASKS_DIR) -> tuple[Path, ...]:
    """The task files in ``tasks_dir`` (``*.toml``), sorted by name; nothing is loaded."""
    tasks_dir = Path(tasks_dir)
    if not tasks_dir.is_dir():
        raise TaskFileError(f"{display_path(tasks_dir)}: tasks folder not found")
    return tuple(sorted(tasks_dir.glob("*.toml")))


def task_names(tasks_dir: Path | None = None) -> tuple[str, ...]:
    """Names of the tasks that load in ``tasks_dir`` (``None``: the registry), sorted."""
    return tuple(load_tasks(tasks_dir))


def added_task_files() -> list[Path]:
    """The task files outside ``tasks/`` that :func:`add_task_file` put in the registry."""
    return [Path(p) for p in os.environ.get(TASK_FILES_VAR, "").split(os.pathsep) if p]


def user_path(path: Path | str) -> Path:
    """``path`` with a leading ``~`` or ``~user`` expanded, as a shell would; an unknown user is
    a :class:`TaskFileError`."""
    try:
        return Path(path).expanduser()
    except RuntimeError:  # "Could not determine home directory" (~nobody_by_that_name)
        raise TaskFileError(f"{path}: no such user's home folder") from None


def add_task_file(path: Path) -> Task:
    """Load the task file at ``path`` (anywhere) and add it to the registry of this process and
    of the processes it starts, so that its task runs by name; returns the task.

    A file whose name is already another file's task is refused: results and episodes name a
    task by its name, so two files of one name could not be told apart.
    """
    path = user_path(path).resolve()
    task = load_task(path)
    if os.pathsep in str(path):
        raise TaskFileError(f"{display_path(path)}: a task file's path cannot hold {os.pathsep!r}")
    folder = locations.TASKS_DIR / path.name
    others = [p for p in [folder, *added_task_files()] if p.stem == task.name and p.exists()]
    other = next((p for p in others if not p.samefile(path)), None)
    if other is not None:
        message = f"its name {quote(task.name)} is already the task of {display_path(other)}"
        raise TaskFileError(f"{display_path(path)}: {message}; rename the file and its 'name'")
    if others:  # the same file: in the registry already
        return task
    known = [str(p) for p in added_task_files()]
    os.environ[TASK_FILES_VAR] = os.pathsep.join([*known, str(path)])
    return task


def load_task(path: Path) -> Task:
    """Read and validate one task file; raises :class:`TaskFileError` on any problem.

    The file is read each time; bytes this process validated before at the same path are not
    parsed again (a registry of library files is listed once per episode)."""
    path = Path(path)
    where = _Where(display_path(path))
    return _task(str(path), where.file, _read_bytes(path, where))


@functools.lru_cache(maxsize=1024)  # the library is 200; at most 64 MiB of bytes held
def _task(path_text: str, shown: str, raw: bytes) -> Task:
    """:func:`load_task` of these bytes (a :class:`TaskFileError` is raised, not cached)."""
    path, where = Path(path_text), _Where(shown)
    data = _read_toml(raw, where)
    _check_keys(data, TASK_FIELDS, TASK_REQUIRED, where)
    name = _name(data["name"], where, "name")
    if name != path.stem:
        message = f"{quote(name)} must equal the file name {quote(path.stem)}"
        raise where.error("name", message)
    objects = _catalog_names(data["objects"], where, "objects")
    distractors = _catalog_names(data.get("distractors", []), where, "distractors")
    task = Task(
        name=name,
        intent=_string(data["intent"], where, "intent"),
        objects=objects,
        distractors=distractors,
        time_limit_s=_time_limit(data["time_limit_s"], where, "time_limit_s"),
        steps=_parse_steps(data["steps"], objects, where),
        path=path,
    )
    _check_storage(task, where)
    _check_steps(task, where)
    return task


def quote(value: Any, chars: int = 40) -> str:
    """``repr(value)`` for a message, a string cut to its first ``chars`` characters + "…"."""
    if isinstance(value, str) and len(value) > chars:
        return repr(value[:chars]) + "…"
    if isinstance(value, int) and value.bit_length() > 64:
        return "a number too large to be one"
    return repr(value)


# ------------------------------------------------------------------------- reading and fields


def display_path(path: Path) -> str:
    """The path as shown in messages: relative to the repository root when inside it."""
    try:
        return str(path.resolve().relative_to(locations.ROOT))
    except (ValueError, OSError, RuntimeError):  # outside the root; a loop of links
        return str(path)


def _read_toml(raw: bytes, where: _Where) -> dict[str, Any]:
    """The file's TOML, bounded first (:mod:`hri_demo.tasks.limits`)."""
    text = _text(raw, where)
    problem = limits.text_problem(text)
    if problem:
        raise where.error(None, f"{problem}: not a task file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise where.error(None, f"not valid TOML: {exc}") from None


def _read_bytes(path: Path, where: _Where) -> bytes:
    """At most :data:`limits.MAX_FILE_BYTES` of a regular file."""
    try:
        if path.exists() and not path.is_file():  # a folder, a pipe that would block, a device
            what = "a folder" if path.is_dir() else "not a regular file"
            raise where.error(None, f"cannot read the file: it is {what}")
        with path.open("rb") as file:
            raw = file.read(limits.MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise where.error(None, f"cannot read the file: {exc.strerror}") from None
    if len(raw) > limits.MAX_FILE_BYTES:
        kib = limits.MAX_FILE_BYTES // 1024
        raise where.error(None, f"larger than {kib} KiB, far more than a task file needs")
    return raw


def _text(raw: bytes, where: _Where) -> str:
    """The file's bytes as UTF-8 text."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise where.error(None, f"not valid UTF-8 text: {exc}") from None


def _check_keys(table: dict, known: tuple[str, ...], required: tuple[str, ...], where: _Where):
    """Unknown keys (typos) and missing required keys are errors."""
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1) if len(key) < 40 else []
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise where.error(key, f"unknown key ({hint}known: {', '.join(known)})")
    for key in required:
        if key not in table:
            raise where.error(key, "missing required field")


def _describe(value: Any) -> str:
    kind = _TOML_TYPES.get(
        type(value), "table" if isinstance(value, dict) else type(value).__name__
    )
    return f"{kind} {quote(value)}" if isinstance(value, str | bool | int | float) else kind


def _unprintable(text: str) -> str | None:
    """The first character of ``text`` that would break a line of the timeline or a message
    (controls such as newline, tab and NUL, line and paragraph separators), or ``None``."""
    for ch in text:
        if unicodedata.category(ch) in ("Cc", "Zl", "Zp"):
            return ch
    return None


def _string(value: Any, where: _Where, field: str, chars: int = limits.MAX_TEXT_CHARS) -> str:
    """A non-empty string of at most ``chars`` characters, none of them a control character."""
    if not isinstance(value, str) or not value.strip():
        raise where.error(field, f"expected a non-empty string, got {_describe(value)}")
    if len(value) > chars:
        message = f"{quote(value)} has {len(value)} characters, more than {chars}"
        raise where.error(field, message)
    bad = _unprintable(value)
    if bad is not None:
        raise where.error(field, f"{quote(value)} holds the control character {bad!r}")
    return value


def _name(value: Any, where: _Where, field: str) -> str:
    """A task name or step id: a short string, without spaces at its ends."""
    name = _string(value, where, field, limits.MAX_NAME_CHARS)
    if name != name.strip():
        raise where.error(field, f"{quote(name)} starts or ends with a space")
    return name


def _strings(value: Any, where: _Where, field: str) -> tuple[str, ...]:
    """A list of at most :data:`limits.MAX_LIST_ITEMS` non-empty strings."""
    if not isinstance(value, list):
        raise where.error(field, f"expected a list of strings, got {_describe(value)}")
    if len(value) > limits.MAX_LIST_ITEMS:
        message = f"{len(value)} entries, more than {limits.MAX_LIST_ITEMS}"
        raise where.error(field, message)
    for item in value:
        if not isinstance(item, str) or not item.strip():
            raise where.error(field, f"expected a list of non-empty strings, got {_describe(item)}")
        _string(item, where, field)
    return tuple(value)


def _bool(value: Any, where: _Where, field: str) -> bool:
    if not isinstance(value, bool):
        raise where.error(field, f"expected true or false, got {_describe(value)}")
    return value


def _time_limit(value: Any, where: _Where, field: str) -> float:
    """A number of seconds within :data:`limits.TIME_LIMIT_S` (checked before any conversion)."""
    low, high = limits.TIME_LIMIT_S
    number_ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not number_ok or (isinstance(value, float) and not math.isfinite(value)) or value <= 0:
        raise where.error(field, f"expected a positive number, got {_describe(value)}")
    if not low <= value <= high:
        message = f"{quote(value)} s is outside {low:g}..{high:g} s"
        raise where.error(field, message)
    return float(value)


def _known(name: str, known: Iterable[str], kind: str, where: _Where, field: str) -> str:
    known = tuple(known)
    if name not in known:
        raise where.error(field, f"unknown {kind} {quote(name)} (known: {', '.join(known)})")
    return name


def _catalog_names(value: Any, where: _Where, field: str) -> tuple[str, ...]:
    """A list of distinct object names from the catalogue."""
    names = _strings(value, where, field)
    for name in names:
        _known(name, catalog.OBJECTS, "object", where, field)
    twice = [name for name, count in Counter(names).items() if count > 1]
    if twice:
        raise where.error(field, f"object {twice[0]!r} is listed twice")
    return names


# ------------------------------------------------------------------------------------- steps


def _parse_steps(value: Any, objects: tuple[str, ...], where: _Where) -> tuple[Step, ...]:
    if not isinstance(value, list) or not all(isinstance(item, dict) for item in value):
        raise where.error("steps", f"expected a list of [[steps]] tables, got {_describe(value)}")
    if not value:
        raise where.error("steps", "a task needs at least one step")
    if len(value) > limits.MAX_STEPS:
        raise where.error("steps", f"{len(value)} steps, more than {limits.MAX_STEPS}")
    return tuple(_parse_step(raw, number, objects, where) for number, raw in enumerate(value, 1))


def _parse_step(raw: dict, number: int, objects: tuple[str, ...], where: _Where) -> Step:
    """One step on its own; checks that need the other steps are in :func:`_check_steps`."""
    at = where.at_step(number)
    step_id = _name(raw.get("id"), at, "id") if "id" in raw else None
    at = where.at_step(number, step_id)
    _check_keys(raw, STEP_FIELDS, STEP_REQUIRED, at)
    obj = _known(_string(raw["object"], at, "object"), catalog.OBJECTS, "object", at, "object")
    if obj not in objects:
        raise at.error("object", f"{obj!r} is not in the task's 'objects' ({', '.join(objects)})")
    place = _string(raw["destination"], at, "destination")
    step = Step(
        id=step_id,
        object=obj,
        destination=_known(place, catalog.DESTINATIONS, "place", at, "destination"),
        utterances=_strings(raw.get("utterances", []), at, "utterances"),
        test_utterances=_strings(raw.get("test_utterances", []), at, "test_utterances"),
        helpable=_bool(raw["helpable"], at, "helpable"),
        ready_after=_strings(raw.get("ready_after", []), at, "ready_after"),
        request=_bool(raw.get("request", False), at, "request"),
        val_utterances=_strings(raw.get("val_utterances", []), at, "val_utterances"),
    )
    _check_held_out(step, at)
    _check_request(step, at)
    return step


def _check_request(step: Step, at: _Where):
    """A request is the person asking the robot: it has words to say and is not proactive."""
    if not step.request:
        return
    if step.helpable:
        raise at.error("request", "a request step cannot also be helpable (it is asked for)")
    if not step.utterances:
        raise at.error("utterances", "a request step needs at least one utterance to ask with")


def _check_held_out(step: Step, at: _Where):
    """Held-out utterances are held out: no test or val utterance is also a training utterance,
    and none is both a val and a test utterance."""
    seen = {u.strip().lower(): "utterances" for u in step.utterances}
    for field in ("test_utterances", "val_utterances"):
        for utterance in getattr(step, field):
            key = utterance.strip().lower()
            if key in seen:
                raise at.error(field, f"{quote(utterance)} is also in {seen[key]!r}")
        seen.update({u.strip().lower(): field for u in getattr(step, field)})


def _check_steps(task: Task, where: _Where):
    """Checks across steps: unique ids and objects, place capacity, ready_after order."""
    ids = [step.id for step in task.steps]
    for number, step in enumerate(task.steps, 1):
        at = where.at_step(number, step.id)
        earlier = task.steps[: number - 1]
        if step.id in ids[: number - 1]:
            raise at.error("id", f"duplicate step id (also step #{ids.index(step.id) + 1})")
        _check_object_once(step, earlier, at)
        _check_place_room(step, earlier, at)
        _check_ready_after(step, ids, number, at)
    moved = {step.object for step in task.steps}
    for obj in task.objects:
        if obj not in moved:
            message = f"{obj!r} is moved by no step (list it under 'distractors' instead)"
            raise where.error("objects", message)


def _check_object_once(step: Step, earlier: tuple[Step, ...], at: _Where):
    for number, other in enumerate(earlier, 1):
        if other.object == step.object:
            same = f" to {step.destination!r}" if other.destination == step.destination else ""
            message = (
                f"step {quote(other.id)} (#{number}) already moves {step.object!r}{same};"
                " each object is moved by at most one step"
            )
            raise at.error("object", message)


def _check_place_room(step: Step, earlier: tuple[Step, ...], at: _Where):
    count = 1 + sum(other.destination == step.destination for other in earlier)
    slots = len(catalog.PLACE_SLOTS)
    if count > slots:
        message = f"place {step.destination!r} would hold {count} objects, it has {slots} slots"
        raise at.error("destination", message)


def _check_ready_after(step: Step, ids: list[str], number: int, at: _Where):
    """``ready_after`` names earlier steps only, each once."""
    for name in step.ready_after:
        if name == step.id:
            raise at.error("ready_after", f"{quote(name)} is this step itself; name earlier steps")
        if name not in ids:
            raise at.error("ready_after", f"unknown step {quote(name)} (steps: {', '.join(ids)})")
        if ids.index(name) >= number - 1:
            later = f"step {quote(name)} (#{ids.index(name) + 1}) comes later; name earlier steps"
            raise at.error("ready_after", later)
    if len(set(step.ready_after)) < len(step.ready_after):
        raise at.error("ready_after", "a step is named twice")


def _check_storage(task: Task, where: _Where):
    """Objects and distractors are distinct and all fit in the storage shelf."""
    for obj in task.distractors:
        if obj in task.objects:
            raise where.error("distractors", f"{obj!r} is also in 'objects'")
    count, slots = len(task.objects) + len(task.distractors), len(catalog.STORAGE_SLOTS)
    if count > slots:
        message = f"{count} objects and distractors, but storage has {slots} slots"
        raise where.error("distractors" if task.distractors else "objects", message)
