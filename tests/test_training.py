"""Training ViLing-MMT: the tiny config trains and its loss falls; checkpoints round-trip safely."""

import importlib.util
import json
import os
import pickle
import shutil
import statistics
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from helpers import model_inputs

import hri_demo.training.train as train_module
from hri_demo.cli.describe import main as describe
from hri_demo.cli.generate_data import main as generate_data
from hri_demo.cli.results import main as results
from hri_demo.cli.train import main as train
from hri_demo.data.card import split_digest
from hri_demo.data.dataset import SimDataset
from hri_demo.data.generate import look_of
from hri_demo.envs.collab import CollabEnv
from hri_demo.harness.batch import Job, run_job
from hri_demo.harness.episode import run_episode
from hri_demo.harness.regression import compare, recorded_rows
from hri_demo.model.config import ModelConfig
from hri_demo.model.inputs import CLASSES, class_index
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.vilingmmt import (
    CHECKPOINT_ERRORS,
    ViLingMMT,
    load_checkpoint,
    load_members,
    save_checkpoint,
)
from hri_demo.model.vocabulary import SPECIALS, Vocabulary
from hri_demo.policies.learned import ViLingPolicy
from hri_demo.policies.registry import make_policy
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.scoring.splits import library_files
from hri_demo.tasks.loader import TASK_FILES_VAR, load_task, scan_tasks
from hri_demo.training import stages
from hri_demo.training.adapt import FINE_TUNED, AdaptOptions, _word_dropouts
from hri_demo.training.augment import Randomisation
from hri_demo.training.moves import intent_key
from hri_demo.training.recipes import CONFIGS, recipe_of, same_recipe
from hri_demo.training.stages import (
    IGNORED,
    cache_split,
    collate,
    detect_split,
    prior_from,
    segments,
)
from hri_demo.training.train import member_path, thread_shares
from hri_demo.vocab.actions import encode
from hri_demo.vocab.errors import TrainingError
from hri_demo.vocab.paths import ROOT, TASKS_DIR
from hri_demo.vocab.text import tokenize


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    for split, n in (("train", "2"), ("test", "1")):
        args = ["--split", split, "--episodes", n, "--out", str(root), "--workers", "1"]
        assert generate_data(args) == 0
    return root


@pytest.fixture(scope="module")
def trained(data, tmp_path_factory):
    """A tiny checkpoint, trained once for the tests of this module."""
    out = tmp_path_factory.mktemp("train") / "v.pt"
    assert train(["--config", "tiny", "--data", str(data), "--out", str(out)]) == 0
    return out


def _table(blob) -> set[tuple[str, str, str]]:
    return {(i, o, d) for i, moves in blob["extra"]["intent_moves"].items() for o, d in moves}


def _helpable(tasks) -> set[tuple[str, str, str]]:
    return {
        (intent_key(t.intent), s.object, s.destination) for t in tasks for s in t.helpable_steps
    }


def _log(path):
    return [json.loads(line) for line in path.with_suffix(".log.jsonl").read_text().splitlines()]


def test_tiny_config_trains_and_its_loss_falls(data, trained):
    rows = _log(trained)
    losses = [r["loss"] for r in rows if r.get("stage") == "encoder_decoder"]
    assert len(losses) == 8 and losses[-1] < 0.6 * losses[0]
    model, blob = load_checkpoint(trained)
    assert blob["extra"]["epoch"] == 8 and model.config.use_graph
    assert blob["extra"]["train_seconds"] > 0
    moves = _table(blob)  # what the oracle did unasked: helpable steps of the six only
    assert moves and moves <= _helpable(scan_tasks(TASKS_DIR).tasks.values())
    (report,) = [r for r in rows if r.get("stage") == "detector_map"]  # on the test split
    assert report["split"] == "test" and set(report["ap"]) == set(CLASSES)
    assert all(ap is None or 0 <= ap <= 1 for ap in report["ap"].values())


def test_rerun_resumes_and_ship_writes_a_compact_float16_copy(data, trained, tmp_path):
    shipped = tmp_path / "shipped.pt"
    args = ["--config", "tiny", "--data", str(data), "--out", str(trained), "--ship", str(shipped)]
    assert train(args) == 0
    assert any("resumed_from_epoch" in r for r in _log(trained))
    full, _ = load_checkpoint(trained)
    compact, blob = load_checkpoint(shipped)
    assert all(
        v.dtype == torch.float16 for v in blob["state_dict"].values() if v.is_floating_point()
    )
    assert shipped.stat().st_size < 0.6 * trained.stat().st_size
    with torch.no_grad():
        a, b = full(*model_inputs(full.config)), compact(*model_inputs(full.config))
    assert torch.allclose(a, b, atol=0.05, rtol=0.05) and not torch.equal(a, b)


def test_no_graph_ablation_can_share_the_trained_detector(data, trained, tmp_path):
    out = tmp_path / "g.pt"
    args = ["--config", "tiny", "--data", str(data), "--out", str(out), "--no-graph"]
    assert train([*args, "--detector", str(trained)]) == 0
    model, _ = load_checkpoint(out)
    source, _ = load_checkpoint(trained)
    assert model.relation is None and not model.config.use_graph
    for (k, v), w in zip(
        model.detector.state_dict().items(), source.detector.state_dict().values(), strict=True
    ):
        assert torch.equal(v, w), k
    assert not any(r.get("stage") == "detector" and "epoch" in r for r in _log(out))


def test_stage_two_from_a_shared_detector_equals_the_full_run(data, trained, tmp_path):
    """Loading --detector's checkpoint does not draw from the init stream: the same seed gives
    the same stage two as the run that trained the detector itself."""
    out = tmp_path / "again.pt"
    args = ["--config", "tiny", "--data", str(data), "--out", str(out), "--threads", "2"]
    assert train([*args, "--detector", str(trained)]) == 0
    full, _ = load_checkpoint(trained)
    again, _ = load_checkpoint(out)
    for (k, v), w in zip(full.state_dict().items(), again.state_dict().values(), strict=True):
        assert torch.equal(v, w), k


