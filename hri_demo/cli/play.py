"""``python -m hri_demo.play``: play the person yourself in a web page while the robot helps.

Serves one page (``play.html``, no network, no build step) and a WebSocket on 127.0.0.1 unless
``--host`` says otherwise. Each open tab is one episode in its own world; closing the tab ends
the episode, which is scored and saved (episode.json, timeline.txt, video.webm) under
``runs/play/``. ``--replay runs/play/X/episode.json --policy P`` replays a saved session's human
steps and sentences with another policy and prints the paired comparison.
"""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import re
import socket
import sys
import threading
import time
from contextlib import asynccontextmanager
from pathlib import Path
from urllib.parse import urlsplit

import torch

from hri_demo.cli.errors import ArgumentParser, fail, interruptible
from hri_demo.cli.run import add_seed_flags, resolve_seed
from hri_demo.cli.tasks import resolve_task, scan_or_fail
from hri_demo.harness.play import PlayOptions, PlaySession, SessionFileError, replay
from hri_demo.harness.timeline import format_summary
from hri_demo.policies.options import UnknownPolicyError
from hri_demo.policies.registry import DEFAULT_POLICY, make_policy, policy_names
from hri_demo.scoring.splits import SPLITS
from hri_demo.vocab.errors import HriError, reason
from hri_demo.vocab.paths import RUNS_DIR

try:  # the optional extra "play"
    import uvicorn
    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.responses import HTMLResponse
    from starlette.routing import Route, WebSocketRoute
    from starlette.websockets import WebSocket

    MISSING = None
except ImportError as err:
    MISSING = err.name

PAGE = Path(__file__).with_name("play.html")
MAX_SESSIONS = 4  # episodes running at once (each is a world and a policy; 2 cores)
MAX_WS_BYTES = 1 << 20  # a larger WebSocket message closes the socket; the session still saves
FRAMES_QUEUED = 4  # camera frames waiting for a slow page before newer ones replace them
SHUTDOWN_WAIT_S = 120.0  # how long stopping the server waits for open episodes to be saved


class SessionLimitError(HriError):
    """More tabs than :data:`MAX_SESSIONS` are open."""


class Sessions:
    """The server's running episodes, each a :class:`PlaySession` on its own thread."""

    def __init__(self, options: PlayOptions, root: Path) -> None:
        self.options, self.root = options, Path(root)
        self.running: list[tuple[PlaySession, threading.Thread]] = []
        self.count = 0
        self._lock = threading.Lock()

    def open(self, emit) -> PlaySession:
        o = self.options
        with self._lock:
            self.running = [(s, t) for s, t in self.running if t.is_alive()]
            if len(self.running) >= MAX_SESSIONS:
                raise SessionLimitError(f"{MAX_SESSIONS} episodes are open already: close a tab")
            self.count += 1
            n = self.count
        name = re.sub(r"[^\w.-]", "_", f"{o.task}-{o.policy}-s{o.seed}")
        out = self.root / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}-{n}"
        session = PlaySession(o, out, emit)
        thread = threading.Thread(target=_play, args=(session,), name=f"play-{n}", daemon=True)
        with self._lock:
            self.running.append((session, thread))
        thread.start()
        return session

    def close_all(self, timeout: float = SHUTDOWN_WAIT_S) -> None:
        """End every open episode and wait (up to ``timeout`` s in all) for it to be saved."""
        with self._lock:
            running = list(self.running)
        for session, _ in running:
            session.close()
        deadline = time.monotonic() + timeout
        for _, thread in running:
            thread.join(max(0.0, deadline - time.monotonic()))


def _play(session: PlaySession) -> None:
    try:
        record = session.run()
        print(f"saved {session.out / 'episode.json'} ({session.ended_by})", flush=True)
        del record
    except Exception as err:  # noqa: BLE001 - one session's failure must not stop the server
        message = f"the episode stopped: {reason(err)}"
        print(f"error: {session.out}: {message}", file=sys.stderr, flush=True)
        session.emit({"type": "error", "message": message})


