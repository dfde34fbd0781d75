"""Training data from the simulator: boxes, determinism, splits, targets, reader, CLI."""

import json
import platform

import numpy as np
import pytest

from hri_demo.cli.generate_data import main as generate_data
from hri_demo.data.behaviours import draw_behaviour
from hri_demo.data.boxes import boxes_from_mask, detection_classes
from hri_demo.data.card import cpu_model, episode_digests, split_digest
from hri_demo.data.dataset import SimDataset
from hri_demo.data.generate import DATA_STREAM, record_episode
from hri_demo.envs.state import EpisodeState
from hri_demo.harness.episode import run_episode
from hri_demo.model.vocabulary import Vocabulary
from hri_demo.scoring.splits import episode_seed
from hri_demo.tasks.loader import TASK_FILES_VAR
from hri_demo.vocab.paths import ROOT


def _check_tight(mask, body, box):
    ys, xs = np.nonzero(mask == body)
    assert (box.x0, box.y0, box.x1, box.y1) == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)


def test_boxes_are_the_masks_pixel_extent_and_hidden_objects_have_none(tasks):
    s = EpisodeState(tasks["make_tea"], np.random.default_rng(0))
    try:
        w = s.world
        start = w.render(segmentation=True).segmentation
        assert {b.cls for b in boxes_from_mask(start, detection_classes(w))} == {"person"}
        while "get_teabag" not in s.done:
            s.advance(0.5)
        w.sim.set_base_pose("sugar", (0.0, 0.0, -0.2))  # inside the counter: hidden
        mask = w.render(segmentation=True).segmentation
        boxes = boxes_from_mask(mask, detection_classes(w))
        names = {b.cls for b in boxes}
        assert {"kettle", "teabag", "person"} <= names and "sugar" not in names
        for box in boxes:
            _check_tight(mask, w.sim.bodies[box.cls], box)
    finally:
        s.close()


def test_same_seed_same_records():
    a, fa = record_episode("pour_juice", "train", 1)
    b, fb = record_episode("pour_juice", "train", 1)
    assert a == b and all(np.array_equal(x, y) for x, y in zip(fa, fb, strict=True))


def test_the_split_digest_names_the_episodes_whose_records_differ(tmp_path):
    for name in ("a", "b"):
        (tmp_path / name / "episodes").mkdir(parents=True)
        for ep in ("make_tea-000000", "set_table-000001"):
            (tmp_path / name / "episodes" / f"{ep}.json").write_text('{"records": [1, 2]}')
    a, b = tmp_path / "a", tmp_path / "b"
    assert split_digest(a) == split_digest(b) and len(split_digest(a)) == 16
    (b / "episodes" / "set_table-000001.json").write_text('{"records": [1, 3]}')
    assert split_digest(a) != split_digest(b)
    da, db = episode_digests(a), episode_digests(b)
    assert [k for k in da if da[k] != db[k]] == ["set_table-000001"]


def _index_with(behaviour, split="train"):
    for i in range(100):
        rng = np.random.default_rng(
            np.random.SeedSequence(episode_seed(split, i), spawn_key=(DATA_STREAM,))
        )
        if draw_behaviour(rng) == behaviour:
            return i
    raise AssertionError(behaviour)


def test_target_suggestion_is_what_the_oracle_does():
    i = _index_with("oracle")
    episode, _ = record_episode("make_tea", "train", i)
    oracle = run_episode("make_tea", "oracle", episode_seed("train", i)).record
    acted = {
        (round(r["t"], 3), r["suggestion"])
        for r in episode["records"]
        if r["suggestion"] and not r["robot_busy"]
    }
    done = {
        (round(iv["t"], 3), f"move({iv['object']}, {iv['destination']})")
        for iv in oracle["interventions"]
    }
    assert acted == done and done


def test_records_name_the_object_of_the_move_the_robot_carries_out():
    """``robot_object``: None while the robot is idle; while busy, the object of the move started
    at the last idle frame (the oracle behaviour does the target move)."""
    episode, _ = record_episode("make_coffee", "train", _index_with("oracle"))
    records = episode["records"]
    assert [r["robot_object"] is not None for r in records] == [r["robot_busy"] for r in records]
    starts = [j for j in range(1, len(records)) if records[j]["robot_busy"]]
    starts = [j for j in starts if not records[j - 1]["robot_busy"]]
    assert len(starts) >= 3
    for j in starts:
        started = records[j - 1]["suggestion"]  # "move(obj, destination)"
        assert started.startswith(f"move({records[j]['robot_object']},")


@pytest.mark.parametrize("plain,shift", [("test", "shifted"), ("val", "val_shifted")])
def test_shifted_frames_differ_but_states_and_targets_match(plain, shift):
    test, ft = record_episode("pour_juice", plain, 0, seed=2_000_000)
    shifted, fs = record_episode("pour_juice", shift, 0, seed=2_000_000)
    for a, b in zip(test["records"], shifted["records"], strict=True):
        for key in ("t", "utterances", "references", "intent", "suggestion"):
            assert a[key] == b[key]
    diff = np.mean([np.abs(x.astype(int) - y).mean() for x, y in zip(ft, fs, strict=True)])
    assert diff > 5.0


