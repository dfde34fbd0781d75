"""Broken ViLing-MMT checkpoints: each measured case by name, then mutated checkpoints by the
thousand (hypothesis). The contract: a checkpoint either loads and the policy decides on a frame
with it, or ``load_checkpoint`` raises one :class:`CheckpointError` whose message is one line
naming the file; never another exception, never code run from the file."""

from __future__ import annotations

import copy
import io
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import fuzz_settings, timed
from hypothesis import HealthCheck, given
from hypothesis import strategies as st

from hri_demo.model.checkpoint_schema import RANGES
from hri_demo.model.config import ModelConfig
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.vilingmmt import (
    CHECKPOINT_ERRORS,
    ViLingMMT,
    load_checkpoint,
    load_members,
    save_checkpoint,
)
from hri_demo.model.vocabulary import SPECIALS
from hri_demo.policies.learned import ViLingPolicy
from hri_demo.vocab.errors import CheckpointError

WORDS = [*SPECIALS, "a", "cup", "kettle", "the", "to", "tray", "put", "making", "tea", "stove"]
CLASSES = 19
#: smaller still than ModelConfig.tiny(): each fuzz case builds and runs one (under 2 s)
TINY = ModelConfig.tiny(
    vocab_size=len(WORDS),
    image_size=32,
    width=0.02,
    d_model=16,
    region_dim=16,
    max_output_tokens=12,
)


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """One thread, as the policy runs beside other processes (PITFALLS: oversubscription)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def tiny_blob(members: int = 0) -> dict:
    """A valid checkpoint's plain fields, of a tiny untrained model (not trained: built)."""
    torch.manual_seed(0)
    cfg = TINY
    model = ViLingMMT(cfg).eval()
    extra = [ViLingMMT(cfg).eval() for _ in range(members)]
    blob = {
        "config": cfg.to_dict(),
        "state_dict": model.state_dict(),
        "vocab": list(WORDS),
        "prior": CooccurrenceCounts.zeros(CLASSES).to_dict(),
        "extra": {},
    }
    if extra:
        blob["members"] = [
            {
                "config": m.config.to_dict(),
                "state_dict": {
                    k: v for k, v in m.state_dict().items() if not k.startswith("detector.")
                },
            }
            for m in extra
        ]
    return blob


BLOB = tiny_blob()
ENSEMBLE = tiny_blob(members=1)


def write(path: Path, value) -> Path:
    torch.save(value, path)
    return path


