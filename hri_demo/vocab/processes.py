"""Worker processes that end with the command that started them.

On Ctrl-C a terminal sends SIGINT to every process of the command; ``kill PID`` or a scheduler
sends SIGTERM to the command alone. Either way the command stops its workers and ends with one
line (``hri_demo.cli.errors.interruptible``): workers ignore SIGINT (:func:`ignore_interrupt`,
so none prints a traceback of its own) and the command terminates them, not waiting for the
episodes they hold (:func:`worker_pool`, :func:`stop_processes`), so none goes on writing into
the output folder after the command has ended.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager


def ignore_interrupt() -> None:
    """A worker's first step: SIGINT left to the command that started it, SIGTERM ends it
    (the default action: a worker holds nothing the command does not write itself)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def stop_processes(processes: Iterable) -> None:
    """SIGTERM to each still running ``multiprocessing.Process`` of ``processes``, then wait
    (one never started is left alone)."""
    processes = [proc for proc in processes if proc.pid is not None]
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join()


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """``pool`` shut down now: queued calls cancelled and running workers terminated (Python
    3.14's ``terminate_workers``; before it, the executor's own process table)."""
    terminate = getattr(pool, "terminate_workers", None)
    if terminate is not None:
        terminate()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    stop_processes(processes)


@contextmanager
def worker_pool(
    workers: int, context=None, initializer: Callable | None = None, initargs: tuple = ()
) -> Iterator[ProcessPoolExecutor]:
    """A ``ProcessPoolExecutor`` of ``workers`` processes whose workers ignore SIGINT, then run
    ``initializer(*initargs)``; left by an exception (an interrupt included) its workers are
    terminated at once, not awaited."""
    start = _Started(initializer)
    pool = ProcessPoolExecutor(workers, context, initializer=start, initargs=initargs)
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


class _Started:
    """:func:`ignore_interrupt`, then ``fn(*args)`` if given (picklable, for any start method)."""

    def __init__(self, fn: Callable | None) -> None:
        self.fn = fn

    def __call__(self, *args) -> None:
        ignore_interrupt()
        if self.fn is not None:
            self.fn(*args)
