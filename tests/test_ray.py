"""``--backend ray``: the same rows, summary and data as the process backend, on a local 2-CPU Ray
started by the command; without Ray, a one-line error naming the extra."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time

import pytest
from helpers import write_renamed

from hri_demo.cli.backend import check_address
from hri_demo.cli.evaluate import main as evaluate
from hri_demo.cli.generate_data import main as generate_data
from hri_demo.envs.collab import CollabEnv
from hri_demo.harness import ray_backend
from hri_demo.harness.batch import Job, policy_for, process_map, read_rows, run_jobs
from hri_demo.harness.episode import policy_rng
from hri_demo.harness.ray_backend import RayStartError, check_reachable, ray_map
from hri_demo.policies.learned import CHECKPOINTS
from hri_demo.policies.registry import make_policy
from hri_demo.tasks.loader import TASK_FILES_VAR
from hri_demo.vocab.actions import encode

needs_checkpoint = pytest.mark.skipif(
    not CHECKPOINTS["vilingmmt"].exists(), reason="the shipped checkpoint is not in policies/"
)

ARGS = ["--tasks", "make_tea,pour_juice", "--policies", "oracle", "--seeds", "0-1"]
ARGS += ["--split", "test", "--workers", "2"]


@pytest.fixture
def ray_shut_down():
    """Ray is shut down after the test, whatever happened in it (the commands shut down the Ray
    they start; this is the net under a test that fails half-way)."""
    ray = pytest.importorskip("ray")
    yield ray
    if ray.is_initialized():
        ray.shutdown()


def _sorted_rows(folder):
    return sorted(json.dumps(r, sort_keys=True) for r in read_rows(folder / "results.jsonl"))


def test_ray_gives_the_process_backends_rows_and_summary_and_resumes(
    ray_shut_down, tmp_path, capsys
):
    here, on_ray = tmp_path / "process", tmp_path / "ray"
    assert evaluate([*ARGS, "--out", str(here)]) == 0
    lines = (here / "results.jsonl").read_text().splitlines()
    assert len(lines) == 8  # 2 tasks x 2 seeds x (oracle, none)
    on_ray.mkdir()  # killed after three rows, half-way through the fourth
    (on_ray / "results.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:50])
    capsys.readouterr()
    assert evaluate([*ARGS, "--backend", "ray", "--out", str(on_ray)]) == 0
    assert "5/5" in capsys.readouterr().err  # the progress bar counted the five it ran
    assert not ray_shut_down.is_initialized()  # the command shut down the Ray it started
    assert _sorted_rows(on_ray) == _sorted_rows(here)
    assert (on_ray / "summary.json").read_text() == (here / "summary.json").read_text()


def test_a_task_file_runs_on_a_ray_started_before_it_was_added(
    ray_shut_down, tmp_path, monkeypatch
):
    """Ray's workers keep the environment their node began with (a cluster's: another
    machine's), so the task files a command adds go with each task."""
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the file added to the registry: undone after
    ray_shut_down.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    task = write_renamed(tmp_path, "make_tea", "brew_tea")
    args = ["--tasks", str(task), "--policies", "oracle", "--seeds", "0", "--split", "test"]
    assert evaluate([*args, "--backend", "ray", "--out", str(tmp_path / "out")]) == 0
    rows = read_rows(tmp_path / "out" / "results.jsonl")
    assert {(r["task"], r["status"]) for r in rows} == {("brew_tea", "ok")}, rows


def test_an_episode_that_raises_on_ray_leaves_the_process_backends_error_row(
    ray_shut_down, tmp_path
):
    jobs = [Job("make_tea", "psychic", "test", 0)]  # fails in the worker, before any episode
    here = run_jobs(jobs, tmp_path / "process.jsonl", 1, map_jobs=process_map(1))
    on_ray = run_jobs(jobs, tmp_path / "ray.jsonl", 2, map_jobs=ray_map(cpus=2))
    assert on_ray == here and here[0]["status"] == "error"
    assert "unknown policy 'psychic'" in here[0]["error"]


@pytest.mark.slow  # generates the same episodes twice; the default suite's ray tests cover the map
def test_generate_data_on_ray_writes_the_process_backends_episodes(ray_shut_down, tmp_path):
    args = ["--split", "val", "--episodes", "2", "--workers", "2"]
    assert generate_data([*args, "--out", str(tmp_path / "process")]) == 0
    assert generate_data([*args, "--backend", "ray", "--out", str(tmp_path / "ray")]) == 0
    here = sorted((tmp_path / "process" / "val" / "episodes").iterdir())
    on_ray = sorted((tmp_path / "ray" / "val" / "episodes").iterdir())
    assert [p.name for p in here] == [p.name for p in on_ray] and len(here) == 4
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(here, on_ray, strict=True))


