"""benchmarks/*.py: bad input is one line naming the flag, before anything is written; every
``--help`` shows a whole sentence; a missing optional extra is one line naming it."""

import importlib.util
import io
import json
import os
import re
import subprocess
import sys
import types

import pytest

from hri_demo.tasks.loader import TASK_FILES_VAR
from hri_demo.vocab.paths import ROOT

BENCHMARKS = ROOT / "benchmarks"
SCRIPTS = sorted(p.stem for p in BENCHMARKS.glob("*.py"))


def bench(name: str, monkeypatch):
    """The script ``benchmarks/NAME.py`` as a module (its folder on the path, as when it runs:
    some import a sibling)."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def one_line_error(main, argv, capsys) -> str:
    """The stderr of ``main(argv)``, checked to be one ``error:`` line with exit code 2."""
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
    assert "Traceback" not in err and "usage:" not in err, err
    return err


@pytest.mark.parametrize(
    "flags, flag",
    [
        (["--splits", "bogus"], "--splits"),
        (["--splits", "test,bogus"], "--splits"),
        (["--tasks", "make_pizza"], "--tasks"),
        (["--seeds", "0"], "--seeds"),
        (["--seeds", "-3"], "--seeds"),
        (["--workers", "0"], "--workers"),
        (["--policies", "nope"], "--policies"),
    ],
)
def test_skill_reliability_refuses_bad_input_before_writing(
    flags, flag, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "out"
    err = one_line_error(
        bench("skill_reliability", monkeypatch).main, [*flags, "--out", str(out)], capsys
    )
    assert flag in err, err
    assert not out.exists() or not any(out.iterdir())


def test_skill_reliability_summary_of_no_episode_shows_no_nan_nor_f1(monkeypatch, capsys):
    bench("skill_reliability", monkeypatch).report("oracle", "test", [])
    out = capsys.readouterr().out
    assert "nan" not in out and "F1 —" in out and "0 episodes" in out, out
    assert "F1 0.000" not in out


def test_skill_reliability_help_says_what_out_holds(monkeypatch, capsys):
    with pytest.raises(SystemExit) as exit_:
        bench("skill_reliability", monkeypatch).main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert exit_.value.code == 0 and "results.jsonl" not in text
    assert "POLICY-SPLIT.jsonl" in text and "oracle-test.jsonl" in text


@pytest.mark.parametrize("name", SCRIPTS)
def test_help_describes_the_script_in_a_whole_sentence(name, monkeypatch, capsys):
    module = bench(name, monkeypatch)
    with pytest.raises(SystemExit) as exit_:
        module.main(["--help"])
    help_text = capsys.readouterr().out
    assert exit_.value.code == 0
    description = " ".join(help_text.split("\n\n")[1].split())  # after the usage block
    assert description == " ".join(module.__doc__.split("\n\n")[0].split())
    assert re.search(r"[.?!]$", description), description


@pytest.mark.parametrize(
    "name, modules, extra",
    [
        ("memory", ["psutil"], ".[bench]"),
        ("play_latency", ["websockets", "websockets.sync", "websockets.sync.client"], ".[play]"),
    ],
)
def test_a_missing_optional_extra_is_one_line_naming_it(name, modules, extra, monkeypatch, capsys):
    for module in modules:
        monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    main = bench(name, monkeypatch).main
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])  # --help runs without the extra
    assert exit_.value.code == 0 and "usage:" in capsys.readouterr().out
    err = one_line_error(main, ["--episodes", "1"], capsys)
    assert f"pip install -e '{extra}'" in err, err


def test_no_pybullet_banner_before_help_or_a_bad_flag():
    # each a fresh process (the banner comes with pybullet's first import); they import
    # decision_latency.py and train_throughput.py, whose imports they share
    runs = [
        [sys.executable, "benchmarks/train_recipe.py", "--help"],
        [sys.executable, "benchmarks/stage_two_layouts.py", "--batches", "x"],
    ]
    procs = [
        subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for cmd in runs
    ]
    (help_out, help_err), (_, bad_err) = [p.communicate(timeout=120) for p in procs]
    assert procs[0].returncode == 0 and help_err == "" and help_out.startswith("usage:")
    assert procs[1].returncode == 2, bad_err
    assert bad_err.startswith("error: argument --batches") and len(bad_err.splitlines()) == 1


@pytest.mark.parametrize(
    "flags, flag",
    [
        (["--threads", "x"], "--threads"),
        (["--threads", "1,x"], "--threads"),
        (["--threads", "0"], "--threads"),
        (["--threads", "-2"], "--threads"),
        (["--decisions", "0"], "--decisions"),
        (["--decisions", "-1"], "--decisions"),
        (["--checkpoint", "no/such.pt"], "--checkpoint"),
    ],
)
def test_decision_latency_refuses_bad_input_before_any_work(flags, flag, monkeypatch, capsys):
    err = one_line_error(bench("decision_latency", monkeypatch).main, flags, capsys)
    assert err.startswith(f"error: {flag}"), err


@pytest.mark.parametrize(
    "flags, flag",
    [
        (["--runs", "0"], "--runs"),
        (["--runs", "-1", "--views-only"], "--runs"),
        (["--env-only", "--repeats", "0"], "--repeats"),
        (["--env-only", "--env-steps", "0"], "--env-steps"),
        (["--env-only", "--vec", "0"], "--vec"),
    ],
)
def test_episode_speed_refuses_a_count_below_one(flags, flag, monkeypatch, capsys):
    err = one_line_error(bench("episode_speed", monkeypatch).main, flags, capsys)
    assert err.startswith(f"error: {flag}: must be >= 1"), err


@pytest.mark.parametrize(
    "policies, said",
    [("oracle,nope", "nope"), ("vilingmmt=missing.pt", "missing.pt"), ("oracle:agree=1", "agree")],
)
def test_episode_speed_checks_its_policies_before_any_episode(policies, said, monkeypatch, capsys):
    err = one_line_error(bench("episode_speed", monkeypatch).main, ["--policies", policies], capsys)
    assert err.startswith("error: --policies: ") and said in err, err


@pytest.mark.parametrize("count", ["0", "-2"])
def test_data_throughput_refuses_episodes_below_one_itself(count, monkeypatch, capsys):
    module = bench("data_throughput", monkeypatch)
    monkeypatch.setattr(module, "generate_data", lambda argv: pytest.fail("generated data"))
    err = one_line_error(module.main, ["--episodes", count], capsys)
    assert err.startswith("error: --episodes: must be >= 1"), err


@pytest.mark.parametrize("name", ["train_throughput", "stage_two_layouts"])
@pytest.mark.parametrize("made", [False, True])  # no such folder; a folder with no episodes
def test_training_benchmarks_name_data_without_episodes(name, made, tmp_path, monkeypatch, capsys):
    data = tmp_path / "data"
    if made:
        (data / "train" / "episodes").mkdir(parents=True)
    err = one_line_error(bench(name, monkeypatch).main, ["--data", str(data)], capsys)
    assert err.startswith("error: --data: ") and "no episodes" in err and str(data) in err, err


@pytest.mark.parametrize(
    "name, flags, flag",
    [
        ("train_throughput", ["--batches", "0"], "--batches"),
        ("stage_two_layouts", ["--batches", "0"], "--batches"),
        ("stage_two_layouts", ["--repeats", "0"], "--repeats"),
    ],
)
def test_training_benchmarks_refuse_a_count_below_one(
    name, flags, flag, tmp_path, monkeypatch, capsys
):
    argv = [*flags, "--data", str(tmp_path / "none")]  # the count is refused before the data
    err = one_line_error(bench(name, monkeypatch).main, argv, capsys)
    assert err.startswith(f"error: {flag}: must be >= 1"), err


def test_stage_two_layouts_names_a_detector_that_does_not_load(tmp_path, monkeypatch, capsys):
    episodes = tmp_path / "data" / "train" / "episodes"
    episodes.mkdir(parents=True)
    (episodes / "000.json").write_text(json.dumps({"meta": {"behaviour": "oracle"}, "records": []}))
    argv = ["--data", str(tmp_path / "data"), "--detector", str(tmp_path / "none.pt")]
    err = one_line_error(bench("stage_two_layouts", monkeypatch).main, argv, capsys)
    assert err.startswith("error: --detector") and "none.pt" in err, err


NOT_A_TASK = 'name = "not_a_task"\n'  # no intent, objects, steps: the loader refuses it


@pytest.mark.parametrize("task", ["missing.toml", "not_a_task.toml"])
def test_adapt_task_refuses_a_bad_task_file_before_making_out(task, tmp_path, monkeypatch, capsys):
    (tmp_path / "not_a_task.toml").write_text(NOT_A_TASK)
    out = tmp_path / "out"
    argv = ["--task", str(tmp_path / task), "--out", str(out)]
    err = one_line_error(bench("adapt_task", monkeypatch).main, argv, capsys)
    assert err.startswith(f"error: --task: {tmp_path / task}"), err
    assert not out.exists()


@pytest.mark.parametrize(
    "flags, flag",
    [
        (["--seeds", "0"], "--seeds: must be >= 1"),
        (["--shipped-seeds", "-1"], "--shipped-seeds: must be >= 1"),
        (["--adapt-seeds", "0"], "--adapt-seeds: must be >= 1"),
        (["--checkpoint", "missing.pt"], "--checkpoint"),
    ],
)
def test_adapt_task_refuses_bad_counts_and_checkpoints_before_making_out(
    flags, flag, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "out"
    argv = [*flags, "--out", str(out)]
    err = one_line_error(bench("adapt_task", monkeypatch).main, argv, capsys)
    assert err.startswith(f"error: {flag}"), err
    assert not out.exists()


WARM_MILK = ROOT / "examples" / "tasks" / "warm_milk.toml"
GLASS = "A glass of warm milk sounds perfect."


@pytest.mark.parametrize(
    "task, swap, flag",
    [
        ("not_a_task.toml", f"{GLASS}=>Milk.", "--task"),
        ("missing.toml", f"{GLASS}=>Milk.", "--task"),
        (WARM_MILK, "Not in the file.=>x", "--swap"),
        (WARM_MILK, f"{GLASS}=>Nothing beats hot milk at night.", "--swap"),  # its val sentence
    ],
)
def test_sentence_swap_checks_the_task_and_its_copy_before_making_out(
    task, swap, flag, tmp_path, monkeypatch, capsys
):
    monkeypatch.setenv(TASK_FILES_VAR, os.environ.get(TASK_FILES_VAR, ""))  # undone after
    (tmp_path / "not_a_task.toml").write_text(NOT_A_TASK)
    out = tmp_path / "out"
    argv = ["--task", str(tmp_path / task), "--swap", swap, "--policy", "none"]
    err = one_line_error(
        bench("sentence_swap", monkeypatch).main, [*argv, "--out", str(out)], capsys
    )
    assert err.startswith(f"error: {flag}"), err
    assert not out.exists()


class FakeServer:
    """``subprocess.Popen`` for play_latency's server: its command kept, ``lines`` its output."""

    def __init__(self, lines: str):
        self.lines, self.commands = lines, []

    def __call__(self, cmd, **kwargs):
        self.commands.append(cmd)
        self.stdout = io.StringIO(self.lines)
        return self

    def terminate(self):
        pass

    def wait(self, timeout=None):
        return 0


