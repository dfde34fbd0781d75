"""Task files by the thousand (hypothesis): the shipped files mutated as structures (values
replaced by huge numbers, deep nesting, long strings, wrong types, control characters; keys
deleted or added) and as text (bytes inserted or cut, deep keys and headers spliced in). The
contract: a file loads into a task whose strings are bounded and printable, or the loader
raises one :class:`TaskFileError` of one short line that starts with the file's path."""

from __future__ import annotations

import copy
import json
import tomllib
import unicodedata
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers import fuzz_settings, timed
from hypothesis import HealthCheck, given
from hypothesis import strategies as st

from hri_demo.tasks import limits
from hri_demo.tasks.loader import load_task, task_files
from hri_demo.tasks.schema import TaskFileError

SHIPPED = {path.stem: tomllib.loads(path.read_text()) for path in task_files()}
MAX_MESSAGE = 600  # characters of one error line: values are quoted shortened


@dataclass(frozen=True)
class Deep:
    """An array nested ``depth`` deep, written as text (a structure that deep would overflow the
    stack of this test's own writer and of hypothesis's printer first)."""

    depth: int


def toml_value(value) -> str:
    """TOML for a value (strings, numbers, booleans, arrays and inline tables)."""
    if isinstance(value, Deep):
        return "[" * value.depth + "1" + "]" * value.depth
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(repr(value), repr(value))
    if isinstance(value, int):
        return str(value) if value.bit_length() < 14_000 else "9" * 5000
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are TOML's (\uXXXX included)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{"
            + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items())
            + "}"
        )
    raise TypeError(type(value))


def toml_text(task: dict) -> str:
    lines = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in task.items() if k != "steps"]
    steps = task.get("steps")
    if isinstance(steps, list) and all(isinstance(s, dict) for s in steps):
        for step in steps:
            lines += [
                "",
                "[[steps]]",
                *(f"{json.dumps(k)} = {toml_value(v)}" for k, v in step.items()),
            ]
    elif "steps" in task:
        lines.append(f"steps = {toml_value(steps)}")
    return "\n".join(lines) + "\n"


CONTROL = st.sampled_from(["\n", "\t", "\x00", "\r", "\x1b", "\u2028", "\x7f", "\x85"])
JUNK = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -1, 10**19, 10**400, 10**5000, 2**64]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=30),
    st.builds(lambda s, n: s * n, st.text(min_size=1, max_size=8), st.integers(50, 20_000)),
    st.builds(lambda a, c, b: a + c + b, st.text(max_size=5), CONTROL, st.text(max_size=5)),
    st.lists(st.text(max_size=10), max_size=40),
    st.builds(Deep, st.integers(2, 700)),
    st.dictionaries(st.text(min_size=1, max_size=5), st.integers(), max_size=3),
)


@st.composite
def mutated_task(draw) -> dict:
    """A shipped task with up to four fields replaced, deleted or added."""
    task = copy.deepcopy(SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))])
    task["name"] = "fuzz"  # the file is written as fuzz.toml
    for _ in range(draw(st.integers(0, 4))):
        steps = task.get("steps") if isinstance(task.get("steps"), list) else []
        target = task
        if steps and isinstance(steps[0], dict) and draw(st.booleans()):
            target = steps[draw(st.integers(0, len(steps) - 1))]
            if not isinstance(target, dict):
                continue
        action = draw(st.sampled_from(["replace", "replace", "delete", "add", "steps"]))
        key = draw(st.sampled_from(sorted(target) or ["name"]))
        if action == "replace":
            target[key] = draw(JUNK)
        elif action == "delete":
            target.pop(key, None)
        elif action == "add":
            target[draw(st.text(min_size=1, max_size=12))] = draw(JUNK)
        elif steps:
            count = draw(st.integers(0, 60))
            task["steps"] = [dict(steps[i % len(steps)]) for i in range(count)]
    return task


@st.composite
def mutated_text(draw) -> bytes:
    """A shipped file's text (renamed to fuzz) with bytes or hostile lines spliced in or cut."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    text = (Path(task_files()[0]).parent / f"{name}.toml").read_text().replace(name, "fuzz")
    data = text.encode()
    at = draw(st.integers(0, len(data)))
    splice = draw(
        st.one_of(
            st.binary(max_size=20),
            st.sampled_from([b"[", b"]", b"{", b'"', b"'''", b'"""', b"\\", b"\x00", b"\xff"]),
            st.builds(lambda n: b"\na" + b".a" * n + b" = 1\n", st.integers(1, 40_000)),
            st.builds(lambda n: b"\n[" + b".".join([b"t"] * n) + b"]\n", st.integers(1, 40_000)),
            st.builds(lambda n: b"\nx = " + b"[" * n + b"]" * n + b"\n", st.integers(1, 1000)),
            st.builds(lambda n: b"\nx = " + b"7" * n + b"\n", st.integers(1, 6000)),
        )
    )
    cut = draw(st.integers(0, 3))
    return data[:at] + splice + data[at + cut :]


def check_contract(path: Path) -> str:
    """'loaded' or 'refused', or an assertion error saying how the contract broke."""
    try:
        task = load_task(path)
    except TaskFileError as err:
        message = str(err)
        assert message.startswith(str(path)), message[:200]
        assert "\n" not in message and len(message) <= MAX_MESSAGE, message[:MAX_MESSAGE]
        return "refused"
    texts = [task.name, task.intent, *(s.id for s in task.steps)]
    texts += [u for s in task.steps for u in (*s.utterances, *s.test_utterances, *s.val_utterances)]
    for text in texts:
        assert len(text) <= limits.MAX_TEXT_CHARS, text[:80]
        assert not any(unicodedata.category(c) in ("Cc", "Zl", "Zp") for c in text), text[:80]
    assert 1 <= task.time_limit_s <= 3600
    return "loaded"


def _fuzz(tmp: Path, strategy, examples: int, as_text) -> dict:
    stats = {"cases": 0, "loaded": 0, "refused": 0, "max_s": 0.0}

    @fuzz_settings(examples, HealthCheck.data_too_large)
    @given(strategy)
    def check(case):
        path = tmp / "fuzz.toml"
        path.write_bytes(as_text(case))
        stats[timed(lambda: check_contract(path), stats)] += 1
        stats["cases"] += 1

    check()
    return stats


EXAMPLES = [50, pytest.param(2000, marks=pytest.mark.slow)]


@pytest.mark.parametrize("examples", EXAMPLES)
def test_mutated_task_structures_load_or_give_one_line(tmp_path, examples):
    stats = _fuzz(tmp_path, mutated_task(), examples, lambda t: toml_text(t).encode())
    print(f"task structures: {stats}")
    assert stats["cases"] == examples and stats["refused"] > 0


@pytest.mark.parametrize("examples", EXAMPLES)
def test_mutated_task_texts_load_or_give_one_line(tmp_path, examples):
    stats = _fuzz(tmp_path, mutated_text(), examples, lambda b: b)
    print(f"task texts: {stats}")
    assert stats["cases"] == examples and stats["refused"] > 0


def test_unmutated_shipped_structures_load_through_the_fuzz_writer(tmp_path):
    """The writer above is faithful: a shipped task written by it loads as the shipped file."""
    for name, task in SHIPPED.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(toml_text(task))
        assert load_task(path).steps == load_task(task_files()[0].parent / f"{name}.toml").steps