def test_a_recipe_refuses_data_generated_with_another_look(data, tmp_path, capsys):
    """The fixture's training split has generate_data's default look (0.5 randomised, as every
    recipe needs); a copy whose episodes say --randomise-look 0 does not train."""

    assert look_of(data / "train" / "episodes") == 0.5 and look_of(data / "test" / "episodes") == 0
    plain = tmp_path / "plain"
    shutil.copytree(data / "train", plain / "train")
    for path in (plain / "train" / "episodes").glob("*.json"):
        episode = json.loads(path.read_text())
        episode["meta"]["randomise_look"] = 0.0
        path.write_text(json.dumps(episode))
    with pytest.raises(SystemExit):
        train(["--config", "tiny", "--data", str(plain), "--out", str(tmp_path / "v.pt")])
    err = capsys.readouterr().err.strip()
    assert "--randomise-look 0.0" in err and "--config tiny needs 0.5" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "v.pt").exists()


def test_training_refuses_data_of_another_generator_version(data, tmp_path, capsys):
    """Version 4 changed every target (the oracle's priority): older data must not train."""

    old = tmp_path / "old"
    shutil.copytree(data / "train", old / "train")
    first = sorted((old / "train" / "episodes").glob("*.json"))[0]
    episode = json.loads(first.read_text())
    episode["meta"]["generator_version"] = "3"
    first.write_text(json.dumps(episode))
    with pytest.raises(SystemExit) as exit_:
        train(["--config", "tiny", "--data", str(old), "--out", str(tmp_path / "v.pt")])
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and len(err.splitlines()) == 1, err
    assert "generator version 3" in err and not (tmp_path / "v.pt").exists()
    args = ["--split", "train", "--episodes", "3", "--out", str(old), "--workers", "1"]
    with pytest.raises(SystemExit):  # nor be topped up with new episodes
        generate_data(args)
    assert "generator version 3" in capsys.readouterr().err
    assert len(list((old / "train" / "episodes").glob("*.json"))) == 2


def test_detector_flag_names_an_unreadable_file(data, tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    args = ["--config", "tiny", "--data", str(data), "--out", str(tmp_path / "x.pt")]
    with pytest.raises(SystemExit) as exit_:
        train([*args, "--detector", str(bad)])
    assert exit_.value.code == 2 and "--detector" in capsys.readouterr().err


def test_resuming_with_another_recipe_is_a_clear_error(data, trained, capsys):
    before = trained.read_bytes()
    with pytest.raises(SystemExit) as exit_:
        train(["--config", "default", "--data", str(data), "--out", str(trained)])
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and len(err.splitlines()) == 1
    assert err.startswith(f"error: --out {trained}: trained with --config tiny")
    assert trained.read_bytes() == before  # nothing lost


def test_seed_flag_is_stored_in_the_recipe_and_resuming_with_another_seed_is_refused(
    data, trained, tmp_path, capsys
):
    out = tmp_path / "s1.pt"
    args = ["--config", "tiny", "--data", str(data), "--detector", str(trained), "--out", str(out)]
    assert train([*args, "--seed", "1"]) == 0
    _, blob = load_checkpoint(out)
    assert blob["extra"]["train_config"]["seed"] == 1
    before = out.read_bytes()
    with pytest.raises(SystemExit) as exit_:
        train(args)  # seed 0, the config's
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and "--seed 1, not --config tiny --seed 0" in err
    assert out.read_bytes() == before


def test_saved_and_reloaded_checkpoint_gives_identical_outputs(tmp_path):
    cfg = ModelConfig.tiny(vocab_size=50)
    model = ViLingMMT(cfg).eval()
    vocab = [*SPECIALS, *(f"w{i}" for i in range(50 - len(SPECIALS)))]
    prior = CooccurrenceCounts.zeros(cfg.num_classes).to_dict()
    save_checkpoint(tmp_path / "m.pt", model, vocab, prior)
    again, blob = load_checkpoint(tmp_path / "m.pt")
    with torch.no_grad():
        assert torch.equal(model(*model_inputs(cfg)), again(*model_inputs(cfg)))
    assert blob["vocab"] == vocab


class _Evil:
    def __reduce__(self):
        return (exec, ("import pathlib; pathlib.Path('pwned').touch()",))


def test_loading_never_runs_code_from_the_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "evil.pt"
    path.write_bytes(pickle.dumps({"config": _Evil()}))
    with pytest.raises(pickle.UnpicklingError):
        load_checkpoint(path)
    assert not (tmp_path / "pwned").exists()


def test_learned_policy_and_describe_run_on_a_trained_checkpoint(trained, tmp_path, capsys):

    out = trained
    policy = make_policy(f"vilingmmt={out}")
    assert not policy.privileged
    env = CollabEnv("make_tea")
    obs, _ = env.reset(seed=0)
    policy.reset(env.task, np.random.default_rng(0))
    for _ in range(3):
        decision = policy.act(obs)  # no ground truth is passed
        obs, *_ = env.step(encode(decision.move))
        assert isinstance(decision.description, str)
    env.close()
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "a.png"), np.zeros((240, 320, 3), np.uint8))  # any size
    (frames / "b.png").write_bytes(b"not an image")
    with pytest.raises(SystemExit) as exit_:
        describe(
            ["--images", str(frames), "--checkpoint", str(out), "--out", str(tmp_path / "d.json")]
        )
    assert exit_.value.code == 2 and "b.png: cannot read this image" in capsys.readouterr().err
    (frames / "b.png").unlink()
    assert (
        describe(
            [
                "--images",
                str(frames),
                "--checkpoint",
                str(out),
                "--out",
                str(tmp_path / "d.json"),
                "--say",
                "I'll boil some water.",
            ]
        )
        == 0
    )
    rows = json.loads((tmp_path / "d.json").read_text())
    assert rows[0]["frame"] == "a.png" and "suggestion" in rows[0]


