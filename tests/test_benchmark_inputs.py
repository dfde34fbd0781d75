"""benchmarks/*.py: bad input is one line naming the flag, before anything is written; every
``--help`` shows a whole sentence; a missing optional extra is one line naming it."""

import importlib.util
import re
import subprocess
import sys

import pytest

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
