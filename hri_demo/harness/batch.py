"""Batch evaluation: episodes of tasks x seeds x policies, in worker processes, resumable.

Each finished episode is appended to ``results.jsonl`` at once (one JSON object a line); an
episode that raises becomes an error row and the rest go on. Running again with the same output
folder skips episodes that already have an ``ok`` row and retries error rows. A learned policy's
rows record the SHA-256 of the checkpoint they ran (``checkpoint_sha256``): a folder whose rows
ran another file under the same policy name is refused, not silently reused.

Where the episodes run is a ``map_jobs`` (:data:`MapJobs`): worker processes on this machine
(:func:`process_map`, the default) or Ray tasks (:mod:`hri_demo.harness.ray_backend`). A learned
policy is loaded once per worker process and reused across its episodes (:func:`policy_for`).
Every row records the SHA-256 of its task's file too (``task_sha256``): rows of a task whose file
has changed since are refused in the same way (a task is named by its name, so an edited or
regenerated file would otherwise resume past episodes of the old task).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import traceback
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import as_completed
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from tqdm import tqdm

from hri_demo.harness.episode import run_episode
from hri_demo.policies.base import Policy
from hri_demo.policies.registry import POLICIES, checkpoint_of, make_policy
from hri_demo.scoring.splits import episode_seed
from hri_demo.tasks.loader import TASK_FILES_VAR, added_task_files
from hri_demo.vocab import paths as locations
from hri_demo.vocab.errors import reason
from hri_demo.vocab.processes import worker_pool

#: ``map_jobs(fn, jobs)``: ``fn(job)`` for every job, somewhere, each result yielded as it
#: finishes (in any order). ``fn`` is a module-level function (it may be sent to a worker).
MapJobs = Callable[[Callable, Iterable], Iterator]


@dataclass(frozen=True)
class Job:
    task: str
    policy: str
    split: str
    index: int  # episode index within the split

    @property
    def seed(self) -> int:
        return episode_seed(self.split, self.index)

    def key(self) -> tuple:
        return (self.split, self.task, self.policy, self.seed)


def run_job(job: Job) -> dict:
    """One results row: the episode record (captions only for policies that describe)."""
    base = {
        "task": job.task,
        "policy": job.policy,
        "split": job.split,
        "index": job.index,
        "seed": job.seed,
    }
    digest = checkpoint_digest(job.policy)
    if digest is not None:
        base["checkpoint_sha256"] = digest
    task_sha = task_digest(job.task)
    if task_sha is not None:
        base["task_sha256"] = task_sha
    try:
        record = run_episode(job.task, policy_for(job.policy), job.seed, job.split).record
    except Exception as err:  # noqa: BLE001 - any failure of one episode becomes its error row
        last = traceback.extract_tb(err.__traceback__)[-1]
        where = f"{Path(last.filename).name}:{last.lineno}"
        return {**base, "status": "error", "error": f"{type(err).__name__}: {err} ({where})"}
    if all(c["generated"] is None for c in record["captions"]):
        record["captions"] = []
    return {**record, **base, "status": "ok"}


def policy_for(name: str) -> str | Policy:
    """What :func:`run_job` hands ``run_episode``: a rule-based policy's name (built afresh, it
    costs nothing), or the learned policy of this process's cache, loaded once per worker and
    reset by every episode. The cache is keyed by the checkpoint's size and modification time
    too, so a checkpoint rewritten in place is loaded again."""
    if name in POLICIES:
        return name
    path = checkpoint_of(name)
    stat = path.stat() if path is not None and path.exists() else None
    return _learned(name, stat and (stat.st_size, stat.st_mtime_ns))


@lru_cache(maxsize=4)
def _learned(name: str, stamp: tuple | None) -> Policy:
    return make_policy(name)


def checkpoint_digest(policy: str) -> str | None:
    """The SHA-256 (hex) of the checkpoint file a learned policy loads; None for a rule-based
    policy or a file that does not exist. Computed once per file, size and modification time."""
    return file_digest(None if policy in POLICIES else checkpoint_of(policy))


def task_file(task: str) -> Path | None:
    """The file the registry runs for the task named ``task`` (``tasks/NAME.toml`` or a file
    :func:`~hri_demo.tasks.loader.add_task_file` added), or None when there is none."""
    for path in (locations.TASKS_DIR / f"{task}.toml", *added_task_files()):
        if path.stem == task and path.is_file():
            return path
    return None


def task_digest(task: str) -> str | None:
    """The SHA-256 (hex) of :func:`task_file`'s file; None when there is none."""
    return file_digest(task_file(task))


def file_digest(path: Path | None) -> str | None:
    """The SHA-256 (hex) of the file at ``path``; None for no path or no such file. Computed
    once per file, size and modification time."""
    if path is None or not path.is_file():
        return None
    stat = path.stat()
    return _digest(str(path.resolve()), stat.st_size, stat.st_mtime_ns)


@lru_cache(maxsize=256)
def _digest(path: str, size: int, mtime_ns: int) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


#: What every results row holds, and its type: what resuming and the summary read first.
ROW_KEYS = {"status": str, "split": str, "task": str, "policy": str, "seed": int}


