"""One-line errors for the command-line entry points (no tracebacks, no usage blocks).

Every entry point imports this module before anything else of the package (pybullet's
build-time banner is held back by ``hri_demo/sim/__init__.py``: an error must be the only line on
stderr). It imports neither torch nor the policies, so that ``tasks``, ``--help`` and a refused
flag answer at once; the readers of checkpoints and evaluation folders are in
:mod:`hri_demo.cli.loading`. Imported by ``python -m hri_demo.X``, it also ends the process with
one line if Ctrl-C or SIGTERM comes while the rest is still being imported.
"""

from __future__ import annotations

import argparse
import difflib
import functools
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from hri_demo.vocab.errors import reason


def fail(message: str, code: int = 2) -> NoReturn:
    print(f"error: {' '.join(str(message).split())}", file=sys.stderr)
    raise SystemExit(code)


#: the second half of the interrupt line of a command that resumes (``interruptible``)
RESUMES = "what was finished is kept; the same command goes on from there"


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is (as Ctrl-C raises ``KeyboardInterrupt``)."""


def _terminated(signum, frame) -> NoReturn:
    raise Terminated


def _starting(signum, frame) -> NoReturn:
    """Ctrl-C or SIGTERM before the command's ``main`` runs (torch takes seconds to import)."""
    name = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C"
    print(f"error: interrupted ({name}) while starting: nothing was done", file=sys.stderr)
    sys.stderr.flush()
    os._exit(128 + signum)  # nothing is open yet, and an import half done must not go on


def _guard_the_start() -> None:
    """Ends a ``python -m hri_demo.X`` process interrupted while it imports with one line, not
    a traceback from inside an import; ``interruptible`` takes over once ``main`` runs. A signal
    the process was started ignoring (``nohup``, a background job) stays ignored."""
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    if spec is None or not spec.name.startswith("hri_demo."):
        return
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _starting)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _starting)


_guard_the_start()


def interruptible(kept: str | None = None) -> Callable:
    """Decorates a command's ``main(argv)``: Ctrl-C (SIGINT) or SIGTERM end it with one line,
    ``error: interrupted`` and ``kept`` (what stays and how to go on), exit code 130 or 143,
    never a traceback; output cut short by a closed pipe (``| head``) ends quietly, exit code 141.
    SIGTERM is raised like Ctrl-C, so the command's ``with`` blocks stop its
    workers (``hri_demo.vocab.processes``) and close its files before it ends."""

    def wrap(main: Callable) -> Callable:
        @functools.wraps(main)
        def run(argv=None):
            main_thread = threading.current_thread() is threading.main_thread()
            before = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
            if before is _starting:
                before = signal.SIG_DFL
            if main_thread and signal.getsignal(signal.SIGINT) is _starting:
                signal.signal(signal.SIGINT, signal.default_int_handler)
            try:
                return main(argv)
            except KeyboardInterrupt as err:
                signal_name, code = (
                    ("SIGTERM", 143) if isinstance(err, Terminated) else ("Ctrl-C", 130)
                )
                fail(f"interrupted ({signal_name})" + (f": {kept}" if kept else ""), code)
            except BrokenPipeError:  # stdout closed early (`| head`): stop quietly, as cat does
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                raise SystemExit(141) from None
            finally:
                if main_thread:
                    signal.signal(signal.SIGTERM, before)

        return run

    return wrap


class ArgumentParser(argparse.ArgumentParser):
    """argparse with its errors as one line naming the flag (``--help`` still shows usage).

    A flag is taken whole, never by its start: ``evaluate --task X`` is refused with "did you
    mean --tasks?", not run as ``--tasks X``."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        unknown = "unrecognized arguments: "
        if message.startswith(unknown):
            flags = [a.split("=")[0] for a in message[len(unknown) :].split() if a[:2] == "--"]
            known = [o for o in self._option_string_actions if o.startswith("--")]
            near = difflib.get_close_matches(flags[0], known, n=1) if flags else []
            if near:
                message += f" (did you mean {near[0]}?)"
        fail(message)

    def parse_args(self, args=None, namespace=None):
        """Also refuses an argument holding a NUL character (no path or name can; a shell
        never passes one, but ``main(argv)`` may be called with anything)."""
        for arg in sys.argv[1:] if args is None else args:
            if "\x00" in str(arg):
                fail(f"argument {str(arg)[:40]!r}: holds a NUL character")
        return super().parse_args(args, namespace)


def warn(message: str) -> None:
    """One warning line on stderr: the command goes on."""
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def counts_or_fail(counts: dict[str, int], low: int = 1) -> None:
    """A one-line error naming the first flag of ``counts`` (flag -> value) under ``low``."""
    for flag, value in counts.items():
        if value < low:
            fail(f"{flag}: must be >= {low}, got {value}")


def folder_or_fail(folder: Path, flag: str) -> Path:
    """``folder`` created if need be and shown writable (a file is made in it and removed), or a
    one-line error naming ``flag``: call it after every other argument is checked and before
    any work, so that nothing is computed and then lost, and a bad argument leaves nothing."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        fail(f"{flag} {folder}: exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        fail(f"{flag} {folder}: cannot write there ({err.strerror or reason(err)})")
    return folder


def file_or_fail(path: Path, flag: str) -> Path:
    """``path`` shown to be a file that can be written (its folder via :func:`folder_or_fail`;
    the file itself is not created), or a one-line error naming ``flag``."""
    path = Path(path)
    if path.is_dir():
        fail(f"{flag} {path}: is a folder; name a file in it, e.g. {path / 'describe.json'}")
    if path.exists() and not os.access(path, os.W_OK):
        fail(f"{flag} {path}: the file cannot be written")
    folder_or_fail(path.parent, flag)
    return path