@pytest.mark.parametrize("command", [evaluate, generate_data], ids=["evaluate", "generate_data"])
def test_without_ray_the_flag_is_a_one_line_error_naming_the_extra(
    command, monkeypatch, capsys, tmp_path
):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails
    with pytest.raises(SystemExit) as exit_:
        command(["--split", "val", "--backend", "ray", "--out", str(tmp_path)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err == "error: --backend ray needs Ray: pip install -e '.[ray]'\n"
    assert not list(tmp_path.iterdir())  # nothing ran, nothing written


def test_an_address_without_the_ray_backend_is_a_one_line_error(capsys, tmp_path):
    with pytest.raises(SystemExit):
        evaluate(["--address", "auto", "--out", str(tmp_path)])
    assert capsys.readouterr().err == "error: --address: only with --backend ray\n"


@needs_checkpoint
def test_a_learned_policy_is_loaded_once_per_worker_and_again_when_its_file_changes(tmp_path):
    path = tmp_path / "copy.pt"
    shutil.copy(CHECKPOINTS["vilingmmt"], path)
    name = f"vilingmmt={path}:agree=1"
    first = policy_for(name)
    assert policy_for(name) is first
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    assert policy_for(name) is not first
    assert policy_for("oracle") == "oracle"  # rule-based ones are built afresh by name


def _decisions(policy, seed: int, steps: int) -> list:
    env = CollabEnv("make_coffee")
    obs, _ = env.reset(seed=seed)
    policy.reset(env.task, policy_rng(seed))
    out = []
    for _ in range(steps):
        decision = policy.act(obs)
        out.append((decision.move, decision.description, decision.intent))
        obs, *_ = env.step(encode(decision.move))
    env.close()
    return out


@needs_checkpoint
def test_a_reused_learned_policy_decides_as_a_freshly_loaded_one():
    reused = policy_for("vilingmmt")
    _decisions(reused, seed=5, steps=6)  # an earlier episode in the same worker
    assert _decisions(reused, seed=2, steps=8) == _decisions(make_policy("vilingmmt"), 2, 8)


@pytest.mark.parametrize(
    "address", ["1.2.3.4:bad", "host", "ray://host:0", "a b:6379", "::1", "[::1", "h:6379:1"]
)
def test_an_address_that_is_no_ray_address_is_one_line_before_any_work(capsys, tmp_path, address):
    with pytest.raises(SystemExit):
        evaluate([*ARGS, "--backend", "ray", "--address", address, "--out", str(tmp_path / "e")])
    err = capsys.readouterr().err
    assert (
        err == f"error: --address: {address!r} is not auto, local, HOST:PORT or ray://HOST:PORT\n"
    )
    assert not (tmp_path / "e" / "results.jsonl").exists()


@pytest.mark.parametrize(
    "address", ["auto", "local", "10.0.0.1:6379", "[::1]:6379", "ray://h:10001"]
)
def test_a_ray_address_passes_the_check(address):
    check_address(address)  # no SystemExit


@pytest.mark.parametrize("error", [ConnectionError, TimeoutError])
def test_a_cluster_that_cannot_be_joined_is_one_line_naming_the_address(
    ray_shut_down, monkeypatch, capsys, tmp_path, error
):
    def refused(**kwargs):
        raise error(f"no cluster at {kwargs['address']}")

    monkeypatch.setattr(ray_backend, "check_reachable", lambda address: None)  # it answers
    monkeypatch.setattr(ray_shut_down, "init", refused)
    with pytest.raises(SystemExit):
        evaluate([*ARGS, "--backend", "ray", "--address", "10.0.0.9:6379", "--out", str(tmp_path)])
    err = capsys.readouterr().err  # after the progress bar, which had started
    assert "Traceback" not in err
    assert err.rstrip("\n").split("\n")[-1] == (
        "error: --address 10.0.0.9:6379: cannot join that Ray cluster"
        f" ({error.__name__}: no cluster at 10.0.0.9:6379)"
    )


def test_the_probe_of_an_address_passes_a_listener_and_names_a_closed_port():
    with socket.create_server(("127.0.0.1", 0)) as server:
        port = server.getsockname()[1]
        check_reachable(f"127.0.0.1:{port}")
        check_reachable(f"ray://127.0.0.1:{port}")
    with pytest.raises(RayStartError, match=f"--address 127.0.0.1:{port}: nothing answers there"):
        check_reachable(f"127.0.0.1:{port}", timeout=2)  # closed now: refused


def test_an_address_where_nothing_answers_fails_before_any_work(
    ray_shut_down, monkeypatch, capsys, tmp_path
):
    with socket.create_server(("127.0.0.1", 0)) as server:
        address = f"127.0.0.1:{server.getsockname()[1]}"  # closed once the block ends
    monkeypatch.setattr(ray_shut_down, "init", lambda **kwargs: pytest.fail("Ray was started"))
    out = tmp_path / "eval"
    with pytest.raises(SystemExit):
        evaluate([*ARGS, "--backend", "ray", "--address", address, "--out", str(out)])
    (line,) = capsys.readouterr().err.splitlines()  # no progress bar before it: nothing begun
    assert line.startswith(f"error: --address {address}: nothing answers")
    assert not out.exists()


def test_a_ray_map_left_early_cancels_the_tasks_not_done(ray_shut_down, tmp_path):
    """On a Ray it did not start (a cluster's), an interrupted map cancels what is left: the
    cluster would otherwise run every remaining episode for nobody."""
    ray_shut_down.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    jobs = [["sh", "-c", f"sleep 1 && touch {tmp_path / str(i)}"] for i in range(4)]
    results = ray_map()(subprocess.run, jobs)  # one at a time on 1 CPU
    next(results)
    results.close()  # what an interrupt in the command does to the map
    time.sleep(6)  # left running, the other three would be done by now
    done = sorted(p.name for p in tmp_path.iterdir())
    # The one that may have begun between the first result and the close is killed by a cancel
    # that Ray carries out later, so under load it can finish; the two never begun must not.
    assert done in (["0"], ["0", "1"])
    assert ray_shut_down.is_initialized()  # a Ray it did not start stays up
