"""Latency of the play page: a human's step message to the simulated body starting to move.

Starts ``python -m hri_demo.play`` on a free port of 127.0.0.1 (real-time pacing, as a user
runs it), connects over the WebSocket as the page does, and plays ``--episodes`` episodes of
``--task`` (default make_tea; the server is started on the same task): whenever the person is
idle it sends the next step not yet done, and times the message from the moment it is sent to
the server's "started" message (pushed from the physics tick in which the body starts the step:
the round trip, so the body starts sooner than this).
Prints the median and p95 over all steps, split by whether the simulation was paused (the
person deciding) or running (the robot moving) when the message was sent, with the machine's
load beside them.

    python benchmarks/play_latency.py [--policy vilingmmt] [--task make_tea] [--episodes 3]
        [--speed 1]

Needs the play page's optional extra (its server and its WebSocket client, ``websockets``):
``pip install -e '.[play]'``.

Target: median <= 200 ms on 2 cores.
"""

from __future__ import annotations

import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hri_demo.cli.errors import ArgumentParser, counts_or_fail, fail
from hri_demo.tasks.loader import load_tasks

ROOT = Path(__file__).resolve().parent.parent
WAIT_S = 120.0  # the longest any one wait may take
PLAY_EXTRA = "pip install -e '.[play]'"


def connect_or_fail():
    """``websockets``' client ``connect``, or a one-line error naming the extra to install."""
    try:
        import starlette  # noqa: F401 - the server's (python -m hri_demo.play), same extra
        import uvicorn  # noqa: F401
        from websockets.sync.client import connect
    except ImportError as err:
        fail(f"benchmarks/play_latency.py needs {err.name or 'websockets'}: {PLAY_EXTRA}")
    return connect


def start_server(policy: str, task: str, speed: float, out: Path) -> tuple[subprocess.Popen, str]:
    """``python -m hri_demo.play`` serving ``task`` on a free port, and its ``host:port``; the
    server's own ``error:`` line (a policy it refuses) passed on as this command's."""
    cmd = [sys.executable, "-m", "hri_demo.play", "--policy", policy, "--task", task]
    cmd += ["--port", "0"]
    cmd += ["--speed", str(speed), "--out", str(out), "--no-baseline"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if found := re.search(r"http://(127\.0\.0\.1:\d+)/", line):
            return proc, found.group(1)
        if line.startswith("error: "):
            proc.wait(WAIT_S)
            fail(line.removeprefix("error: "))
    proc.kill()
    raise SystemExit("the play server did not start")


def messages(ws, deadline: float):
    """The socket's JSON messages (frames skipped) until ``deadline``."""
    while (left := deadline - time.monotonic()) > 0:
        m = ws.recv(timeout=left)
        if isinstance(m, str):
            yield json.loads(m)


def one_episode(connect, url: str, steps: list[str]) -> list[tuple[bool, float]]:
    """(paused when sent, ms from send to "started") for each step sent in one episode."""
    timings = []
    with connect(f"ws://{url}/ws", open_timeout=WAIT_S) as ws:
        deadline = time.monotonic() + 10 * WAIT_S
        sent_at, paused = None, False
        for m in messages(ws, deadline):
            if m["type"] == "started" and sent_at is not None:
                timings.append((paused, (time.perf_counter() - sent_at) * 1e3))
                sent_at = None
            elif m["type"] == "ended":
                break
            elif m["type"] == "state" and sent_at is None and not m["person_doing"]:
                todo = [s for s in steps if s not in m["done"]]
                if todo and not m["queued"]:
                    paused = m["paused"]
                    sent_at = time.perf_counter()
                    ws.send(json.dumps({"type": "step", "step": todo[0]}))
                    steps = steps[steps.index(todo[0]) + 1 :]
    return timings


def summary(name: str, ms: list[float]) -> str:
    if not ms:
        return f"{name:>8}: no steps"
    return (
        f"{name:>8}: median {statistics.median(ms):6.1f} ms  p95 {np.percentile(ms, 95):6.1f} ms"
        f"  max {max(ms):6.1f} ms  ({len(ms)} steps)"
    )


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", default="vilingmmt")
    ap.add_argument("--task", default="make_tea")
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--speed", type=float, default=1.0, help="the server's --speed (1: real time)")
    args = ap.parse_args(argv)
    counts_or_fail({"--episodes": args.episodes})
    if not 0 <= args.speed <= 100:  # the server's range
        fail(f"--speed: must be >= 0 and <= 100, got {args.speed:g}")
    tasks = load_tasks()
    if args.task not in tasks:
        fail(f"--task: unknown {args.task} (known: {', '.join(tasks)})")
    connect = connect_or_fail()
    steps = [s.id for s in tasks[args.task].steps]
    with tempfile.TemporaryDirectory() as out:
        proc, url = start_server(args.policy, args.task, args.speed, Path(out))
        try:
            timings = [t for _ in range(args.episodes) for t in one_episode(connect, url, steps)]
        finally:
            proc.terminate()
            proc.wait(WAIT_S)
    everything = [ms for _, ms in timings]
    print(f"policy {args.policy}, task {args.task}, {args.episodes} episodes, speed {args.speed:g}")
    print(summary("all", everything))
    print(summary("paused", [ms for p, ms in timings if p]))
    print(summary("running", [ms for p, ms in timings if not p]))
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    median = f"{statistics.median(everything):.1f} ms" if everything else "—"
    print(
        f"median {median} from a step message to the body starting it (target <= 200 ms);"
        f" {os.cpu_count()} cores, load average {load}"
    )


if __name__ == "__main__":
    main()
