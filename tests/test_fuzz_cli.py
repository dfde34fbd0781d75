"""Argument lists by the thousand (hypothesis) for run, evaluate, describe and tasks, called
in-process with the work itself stubbed out. The contract: the command reaches its work (or
prints help or a listing, exit 0), or it exits non-zero with exactly one line on stderr that
starts with ``error:`` and names a flag, a file or the argument at fault, with no traceback,
nothing on stdout and nothing written."""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from helpers import Reached, fuzz_settings, stub_the_work, timed
from hypothesis import HealthCheck, given
from hypothesis import strategies as st

from hri_demo.cli import describe, evaluate, run
from hri_demo.cli import tasks as tasks_cli
from hri_demo.model.config import ModelConfig
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.vilingmmt import ViLingMMT, save_checkpoint
from hri_demo.model.vocabulary import SPECIALS
from hri_demo.vocab import paths as locations


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, str]:
    """Inputs the argument lists point at: good and broken files of each kind."""
    root = tmp_path_factory.mktemp("inputs")
    (root / "folder").mkdir()
    (root / "file.txt").write_text("text\n")
    (root / "empty.pt").write_bytes(b"")
    (root / "images").mkdir()
    cv2.imwrite(str(root / "images" / "a.png"), np.zeros((40, 40, 3), np.uint8))
    words = [*SPECIALS, "a", "cup"]
    model = ViLingMMT(ModelConfig.tiny(vocab_size=len(words), image_size=32, width=0.02))
    save_checkpoint(root / "tiny.pt", model, words, CooccurrenceCounts.zeros(19).to_dict())
    juice = (locations.TASKS_DIR / "pour_juice.toml").read_text()
    (root / "my_juice.toml").write_text(juice.replace('"pour_juice"', '"my_juice"'))
    (root / "broken.toml").write_text('name = "broken"\ntime_limit_s = ' + "9" * 30 + "\n")
    (root / "deep.toml").write_text("x = " + "[" * 700 + "]" * 700 + "\n")
    names = ["folder", "file.txt", "empty.pt", "images", "tiny.pt", "my_juice.toml"]
    names += ["broken.toml", "deep.toml"]
    paths = {name: str(root / name) for name in names}
    paths["missing"] = str(root / "missing" / "x")
    paths["unwritable"] = "/sys/hri_demo_cannot_write_here"
    return paths


@pytest.fixture
def stubs(monkeypatch, tmp_path):
    stub_the_work(monkeypatch)
    monkeypatch.chdir(tmp_path)  # a junk relative --out that reaches the work lands here
    monkeypatch.delenv("DISPLAY", raising=False)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


TEXT = st.text(max_size=12)
NUMBERS = ["0", "1", "-1", "2", "x", "", "1e3", "nan", "inf", "9" * 30, "9" * 5000]


def values(good: list[str], bad: list[str], files_: tuple[str, ...] = ()):
    """Mostly a good value; else a bad one, a ``{file}`` reference or junk text."""
    good_ = st.sampled_from(good)
    bad_ = st.sampled_from(bad + [f"{{{f}}}" for f in files_]) if bad or files_ else TEXT
    return st.one_of(good_, good_, good_, bad_, TEXT)


OUT_FILES = ("folder", "file.txt", "missing", "unwritable")
RUN = {
    "--task": values(
        ["make_tea", "pour_juice", "{my_juice.toml}"],
        ["nope", "", "x/y"],
        ("broken.toml", "deep.toml", "folder", "file.txt", "missing"),
    ),
    "--policy": values(
        ["oracle", "none", "random", "handcrafted"],
        # never the shipped checkpoint (vilingmmt, vilingmmt=): loading 18 MB is not a bad input
        ["bogus", "vilingmmt:agree=0", "vilingmmt:x", "vilingmmt={empty.pt}"]
        + ["vilingmmt={file.txt}", "vilingmmt={missing}", "vilingmmt={tiny.pt}:agree=0"],
    ),
    "--seed": values(["0", "7"], NUMBERS),
    "--episode": values(["0", "3"], NUMBERS),
    "--split": values(["test", "train", "val"], ["bogus", ""]),
    "--video-fps": values(["2", "0.5"], NUMBERS),
    "--out": values(["{case}/out", "{case}/a/b"], [], OUT_FILES),
}
RUN_SWITCHES = ["--no-video", "--no-baseline", "--no-video", "--gui", "--bogus", "stray"]
EVALUATE = {
    "--tasks": values(
        ["all", "make_tea", "{my_juice.toml},make_tea"],
        ["make_tea,nope", ",", "{broken.toml}", "{deep.toml},make_tea", "{folder}"],
    ),
    "--policies": values(["none", "oracle,none"], ["bogus", "vilingmmt={empty.pt}", ""]),
    "--seeds": values(["0", "0-9", "0,2,5-7"], ["5-3", "0-99999999999", "-1", "x", "", "1-"]),
    "--split": values(["test", "test,val"], ["bogus", "all", ""]),
    "--workers": values(["1", "2"], NUMBERS),
    "--threads": values(["1"], NUMBERS),
    "--out": values(["{case}/out"], [], OUT_FILES),
}
DESCRIBE = {
    "--images": values(["{images}"], [], ("folder", "file.txt", "missing")),
    "--video": values(["{file.txt}"], [], ("missing", "images")),
    "--say": TEXT,
    "--checkpoint": values(["{tiny.pt}"], [], ("empty.pt", "file.txt", "missing", "folder")),
    "--out": values(["{case}/d.json", "{case}/x/d.json"], [], OUT_FILES),
}


