"""Playing the person yourself: the human-driven episode, its messages, the server and the page.

The browser test needs Playwright's Python client and the distribution's chromium
(``pip install playwright``, ``apt-get install -y chromium``); it is skipped, with the reason,
where either is missing. Set ``HRI_PLAY_SCREENSHOT=docs/play.png`` to keep its still of the page.
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import pytest
from helpers import CHROMIUM, CHROMIUM_ARGS, stop, write_renamed

from hri_demo.cli import play as play_cli
from hri_demo.cli.play import main as play_main
from hri_demo.cli.play import parse_args, same_origin
from hri_demo.harness.play import (
    MAX_MESSAGE_CHARS,
    PlayMessageError,
    PlayOptions,
    PlaySession,
    SessionFileError,
    command_from,
    parse_message,
    read_session,
    replay,
)
from hri_demo.policies.registry import learned_policies
from hri_demo.scoring.outcomes import Counts
from hri_demo.tasks.loader import TASK_FILES_VAR, load_tasks

ROOT = Path(__file__).resolve().parent.parent
WAIT_S = 120.0  # the longest any one wait for the simulation may take
TEA = load_tasks()["make_tea"]
TEA_OBJECTS = (*TEA.objects, *TEA.distractors)


# --- driving a session without a server ---------------------------------------------------------
class Driver:
    """A session on its own thread, with the messages it emits read in order."""

    def __init__(self, out: Path, **options) -> None:
        self.messages: queue.Queue = queue.Queue()
        options = {"policy": "oracle", "speed": 0.0, "baseline": False, **options}
        self.session = PlaySession(PlayOptions(**options), out, self.messages.put)
        self.record = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        self.record = self.session.run()

    def next(self, kind: str) -> dict:
        """The next emitted message of ``kind`` ("paused": a state in which the person decides,
        or the end)."""
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            m = self.messages.get(timeout=WAIT_S)
            if isinstance(m, bytes):
                continue
            if kind == "paused" and (m["type"] == "ended" or m["type"] == "state" and m["paused"]):
                return m
            if m["type"] == kind:
                return m
        raise AssertionError(f"no {kind} message within {WAIT_S} s")

    def send(self, **message) -> None:
        assert self.session.submit(json.dumps(message)) is None

    def finish(self) -> dict:
        self.thread.join(WAIT_S)
        assert not self.thread.is_alive()
        return self.record


def play_tea(driver: Driver, said: dict[str, str]) -> dict:
    """Do make_tea's steps in order, as the page's buttons would, saying ``said[step]`` first."""
    state = driver.next("paused")
    for step in TEA.steps:
        if state["type"] == "ended":
            break
        if step.id in state["done"]:
            continue
        if step.id in said:
            driver.send(type="say", text=said[step.id])
        driver.send(type="step", step=step.id)
        state = driver.next("paused")
    return driver.finish()


@pytest.fixture(scope="module")
def tea_session(tmp_path_factory):
    """make_tea played step by step with the oracle helping, and its record."""
    out = tmp_path_factory.mktemp("play") / "tea"
    said = {"boil_water": "I'll boil some water.", "get_teabag": "I feel like a cup of tea."}
    return out, play_tea(Driver(out), said)


def test_a_human_session_is_completed_scored_and_saved_like_any_episode(tea_session):
    out, record = tea_session
    saved = json.loads((out / "episode.json").read_text())
    assert saved == json.loads(json.dumps(record))
    assert record["completed"] and record["person"] == "human"
    outcomes = [iv["outcome"] for iv in record["interventions"]]
    assert outcomes and set(outcomes) == {"correct"}
    assert record["counts"]["helped"] == record["counts"]["correct"] == len(outcomes)
    assert [c["type"] for c in record["human"]["commands"]].count("say") == 2
    timeline = (out / "timeline.txt").read_text()
    assert 'says "I\'ll boil some water."' in timeline
    assert "is done by the robot" in timeline
    assert (out / "video.webm").stat().st_size > 0


def test_the_robot_hears_the_humans_sentences_as_it_hears_the_scripted_persons(tea_session):
    _, record = tea_session
    heard = [c for c in record["captions"] if "tea" in c["intent"]]
    assert heard, "the scene's intent never became known"
    steps = {s["step"]: s for s in record["steps"]}
    assert steps["boil_water"]["done_by"] == "person"
    assert any(s["done_by"] == "robot" for s in record["steps"])


def test_the_learned_policy_helps_a_human_as_it_helps_the_scripted_person(tmp_path):
    if "vilingmmt" not in learned_policies():
        pytest.skip("policies/vilingmmt.pt is not there")
    said = {"boil_water": "I'll boil some water.", "get_teabag": "I feel like a cup of tea."}
    record = play_tea(Driver(tmp_path / "learned", policy="vilingmmt"), said)
    assert record["completed"] and record["policy"] == "vilingmmt"
    assert {iv["outcome"] for iv in record["interventions"]} == {"correct"}
    assert record["metrics"]["f1"] >= 0.8


def test_a_replay_with_the_same_policy_reproduces_the_human_session(tea_session, tmp_path):
    out, record = tea_session
    original, again = replay(out / "episode.json", "oracle", tmp_path / "again", baseline=False)
    assert (
        original["completion_time_s"] == again["completion_time_s"] == record["completion_time_s"]
    )
    assert again["interventions"] == record["interventions"]
    assert again["steps"] == record["steps"]
    assert again["person"] == "replayed human"


def test_a_session_of_a_task_file_replays_once_the_file_is_given(
    tea_session, tmp_path, capsys, monkeypatch
):
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the file added to the registry: undone after
    out, _ = tea_session
    task = write_renamed(tmp_path, "make_tea", "brew_tea")
    session = tmp_path / "brew" / "episode.json"
    session.parent.mkdir()
    record = json.loads((out / "episode.json").read_text())
    session.write_text(json.dumps({**record, "task": "brew_tea"}))
    argv = ["--replay", str(session), "--policy", "oracle", "--no-baseline"]
    argv += ["--out", str(tmp_path)]
    with pytest.raises(SystemExit):
        play_main(argv)
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'brew_tea' is not a known task" in err, err
    assert "--task" in err
    assert play_main([*argv, "--task", str(task)]) == 0
    assert json.loads((tmp_path / "brew-replay-oracle" / "episode.json").read_text())["task"] == (
        "brew_tea"
    )


@pytest.mark.slow  # runs to make_tea's time limit (150 simulated s)
def test_a_replay_with_the_robot_doing_nothing_leaves_its_steps_undone(tea_session, tmp_path):
    out, record = tea_session
    _, alone = replay(out / "episode.json", "none", tmp_path / "none", baseline=False)
    assert alone["counts"]["interventions"] == 0
    by_robot = {s["step"] for s in record["steps"] if s["done_by"] == "robot"}
    assert by_robot and not alone["completed"]
    assert all(s["done"] is None for s in alone["steps"] if s["step"] in by_robot)


def test_a_sentence_asking_the_robot_for_a_step_is_a_request(tmp_path):
    driver = Driver(tmp_path / "ask")
    driver.next("paused")
    driver.send(type="say", text="Could you put the kettle on the stove?")
    state = driver.next("paused")
    for _ in range(40):  # the robot answers; the person stays idle meanwhile
        if "boil_water" in state["done"]:
            break
        driver.send(type="wait", seconds=2)
        state = driver.next("paused")
    driver.send(type="end")
    record = driver.finish()
    assert record["requests"] == {"asked": 1, "fulfilled": 1}
    assert record["steps"][0]["done_by"] == "robot"
    # answering a request is not proactive help
    assert all(iv["object"] != "kettle" for iv in record["interventions"])


def test_saying_no_records_the_robots_move_as_unwanted(tmp_path):
    driver = Driver(tmp_path / "no")
    driver.next("paused")
    driver.send(type="no")
    assert "no move of its own" in driver.next("error")["message"]
    driver.send(type="step", step="boil_water")
    while True:
        state = driver.next("state")
        if state["robot_doing"]:
            break
    driver.send(type="no")
    driver.send(type="end")
    record = driver.finish()
    unwanted = [iv for iv in record["interventions"] if iv["unwanted"]]
    assert len(unwanted) == 1 and len(record["human"]["unwanted"]) == 1
    assert Counts(**record["counts"]).interventions >= 1  # evaluate's summaries read it as ever
    assert record["human"]["unwanted"][0]["object"] == unwanted[0]["object"]
    assert record["human"]["ended_by"] == "closed"


def test_any_object_can_be_moved_to_any_place_by_the_human(tmp_path):
    driver = Driver(tmp_path / "move", policy="none")
    driver.next("paused")
    driver.send(type="move", object="bread", place="sink")
    driver.next("paused")
    driver.send(type="end")
    record = driver.finish()
    moved = [c for c in record["human"]["commands"] if c["type"] == "move"]
    assert moved == [{"t": 0.0, "type": "move", "object": "bread", "place": "sink"}]
    timeline = (tmp_path / "move" / "timeline.txt").read_text()
    assert "person  finishes move_bread_to_sink" in timeline
    assert not record["completed"]


@pytest.mark.parametrize(
    ("raw", "says"),
    [
        ("{not json", "not JSON"),
        ("[1, 2]", "JSON object"),
        ("[" * 5000, "longer than"),
        ("[" * 4000, "nested too deeply"),
        (b"\xff\xfe", "not UTF-8"),
        ('{"type": "fly"}', "unknown message type 'fly'"),
        ('{"type": "step", "step": "make_soup"}', "step is 'make_soup', not one of: boil_water"),
        ('{"type": "step"}', "step is nothing"),
        ('{"type": "move", "object": "unicorn", "place": "tray"}', "object is 'unicorn'"),
        ('{"type": "move", "object": "milk", "place": "roof"}', "place is 'roof'"),
        ('{"type": "say", "text": 5}', "must be a string"),
        ('{"type": "say", "text": "   "}', "nothing to say"),
        (json.dumps({"type": "say", "text": "a" * 300}), "300 characters"),
        ('{"type": "wait", "seconds": 1e400}', "seconds must be"),
        ('{"type": "wait", "seconds": true}', "seconds must be"),
    ],
)
def test_a_bad_message_is_refused_with_one_line_saying_why(raw, says):
    with pytest.raises(PlayMessageError) as err:
        command_from(parse_message(raw), TEA, TEA_OBJECTS)
    assert says in str(err.value) and "\n" not in str(err.value)
    assert len(str(err.value)) < 300


def test_a_message_at_the_size_limit_is_still_read():
    base = json.dumps({"type": "say", "text": "Some milk.", "pad": ""})
    raw = json.dumps(
        {"type": "say", "text": "Some milk.", "pad": " " * (MAX_MESSAGE_CHARS - len(base))}
    )
    assert len(raw) == MAX_MESSAGE_CHARS
    assert command_from(parse_message(raw), TEA, TEA_OBJECTS).text == "Some milk."


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        (lambda r: r.pop("human"), 'no "human" field'),
        (lambda r: r.update(task="make_soup"), "task:"),
        (lambda r: r.update(seed=-1), "seed:"),
        (lambda r: r["human"].update(commands={}), "human.commands: must be a list"),
        (lambda r: r["human"]["commands"].append({"t": -1, "type": "wait"}), "t: must be"),
        (
            lambda r: r["human"]["commands"].append({"t": 1.0, "type": "step", "step": "x"}),
            "human.commands[",
        ),
    ],
)
def test_a_broken_saved_session_gives_one_line_naming_the_field(tea_session, tmp_path, edit, says):
    out, record = tea_session
    broken = json.loads(json.dumps(record))
    edit(broken)
    path = tmp_path / "episode.json"
    path.write_text(json.dumps(broken))
    with pytest.raises(SessionFileError) as err:
        read_session(path)
    assert says in str(err.value) and str(path) in str(err.value)


def test_a_saved_session_that_is_not_json_gives_one_line(tmp_path):
    path = tmp_path / "episode.json"
    path.write_text("{" * 10)
    with pytest.raises(SessionFileError, match="not a JSON episode record"):
        read_session(path)


def test_the_server_listens_on_this_machine_only_unless_told():
    args = parse_args([], list(load_tasks()))
    assert args.host == "127.0.0.1" and args.port == 8000 and args.task == "make_tea"
    assert parse_args(["--host", "0.0.0.0"], list(load_tasks())).host == "0.0.0.0"


def test_the_page_loads_nothing_from_the_network_and_ships_with_the_package():
    page = (ROOT / "hri_demo" / "cli" / "play.html").read_text()
    assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", page)
    assert "fetch(" not in page and "import " not in page
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "play.html" in project["tool"]["setuptools"]["package-data"]["hri_demo.cli"]


def test_only_the_servers_own_page_may_open_an_episode_socket():
    assert same_origin({"host": "127.0.0.1:8000", "origin": "http://127.0.0.1:8000"})
    assert same_origin({"host": "127.0.0.1:8000"})  # a client that is no web page
    assert not same_origin({"host": "127.0.0.1:8000", "origin": "http://evil.example"})


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--port", "70000"], "--port"),
        (["--speed", "-1"], "--speed"),
        (["--policy", "nobody"], "--policy"),
        (["--replay", "/nonexistent/episode.json"], "--replay"),
        (["--task", "/nonexistent/brew_tea.toml"], "--task"),
        (["--task", "no_such_task"], "--task"),
    ],
)
def test_bad_command_lines_give_one_line_errors(argv, says, capsys, monkeypatch):
    monkeypatch.setattr(play_cli, "serve", stop)  # a line taken as good fails here, not serves
    with pytest.raises(SystemExit) as exit_:
        play_main(["--policy", "oracle", *argv])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and says in err and len(err.strip().splitlines()) == 1


# --- the server ---------------------------------------------------------------------------------
class Server:
    """``python -m hri_demo.play`` on a free port of 127.0.0.1, as a user starts it."""

    def __init__(self, out: Path, policy: str = "oracle", *flags: str) -> None:
        cmd = [sys.executable, "-m", "hri_demo.play", "--policy", policy, "--port", "0"]
        cmd += ["--speed", "0", "--out", str(out), *flags]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
        )
        self.lines: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        self.url = self._wait_for_url()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line)
        self.lines.put(None)

    def _wait_for_url(self) -> str:
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            line = self.lines.get(timeout=WAIT_S)
            if line is None:
                raise AssertionError("the server stopped before printing its address")
            if found := re.search(r"http://(127\.0\.0\.1:\d+)/", line):
                return found.group(1)
        raise AssertionError("the server printed no address")

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(WAIT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    pytest.importorskip("uvicorn", reason="the 'play' extra is not installed")
    pytest.importorskip("websockets", reason="the 'play' extra is not installed")
    out = tmp_path_factory.mktemp("served")
    s = Server(out)
    yield s, out
    s.stop()


class Socket:
    """One tab's WebSocket, its messages read in order, every wait bounded."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.hello = self.next("hello")

    def next(self, kind: str, where=lambda m: True) -> dict:
        deadline = time.monotonic() + WAIT_S
        while (left := deadline - time.monotonic()) > 0:
            m = self.ws.recv(timeout=left)
            if isinstance(m, bytes):
                continue
            m = json.loads(m)
            if m["type"] == kind and where(m):
                return m
        raise AssertionError(f"no {kind} message within {WAIT_S} s")

    def send(self, raw) -> None:
        self.ws.send(raw)


