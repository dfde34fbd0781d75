"""Evaluation throughput: episodes per minute on the process backend (1 and 2 workers) and on
Ray, side by side: a local Ray of 2 CPUs started and shut down inside the timing (as ``evaluate
--backend ray`` does), then one started beforehand (its start timed apart), as a cluster is.

Runs the same small evaluation (``--tasks``, oracle and none, ``--seeds``) into fresh folders,
once per backend, in this process's run; the machine's load average is printed beside. Ray is
the optional extra ``pip install -e '.[ray]'`` (``--backends process`` runs without it).

    python benchmarks/eval_throughput.py [--tasks make_tea,pour_juice] [--seeds 0-1]
        [--backends process,ray]
"""

from __future__ import annotations

import logging
import os
import tempfile
import time
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail
from hri_demo.cli.evaluate import parse_list, parse_seeds
from hri_demo.cli.tasks import resolve_tasks, scan_or_fail
from hri_demo.harness.batch import Job, process_map, run_jobs
from hri_demo.harness.ray_backend import RAY_EXTRA, RayMissingError, import_ray, ray_map


def rate(jobs, workers: int, map_jobs) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rows = run_jobs(jobs, Path(tmp) / "results.jsonl", workers, map_jobs=map_jobs)
        minutes = (time.perf_counter() - t0) / 60
    assert all(r["status"] == "ok" for r in rows)
    return len(rows) / minutes


def ray_started(jobs) -> float:
    """Episodes/min on a local Ray started before the timing (its start printed apart)."""
    ray = import_ray()
    t0 = time.perf_counter()
    ray.init(
        num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING
    )
    start = time.perf_counter() - t0
    try:
        per_minute = rate(jobs, 2, ray_map(cpus=2))
    finally:
        ray.shutdown()
    print(
        f"ray, 2 CPUs (started before, in {start:.1f} s): {per_minute:.1f} episodes/min"
        f" (load average {os.getloadavg()[0]:.2f})"
    )
    return per_minute


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default="make_tea,pour_juice", help="comma-separated tasks")
    ap.add_argument("--seeds", default="0-1", help="episode indices of the test split, e.g. 0-1")
    ap.add_argument("--backends", default="process,ray", help="process, ray or process,ray")
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    tasks = resolve_tasks(args.tasks, scan_or_fail(), "--tasks")
    args.backends = parse_list(args.backends, ["process", "ray"], "--backends")
    if "ray" in args.backends:
        try:
            import_ray()
        except RayMissingError:
            fail(f"--backends ray: needs Ray: {RAY_EXTRA} (or --backends process)")
    jobs = [Job(t, p, "test", i) for t in tasks for i in seeds for p in ("oracle", "none")]
    runs = {}
    if "process" in args.backends:
        runs["process, 1 worker"] = (1, process_map(1))
        runs["process, 2 workers"] = (2, process_map(2))
    if "ray" in args.backends:
        runs["ray, 2 CPUs (start included)"] = (2, ray_map(cpus=2))
    rates = {}
    for label, (workers, map_jobs) in runs.items():
        rates[label] = rate(jobs, workers, map_jobs)
        print(f"{label}: {rates[label]:.1f} episodes/min (load average {os.getloadavg()[0]:.2f})")
    if "ray" in args.backends:
        rates["ray, 2 CPUs (started before)"] = ray_started(jobs)
    first = next(iter(rates.values()))
    print(
        f"{len(jobs)} episodes, {os.cpu_count()} cores: "
        + ", ".join(f"{label} {r:.1f}/min (x{r / first:.2f})" for label, r in rates.items())
    )


if __name__ == "__main__":
    main()