def same_origin(headers) -> bool:
    """Whether a WebSocket handshake comes from this server's own page (or from no page):
    another site open in the browser may not drive the person."""
    origin = headers.get("origin")
    return origin is None or urlsplit(origin).netloc == headers.get("host")


def make_app(options: PlayOptions, root: Path) -> Starlette:
    """The page at ``/`` and the episode socket at ``/ws``."""
    sessions = Sessions(options, root)
    page = PAGE.read_text(encoding="utf-8")

    async def index(request):
        return HTMLResponse(page)

    async def episode(ws: WebSocket):
        if not same_origin(ws.headers):
            await ws.close(code=1008)
            return
        await ws.accept()
        outbox: asyncio.Queue = asyncio.Queue()
        emit = _emitter(asyncio.get_running_loop(), outbox)
        try:
            session = await run_in_threadpool(sessions.open, emit)
        except (HriError, ValueError) as err:
            await ws.send_json({"type": "error", "message": str(err)})
            await ws.close()
            return
        sender = asyncio.create_task(_send(ws, outbox))
        try:
            await _receive(ws, session, outbox)
        finally:
            session.close()
            sender.cancel()

    @asynccontextmanager
    async def lifespan(app):
        yield
        await run_in_threadpool(sessions.close_all)

    routes = [Route("/", index), WebSocketRoute("/ws", episode)]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.sessions = sessions
    return app


def _emitter(loop: asyncio.AbstractEventLoop, outbox: asyncio.Queue):
    """A thread-safe ``emit`` for a session: hands its messages to the socket's event loop."""

    def offer(message) -> None:
        if isinstance(message, bytes) and outbox.qsize() >= FRAMES_QUEUED:
            return  # the page is behind: drop this frame, a newer one follows
        outbox.put_nowait(message)

    def emit(message) -> None:
        try:
            loop.call_soon_threadsafe(offer, message)
        except RuntimeError:  # the server has stopped; the session still saves its episode
            pass

    return emit


async def _receive(ws: WebSocket, session: PlaySession, outbox: asyncio.Queue) -> None:
    while True:
        message = await ws.receive()
        if message["type"] == "websocket.disconnect":
            return
        raw = message.get("text")
        error = session.submit(raw if raw is not None else message.get("bytes"))
        if error:
            outbox.put_nowait({"type": "error", "message": error})


async def _send(ws: WebSocket, outbox: asyncio.Queue) -> None:
    try:
        while True:
            message = await outbox.get()
            if isinstance(message, bytes):
                await ws.send_bytes(message)
            else:
                await ws.send_json(message)
    except Exception:  # noqa: BLE001 - the tab has gone; its session is closed by the receiver
        return


# --- command line -------------------------------------------------------------------------------
def parse_args(argv, task_names) -> argparse.Namespace:
    ap = ArgumentParser(prog="python -m hri_demo.play", description=__doc__)
    ap.add_argument(
        "--task",
        default="make_tea",
        metavar="TASK",
        help="one of: " + ", ".join(task_names) + "; or the path of a task file anywhere"
        " (default make_tea)",
    )
    ap.add_argument(
        "--policy",
        default=DEFAULT_POLICY,
        metavar="POLICY",
        help="one of: " + ", ".join(policy_names()) + f" (default {DEFAULT_POLICY})",
    )
    add_seed_flags(ap)
    ap.add_argument(
        "--split",
        choices=list(SPLITS),
        default="test",
        help="paraphrases, layouts and looks (default test)",
    )
    ap.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1: this machine only)",
    )
    ap.add_argument("--port", type=int, default=8000, help="port (default 8000; 0: any free one)")
    ap.add_argument(
        "--out",
        type=Path,
        default=RUNS_DIR / "play",
        help="folder the episodes are saved under (default runs/play)",
    )
    ap.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="simulated seconds per second while the simulation runs (default 1: "
        "real time; 0: as fast as it goes)",
    )
    ap.add_argument(
        "--no-baseline", action="store_true", help="skip the person-alone run (no speedup)"
    )
    ap.add_argument(
        "--replay",
        type=Path,
        metavar="EPISODE_JSON",
        help="replay a saved session's human steps with --policy instead of serving",
    )
    args = ap.parse_args(argv)
    if args.policy not in policy_names() and not args.policy.startswith("vilingmmt"):
        ap.error(
            f"argument --policy: invalid choice: {args.policy!r} "
            f"(choose from {', '.join(policy_names())})"
        )
    resolve_seed(ap, args)
    if not 0 <= args.port <= 65535:
        ap.error("argument --port: must be in 0..65535")
    if not 0 <= args.speed <= 100:
        ap.error("argument --speed: must be >= 0 and <= 100")
    return args