def connect(url: str):
    from websockets.sync.client import connect

    return connect(f"ws://{url}/ws", open_timeout=WAIT_S)


def wait_for_file(path: Path) -> dict:
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        if path.exists():
            return json.loads(path.read_text())
        time.sleep(0.1)
    raise AssertionError(f"{path} was not written")


def test_a_task_file_anywhere_is_played(tmp_path):
    pytest.importorskip("uvicorn", reason="the 'play' extra is not installed")
    pytest.importorskip("websockets", reason="the 'play' extra is not installed")
    task = write_renamed(tmp_path, "make_tea", "brew_tea")
    s = Server(tmp_path / "out", "oracle", "--task", str(task))
    try:
        with connect(s.url) as ws:
            hello = Socket(ws).hello
    finally:
        s.stop()
    assert hello["task"] == "brew_tea" and hello["intent"] == "making tea"


def test_malformed_messages_get_an_error_and_the_session_carries_on(server):
    s, _ = server
    with connect(s.url) as ws:
        tab = Socket(ws)
        _send_bad_messages_then_a_step(tab)
    record = wait_for_file(Path(tab.hello["out"]) / "episode.json")
    assert record["human"]["ended_by"] == "closed"
    assert [c["type"] for c in record["human"]["commands"]] == ["step"]


