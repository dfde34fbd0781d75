"""``python -m hri_demo.tasks``: check a task file, or list the registry with its broken files.

``check FILE`` prints what the loader found (name, intent, time limit, objects, each step with
its object -> destination, whether the robot may help and after which steps) and a warning line
for each thing that loads but may not be meant (:mod:`hri_demo.tasks.doubts`: nothing to help
with, a time limit the person alone may miss, a name another file has), or the file's one
problem in one line, exit code 2. ``list`` prints every task of ``tasks/`` and, for each file
that does not load, its one-line reason (a broken file takes out its own task only).

Also here: how ``run --task`` and ``evaluate --tasks`` read a task given by name or by path,
and a task list's folders (their ``*.toml`` files) and ``library:SPLIT`` (the generated
library's tasks of one task split).
"""

from __future__ import annotations

import sys
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail, interruptible, warn
from hri_demo.scoring.splits import LIBRARY_DIR, TASK_SPLITS, library_files, task_splits
from hri_demo.tasks.cues import cue_step
from hri_demo.tasks.doubts import doubts
from hri_demo.tasks.loader import (
    TaskScan,
    add_task_file,
    load_task,
    load_tasks,
    quote,
    scan_tasks,
    user_path,
)
from hri_demo.tasks.schema import Task, TaskFileError


def is_path(text: str) -> bool:
    """Whether a ``--task`` value names a file (``*.toml`` or a path) rather than a task."""
    return text.endswith(".toml") or "/" in text or text.startswith("~")


def resolve_task(text: str, scan: TaskScan, flag: str) -> str:
    """The name under which the task ``text`` runs: a task of the registry by name, or a task
    file anywhere (added to the registry, :func:`hri_demo.tasks.loader.add_task_file`); or a
    one-line error naming ``flag``."""
    if is_path(text):
        try:
            return add_task_file(Path(text)).name
        except TaskFileError as err:
            fail(f"argument {flag}: {err}")
    if text in scan.broken:
        fail(f"argument {flag} {quote(text)}: {scan.broken[text]}")
    if text not in scan.tasks:
        broken = f"; broken: {', '.join(scan.broken)}" if scan.broken else ""
        known = ", ".join(scan.tasks)
        fail(
            f"argument {flag}: invalid choice: {quote(text)} (choose from {known}{broken};"
            " or a task file PATH.toml)"
        )
    return text


LIBRARY = "library:"  # a task list's library:train, library:val, library:unseen


def library_part(text: str, flag: str) -> list[str]:
    """The task files of ``library:SPLIT``: the generated library's tasks of that task split."""
    split = text[len(LIBRARY) :]
    if split not in TASK_SPLITS:
        known = ", ".join(LIBRARY + s for s in TASK_SPLITS)
        fail(f"{flag}: unknown {quote(text)} (the library's task splits: {known})")
    try:
        files = library_files(split)
    except TaskFileError as err:
        fail(f"{flag} {text}: {err}")
    if not files:
        fail(f"{flag} {text}: no task files in {LIBRARY_DIR} (python -m hri_demo.make_tasks)")
    return [str(path) for path in files]


def folder_part(folder: Path, flag: str) -> list[str]:
    """The task files (``*.toml``, sorted) of a folder named in a task list."""
    files = sorted(str(f) for f in folder.glob("*.toml") if f.is_file())
    if not files:
        fail(f"{flag} {folder}: a folder without task files (*.toml)")
    return files


def _expanded(part: str, scan: TaskScan, flag: str) -> list[str]:
    """One entry of a task list as task names and files: ``library:SPLIT``'s files, a folder's
    files (a task's name wins over a folder of that name), or the entry itself."""
    if part.startswith(LIBRARY):
        return library_part(part, flag)
    try:
        folder = user_path(Path(part))
    except TaskFileError:
        return [part]  # resolve_task says why
    if part not in scan.tasks and folder.is_dir():
        return folder_part(folder, flag)
    return [part]