def test_results_doc_is_generated_from_an_evaluation(data, trained, tmp_path, capsys):
    rows = [run_job(Job("make_tea", p, "test", 0)) for p in (f"vilingmmt={trained}", "none")]
    rows[0]["policy"] = "vilingmmt"  # as the shipped checkpoint is named
    folder = tmp_path / "eval"
    folder.mkdir()
    (folder / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = tmp_path / "results.md"
    args = ["--eval", str(folder), "--checkpoint", str(trained), "--data", str(data)]
    assert results([*args, "--out", str(out)]) == 0
    text = out.read_text()
    for part in ("## Targets", "| test | proactive F1 | vilingmmt | ≥ 0.95 |", "AP@0.5", "paper"):
        assert part in text
    recorded = recorded_rows(out.with_suffix(".json"))
    assert list(recorded) == [("test", "make_tea", "vilingmmt", 0)]
    assert compare(list(recorded.values()), recorded) == []
    assert "has not finished" in capsys.readouterr().err  # the folder has no summary.json
    docs = [(p, p.stat().st_mtime) for p in (ROOT / "docs").glob("results.*")]
    assert results(args) == 0  # no --out: the page goes beside the evaluation, never docs/
    assert (folder / "results.md").is_file() and (folder / "results.json").is_file()
    assert [(p, p.stat().st_mtime) for p in (ROOT / "docs").glob("results.*")] == docs
    with pytest.raises(SystemExit) as exit_:
        results(["--eval", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x.md")])
    assert exit_.value.code == 2 and "--eval" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        results([*args, "--out", str(tmp_path / "page")])
    assert exit_.value.code == 2 and "FILE.md" in capsys.readouterr().err


def _reseeded(trained, path, seed, **changes):
    """A copy of ``trained`` whose stored recipe says ``seed`` (and ``changes``)."""
    blob = torch.load(trained, map_location="cpu", weights_only=True)
    blob["extra"]["train_config"] |= {"seed": seed, **changes}
    torch.save(blob, path)
    return path


@pytest.fixture(scope="module")
def tea_rows(trained):
    """``trained``'s and ``none``'s rows of one make_tea test episode."""
    return [run_job(Job("make_tea", p, "test", 0)) for p in (f"vilingmmt={trained}", "none")]


def test_results_tabulate_other_training_seeds_beside_the_shipped_file(
    data, trained, tea_rows, tmp_path
):
    shipped = [{**tea_rows[0], "policy": "vilingmmt"}, tea_rows[1]]
    files = [_reseeded(trained, tmp_path / f"s{s}.pt", s) for s in (2, 1)]
    # the copies hold the same weights, so their episode is tea_rows[0]'s
    theirs = [{**tea_rows[0], "policy": f"vilingmmt={f}"} for f in files]
    tallies = [  # seed 2: half right; seed 1: all right (the rows' own tallies replaced)
        Counts(interventions=2, correct=1, wrong=1, opportunities=2, helped=1, missed=1),
        Counts(interventions=1, correct=1, opportunities=1, helped=1),
    ]
    for row, tally in zip(theirs, tallies, strict=True):
        row["counts"] = tally.to_json()
    for name, rows in (("eval", shipped), ("retrains", [*theirs, tea_rows[1]])):
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = tmp_path / "results.md"
    args = ["--eval", str(tmp_path / "eval"), "--checkpoint", str(trained), "--data", str(data)]
    assert results([*args, "--out", str(out), "--retrains", str(tmp_path / "retrains")]) == 0
    text = out.read_text()
    f1 = [decision_metrics(Counts(**shipped[0]["counts"])).f1]
    f1 += [decision_metrics(t).f1 for t in reversed(tallies)]  # seeds 1, 2
    assert "| split | metric | seed 0 (shipped) | seed 1 | seed 2 | mean ± sd |" in text
    row = next(line for line in text.splitlines() if line.startswith("| test | F1 | "))
    mean, sd = statistics.fmean(f1), statistics.stdev(f1)
    assert row == f"| test | F1 | {f1[0]:.3f} | 1.000 | 0.500 | **{mean:.3f} ± {sd:.3f}** |"
    assert f"| test | proactive F1, mean of 3 training seeds (sd {sd:.3f}) | vilingmmt |" in text
    assert f"--policies vilingmmt={files[1]},vilingmmt={files[0]} --seeds 0 " in text
    assert [r["seed"] for r in json.loads(out.with_suffix(".json").read_text())["retrains"]] == [
        0,
        1,
        2,
    ]


@pytest.mark.parametrize(
    "change, message",
    [
        ({"seed": 0}, "has training seed 0, as"),
        ({"seed": 1, "lr": 0.5}, "train_config 'lr' differs from"),
    ],
)
def test_results_refuse_a_retrain_of_another_recipe_or_a_seed_twice(
    data, trained, tea_rows, tmp_path, capsys, change, message
):
    row = tea_rows[0]
    (tmp_path / "eval").mkdir()
    (tmp_path / "eval" / "results.jsonl").write_text(json.dumps({**row, "policy": "vilingmmt"}))
    other = _reseeded(trained, tmp_path / "other.pt", **change)
    (tmp_path / "retrains").mkdir()
    (tmp_path / "retrains" / "results.jsonl").write_text(
        json.dumps({**row, "policy": f"vilingmmt={other}"})
    )
    args = ["--eval", str(tmp_path / "eval"), "--checkpoint", str(trained), "--data", str(data)]
    with pytest.raises(SystemExit) as exit_:
        results([*args, "--out", str(tmp_path / "r.md"), "--retrains", str(tmp_path / "retrains")])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r.md").exists()


def _adapted(trained, path, seed, **changes):
    """A copy of ``trained`` that says ``train --adapt --seed SEED`` wrote it (and ``changes``)."""
    blob = torch.load(trained, map_location="cpu", weights_only=True)
    options = {"episodes": 8, "replay": 4, "threads": 1, "seed": seed, **changes}
    blob["extra"] |= {"adapt_options": options, "adapted_tasks": ["gen_001_lunch"]}
    torch.save(blob, path)
    return path


def test_results_tell_adapt_seeds_of_one_base_file_apart(data, trained, tea_rows, tmp_path, capsys):
    """Files ``train --adapt`` wrote from one base differ in their adapt ``--seed``: those are
    the retrains (the base's training seed is the same for each), and an adapt of other
    options, or a file that was not adapted, is another recipe."""
    shipped = _adapted(trained, tmp_path / "shipped.pt", 0)
    files = [_adapted(trained, tmp_path / f"a{s}.pt", s, threads=2) for s in (1, 2)]
    rows = {"eval": [{**tea_rows[0], "policy": "vilingmmt"}, tea_rows[1]]}
    rows["retrains"] = [{**tea_rows[0], "policy": f"vilingmmt={f}"} for f in files]
    for name, mine in rows.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in mine))
    args = ["--eval", str(tmp_path / "eval"), "--checkpoint", str(shipped), "--data", str(data)]
    out, retrains = tmp_path / "r.md", ["--retrains", str(tmp_path / "retrains")]
    assert results([*args, "--out", str(out), *retrains]) == 0
    text = out.read_text()
    assert "proactive F1, mean of 3 adapt seeds (sd 0.000)" in text  # the same weights
    assert "## How much a retrain varies (adapt seeds)" in text
    assert [r["seed"] for r in json.loads(out.with_suffix(".json").read_text())["retrains"]] == [
        0,
        1,
        2,
    ]
    for write, message in (
        (lambda: _adapted(trained, files[0], 1, episodes=16), "adapt 'episodes' differs from"),
        (lambda: shutil.copy(trained, files[0]), "not written by train --adapt, as"),
    ):
        write()
        with pytest.raises(SystemExit) as exit_:
            results([*args, "--out", str(tmp_path / "x.md"), *retrains])
        err = capsys.readouterr().err.splitlines()[-1]
        assert exit_.value.code == 2 and message in err and str(files[0]) in err, err


def test_stage_one_runs_on_randomised_frames(data, trained):
    """``--config default``'s detector trains on randomised frames and boxes."""

    assert CONFIGS["default"].detector_randomisation is not None
    model, _ = load_checkpoint(trained)
    sub = torch.utils.data.Subset(SimDataset(data, "train"), range(16))
    before = [p.detach().clone() for p in model.detector.parameters()]
    rows, r = [], Randomisation(probability=1.0)
    stages.train_detector(model, sub, 1, 2, 4, 1e-3, np.random.default_rng(0), rows.append, r)
    assert np.isfinite(rows[0]["loss"]) and rows[0]["loss"] > 0
    assert any(
        not torch.equal(a, b) for a, b in zip(before, model.detector.parameters(), strict=True)
    )


def test_stage_two_leaves_only_robot_busy_frames_moves_out_of_the_loss(data, trained):
    """The cache marks the suggestion tokens of exactly the frames recorded while the robot was
    busy; description and intent stay learned."""

    model, blob = load_checkpoint(trained)
    train_split = SimDataset(data, "train")
    vocab, prior = Vocabulary(tuple(blob["vocab"])), CooccurrenceCounts.from_dict(blob["prior"])
    cached = cache_split(model, train_split, vocab, prior, detect_split(model, train_split))
    busy = [train_split[j].meta["robot_busy"] for j in range(len(train_split))]
    assert 0 < sum(busy) < len(busy)  # the tiny data has both kinds of frame
    for b, c in zip(busy, cached, strict=True):
        plain = segments(c.target.tolist())
        # a busy frame's move (segment 2) ignored; description (0) and intent (1) kept
        assert c.segment.tolist() == [IGNORED if b and s == 2 else s for s in plain.tolist()]


def test_a_recipe_stored_before_a_field_existed_counts_as_its_default():

    recipe = recipe_of(CONFIGS["default"])
    older = {k: v for k, v in recipe.items() if k != "word_dropout"}
    assert same_recipe(older, recipe)
    assert not same_recipe(older, recipe_of(replace(CONFIGS["default"], word_dropout=0.5)))
    assert not same_recipe(None, recipe) and same_recipe(None, None)
    stateless = replace(CONFIGS["default"], model=ModelConfig())  # no robot-state token
    no_model = {k: v for k, v in recipe_of(stateless).items() if k != "model"}
    assert same_recipe(no_model, recipe_of(stateless)) and not same_recipe(no_model, recipe)
    older_model = {**recipe, "model": {k: v for k, v in recipe["model"].items() if k != "motion"}}
    assert recipe["model"]["motion"] and not same_recipe(older_model, recipe)
    default = CONFIGS["default"]
    before = recipe_of(replace(default, model=replace(default.model, motion=False)))
    assert same_recipe(older_model, before)  # a checkpoint from before motion: off


def test_a_stored_recipe_with_a_retired_field_is_the_same_only_at_its_kept_value():

    recipe = recipe_of(CONFIGS["default"])
    assert same_recipe({**recipe, "settle_frames": 0, "loss_weights": (1.0, 1.0, 1.0)}, recipe)
    assert not same_recipe({**recipe, "settle_frames": 2}, recipe)
    assert not same_recipe({**recipe, "loss_weights": [1.0, 2.0, 4.0]}, recipe)


def test_the_robot_state_token_is_read_only_by_models_built_with_it():
    inputs = model_inputs(ModelConfig.tiny(vocab_size=50))
    busy, idle = torch.tensor([True, False]), torch.tensor([False, False])
    with torch.no_grad():
        stateful = ViLingMMT(ModelConfig.tiny(vocab_size=50, robot_state=True)).eval()
        a, b = stateful(*inputs, busy), stateful(*inputs, idle)
        assert not torch.allclose(a[0], b[0]) and torch.equal(a[1], b[1])  # per frame
        assert torch.equal(stateful(*inputs), b)  # no state given: idle
        blind = ViLingMMT(ModelConfig.tiny(vocab_size=50)).eval()
        assert blind.robot_state is None and torch.equal(blind(*inputs, busy), blind(*inputs))


def test_the_carried_object_is_read_only_by_models_built_with_it():
    inputs = model_inputs(ModelConfig.tiny(vocab_size=50))
    busy = torch.tensor([True, True])
    milk, sugar = CLASSES.index("milk"), CLASSES.index("sugar")
    with torch.no_grad():
        carried = ViLingMMT(ModelConfig.tiny(vocab_size=50, robot_state=True, robot_object=True))
        carried.eval()
        a = carried(*inputs, busy, torch.tensor([milk, milk]))
        b = carried(*inputs, busy, torch.tensor([sugar, milk]))
        assert not torch.allclose(a[0], b[0]) and torch.equal(a[1], b[1])  # per frame
        nothing = carried(*inputs, busy, torch.tensor([-1, -1]))
        assert torch.equal(carried(*inputs, busy), nothing)  # none given: nothing carried
        stateful = ViLingMMT(ModelConfig.tiny(vocab_size=50, robot_state=True)).eval()
        assert stateful.robot_object is None
        assert torch.equal(
            stateful(*inputs, busy, torch.tensor([milk, sugar])), stateful(*inputs, busy)
        )


def test_stage_two_caches_the_object_the_robot_carries_out_a_move_on(data, trained):

    model, blob = load_checkpoint(trained)
    split = SimDataset(data, "train")
    detected = detect_split(model, split)
    cached = cache_split(
        model, split, Vocabulary(tuple(blob["vocab"])), prior_from(detected), detected
    )
    truth = [class_index(split[i].meta["robot_object"]) for i in range(len(split))]
    assert [c.carrying for c in cached] == truth
    assert [c >= 0 for c in truth] == [c.busy for c in cached] and any(c >= 0 for c in truth)
    assert collate(cached[:8])[6].tolist() == truth[:8]


def test_stage_two_caches_the_robot_state_of_every_frame(data, trained):

    model, blob = load_checkpoint(trained)
    assert model.config.robot_state  # the tiny recipe, like default, reads it

    train_split = SimDataset(data, "train")
    detected = detect_split(model, train_split)
    cached = cache_split(
        model, train_split, Vocabulary(tuple(blob["vocab"])), prior_from(detected), detected
    )
    truth = [bool(train_split[i].meta["robot_busy"]) for i in range(len(train_split))]
    assert [c.busy for c in cached] == truth and any(truth) and not all(truth)
    busy = collate(cached[:8])[5]
    assert busy.dtype == torch.bool and busy.tolist() == truth[:8]


def test_an_ensemble_recipe_trains_its_members_on_one_detector_and_ships_them(
    data, trained, tmp_path
):

    out, shipped = tmp_path / "e.pt", tmp_path / "e-shipped.pt"
    args = ["--config", "tiny_ensemble", "--data", str(data), "--out", str(out)]
    assert train([*args, "--detector", str(trained), "--ship", str(shipped)]) == 0
    member_file = member_path(out, 1)
    assert member_file.name == "e.member1.pt" and member_file.exists()
    _, member_blob = load_checkpoint(member_file)
    assert member_blob["extra"]["train_config"]["word_dropout"] == 0.5
    assert tuple(member_blob["extra"]["train_config"]["ensemble_word_dropout"]) == ()
    model, blob = load_checkpoint(out)
    first, second = load_members(model, blob)
    assert first is model and second.detector is model.detector  # one detector, shared
    assert all(not k.startswith("detector.") for k in blob["members"][0]["state_dict"])
    alone, _ = load_checkpoint(member_file)
    for (k, v), w in zip(second.state_dict().items(), alone.state_dict().values(), strict=True):
        assert torch.equal(v, w), k  # the member as it was trained
    assert not torch.equal(second.decoder.head.weight, first.decoder.head.weight)
    compact, compact_blob = load_checkpoint(shipped)
    assert len(load_members(compact, compact_blob)) == 2
    assert all(
        v.dtype == torch.float16
        for v in compact_blob["members"][0]["state_dict"].values()
        if v.is_floating_point()
    )
    # a second run resumes both members and writes the same ensemble
    before = {k: v.clone() for k, v in blob["members"][0]["state_dict"].items()}
    assert train(args) == 0
    _, again = load_checkpoint(out)
    assert all(torch.equal(before[k], v) for k, v in again["members"][0]["state_dict"].items())
    assert any("resumed_from_epoch" in r for r in _log(member_file))


def test_ensemble_members_share_stage_two_inputs_exactly(data, trained, tmp_path, monkeypatch):
    """The second member takes the first member's detector pass and cache (one pass, not two)
    and trains to the very weights a pass of its own gives."""

    passes, detect, inputs = [], train_module.detect_split, train_module.stage_two_inputs
    monkeypatch.setattr(
        train_module, "detect_split", lambda *a, **k: [passes.append(1), detect(*a, **k)][1]
    )

    def ensemble(name: str) -> tuple[list[dict], dict, int]:
        out, passes[:] = tmp_path / name, []
        args = ["--config", "tiny_ensemble", "--data", str(data), "--out", str(out)]
        assert train([*args, "--detector", str(trained), "--members-in-turn"]) == 0
        blob = load_checkpoint(out)[1]
        return [blob["state_dict"], *(m["state_dict"] for m in blob["members"])], blob, len(passes)

    shared, shared_blob, one_pass = ensemble("shared.pt")
    # every member its own pass, as before the inputs were shared
    monkeypatch.setattr(train_module, "stage_two_inputs", lambda *a: inputs(*a[:-1], {}))
    alone, alone_blob, two_passes = ensemble("alone.pt")
    assert (one_pass, two_passes) == (1, 2)
    assert shared_blob["prior"] == alone_blob["prior"] and len(shared) == len(alone) == 2
    for x, y in zip(shared, alone, strict=True):
        assert x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)