def _send_bad_messages_then_a_step(tab: Socket) -> None:
    for raw in [
        "{oops",
        "null",
        json.dumps({"type": "move", "object": "unicorn", "place": "tray"}),
        json.dumps({"type": "say", "text": "x" * 10_000}),
        b"\x00\xff binary",
        json.dumps({"type": "step", "step": 7}),
    ]:
        tab.send(raw)
        assert tab.next("error")["message"]
    tab.send(json.dumps({"type": "step", "step": "boil_water"}))
    assert tab.next("started")["command"] == "boil_water"
    state = tab.next("state", lambda m: "boil_water" in m["done"])
    assert state["t"] > 0


def test_two_tabs_get_two_episodes_each_in_its_own_world(server):
    s, _ = server
    with connect(s.url) as ws_one, connect(s.url) as ws_two:
        one, two = Socket(ws_one), Socket(ws_two)
        assert one.hello["out"] != two.hello["out"]
        one.send(json.dumps({"type": "step", "step": "boil_water"}))
        one.next("state", lambda m: "boil_water" in m["done"])
        two.send(json.dumps({"type": "say", "text": "Tea sounds good right now."}))
        two_state = two.next("state", lambda m: m["paused"] and m["t"] > 0)
        assert two_state["done"] == []
    first = wait_for_file(Path(one.hello["out"]) / "episode.json")
    second = wait_for_file(Path(two.hello["out"]) / "episode.json")
    assert first["steps"][0]["done"] is not None and second["steps"][0]["done"] is None
    assert second["human"]["commands"][0]["text"] == "Tea sounds good right now."