def resolve_tasks(text: str, scan: TaskScan, flag: str) -> list[str]:
    """``all`` (every task that loads) or comma-separated names, task files, folders of task
    files and ``library:SPLIT`` (the generated library's tasks of a task split: ``train``,
    ``val`` or ``unseen``), as names."""
    if text == "all":
        return list(scan.tasks)
    parts = [p.strip() for p in text.split(",") if p.strip()]
    parts = [f for p in parts for f in _expanded(p, scan, flag)]
    if not parts:
        fail(f"{flag}: unknown empty list (known: {', '.join(scan.tasks)})")
    unknown = [p for p in parts if not is_path(p) and p not in scan.tasks and p not in scan.broken]
    if unknown:
        known = ", ".join(scan.tasks)
        shown = ", ".join(u if u.isprintable() and len(u) <= 40 else quote(u) for u in unknown)
        fail(f"{flag}: unknown {shown} (known: {known})")
    names = [resolve_task(p, scan, flag) for p in parts]
    return list(dict.fromkeys(names))


def trainable_or_fail(names: list[str], flag: str) -> None:
    """A one-line error when ``names`` hold a task of the library's ``val`` or ``unseen`` task
    split: training data may use the library's ``train`` tasks only (their figures would no
    longer be of tasks the model never saw)."""
    try:
        library = load_tasks(LIBRARY_DIR)
    except TaskFileError:
        return  # no library here: nothing to keep out
    held = task_splits(library)
    held_out = [n for n in names if held.get(n, "train") != "train"]
    if held_out:
        which = ", ".join(f"{n} ({held[n]})" for n in held_out[:3])
        more = f" and {len(held_out) - 3} more" if len(held_out) > 3 else ""
        fail(
            f"{flag}: {which}{more}: a task of the library's val or unseen split; training data"
            " may use its train tasks only (library:train)"
        )


def scan_or_fail() -> TaskScan:
    """The registry's tasks and broken files, or a one-line error (no ``tasks/`` folder)."""
    try:
        return scan_tasks()
    except TaskFileError as err:
        fail(str(err))


def describe_task(task: Task, cue: str) -> list[str]:
    """What the loader found in a task file, for a person to read."""
    lines = [
        f"{task.name}: {task.intent!r}, time limit {task.time_limit_s:g} s",
        f"objects: {', '.join(task.objects)}",
        f"distractors: {', '.join(task.distractors) or '-'}",
        f"steps ({len(task.steps)}; cue step, from which the intent can be known: {cue}):",
    ]
    width = max(len(s.id) for s in task.steps)
    for number, s in enumerate(task.steps, 1):
        kind = "request" if s.request else ("helpable" if s.helpable else "person")
        ready = f", ready after {', '.join(s.ready_after)}" if s.ready_after else ""
        held_out = [str(len(u)) if u else "train's" for u in (s.val_utterances, s.test_utterances)]
        said = "/".join([str(len(s.utterances)), *held_out])  # none of their own: train's
        move = f"{s.object} -> {s.destination}"
        lines.append(f"  {number}. {s.id:<{width}}  {move:<28} {kind}{ready} (said {said})")
    lines.append("(said: utterances for train/val/test; train's where a split has none of its own)")
    return lines


def check(text: str) -> int:
    if not text.strip():
        fail("argument FILE: an empty path; name a task file, e.g. tasks/make_tea.toml")
    path = Path(text)
    try:
        task = load_task(user_path(path))
    except TaskFileError as err:
        fail(str(err))
    registry = scan_or_fail().tasks
    print(f"{path}: loads")
    print("\n".join(describe_task(task, cue_step(task, {**registry, task.name: task}))), flush=True)
    for line in doubts(task, registry):
        warn(line)
    return 0


def listing(scan: TaskScan) -> list[str]:
    lines = [f"{name}: {len(t.steps)} steps, {t.intent!r}" for name, t in scan.tasks.items()]
    lines += [f"BROKEN {reason}" for reason in scan.broken.values()]
    return lines


@interruptible()
def main(argv=None) -> int:
    ap = ArgumentParser(prog="python -m hri_demo.tasks", description=__doc__)
    commands = ap.add_subparsers(dest="command", required=True, metavar="{check,list}")
    one = commands.add_parser("check", help="load one task file and say what it holds")
    one.add_argument("file", metavar="FILE")
    commands.add_parser("list", help="the tasks of tasks/, and why any file there does not load")
    args = ap.parse_args(argv)
    if args.command == "check":
        return check(args.file)
    print("\n".join(listing(scan_or_fail())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