def refused(path: Path) -> str:
    with pytest.raises(CheckpointError) as info:
        load_checkpoint(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and len(message) < 400, message
    return message


def works(path: Path) -> None:
    """The policy loads the file and decides on one frame."""
    policy = ViLingPolicy(path, near_words=0)
    policy.reset(None, np.random.default_rng(0))
    image = np.full((48, 48, 3), 127, np.uint8)
    policy.describe(image, "I need a cup", busy=False)


def test_tiny_checkpoint_saved_by_the_model_code_loads_and_decides(tmp_path):
    model = ViLingMMT(TINY)
    prior = CooccurrenceCounts.zeros(CLASSES).to_dict()
    save_checkpoint(tmp_path / "m.pt", model, list(WORDS), prior, half=True)
    works(tmp_path / "m.pt")
    works(write(tmp_path / "e.pt", ENSEMBLE))
    assert len(load_members(*load_checkpoint(tmp_path / "e.pt"))) == 2


def _set(path: tuple, value):
    def mutate(blob):
        node = blob
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return blob

    return mutate


def _drop(*path):
    def mutate(blob):
        node = blob
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
        return blob

    return mutate


STATE_KEY = next(iter(BLOB["state_dict"]))
FLOAT_KEY = next(k for k, v in BLOB["state_dict"].items() if v.is_floating_point())
#: (test id, a broken checkpoint from the valid tiny one, what the message says)
BROKEN = [
    ("bare-tensor", lambda b: torch.zeros(3), "expected a dict with config"),
    ("list", lambda b: [1, 2, 3], "expected a dict with config"),
    ("no-config", _drop("config"), "no 'config'"),
    ("config-list", _set(("config",), [1]), "config: expected a dict"),
    ("image-size-zero", _set(("config", "image_size"), 0), "'image_size' is 0, outside 32..1024"),
    ("image-size-float", _set(("config", "image_size"), 64.5), "'image_size' must be a whole"),
    ("width-nan", _set(("config", "width"), float("nan")), "'width' is nan"),
    ("heads-misfit", _set(("config", "n_heads"), 3), "d_model 16 is not a multiple of n_heads"),
    ("no-decoder", _set(("config", "decoder_layers"), 0), "'decoder_layers' is 0, outside 1..32"),
    ("eight-anchors", _set(("config", "anchors"), [[4, 4]] * 8), "'anchors' must be 9 pairs"),
    ("anchor-negative", _set(("config", "anchors"), [[4, -4]] * 9), "'anchors' must be 9 pairs"),
    ("anchor-string", _set(("config", "anchors"), "big"), "'anchors' must be 9 pairs"),
    ("unknown-config-key", _set(("config", "colour"), 1), "config: unknown field 'colour'"),
    ("robot-state-int", _set(("config", "robot_state"), 1), "'robot_state' must be true or"),
    ("huge-model", _set(("config", "d_model"), 10**9), "'d_model' is 1000000000, outside"),
    ("vocab-string", _set(("vocab",), "a cup"), "vocab: expected a list of words"),
    ("vocab-ints", _set(("vocab",), list(range(15))), "vocab: expected a list of words"),
    ("vocab-five-words", _set(("vocab",), ["a", "b", "c", "d", "e"]), "special tokens"),
    ("vocab-short", _set(("vocab",), WORDS[:-1]), "14 words, the config says 15"),
    ("vocab-twice", _set(("vocab",), [*WORDS[:-1], "cup"]), "a word is listed twice"),
    ("vocab-newline", _set(("vocab",), [*WORDS[:-1], "a\nb"]), "unprintable"),
    ("prior-missing", _drop("prior"), "no 'prior'"),
    ("prior-short", _set(("prior", "n"), [0] * 5), "prior: 'n' must be 19 counts"),
    ("prior-negative", _set(("prior", "nn", 0, 0), -1), "'nn' must be 19 rows"),
    ("prior-huge", _set(("prior", "n", 0), 10**30), "'n' must be 19 counts"),
    ("state-missing-key", _drop("state_dict", STATE_KEY), "missing weight"),
    ("state-extra-key", _set(("state_dict", "ghost.weight"), torch.zeros(1)), "unexpected"),
    ("state-wrong-shape", _set(("state_dict", FLOAT_KEY), torch.zeros(2, 2)), "the config needs"),
    ("state-not-tensor", _set(("state_dict", FLOAT_KEY), [1.0]), "not a tensor"),
    ("state-nan", lambda b: b["state_dict"][FLOAT_KEY].fill_(float("nan")) is None or b, "NaN"),
    ("extra-list", _set(("extra",), []), "'extra' must be a dict"),
    ("members-dict", _set(("members",), {}), "'members' must be a list"),
]


@pytest.mark.parametrize(
    ("mutate", "expected"), [c[1:] for c in BROKEN], ids=[c[0] for c in BROKEN]
)
def test_broken_checkpoint_is_one_line_naming_the_field(tmp_path, mutate, expected):
    path = write(tmp_path / "broken.pt", mutate(copy.deepcopy(BLOB)))
    assert expected in refused(path)


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("width", 0.125, "'width' differs from the first model's detector"),
        ("vocab_size", 14, "vocabulary size differs"),
        ("image_size", 0, "member 1: config: 'image_size' is 0"),
    ],
)
def test_ensemble_member_that_does_not_fit_is_named(tmp_path, key, value, expected):
    blob = copy.deepcopy(ENSEMBLE)
    blob["members"][0]["config"][key] = value
    assert expected in refused(write(tmp_path / "e.pt", blob))


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"", "the file is empty"),  # was EOFError
        (b"just some text\n", "not a torch checkpoint file"),  # was IndexError: pop from empty list
        (b"PK\x03\x04" + b"\x00" * 64, "not a torch checkpoint file"),
    ],
    ids=["zero-bytes", "text", "bad-zip"],
)
def test_file_that_is_not_a_torch_checkpoint_is_one_line(tmp_path, content, expected):
    path = tmp_path / "m.pt"
    path.write_bytes(content)
    assert expected in refused(path)


def test_truncated_checkpoint_is_one_line(tmp_path):
    data = (write(tmp_path / "whole.pt", BLOB)).read_bytes()
    (tmp_path / "cut.pt").write_bytes(data[: len(data) // 2])
    assert "not a torch checkpoint file" in refused(tmp_path / "cut.pt")


def test_folder_given_as_checkpoint_is_one_line(tmp_path):
    assert "is a folder" in refused(tmp_path)


class _Evil:
    def __reduce__(self):
        return (exec, ("import pathlib; pathlib.Path('pwned').touch()",))


def test_pickle_payload_is_refused_as_a_checkpoint_error_and_runs_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "evil.pt"
    path.write_bytes(pickle.dumps({"config": _Evil()}))
    assert "refused by torch.load(weights_only=True)" in refused(path)
    torch.save({"config": _Evil()}, tmp_path / "evil_zip.pt")
    assert "refused by torch.load" in refused(tmp_path / "evil_zip.pt")
    assert not (tmp_path / "pwned").exists()


def test_checkpoint_errors_still_include_the_one_type():
    assert CheckpointError in CHECKPOINT_ERRORS


# ------------------------------------------------------------------------------------ fuzzing

FLOAT_KEYS = [k for k, v in BLOB["state_dict"].items() if v.is_floating_point()]
WEIRD = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**40), max_value=10**40),
    st.sampled_from([0, -1, 1, 2**31, 2**63, 10**400]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=50),
    st.text(min_size=1, max_size=20).map(lambda s: s * 5000),
    st.lists(st.integers(-5, 50), max_size=20),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
    st.builds(lambda n: torch.zeros(n), st.integers(0, 5)),
    st.builds(lambda n: list(WORDS[:n]), st.integers(0, len(WORDS))),
)