def read_rows(path: Path) -> list[dict]:
    """Rows of a results file; a torn last line (an interrupted write) is dropped. A line that is
    not JSON (but the last), or is JSON but not a row, is a ``ValueError`` naming the line."""
    if not path.exists():
        return []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: cannot be read ({reason(err)})") from None
    parsed = []  # (line number, value): every line is read as JSON before any is checked
    for number, line in enumerate(lines, 1):
        try:
            parsed.append((number, json.loads(line)))
        except json.JSONDecodeError:
            if number != len(lines):
                raise ValueError(f"{path}: line {number} is not valid JSON") from None
        except (ValueError, RecursionError):  # a number over 4,300 digits, nesting too deep
            raise ValueError(f"{path}: line {number} is not a results row") from None
    for number, row in parsed:
        problem = _row_problem(row)
        if problem:
            raise ValueError(f"{path}: line {number} is not a results row ({problem})")
    return [row for _, row in parsed]


def _row_problem(row) -> str | None:
    if not isinstance(row, dict):
        return f"a JSON {type(row).__name__}, not an object"
    for key, kind in ROW_KEYS.items():
        if not isinstance(row.get(key), kind) or isinstance(row.get(key), bool):
            return f"{key!r} missing or not a {kind.__name__}"
    return None


def check_checkpoints(jobs: list[Job], rows: list[dict], results: Path) -> None:
    """A ``ValueError`` when an ``ok`` row of a policy the jobs run was made with another
    checkpoint file than the policy loads now (rows from before digests were kept pass)."""
    for policy in sorted({j.policy for j in jobs}):
        stale = _stale(rows, "policy", policy, "checkpoint_sha256", checkpoint_digest(policy))
        if stale:
            raise ValueError(
                f"{results}: {stale} rows of {policy!r} ran another checkpoint than"
                f" {checkpoint_of(policy)} holds now (use another --out)"
            )


def check_tasks(jobs: list[Job], rows: list[dict], results: Path) -> None:
    """A ``ValueError`` when an ``ok`` row of a task the jobs run was made from another version
    of the task's file than the registry holds now (rows from before digests were kept pass)."""
    for task in sorted({j.task for j in jobs}):
        stale = _stale(rows, "task", task, "task_sha256", task_digest(task))
        if stale:
            raise ValueError(
                f"{results}: {stale} rows of task {task!r} ran another version of"
                f" {task_file(task)} (it changed since; use another --out)"
            )


def _stale(rows: list[dict], key: str, value: str, field: str, digest: str | None) -> int:
    """How many ``ok`` rows with ``row[key] == value`` recorded another ``field`` digest than
    ``digest`` (a row that recorded none passes)."""
    return sum(
        r[key] == value and r["status"] == "ok" and r.get(field, digest) != digest for r in rows
    )


def pending_jobs(jobs: list[Job], rows: list[dict]) -> list[Job]:
    done = {(r["split"], r["task"], r["policy"], r["seed"]) for r in rows if r["status"] == "ok"}
    return [j for j in jobs if j.key() not in done]


def _rewrite_clean(path: Path, rows: list[dict]) -> None:
    """Drop a torn last line before appending to the file."""
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def set_threads(threads: int) -> None:
    """Torch's intra-op threads in this process (the learned policies' inference)."""
    import torch

    torch.set_num_threads(threads)


def worker_start(threads: int) -> tuple[int, str]:
    """What :func:`start_worker` is given: ``threads`` and the task files this process has added
    to the registry (``add_task_file``) by now."""
    return threads, os.environ.get(TASK_FILES_VAR, "")


def start_worker(threads: int, task_files: str) -> None:
    """A worker's start (a pool's process, a Ray task): its torch threads, and the task files the
    parent added to the registry now, not when the fork server or the Ray node started."""
    set_threads(threads)
    os.environ[TASK_FILES_VAR] = task_files


def process_map(workers: int, threads: int = 1) -> MapJobs:
    """A :data:`MapJobs` over ``workers`` worker processes (1: in this process), each with
    ``threads`` torch threads. Workers come from a fork server, not from forking this process:
    a process that has run Ray (or any library with threads of its own) can crash a plain fork."""

    def map_jobs(fn: Callable, jobs: Iterable) -> Iterator:
        if workers <= 1:
            set_threads(threads)
            yield from map(fn, jobs)
            return
        context = multiprocessing.get_context("forkserver")
        with worker_pool(workers, context, start_worker, worker_start(threads)) as pool:
            for future in as_completed([pool.submit(fn, j) for j in jobs]):
                yield future.result()

    return map_jobs


def run_jobs(
    jobs: list[Job],
    results: Path,
    workers: int,
    threads: int = 1,
    map_jobs: MapJobs | None = None,
) -> list[dict]:
    """Run what is not done yet, appending each row as it finishes; returns all rows.

    ``threads``: torch threads per worker (more threads than cores makes every worker slower);
    ``map_jobs``: where the episodes run (default: ``process_map(workers, threads)``).
    """
    rows = read_rows(results)
    check_checkpoints(jobs, rows, results)
    check_tasks(jobs, rows, results)
    _rewrite_clean(results, rows)
    todo = pending_jobs(jobs, rows)
    map_jobs = map_jobs or process_map(workers, threads)
    bar = tqdm(total=len(todo), desc="episodes", unit="ep", smoothing=0.1)
    with bar, results.open("a") as out:  # the bar closed before any error is printed
        for row in map_jobs(run_job, todo):
            out.write(json.dumps(row) + "\n")
            out.flush()
            rows.append(row)
            bar.update()
    return rows