def test_members_side_by_side_train_exactly_as_one_thread_in_turn(data, trained, tmp_path):
    """With --threads 2 an ensemble's members train stage two at once, one process and one
    thread each, to the very weights that --threads 1 (one after another) gives."""

    def ensemble(name: str, *flags: str) -> tuple[list[dict], Path]:
        out = tmp_path / name
        args = ["--config", "tiny_ensemble", "--data", str(data), "--out", str(out), *flags]
        assert train([*args, "--detector", str(trained)]) == 0
        blob = load_checkpoint(out)[1]
        return [blob["state_dict"], *(m["state_dict"] for m in blob["members"])], out

    in_turn, _ = ensemble("in_turn.pt", "--threads", "1")
    at_once, out = ensemble("at_once.pt", "--threads", "2")
    rows = [
        next(r for r in _log(path) if "stage_two_threads" in r)
        for path in (out, member_path(out, 1))
    ]
    assert [r["stage_two_threads"] for r in rows] == [1, 1]
    pids = {r["pid"] for r in rows}
    assert len(pids) == 2 and os.getpid() not in pids  # two processes, neither this one
    assert len(in_turn) == len(at_once) == 2
    for x, y in zip(in_turn, at_once, strict=True):
        assert x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)


@pytest.mark.parametrize(
    "threads, members, shares", [(2, 2, [1, 1]), (3, 2, [2, 1]), (4, 2, [2, 2]), (5, 3, [2, 2, 1])]
)
def test_side_by_side_members_share_out_every_thread(threads, members, shares):

    assert thread_shares(threads, members) == shares


