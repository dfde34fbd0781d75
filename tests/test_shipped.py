"""The shipped checkpoints: compact, safe to load, registered, and still what the model card says.

A few episodes of the recorded evaluation (docs/results.json, written by
``python -m hri_demo.results``) are rerun with the shipped files and compared within a tolerance.
"""

import json
import subprocess
import sys

import pytest
import torch

from hri_demo.harness.batch import Job, run_job
from hri_demo.harness.regression import RESULTS_JSON, compact_row, compare, recorded_rows
from hri_demo.model.vilingmmt import load_checkpoint, load_members
from hri_demo.policies.learned import CHECKPOINTS
from hri_demo.policies.registry import DEFAULT_POLICY, policy_names
from hri_demo.scoring.splits import TASK_SPLITS, library_files
from hri_demo.training.recipes import CONFIGS, recipe_of, same_recipe

MB = 1 << 20
# the name the shipped pair was trained under; its recipe is --config default's
SHIPPED_CONFIG = "motion"
RERUN = (("make_tea", 0), ("set_table", 0))  # (task, test-split index) rerun per checkpoint


def test_both_checkpoints_ship_and_are_compact():
    sizes = {name: path.stat().st_size for name, path in CHECKPOINTS.items()}
    assert sum(sizes.values()) <= 40 * MB, sizes


@pytest.mark.parametrize("name", list(CHECKPOINTS))
def test_shipped_checkpoint_loads_with_its_config_vocabulary_and_prior(name):
    model, blob = load_checkpoint(CHECKPOINTS[name])  # weights_only=True inside
    assert model.config.use_graph == (name == "vilingmmt")
    assert (model.relation is None) == (name == "vilingmmt_nograph")
    assert len(blob["vocab"]) == model.config.vocab_size
    assert blob["prior"]["n"]
    config = CONFIGS["default"]
    assert blob["extra"]["config_name"] == SHIPPED_CONFIG
    assert same_recipe(blob["extra"]["train_config"], recipe_of(config))  # --config default's
    assert blob["extra"]["train_seconds"] > 0
    members = load_members(model, blob)  # the recipe's ensemble, on one detector
    assert len(members) == 1 + len(config.ensemble_word_dropout) == 2
    assert all(m.detector is model.detector and m.config == model.config for m in members)
    states = [blob["state_dict"], *(m["state_dict"] for m in blob["members"])]
    floats = [v for state in states for v in state.values() if v.is_floating_point()]
    assert all(v.dtype == torch.float16 for v in floats)  # compact on disk
    assert all(p.dtype == torch.float32 for p in model.parameters())  # computes in float32
    assert name in policy_names()


def test_the_pair_shares_its_detector_and_its_dagger_round():
    """The ablation's two files differ only in R_emb and stage two's draws (model card)."""
    (graph, g), (nograph, n) = (load_checkpoint(CHECKPOINTS[k]) for k in CHECKPOINTS)
    assert g["extra"]["dagger"] == n["extra"]["dagger"]  # the same learner episodes
    (dagger,) = g["extra"]["dagger"]
    assert dagger["episodes"] == 64  # one round, aggregated with the 240 oracle episodes
    mine, theirs = graph.detector.state_dict(), nograph.detector.state_dict()
    assert mine.keys() == theirs.keys()
    assert all(torch.equal(mine[k], theirs[k]) for k in mine)


def test_the_pair_was_taught_the_library_train_tasks_only_alike():
    """The shipped pair is the base recipe's taught the library's ``train`` tasks by one
    ``train --adapt`` each, with the same flags: no ``val`` or ``unseen`` task (nor its seeds)
    reached training, and each holds the table of moves its teacher made unasked."""
    taught = {p.stem for p in library_files("train")}
    held_out = {p.stem for split in TASK_SPLITS if split != "train" for p in library_files(split)}
    extras = [load_checkpoint(path)[1]["extra"] for path in CHECKPOINTS.values()]
    for extra in extras:
        assert set(extra["adapted_tasks"]) == taught and not taught & held_out
        assert extra["intent_moves"] and extra["adapt_options"]["replay"] > 0
    assert extras[0]["adapt_options"] == extras[1]["adapt_options"]
    assert extras[0]["intent_moves"] == extras[1]["intent_moves"]  # counted on the same episodes