def _copy(value):
    """A copy of a checkpoint's dicts and lists that shares its tensors (never changed in place
    by the mutations below; a deep copy of the weights would take most of each case's time)."""
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


#: config numbers whose upper end is valid but makes inference slow in proportion (a 1024 px
#: image, 256 regions): only their lower end is drawn, as time is not what a bad input costs
COSTLY = ("image_size", "max_regions", "max_output_tokens", "max_utterance_tokens", "roi_size")


def _in_range(key: str):
    """A config value at one end of its allowed range (a valid but unusual checkpoint)."""
    low, high = RANGES[key]
    ends = [low] if key in COSTLY else [low, high]
    whole = isinstance(getattr(TINY, key), int)
    return st.sampled_from([int(v) for v in ends] if whole else ends)


@st.composite
def mutated_blob(draw):
    """The valid tiny checkpoint with up to three fields replaced (by junk or by values at the
    ends of their ranges), deleted or reshaped."""
    blob = _copy(draw(st.sampled_from([BLOB, ENSEMBLE])))
    for _ in range(draw(st.integers(0, 3))):
        where = draw(st.sampled_from(["top", "config", "vocab", "prior", "state", "shape"]))
        if where == "top":
            key = draw(st.sampled_from([*blob, "members", "junk"]))
            if draw(st.booleans()) and key in blob:
                del blob[key]
            else:
                blob[key] = draw(WEIRD)
        elif where == "config" and isinstance(blob.get("config"), dict):
            key = draw(st.sampled_from([*blob["config"], "unknown"]))
            valid = key in RANGES and draw(st.booleans())
            blob["config"][key] = draw(_in_range(key) if valid else WEIRD)
        elif where == "vocab" and isinstance(blob.get("vocab"), list) and blob["vocab"]:
            index = draw(st.integers(0, len(blob["vocab"]) - 1))
            blob["vocab"][index] = draw(WEIRD)
        elif where == "prior" and isinstance(blob.get("prior"), dict):
            key = draw(st.sampled_from(["n", "nn"]))
            blob["prior"][key] = draw(WEIRD)
        elif where in ("state", "shape") and isinstance(blob.get("state_dict"), dict):
            key = draw(st.sampled_from(FLOAT_KEYS))
            old = blob["state_dict"].get(key)  # junk may have replaced the whole dict
            if where == "shape":
                shape = getattr(old, "shape", (1,))  # an earlier mutation may have left junk
                blob["state_dict"][key] = torch.zeros(*[draw(st.integers(0, 4)) for _ in shape])
            else:
                blob["state_dict"][key] = draw(WEIRD)
    return blob


def _serialise(blob, cut: float | None) -> bytes:
    buffer = io.BytesIO()
    torch.save(blob, buffer)
    data = buffer.getvalue()
    return data if cut is None else data[: int(len(data) * cut)]


def _contract(path: Path) -> str:
    """'loaded' (and decided on a frame) or 'refused' with one line naming the file."""
    try:
        works(path)
    except CheckpointError as err:
        message = str(err)
        assert "\n" not in message and str(path) in message and len(message) < 400, message
        return "refused"
    return "loaded"


def _fuzz_checkpoints(tmp: Path, examples: int) -> dict:
    stats = {"cases": 0, "loaded": 0, "refused": 0, "max_s": 0.0}

    @fuzz_settings(examples, HealthCheck.data_too_large)
    @given(mutated_blob(), st.one_of(st.none(), st.floats(0.0, 0.999)))
    def check(blob, cut):
        path = tmp / "fuzz.pt"
        path.write_bytes(_serialise(blob, cut))
        stats[timed(lambda: _contract(path), stats)] += 1
        stats["cases"] += 1

    check()
    return stats


@pytest.mark.parametrize("examples", [30, pytest.param(2000, marks=pytest.mark.slow)])
def test_mutated_checkpoints_load_and_decide_or_give_one_line(tmp_path, examples):
    stats = _fuzz_checkpoints(tmp_path, examples)
    print(f"checkpoints: {stats}")
    assert stats["cases"] == examples and stats["refused"] > 0 and stats["loaded"] > 0
