"""Episodes as Ray tasks: ``evaluate`` and ``generate_data`` on a cluster (``--backend ray``).

:func:`ray_map` is a :data:`hri_demo.harness.batch.MapJobs`, like the process pool's: each job
becomes a Ray task of one CPU, and results come back as they finish, so the results file, resume,
error rows and the progress bar are those of :func:`hri_demo.harness.batch.run_jobs`. Jobs name
their policy (a learned one by checkpoint path), never carry a model: a Ray worker imports the
package afresh and loads a learned policy once, into its module-level cache
(:func:`hri_demo.harness.batch.policy_for`), for all the episodes it runs.

By default the map starts a local Ray with ``cpus`` CPUs (``--workers``) and no dashboard, and
shuts it down when done; with ``address`` it joins that cluster (``"auto"``, ``"HOST:PORT"`` or
``"ray://HOST:10001"``), whose nodes must have this package installed and the task and checkpoint
files at the same paths. Each task carries the task files this process added to its registry
(``--tasks FILE``, :data:`hri_demo.tasks.loader.TASK_FILES_VAR`): a worker started before
they were added, or by another machine, would not know their tasks. A ``HOST:PORT`` where
nothing accepts a connection is one error within ``REACH_TIMEOUT_S`` (:func:`check_reachable`),
before Ray starts retrying it. Ray is an optional extra: ``pip install -e '.[ray]'``.
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Callable, Iterable, Iterator
from urllib.parse import urlsplit

from hri_demo.harness.batch import MapJobs, start_worker, worker_start
from hri_demo.vocab.errors import HriError, reason

RAY_EXTRA = "pip install -e '.[ray]'"
REACH_TIMEOUT_S = 5.0  # how long the probe of a HOST:PORT address waits for an answer


class RayMissingError(HriError):
    """``--backend ray`` without Ray installed."""


class RayStartError(HriError):
    """Ray did not start, or the cluster at ``--address`` could not be joined."""


def import_ray():
    """The ``ray`` module, or :class:`RayMissingError` naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise RayMissingError(f"--backend ray needs Ray: {RAY_EXTRA}") from None
    return ray


def check_reachable(address: str, timeout: float = REACH_TIMEOUT_S) -> None:
    """:class:`RayStartError` unless something accepts a TCP connection at ``address``
    (``HOST:PORT`` or ``ray://HOST:PORT``) within ``timeout`` s (the host name's lookup comes
    before it): Ray itself retries a cluster that is not there for minutes, printing as it goes,
    before it gives up."""
    parts = urlsplit("//" + address.removeprefix("ray://"))
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout):
            pass
    except OSError as err:  # refused, unknown host, unreachable, timed out
        message = f"--address {address}: nothing answers there ({reason(err)})"
        raise RayStartError(message) from None


def in_worker(fn: Callable, job, start: tuple[int, str]):
    """One job in a Ray worker, started as a pool's worker is (:func:`start_worker`: its torch
    threads, Ray giving the task one CPU, and the caller's added task files)."""
    start_worker(*start)
    return fn(job)


def ray_map(address: str | None = None, cpus: int = 2, threads: int = 1) -> MapJobs:
    """A :data:`MapJobs` over Ray tasks of one CPU each, on a local Ray of ``cpus`` CPUs started
    for the map (``address`` None) or on the cluster at ``address``; Ray already initialised in
    this process (a test's, a notebook's) is used as it is and left running. A cluster's
    ``address`` is probed here, before the map is used (:class:`RayStartError` when nothing
    answers), so a caller learns it before it begins any work."""
    ray = import_ray()
    joining = address not in (None, "local")  # "local": a new local Ray of cpus CPUs, as None
    if joining and address != "auto" and not ray.is_initialized():
        check_reachable(address)

    def map_jobs(fn: Callable, jobs: Iterable) -> Iterator:
        jobs = list(jobs)
        if not jobs:
            return
        started = not ray.is_initialized()
        if started:
            try:
                ray.init(
                    address=address,
                    num_cpus=None if joining else cpus,
                    include_dashboard=False,
                    log_to_driver=False,  # (every worker would echo pybullet's banner)
                    logging_level=logging.WARNING,
                )
            except (OSError, RuntimeError, ValueError) as err:  # refused, unknown host, timeout
                what = "--backend ray: Ray did not start"
                if joining:
                    what = f"--address {address}: cannot join that Ray cluster"
                raise RayStartError(f"{what} ({reason(err)})") from None
        pending: list = []
        try:
            task = ray.remote(num_cpus=1)(in_worker)
            start = worker_start(threads)
            pending = [task.remote(fn, job, start) for job in jobs]
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                yield ray.get(done[0])
        except BaseException:  # interrupted or left early: a cluster would run the rest for none
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        finally:
            if started:
                ray.shutdown()

    return map_jobs