def test_run_make_tea_defaults_to_the_learned_policy(tmp_path):
    """README's main command, as is (but headless and without the person-alone rerun)."""
    assert DEFAULT_POLICY == "vilingmmt"
    out = tmp_path / "tea"
    cmd = [sys.executable, "-m", "hri_demo.run", "--task", "make_tea", "--out", str(out)]
    proc = subprocess.run([*cmd, "--no-video"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "episode.json").read_text())
    assert record["policy"] == "vilingmmt" and record["completed"]
    assert all(c["generated"] for c in record["captions"])


@pytest.mark.parametrize("name", list(CHECKPOINTS))
def test_short_evaluation_matches_the_recorded_results(name):
    rows = [compact_row(run_job(Job(task, name, "test", i))) for task, i in RERUN]
    problems = compare(rows, recorded_rows(RESULTS_JSON))
    assert not problems, problems


@pytest.mark.parametrize("busy", [False, True])
def test_the_policy_tells_the_model_its_own_state(busy, monkeypatch):
    from hri_demo.policies.registry import make_policy

    policy = make_policy("vilingmmt")
    assert policy.model.config.robot_state  # the shipped recipe reads it
    assert policy.model.config.motion  # and how each box moved since the previous frame
    policy.reset(None, None)
    seen = []
    monkeypatch.setattr(policy.model, "memory", lambda *a: seen.append(a[5:7]) or _stop())
    with pytest.raises(_Stop):
        policy.act({"image": torch.zeros(128, 128, 3, dtype=torch.uint8).numpy(),
                    "utterances": "", "robot_busy": busy})  # fmt: skip
    assert seen[0][0].tolist() == [busy] and seen[0][1].tolist() == [-1]  # carrying nothing


class _Stop(Exception):
    pass


def _stop():
    raise _Stop


def test_decision_rules_can_be_switched_by_name():
    from hri_demo.policies.options import UnknownPolicyError
    from hri_demo.policies.registry import make_policy

    policy = make_policy("vilingmmt:intent_first=0")
    assert not policy.intent_first and policy.once_per_move
    assert policy.stem_words  # on by default
    policy = make_policy("vilingmmt:once_per_move=0+stem_words=0")  # + joins options
    assert policy.intent_first and not policy.once_per_move and not policy.stem_words
    assert make_policy("vilingmmt_nograph").model.relation is None
    with pytest.raises(UnknownPolicyError, match="policy option 'bogus=1'"):
        make_policy("vilingmmt:bogus=1")
    assert make_policy("vilingmmt").agree == 2 and make_policy("vilingmmt:agree=3").agree == 3
    assert make_policy("vilingmmt").busy_agrees  # the defaults chosen on val
    assert not make_policy("vilingmmt:busy_agrees=0").busy_agrees
    assert make_policy("vilingmmt").requests_first  # chosen on the val splits
    assert not make_policy("vilingmmt:requests_first=0").requests_first
    with pytest.raises(UnknownPolicyError, match="policy option 'agree=0'"):
        make_policy("vilingmmt:agree=0")
    assert make_policy("vilingmmt:agree=150").agree == 150  # a count: no upper bound
    assert make_policy("vilingmmt").near_words == 55  # the default chosen on val
    near = make_policy("vilingmmt:near_words=55")
    assert near.near_words == 55 and near.nearest.threshold == 0.55
    assert near.vocab.words[near.near("espresso")] == "coffee"  # outside the vocabulary
    assert make_policy("vilingmmt:near_words=0").nearest is None  # 0: off
    assert make_policy("vilingmmt").nearest.margin == 0.0  # no margin to the runner-up
    speech = make_policy("vilingmmt")  # the speech rules chosen on val_noisy: on
    assert speech.clean_speech and speech.typo_words and speech.misspelt.then is speech.nearest
    plain = make_policy("vilingmmt:clean_speech=0+typo_words=0")
    assert not plain.clean_speech and plain.misspelt is None and plain.near is plain.nearest
    for bad in ("near_words=101", "near_words=-1", "near_words=0.5", "started_agrees=1"):
        with pytest.raises(UnknownPolicyError, match=f"policy option '{bad}'"):
            make_policy(f"vilingmmt:{bad}")