def play_latency(server: FakeServer, monkeypatch):
    """play_latency's ``main`` with ``server`` for its server and no socket (no episode)."""
    module = bench("play_latency", monkeypatch)
    fake = types.SimpleNamespace(Popen=server, PIPE=subprocess.PIPE, STDOUT=subprocess.STDOUT)
    monkeypatch.setattr(module, "subprocess", fake)
    monkeypatch.setattr(module, "connect_or_fail", lambda: None)
    monkeypatch.setattr(module, "one_episode", lambda connect, url, steps: [])
    return module.main


def test_play_latency_starts_the_server_on_its_task(monkeypatch, capsys):
    server = FakeServer("play make_coffee: open http://127.0.0.1:4321/ in a browser\n")
    play_latency(server, monkeypatch)(["--task", "make_coffee", "--episodes", "1"])
    (cmd,) = server.commands
    assert cmd[cmd.index("--task") + 1] == "make_coffee", cmd
    assert "task make_coffee, 1 episodes" in capsys.readouterr().out


def test_play_latency_passes_on_the_server_s_error_line(monkeypatch, capsys):
    server = FakeServer("error: --policy: unknown policy 'nope'\n")
    err = one_line_error(play_latency(server, monkeypatch), ["--policy", "nope"], capsys)
    assert err.startswith("error: --policy: unknown policy"), err


@pytest.mark.parametrize(
    "flags, flag",
    [(["--episodes", "0"], "--episodes"), (["--speed", "-1"], "--speed")],
)
def test_play_latency_refuses_bad_counts_before_starting_a_server(flags, flag, monkeypatch, capsys):
    server = FakeServer("")
    err = one_line_error(play_latency(server, monkeypatch), flags, capsys)
    assert err.startswith(f"error: {flag}: must be >= "), err
    assert not server.commands