def _listen(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
        sock.listen(64)
    except (OSError, OverflowError) as err:
        sock.close()
        fail(f"--host {host} --port {port}: cannot listen there ({getattr(err, 'strerror', err)})")
    return sock


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def serve(args, options: PlayOptions) -> int:
    if MISSING:
        fail(
            f"the web page needs the 'play' extra ({MISSING} is missing): "
            "pip install 'hri_demo[play]'"
        )
    sock = _listen(args.host, args.port)
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    print(
        f"play {options.task} with the {options.policy} policy: open http://{shown}:{port}/"
        f"  (episodes saved under {args.out}; Ctrl-C stops)",
        flush=True,
    )
    if not _is_loopback(host):
        print(f"warning: listening on {host}: other machines can reach this page", flush=True)
    config = uvicorn.Config(
        make_app(options, args.out), log_level="warning", ws_max_size=MAX_WS_BYTES, lifespan="on"
    )
    try:
        uvicorn.Server(config).run(sockets=[sock])  # open episodes are saved as it stops
    except KeyboardInterrupt:  # uvicorn re-raises the Ctrl-C it has handled
        pass
    print("stopped", flush=True)
    return 0


def replay_and_compare(args) -> int:
    policy = re.sub(r"[^\w.-]", "_", args.policy)
    out = args.out / f"{args.replay.parent.name}-replay-{policy}"
    try:
        original, record = replay(args.replay, args.policy, out, baseline=not args.no_baseline)
    except SessionFileError as err:
        fail(f"--replay: {err}")
    print(
        "\n".join(
            [
                "the human session:",
                *format_summary(original),
                "",
                f"replayed with {args.policy}:",
                *format_summary(record),
                "",
            ]
        )
    )
    for line in paired_lines(original, record):
        print(line)
    print(f"wrote {out / 'episode.json'}")
    return 0


def paired_lines(a: dict, b: dict) -> list[str]:
    """The paired comparison of a session and its replay, one line per measure."""

    def num(v):
        return "—" if v is None else f"{v:.3f}" if isinstance(v, float) else str(v)

    rows = [
        ("completed", a["completed"], b["completed"]),
        ("completion time, s", a["completion_time_s"], b["completion_time_s"]),
        ("correct interventions", a["counts"]["correct"], b["counts"]["correct"]),
        ("interventions", a["counts"]["interventions"], b["counts"]["interventions"]),
        ("F1", a["metrics"]["f1"], b["metrics"]["f1"]),
        ("speedup", a["metrics"]["speedup"], b["metrics"]["speedup"]),
    ]
    head = f"{'':<24}{a['policy']:>14}{b['policy']:>14}"
    return [head, *(f"{name:<24}{num(x):>14}{num(y):>14}" for name, x, y in rows)]


@interruptible()
def main(argv=None) -> int:
    scan = scan_or_fail()
    args = parse_args(argv, list(scan.tasks))
    args.task = resolve_task(args.task, scan, "--task")
    try:
        make_policy(args.policy)
    except UnknownPolicyError as err:
        fail(f"--policy: {err}")
    torch.set_num_threads(1)  # a policy per open tab, on a machine of few cores
    if args.replay:
        return replay_and_compare(args)
    options = PlayOptions(
        task=args.task,
        policy=args.policy,
        seed=args.seed,
        split=args.split,
        speed=args.speed,
        baseline=not args.no_baseline,
    )
    return serve(args, options)


if __name__ == "__main__":
    sys.exit(main())