def test_a_randomised_look_changes_the_frames_not_the_states_and_is_recorded():
    from hri_demo.envs.state import EpisodeConfig
    from hri_demo.sim.appearance import RANDOMISED_LOOK_SCALE

    plain, fp = record_episode("pour_juice", "train", 0)
    looked, fl = record_episode("pour_juice", "train", 0, config=EpisodeConfig(randomise_look=1.0))
    assert plain["meta"]["look_scale"] == 0 and plain["meta"]["randomise_look"] == 0
    assert looked["meta"]["look_scale"] == RANDOMISED_LOOK_SCALE
    for a, b in zip(plain["records"], looked["records"], strict=True):
        for key in ("t", "utterances", "references", "intent", "suggestion"):
            assert a[key] == b[key]
    assert np.mean([np.abs(x.astype(int) - y).mean() for x, y in zip(fp, fl, strict=True)]) > 5


def test_generating_into_data_of_another_look_is_a_clear_error(tmp_path, capsys):
    from hri_demo.data.split import generate
    from hri_demo.vocab.errors import DataError

    args = ["--split", "val", "--episodes", "1", "--out", str(tmp_path), "--workers", "1"]
    assert generate_data(args) == 0
    with pytest.raises(DataError, match=r"^--randomise-look 0.5: .* generated with 0.0 "):
        generate("val", 2, tmp_path, workers=1, randomise_look=0.5)  # the library raises
    with pytest.raises(SystemExit):
        generate_data([*args, "--episodes", "2", "--randomise-look", "0.5"])
    err = capsys.readouterr().err
    assert "--randomise-look 0.5" in err and "generated with 0.0" in err
    assert len(list((tmp_path / "val" / "episodes").glob("*.json"))) == 1  # nothing written
    with pytest.raises(SystemExit):
        generate_data([*args, "--randomise-look", "2"])


def test_tasks_flag_names_the_tasks_episodes_cycle_through(tmp_path, capsys, monkeypatch):
    # a broad training set: task files anywhere beside the registry's names, in one folder
    monkeypatch.setenv(TASK_FILES_VAR, "")  # the file added to the registry: undone after
    milk = str(ROOT / "examples/tasks/warm_milk.toml")
    args = ["--split", "val", "--episodes", "2", "--out", str(tmp_path), "--workers", "1"]
    assert generate_data([*args, "--tasks", f"{milk},pour_juice"]) == 0
    card = json.loads((tmp_path / "val" / "card.json").read_text())
    assert card["episodes_per_task"] == {"pour_juice": 1, "warm_milk": 1}
    capsys.readouterr()
    # the same folder with another task list would mix two data sets: refused, nothing written
    with pytest.raises(SystemExit):
        generate_data([*args, "--episodes", "3", "--tasks", "pour_juice"])
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--tasks:" in err
    assert "episode 0 of warm_milk, these tasks give it pour_juice" in err
    assert len(list((tmp_path / "val" / "episodes").glob("*.json"))) == 2
    with pytest.raises(SystemExit):
        generate_data([*args, "--tasks", "no_such_task"])
    assert "--tasks: unknown no_such_task" in capsys.readouterr().err


def test_a_learner_drives_the_robot_and_the_oracle_still_labels_every_frame():
    from hri_demo.data.generate import Learner
    from hri_demo.vocab.paths import POLICIES_DIR

    i = _index_with("oracle")
    learner = Learner(POLICIES_DIR / "vilingmmt.pt", 1.0)
    driven, _ = record_episode("make_tea", "train", i, learner=learner)
    plain, _ = record_episode("make_tea", "train", i)
    assert driven["meta"]["behaviour"] == "learner" and plain["meta"]["behaviour"] == "oracle"
    assert driven["meta"]["learner"] == {"checkpoint": str(learner.checkpoint), "share": 1.0}
    busy = lambda ep: [r["robot_busy"] for r in ep["records"]]  # noqa: E731
    assert busy(driven) != busy(plain)  # the learned robot moves at other times
    # the labels are the oracle's: a move wherever the oracle would start one
    assert any(r["suggestion"] for r in driven["records"] if not r["robot_busy"])
    j = _index_with("none")
    assert (
        record_episode("pour_juice", "train", j, learner=learner)[0]["records"]
        == (record_episode("pour_juice", "train", j)[0]["records"])
    )  # other behaviours are as without a learner


def test_a_bad_learner_flag_is_a_one_line_error(tmp_path, capsys):
    from hri_demo.vocab.paths import POLICIES_DIR

    args = ["--split", "val", "--episodes", "1", "--out", str(tmp_path), "--workers", "1"]
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(SystemExit):
        generate_data([*args, "--learner", str(tmp_path / "bad.pt")])
    assert "--learner" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        shipped = str(POLICIES_DIR / "vilingmmt.pt")
        generate_data([*args, "--learner", shipped, "--learner-share", "0"])
    assert "--learner-share" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        generate_data([*args, "--learner-only"])
    assert "--learner-only needs --learner" in capsys.readouterr().err
    assert not (tmp_path / "val").exists()  # nothing written
    assert generate_data(args) == 0
    with pytest.raises(SystemExit):
        generate_data([*args, "--episodes", "2", "--learner", shipped])
    assert "generated with no learner" in capsys.readouterr().err  # a folder never mixes them
    assert len(list((tmp_path / "val" / "episodes").glob("*.json"))) == 1