# --- the page in a browser ----------------------------------------------------------------------
def _browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install -y chromium)")
    return sync_api


def test_a_human_plays_make_tea_through_the_page_and_the_robot_helps(server, tmp_path):
    sync_api = _browser()
    s, _ = server
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1180, "height": 820})
            page.set_default_timeout(WAIT_S * 1000)
            page.goto(f"http://{s.url}/")
            sync_api.expect.set_options(timeout=WAIT_S * 1000)
            out = _play_through_the_page(page, sync_api.expect, tmp_path)
        finally:
            browser.close()
    record = wait_for_file(Path(out) / "episode.json")
    assert record["completed"] and record["person"] == "human"
    assert record["interventions"] and {iv["outcome"] for iv in record["interventions"]} == {
        "correct"
    }
    assert record["metrics"]["speedup"] is not None
    said = [c["text"] for c in record["human"]["commands"] if c["type"] == "say"]
    assert said == ["I'll boil some water.", "I feel like a cup of tea."]


def _play_through_the_page(page, expect, tmp_path: Path) -> str:
    expect(page.locator("#status")).to_have_text("your move")
    page.click("#say")  # nothing typed
    expect(page.locator("#error")).to_contain_text("nothing to say")
    page.evaluate("send({type: 'move', object: 'unicorn', place: 'tray'})")
    expect(page.locator("#error")).to_contain_text("object is 'unicorn'")
    for step in TEA.steps:
        button = page.locator(f'button.step[data-step="{step.id}"]')
        if page.locator("#result").is_visible():
            break
        if button.is_hidden():
            continue
        if step.id in ("boil_water", "get_teabag"):
            said = {
                "boil_water": "I'll boil some water.",
                "get_teabag": "I feel like a cup of tea.",
            }
            page.fill("#say-text", said[step.id])
            page.press("#say-text", "Enter")
        button.click()
        expect(button).to_be_hidden()
        if step.id == "get_teabag":
            expect(page.locator("#last-suggestion")).to_contain_text("move(")
            _screenshot(page, tmp_path)
    expect(page.locator("#result")).to_be_visible()
    expect(page.locator("#status")).to_contain_text("ended (completed)")
    assert "interventions" in page.locator("#summary").text_content()
    return page.locator("#out").text_content()


def _screenshot(page, tmp_path: Path) -> None:
    shot = tmp_path / "play.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 10_000
    if keep := os.environ.get("HRI_PLAY_SCREENSHOT"):
        shutil.copyfile(shot, keep)
