"""Ctrl-C and SIGTERM end a command with one line and take its workers with it.

A terminal's Ctrl-C sends SIGINT to every process of the command; ``kill PID`` sends SIGTERM to
the command alone, and its worker processes once went on writing episodes into the output folder
after it had gone. Real processes here, in a session of their own, signalled as those two are.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from hri_demo.cli.errors import RESUMES, Terminated, interruptible

ROOT = Path(__file__).resolve().parent.parent


def _start(argv: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, *argv],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal gives a command
    )


def _wait_for(done, proc: subprocess.Popen, seconds: float = 120) -> None:
    end = time.monotonic() + seconds
    while not done():
        assert proc.poll() is None, f"ended before the signal: {proc.stderr.read()}"
        assert time.monotonic() < end, "the command did not get going"
        time.sleep(0.2)


def _pgrep(which: str, pid: int) -> list[str]:
    """The pids ``pgrep`` finds: ``-g`` in process group ``pid``, ``-P`` children of ``pid``."""
    found = subprocess.run(["pgrep", which, str(pid)], capture_output=True, text=True)
    return found.stdout.split()


def _interrupt(proc: subprocess.Popen, how: str) -> tuple[str, int]:
    """Signals ``proc`` as a user does (``how``: "ctrl-c" its whole group, "term" it alone);
    returns the signal's name in the command's line and the exit code it must end with."""
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
        return "Ctrl-C", 130
    proc.send_signal(signal.SIGTERM)
    return "SIGTERM", 143


def _signal_and_check(proc: subprocess.Popen, how: str, kept: str | None) -> None:
    """Signals ``proc`` (:func:`_interrupt`) and checks the end: exit code, one line on stderr
    after the progress bar, no process of the group left."""
    name, code = _interrupt(proc, how)
    try:
        _, err = proc.communicate(timeout=60)
        end = time.monotonic() + 10  # multiprocessing's fork server and resource tracker end
        while _pgrep("-g", proc.pid) and time.monotonic() < end:  # when they see the command gone
            time.sleep(0.2)
    finally:
        left = _pgrep("-g", proc.pid)
        for pid in left:  # never leave one behind, whatever the test finds
            os.kill(int(pid), signal.SIGKILL)
    assert proc.returncode == code, err
    assert "Traceback" not in err, err
    last = err.replace("\r", "\n").strip().splitlines()[-1]
    assert last == f"error: interrupted ({name})" + (f": {kept}" if kept else "")
    assert not left, f"workers left running: {left}"


def test_sigterm_stops_generate_datas_workers_and_they_write_no_more(tmp_path):
    folder = tmp_path / "val" / "episodes"
    argv = ["-m", "hri_demo.generate_data", "--split", "val", "--episodes", "12"]
    proc = _start([*argv, "--workers", "2", "--out", str(tmp_path)])
    _wait_for(lambda: any(folder.glob("*.json")), proc)
    _signal_and_check(proc, "term", RESUMES)
    written = sorted(folder.glob("*.json"))
    time.sleep(3)  # a worker left running would finish its episode meanwhile
    assert sorted(folder.glob("*.json")) == written and len(written) < 12


def test_ctrl_c_stops_evaluates_workers_quietly_and_keeps_its_rows(tmp_path):
    """The workers get the Ctrl-C too: they ignore it (no traceback each), the command ends them."""
    results = tmp_path / "results.jsonl"
    argv = ["-m", "hri_demo.evaluate", "--tasks", "make_tea", "--policies", "oracle"]
    argv += ["--seeds", "0-9", "--split", "val", "--workers", "2", "--out", str(tmp_path)]
    proc = _start(argv)
    _wait_for(lambda: results.exists() and results.read_text().count("\n") >= 1, proc)
    _signal_and_check(proc, "ctrl-c", RESUMES)
    rows = results.read_text()
    time.sleep(3)
    assert results.read_text() == rows and 1 <= rows.count("\n") < 20  # 10 seeds x (oracle, none)


def _catches_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler of its own for SIGTERM (``SigCgt`` in /proc)."""
    status = Path(f"/proc/{pid}/status").read_text()
    caught = int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("SigCgt")), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
@pytest.mark.parametrize("how", ["ctrl-c", "term"])
def test_an_interrupt_while_the_command_imports_is_one_line(tmp_path, how):
    """Torch takes seconds to import: a Ctrl-C then once printed a traceback from inside it."""
    argv = ["-m", "hri_demo.run", "--task", "make_tea", "--no-video", "--out", str(tmp_path)]
    proc = _start(argv)
    _wait_for(lambda: _catches_sigterm(proc.pid), proc, seconds=30)  # hri_demo.cli.errors is in
    name, code = _interrupt(proc, how)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert err == f"error: interrupted ({name}) while starting: nothing was done\n"
    assert not list(tmp_path.iterdir())


def test_training_members_processes_end_with_the_command():
    """``train``'s members side by side (``in_processes``) are terminated, not left training."""
    program = textwrap.dedent(
        """
        import time
        from hri_demo.cli.errors import interruptible
        from hri_demo.training.train import in_processes

        @interruptible("kept")
        def main(argv=None):
            in_processes([(time.sleep, (120,)), (time.sleep, (120,))])

        main()
        """
    )
    proc = _start(["-c", program])
    _wait_for(lambda: len(_pgrep("-P", proc.pid)) == 2, proc, seconds=60)  # both members started
    _signal_and_check(proc, "term", "kept")


@pytest.mark.parametrize(
    ("raised", "code", "line"),
    [
        (KeyboardInterrupt, 130, "error: interrupted (Ctrl-C): kept"),
        (Terminated, 143, "error: interrupted (SIGTERM): kept"),
    ],
)
def test_interruptible_turns_an_interrupt_into_one_line(raised, code, line, capsys):
    before = signal.getsignal(signal.SIGTERM)

    @interruptible("kept")
    def main(argv=None):
        assert signal.getsignal(signal.SIGTERM) is not before  # SIGTERM raises while it runs
        raise raised

    with pytest.raises(SystemExit) as ended:
        main([])
    assert ended.value.code == code
    assert capsys.readouterr().err.splitlines() == [line]
    assert signal.getsignal(signal.SIGTERM) is before


def test_interruptible_passes_the_result_and_other_errors_through():
    assert interruptible()(lambda argv=None: 7)() == 7
    with pytest.raises(ValueError):
        interruptible()(lambda argv=None: int("x"))()