def test_learner_only_writes_the_episodes_the_learner_drives_and_nothing_else(tmp_path):
    from hri_demo.data.generate import Learner, learner_of
    from hri_demo.vocab.paths import POLICIES_DIR

    i = _index_with("oracle")  # the first oracle episode: those before it are of other kinds
    shipped = POLICIES_DIR / "vilingmmt.pt"
    args = ["--split", "train", "--episodes", str(i + 1), "--out", str(tmp_path)]
    flags = ["--workers", "1", "--learner", str(shipped), "--learner-share", "1", "--learner-only"]
    assert generate_data([*args, *flags]) == 0
    folder = tmp_path / "train" / "episodes"
    (written,) = folder.glob("*.json")
    meta = json.loads(written.read_text())["meta"]
    assert meta["index"] == i and meta["behaviour"] == "learner"
    assert learner_of(folder) == Learner(shipped, 1.0, only=True)


def test_test_split_says_paraphrases_no_training_record_has(tmp_path):
    train = [record_episode("pour_juice", "train", i)[0] for i in range(2)]
    test = record_episode("pour_juice", "test", 0)[0]
    said = lambda eps: {r["utterances"] for e in eps for r in e["records"]}  # noqa: E731
    last = lambda texts: {t.split(". ")[-1] for t in texts if t}  # noqa: E731
    assert last(said([test])) - last(said(train))


def test_cli_is_resumable_and_the_reader_reads_it_back(tmp_path, capsys):
    out = tmp_path / "data"
    assert (
        generate_data(["--split", "train", "--episodes", "1", "--out", str(out), "--workers", "1"])
        == 0
    )
    first = sorted((out / "train" / "episodes").iterdir())
    stamp = first[0].stat().st_mtime_ns
    assert (
        generate_data(["--split", "train", "--episodes", "2", "--out", str(out), "--workers", "1"])
        == 0
    )
    assert first[0].stat().st_mtime_ns == stamp  # not regenerated
    card = json.loads((out / "train" / "card.json").read_text())
    assert card["episodes"] == 2 and card["frames"] > 20 and "person" in card["boxes_per_class"]
    assert set(card["packages"]) == {"python", "numpy", "pybullet"}
    assert card["packages"]["numpy"] == np.__version__
    card_md = (out / "train" / "card.md").read_text()
    assert card["machine"]["cpu"] and card["machine"]["cpu"] in card_md
    assert len(card["episode_digests"]) == 2 and card["digest"] in card_md
    ds = SimDataset(out, "train")
    sample = ds[len(ds) - 1]
    assert sample.image.shape == (128, 128, 3) and len(sample.references) == 5
    assert len(sample.history) >= 1 and sample.history[-1] == tuple(
        sorted({b.cls for b in sample.boxes})
    )
    vocab = Vocabulary.build(ds.texts())
    assert (
        vocab.decode(vocab.encode("The person is making coffee")) == "the person is making coffee"
    )
    assert vocab.encode("zyzzyva")[0] == vocab.words.index("<unk>")


def test_reader_without_data_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no episodes"):
        SimDataset(tmp_path, "train")


def test_stemmed_encoding_maps_unknown_words_to_a_known_stem_only():
    vocab = Vocabulary.build(["Let me get a glass.", "I'm making toast.", "Where are the teabags?"])
    unk = vocab.ids["<unk>"]
    plain = vocab.encode("Where are the glasses? Toasted teabags, zyzzyva.")
    stemmed = vocab.encode("Where are the glasses? Toasted teabags, zyzzyva.", stems=True)
    assert vocab.decode(stemmed) == "where are the glass toast teabags"
    assert plain.count(unk) == 3 and stemmed.count(unk) == 1
    # a known word keeps its own id, even where a shorter word shares its stem
    assert vocab.encode("making toast", stems=True) == vocab.encode("making toast")


def test_encoding_asks_near_only_for_words_outside_vocabulary_and_stems():
    vocab = Vocabulary.build(["Let me get a glass of coffee."])
    asked = []

    def near(word):
        asked.append(word)
        return vocab.ids["coffee"] if word == "espresso" else None

    ids = vocab.encode("An espresso in the glasses", stems=True, near=near)
    assert vocab.decode(ids) == "coffee glass"  # "an", "in", "the" stay <unk>
    assert asked == ["an", "espresso", "in", "the"]  # "glasses" was read by its stem first
    assert vocab.encode("a glass", near=near) == vocab.encode("a glass") and len(asked) == 4


def test_the_cpu_model_is_read_from_cpuinfo_and_falls_back_without_it(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: Example CPU 9000 @ 3.0GHz\nflags\t: sse\n")
    assert cpu_model(info) == "Example CPU 9000 @ 3.0GHz"
    assert cpu_model(tmp_path / "absent") == (platform.processor() or platform.machine())