def test_a_member_failing_side_by_side_is_named_and_the_others_epochs_are_kept(
    data, trained, tmp_path, capsys
):

    out = tmp_path / "e.pt"
    shutil.copy(trained, member_path(out, 1))  # another recipe's file: that member refuses it
    args = ["--config", "tiny_ensemble", "--data", str(data), "--out", str(out)]
    with pytest.raises(SystemExit) as err:
        train([*args, "--detector", str(trained), "--threads", "2"])
    assert err.value.code == 2
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert message.startswith(f"error: --out {member_path(out, 1)}: its stage two stopped")
    assert "Traceback" not in message
    assert load_checkpoint(out)[1]["extra"]["epoch"] == 2  # the first member finished


def test_a_member_that_does_not_fit_is_a_checkpoint_error(trained, tmp_path):

    model, blob = load_checkpoint(trained)
    blob["members"] = [{"config": blob["config"], "state_dict": {"bogus.weight": torch.ones(1)}}]
    with pytest.raises(CHECKPOINT_ERRORS, match="member 1: weights do not fit"):
        load_members(model, blob)


def _learner_folder(data, root, behaviour="learner"):
    """``data``'s training episodes as a ``generate_data --learner`` folder would hold them
    (meta rewritten: the aggregation is tested here, the learner's episodes in test_data)."""

    folder = root / "train" / "episodes"
    folder.mkdir(parents=True)
    for path in (data / "train" / "episodes").glob("*.json"):
        episode = json.loads(path.read_text())
        episode["meta"].update(behaviour=behaviour, learner={"checkpoint": "l.pt", "share": 1.0})
        (folder / path.name).write_text(json.dumps(episode))
        frames = path.with_suffix(".frames.npz")
        shutil.copy(frames, folder / frames.name)
    return root