def test_agree_starts_a_move_only_after_that_many_proposals_in_a_row(tasks):
    from hri_demo.vocab.actions import Move

    cup, mug = Move("cup", "counter_left"), Move("mug", "counter_left")
    proposals = [cup, mug, mug, None, cup, cup, cup]
    idle = [False] * len(proposals)
    for agree, expected in ((1, [cup, mug, None, None, None, None, None]),
                            (2, [None, None, mug, None, None, cup, None])):  # fmt: skip
        # intent_moves=0: the mug is no move of making tea; these tests are of agreeing alone
        moves = _moves_started(f"vilingmmt:agree={agree}+intent_moves=0", tasks, proposals, idle)
        assert moves == expected


def _moves_started(policy_name, tasks, proposals, busy):
    """The moves ``policy_name`` starts when its model proposes ``proposals`` in turn, with the
    robot busy at the decisions ``busy`` marks."""
    import numpy as np

    from hri_demo.model.suggestion import ParsedOutput
    from hri_demo.policies.registry import make_policy

    policy = make_policy(policy_name)
    policy.reset(tasks["make_tea"], np.random.default_rng(0))
    outputs = iter(ParsedOutput("", "making tea", m, True) for m in proposals)
    policy.describe = lambda *a: next(outputs)
    return [policy.act({"image": None, "utterances": "", "robot_busy": b}).move for b in busy]


def test_while_busy_the_policy_tells_the_model_the_object_of_its_own_move(tasks):
    import numpy as np

    from hri_demo.model.suggestion import ParsedOutput
    from hri_demo.policies.registry import make_policy
    from hri_demo.vocab.actions import Move

    policy = make_policy("vilingmmt:agree=1+intent_moves=0")  # the kettle: no move of tea's
    policy.reset(tasks["make_tea"], np.random.default_rng(0))
    proposals = iter([Move("cup", "counter_left"), None, None, Move("kettle", "stove"), None])
    seen = []

    def describe(image, utterances, busy, carrying):
        seen.append(carrying)
        return ParsedOutput("", "making tea", next(proposals), True)

    policy.describe = describe
    for busy in (False, True, False, False, True):
        policy.act({"image": None, "utterances": "", "robot_busy": busy})
    assert seen == [None, "cup", None, None, "kettle"]


def test_with_busy_agrees_a_decision_while_the_robot_was_busy_counts_as_agreeing(tasks):
    """``agree=2``: after a stretch of robot-busy decisions, the first idle proposal starts at
    once with ``busy_agrees`` (the default) and only at the next one without; after an idle
    decision that proposed something else, it must be proposed twice either way."""
    from hri_demo.vocab.actions import Move

    cup, mug = Move("cup", "counter_left"), Move("mug", "counter_left")
    proposals = [None, cup, mug, mug, cup, cup, None, mug, mug]
    busy = [False, False, False, True, True, False, False, False, False]
    idle = [None] * 5
    for option, expected in (("busy_agrees=1", [*idle, cup, None, None, mug]),
                             ("busy_agrees=0", [*idle, None, None, None, mug])):  # fmt: skip
        name = f"vilingmmt:agree=2+{option}+intent_moves=0"  # the mug: no move of tea's
        moves = _moves_started(name, tasks, proposals, busy)
        assert moves == expected, option