@st.composite
def argv_of(draw, grammar: dict, switches: list[str], always: tuple[str, ...]):
    """An argument list: some of the flags with drawn values (or none), shuffled."""
    flags = draw(st.lists(st.sampled_from(sorted(grammar)), unique=True, max_size=len(grammar)))
    flags = list(dict.fromkeys([*always, *flags]))
    pairs = []
    for flag in draw(st.permutations(flags)):
        value = draw(grammar[flag])
        pairs.append([flag] if draw(st.integers(0, 15)) == 0 else [flag, value])
    if draw(st.booleans()):
        pairs += [[s] for s in draw(st.lists(st.sampled_from(switches), unique=True, max_size=2))]
    return [part for pair in pairs for part in pair]


TASK_WORDS = ["check", "list", "--help", "{my_juice.toml}", "{broken.toml}", "{deep.toml}"]
TASK_WORDS += ["{folder}", "{missing}", "{file.txt}", "{case}/x.toml", "x"]
TASKS_ARGV = st.one_of(
    st.just(["list"]),
    st.lists(st.one_of(st.sampled_from(TASK_WORDS), st.sampled_from(TASK_WORDS), TEXT), max_size=4),
)

COMMANDS = {
    "run": (run.main, argv_of(RUN, RUN_SWITCHES, ("--policy", "--out"))),
    "evaluate": (evaluate.main, argv_of(EVALUATE, ["--bogus"], ("--out",))),
    "describe": (
        describe.main,
        argv_of(DESCRIBE, ["--bogus"], ("--images", "--checkpoint", "--out")),
    ),
    "tasks": (tasks_cli.main, TASKS_ARGV),
}


def fill(arg: str, paths: dict[str, str]) -> str:
    """``arg`` with each ``{name}`` of ``paths`` replaced by its path."""
    for key, path in paths.items():
        arg = arg.replace("{" + key + "}", path)
    return arg


def listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def outcome(main, argv: list[str], capsys) -> tuple[object, str, str]:
    try:
        code = main(argv)
    except SystemExit as exit_:
        code = exit_.code
    except Reached:
        code = "work"
    out, err = capsys.readouterr()
    return code, out, err


def names_something(line: str, argv: list[str]) -> bool:
    """Whether an error line names a flag, a file, an argument or a value of ``argv``."""
    if "--" in line or "argument" in line or "FILE" in line or "{check,list}" in line:
        return True
    if any(a and line.startswith(f"error: {a}:") for a in argv):  # a file, named first
        return True
    return any(len(a) > 2 and a in line for a in argv) or ".toml" in line


def _fuzz(name: str, files: dict, tmp: Path, capsys, examples: int) -> dict:
    main, strategy = COMMANDS[name]
    stats = {"cases": 0, "work": 0, "ok": 0, "refused": 0, "max_s": 0.0}

    @fuzz_settings(examples, HealthCheck.function_scoped_fixture)
    @given(strategy)
    def check(template):
        case = Path(tempfile.mkdtemp(dir=tmp))
        argv = [fill(a, {**files, "case": str(case)}) for a in template]
        before = listing(Path(files["folder"]).parent)
        code, out, err = timed(lambda: outcome(main, argv, capsys), stats)
        if code in ("work", 0, None):
            stats["work" if code == "work" else "ok"] += 1
        else:
            lines = err.splitlines()
            assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (argv, err)
            assert names_something(lines[0], argv), (argv, lines[0])
            assert out == "" and not any(case.iterdir()), (argv, out)
            assert listing(Path(files["folder"]).parent) == before, argv
            stats["refused"] += 1
        assert "Traceback" not in err
        stats["cases"] += 1

    check()
    return stats


@pytest.mark.parametrize("examples", [40, pytest.param(2000, marks=pytest.mark.slow)])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_argument_lists_reach_the_work_or_give_one_line(
    stubs, files, tmp_path, capsys, command, examples
):
    stats = _fuzz(command, files, tmp_path, capsys, examples)
    print(f"cli {command}: {stats}")
    assert stats["cases"] == examples and stats["refused"] > 0