def test_dagger_adds_the_learner_episodes_to_stage_two_only(data, trained, tmp_path, capsys):
    rounds = _learner_folder(data, tmp_path / "round1")
    out = tmp_path / "d.pt"
    args = ["--config", "tiny", "--data", str(data), "--out", str(out), "--threads", "2"]
    assert train([*args, "--dagger", str(rounds)]) == 0
    model, blob = load_checkpoint(out)
    assert blob["extra"]["dagger"] == [{"folder": str(rounds), "learner": "l.pt", "episodes": 2}]
    digests = blob["extra"]["data_digests"]  # which data, checkable against a regenerated copy
    assert list(digests) == [str(data), str(rounds)]
    assert digests[str(data)] == split_digest(data / "train") != digests[str(rounds)]
    plain, _ = load_checkpoint(trained)
    for (k, v), w in zip(
        model.detector.state_dict().items(), plain.detector.state_dict().values(), strict=True
    ):
        assert torch.equal(v, w), k  # stage one trained on --data alone
    # stage two trained on more frames (the tiny detector finds nothing, so the priors agree)
    assert not torch.equal(model.decoder.head.weight, plain.decoder.head.weight)
    with pytest.raises(SystemExit):
        train(args)  # resumed without the round it was trained with
    assert "other --dagger data" in capsys.readouterr().err


def test_dagger_refuses_a_folder_without_learner_episodes(data, tmp_path, capsys):
    other = _learner_folder(data, tmp_path / "r", behaviour="oracle")
    for folder, why in ((other, "no episodes of behaviour learner"), (tmp_path, "no episodes")):
        with pytest.raises(SystemExit):
            train(["--config", "tiny", "--data", str(data), "--dagger", str(folder)])
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: --dagger") and why in err and "\n" not in err


def test_detector_only_writes_stage_one_and_a_later_run_takes_it_from_there(
    data, trained, tmp_path, capsys
):
    out = tmp_path / "det.pt"
    args = ["--config", "tiny", "--data", str(data), "--out", str(out), "--threads", "2"]
    assert train([*args, "--detector-only"]) == 0
    model, blob = load_checkpoint(out)
    full, full_blob = load_checkpoint(trained)
    assert blob["extra"]["epoch"] == 0 and not any(blob["prior"]["n"])
    for (k, v), w in zip(
        model.detector.state_dict().items(), full.detector.state_dict().values(), strict=True
    ):
        assert torch.equal(v, w), k  # the same seed's stage one as the full run's
    assert not any(r.get("stage") == "encoder_decoder" for r in _log(out))
    assert train(args) == 0  # resumed: stage two on it, the prior counted afresh
    again, again_blob = load_checkpoint(out)
    assert again_blob["extra"]["epoch"] == 8 and again_blob["prior"] == full_blob["prior"]
    capsys.readouterr()  # the runs' progress bars
    for flag in (["--detector", str(trained)], ["--ship"]):
        with pytest.raises(SystemExit):
            train([*args, "--detector-only", *flag])
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: --detector-only") and flag[0] in err and "\n" not in err


def test_detector_map_benchmark_tabulates_checkpoints_side_by_side(data, trained, tmp_path, capsys):

    path = Path(__file__).parents[1] / "benchmarks" / "detector_map.py"
    spec = importlib.util.spec_from_file_location("detector_map", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = tmp_path / "map.json"
    args = ["--data", str(data), "--splits", "test", "--out", str(out)]
    assert bench.main(["--checkpoints", f"{trained},{trained}", *args]) == 0
    table = capsys.readouterr().out
    assert "| class | [0] test | [1] test |" in table and "| mAP |" in table
    results = json.loads(out.read_text())
    assert set(results[str(trained)]["test"]["ap"]) == set(CLASSES)
    other = tmp_path / "other"  # a second folder: a column per folder and split
    other.symlink_to(data)
    folders = ["--data", f"{data},{other}", "--splits", "test"]
    assert bench.main(["--checkpoints", str(trained), *folders]) == 0
    assert f"| class | [0] {data}:test | [0] {other}:test |" in capsys.readouterr().out
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(SystemExit):
        bench.main(["--checkpoints", str(bad), *args])
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --checkpoints") and "\n" not in err


def test_describe_names_an_unreadable_checkpoint_in_one_line(tmp_path, capsys):

    images = tmp_path / "frames"
    images.mkdir()
    cv2.imwrite(str(images / "0.png"), np.zeros((8, 8, 3), np.uint8))
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(SystemExit) as exit_:
        describe(["--images", str(images), "--checkpoint", str(bad)])
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and err.startswith("error: --checkpoint") and str(bad) in err
    assert len(err.splitlines()) == 1
    assert "\n" not in err


@pytest.fixture(scope="module")
def adapted(trained, tmp_path_factory):
    """The tiny checkpoint taught one task file it never saw (a generated unseen task). The
    file joins this process's task registry for the module's tests only."""

    registry = os.environ.get(TASK_FILES_VAR)

    folder = tmp_path_factory.mktemp("adapt")
    new = folder / "picnic_basket.toml"
    source = library_files("train")[0].read_text()
    new.write_text(source.replace("name = ", 'name = "picnic_basket"\n# was: ', 1))
    out = folder / "adapted.pt"
    args = ["--adapt", trained, "--tasks", new, "--out", out, "--episodes", "1", "--replay", "1"]
    args += ["--epochs", "1", "--workers", "1", "--threads", "1"]
    assert train([str(a) for a in args]) == 0
    yield trained, new, out, [str(a) for a in args]
    if registry is None:
        os.environ.pop(TASK_FILES_VAR, None)
    else:
        os.environ[TASK_FILES_VAR] = registry


def test_adapting_grows_the_vocabulary_and_keeps_the_old_ids(adapted):

    trained, new, out, _ = adapted
    _, before = load_checkpoint(trained)
    model, after = load_checkpoint(out)
    old, grown = before["vocab"], after["vocab"]
    assert grown[: len(old)] == old and len(grown) > len(old)
    assert set(tokenize(load_task(new).intent)) <= set(grown)  # it can say the new intent
    assert model.config.vocab_size == len(grown)
    assert after["extra"]["adapted_tasks"] == ["picnic_basket"]
    assert after["extra"]["adapted_from"] == str(trained)
    assert after["extra"]["known_words"] == len(old)  # what the policy's old_words reads first
    helpable = _helpable([*scan_tasks(TASKS_DIR).tasks.values(), load_task(new)])
    assert _table(before) <= _table(after) <= helpable  # the old table, and the new episode's
    assert ViLingPolicy(out).nearest.known == tuple(w for w in old if w not in SPECIALS)
    assert ViLingPolicy(out, old_words=False).nearest.known == ()


def test_an_adapted_checkpoint_runs_the_new_task(adapted):

    _, new, out, _ = adapted
    record = run_episode("picnic_basket", f"vilingmmt={out}", 0, "test").record
    assert record["task"] == "picnic_basket" and record["captions"]


def test_adapting_again_with_the_same_command_leaves_the_file_or_resumes_to_its_weights(
    adapted, capsys
):
    _, _, out, args = adapted
    written = out.read_bytes()
    first = load_checkpoint(out)[0].state_dict()
    capsys.readouterr()
    assert train([*args, "--threads", "2"]) == 0  # done: threads do not change the weights
    said = capsys.readouterr().err.splitlines()
    assert len(said) == 1 and "left as it is" in said[0] and str(out) in said[0], said
    assert out.read_bytes() == written  # its digest still matches what was scored on it
    out.unlink()  # the work folder stays: episodes and the member's epochs are on disk
    try:
        assert train(args) == 0
        said = capsys.readouterr().err.splitlines()[0]  # before the progress bars
        assert said.startswith("train --adapt: teaching ") and "picnic_basket" in said, said
        again = load_checkpoint(out)[0].state_dict()
        assert all(torch.equal(first[k], again[k]) for k in first)
    finally:
        if not out.exists():
            out.write_bytes(written)


def test_adapt_ships_the_compact_copy_of_what_it_adapted(adapted, tmp_path, capsys):
    _, _, out, args = adapted
    shipped = tmp_path / "policies" / "vilingmmt.pt"
    shipped.parent.mkdir()
    assert train([*args, "--ship", str(shipped)]) == 0  # done already: shipped all the same
    said = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert said[-1] == {"shipped": str(shipped), "bytes": shipped.stat().st_size}
    (model, blob), (_, full) = load_checkpoint(shipped), load_checkpoint(out)
    assert blob["extra"] == full["extra"] and blob["vocab"] == full["vocab"]
    assert all(
        v.dtype == torch.float16 for v in blob["state_dict"].values() if v.is_floating_point()
    )
    assert len(load_members(model, blob)) == len(load_members(*load_checkpoint(out)))


def test_adapting_with_other_flags_onto_a_finished_file_writes_it_again(adapted, tmp_path):
    _, _, out, args = adapted
    other = tmp_path / "again.pt"
    copy_episodes(out, other)
    shutil.copy(out, other)
    flags = [str(other) if a == str(out) else a for a in args]
    assert train([*flags, "--word-dropout", "0.9"]) == 0
    assert load_checkpoint(other)[1]["extra"]["adapt_options"]["word_dropout"] == 0.9


def copy_episodes(out: Path, other: Path) -> None:
    """``out``'s adapt episodes beside ``other`` (not its fine-tuned members): another run of
    ``train --adapt --out other`` fine-tunes on the same data without generating them again."""

    shutil.copytree(
        out.with_suffix(".adapt"),
        other.with_suffix(".adapt"),
        ignore=shutil.ignore_patterns(*FINE_TUNED),
    )


def adapt_beside(adapted, other: Path, *flags: str) -> None:
    """The ``adapted`` fixture's command again with ``--out other`` and ``flags``, on its
    episodes."""
    _, _, out, args = adapted
    copy_episodes(out, other)  # the same episodes: they depend on neither seed nor masking
    assert train([*(str(other) if a == str(out) else a for a in args), *flags]) == 0


def test_an_adapt_seed_draws_other_weights_and_never_resumes_another_seeds_run(
    adapted, tmp_path, capsys
):
    _, _, out, args = adapted
    other = tmp_path / "seed1.pt"
    adapt_beside(adapted, other, "--seed", "1")
    first, second = load_checkpoint(out)[0].state_dict(), load_checkpoint(other)[0].state_dict()
    assert any(not torch.equal(first[k], second[k]) for k in first)
    assert load_checkpoint(other)[1]["extra"]["adapt_options"]["seed"] == 1
    capsys.readouterr()
    with pytest.raises(SystemExit):
        train([*args, "--seed", "2"])  # seed 0's members are in out's folder
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "fine-tuned with --seed 0, not --seed 2" in err, err


def test_adapt_word_dropout_masks_every_member_and_is_recorded(adapted, tmp_path):
    out = adapted[2]
    other = tmp_path / "masked.pt"
    adapt_beside(adapted, other, "--word-dropout", "0.9")
    first, second = load_checkpoint(out)[0].state_dict(), load_checkpoint(other)[0].state_dict()
    assert any(not torch.equal(first[k], second[k]) for k in first)  # the fixture masked at 0.6
    assert load_checkpoint(other)[1]["extra"]["adapt_options"]["word_dropout"] == 0.9
    recipe = tmp_path / "recipe.pt"
    adapt_beside(adapted, recipe, "--word-dropout", "recipe")  # the tiny recipe's 0: no masking
    third = load_checkpoint(recipe)[0].state_dict()
    assert any(not torch.equal(first[k], third[k]) for k in first)
    assert load_checkpoint(recipe)[1]["extra"]["adapt_options"]["word_dropout"] is None


def test_adapt_fine_tunes_the_shared_detector_first_and_resumes_it(adapted, capsys):
    """By default (``--detector-epochs 4``) the detector moves, is kept in
    ``OUT.adapt/detector.pt`` for a resumed run, and a run with another N refuses that folder
    (``--detector-epochs 0`` keeps it frozen: the side-by-side test below)."""
    trained, _, out, args = adapted
    det = lambda path: load_checkpoint(path)[0].detector.state_dict()  # noqa: E731
    before, moved = det(trained), det(out)
    assert any(not torch.equal(before[k], moved[k]) for k in before)
    saved = torch.load(out.with_suffix(".adapt") / "detector.pt", weights_only=True)
    assert (saved["seed"], saved["detector_epochs"]) == (0, AdaptOptions().detector_epochs)
    capsys.readouterr()
    with pytest.raises(SystemExit):
        train([*args, "--detector-epochs", "2"])  # out's folder holds the fixture's 4
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "fine-tuned with --detector-epochs 4, not --detector-epochs 2" in err, err


def test_adapt_gives_each_member_its_recipe_rate_or_the_flag_s():

    recipe = {"word_dropout": 0.1, "ensemble_word_dropout": [0.6]}
    by_recipe = AdaptOptions(word_dropout=None)
    assert _word_dropouts(recipe, 2, by_recipe) == [0.1, 0.6]
    assert _word_dropouts(recipe, 3, by_recipe) == [0.1, 0.6, 0.0]  # a member it does not list
    assert _word_dropouts({}, 1, by_recipe) == [0.0]  # a recipe stored without the fields
    assert _word_dropouts(recipe, 2, AdaptOptions(word_dropout=0.5)) == [0.5, 0.5]
    with pytest.raises(TrainingError, match="lists 2 members, the file holds 1"):
        _word_dropouts(recipe, 1, by_recipe)


def test_adapting_an_ensemble_side_by_side_gives_the_weights_of_one_thread_in_turn(
    data, trained, adapted, tmp_path
):
    """With --threads 2 the members of an ensemble fine-tune at once, one process each, to the
    very weights --threads 1 (one after another) gives; the same seed, the same weights. The
    detector stays frozen here: its fine-tuning runs on all --threads, and torch's sums over 1
    and 2 threads differ in the last bits (as stage one's do: same seed and threads, same
    weights)."""
    _, new, _, args = adapted
    ensemble = tmp_path / "ensemble.pt"
    recipe = ["--config", "tiny_ensemble", "--data", str(data), "--out", str(ensemble)]
    assert train([*recipe, "--detector", str(trained), "--threads", "1"]) == 0

    def adapt(name: str, threads: str) -> list[dict]:
        out = tmp_path / name
        copy_episodes(Path(args[args.index("--out") + 1]), out)
        flags = ["--adapt", str(ensemble), "--tasks", str(new), "--out", str(out)]
        flags += ["--episodes", "1", "--replay", "1", "--epochs", "1", "--workers", "1"]
        flags += ["--detector-epochs", "0"]
        assert train([*flags, "--threads", threads]) == 0
        blob = load_checkpoint(out)[1]
        return [blob["state_dict"], *(m["state_dict"] for m in blob["members"])]

    in_turn, at_once = adapt("in_turn.pt", "1"), adapt("at_once.pt", "2")
    assert len(in_turn) == len(at_once) == 2
    detector = {
        k: v for k, v in load_checkpoint(ensemble)[1]["state_dict"].items() if "detector." in k
    }
    assert detector and all(torch.equal(in_turn[0][k], v) for k, v in detector.items())  # frozen
    assert not (tmp_path / "in_turn.adapt" / "detector.pt").exists()
    for x, y in zip(in_turn, at_once, strict=True):
        assert x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--tasks", "make_tea"], "--adapt, --tasks and --out go together"),
        (["--adapt", "missing.pt", "--tasks", "make_tea", "--out", "o.pt"], "--adapt missing.pt:"),
        (["--adapt", "CKPT", "--tasks", "nope", "--out", "o.pt"], "--tasks: unknown nope"),
        (["--adapt", "CKPT", "--tasks", "make_tea", "--out", "o.pt", "--dagger", "d"], "--dagger"),
        (["--adapt", "CKPT", "--tasks", "BROKEN", "--out", "o.pt"], "broken.toml"),
        (["--adapt", "CKPT", "--tasks", "library:unseen", "--out", "o.pt"], "(unseen)"),
        (["--adapt", "CKPT", "--tasks", "library:test", "--out", "o.pt"], "library:unseen)"),
        (["--adapt", "CKPT", "--tasks", "make_tea", "--out", "."], "is a folder"),
        (["--adapt", "CKPT", "--tasks", "make_tea", "--out", "o.pt", "--ship", "."], "--ship .:"),
        (["--adapt", "CKPT", "--tasks", "make_tea", "--out", "o.pt", "--seed", "-1"], "--seed"),
        (
            ["--adapt", "CKPT", "--tasks", "make_tea", "--out", "o.pt", "--episodes", "0"],
            "--episodes: must be >= 1, got 0",  # before the start line: the only line
        ),
        (
            ["--adapt", "CKPT", "--tasks", "make_tea", "--out", "o.pt", "--detector-epochs", "-1"],
            "--detector-epochs: must be >= 0, got -1",
        ),
        (
            ["--adapt", "CKPT", "--tasks", "make_tea", "--out", "o", "--word-dropout", "2"],
            "between",
        ),
        (
            ["--adapt", "CKPT", "--tasks", "make_tea", "--out", "o", "--word-dropout", "most"],
            "'most' is not a number or recipe",
        ),
    ],
)
def test_adapt_refuses_bad_arguments_in_one_line(trained, tmp_path, capsys, extra, message):
    broken = tmp_path / "broken.toml"
    broken.write_text('name = "broken"\nsteps = 3\n')
    argv = [str(trained) if a == "CKPT" else str(broken) if a == "BROKEN" else a for a in extra]
    with pytest.raises(SystemExit) as exit_:
        train(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and len(err.strip().splitlines()) == 1 and message in err, err
