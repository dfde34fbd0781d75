"""The baseline policies: none, reactive, handcrafted, random, oracle, and request parsing."""

import pytest

from hri_demo.harness.batch import Job, run_job
from hri_demo.harness.episode import run_episode
from hri_demo.policies.options import UnknownPolicyError
from hri_demo.policies.registry import POLICIES, make_policy
from hri_demo.policies.requests import parse_request
from hri_demo.policies.simple import OraclePolicy
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.scoring.splits import episode_seed
from hri_demo.tasks.loader import load_tasks, task_names
from hri_demo.vocab.actions import Move

REQUESTS = [
    (t.name, s, u)
    for t in load_tasks().values()
    for s in t.steps
    if s.request
    for u in s.utterances + s.test_utterances
]


@pytest.mark.parametrize(("task", "step", "text"), REQUESTS, ids=[r[2] for r in REQUESTS])
def test_every_request_utterance_parses_to_its_step(task, step, text):
    assert parse_request(text) == Move(step.object, step.destination)


@pytest.mark.parametrize(
    "text",
    ["I need a cup.", "Could you help me?", "Could you put the cup and the mug on the tray?"],
)
def test_non_requests_do_not_parse(text):
    assert parse_request(text) is None


def test_unknown_policy_is_a_clear_error():
    with pytest.raises(UnknownPolicyError, match="unknown policy 'psychic'"):
        make_policy("psychic")


@pytest.mark.parametrize(
    "content", [b"not a checkpoint", b"\x80\x02}q\x00."], ids=["text", "pickle"]
)
def test_an_unreadable_checkpoint_is_a_one_line_policy_error(content, tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(content)
    with pytest.raises(UnknownPolicyError, match="not a readable ViLing-MMT checkpoint") as err:
        make_policy(f"vilingmmt={bad}")
    assert str(bad) in str(err.value) and "\n" not in str(err.value)


@pytest.fixture(scope="module")
def rows():
    """Every task, test split episode 0, with each baseline."""
    jobs = [Job(t, p, "test", 0) for t in task_names() for p in POLICIES]
    return [run_job(j) for j in jobs]


def _f1(rows, policy):
    counts = Counts.of_rows(r for r in rows if r["policy"] == policy)
    return decision_metrics(counts).f1, counts


def test_rows_ran(rows):
    assert all(r["status"] == "ok" for r in rows), [r.get("error") for r in rows]


def test_none_and_reactive_never_intervene(rows):
    for r in rows:
        if r["policy"] in ("none", "reactive"):
            assert r["counts"]["interventions"] == 0, r["task"]


@pytest.mark.parametrize("policy", ["reactive", "oracle"])
def test_requests_are_fulfilled(rows, policy):
    asked = [r for r in rows if r["policy"] == policy and r["requests"]["asked"]]
    assert asked and all(r["requests"]["fulfilled"] == r["requests"]["asked"] for r in asked)


def test_oracle_is_perfect_on_the_test_split(rows):
    f1, counts = _f1(rows, "oracle")
    assert counts.correct == counts.interventions and f1 >= 0.9
    assert all(r["completed"] for r in rows if r["policy"] == "oracle")


def test_handcrafted_lands_between_random_and_oracle(rows):
    f1 = {p: _f1(rows, p)[0] for p in ("random", "handcrafted", "oracle")}
    assert f1["random"] < f1["handcrafted"] < f1["oracle"], f1


def test_only_the_oracle_describes(rows):
    for r in rows:
        assert (r["metrics"]["bleu4"] is not None) == (r["policy"] == "oracle")


def _first_helped(record) -> dict[float, str]:
    """For each time at which several windows opened together, the step helped first."""
    helped = {i["step"]: i["t"] for i in record["interventions"] if i["outcome"] == "correct"}
    by_open: dict[float, list] = {}
    for o in record["opportunities"]:
        by_open.setdefault(o["t_open"], []).append(o["step"])
    return {
        t: min((s for s in steps if s in helped), key=helped.get)
        for t, steps in by_open.items()
        if len(steps) > 1 and any(s in helped for s in steps)
    }


def test_oracle_takes_the_first_open_step_in_task_order():
    """make_toast opens the knife's and the juice's windows together, after the bread."""
    order = [s.id for s in load_tasks()["make_toast"].helpable_steps]
    seed = episode_seed("test", 0)
    record = run_episode("make_toast", OraclePolicy(), seed, "test").record
    firsts = _first_helped(record)
    assert firsts, record["opportunities"]
    for t, step in firsts.items():
        together = [o["step"] for o in record["opportunities"] if o["t_open"] == t]
        assert step == sorted(together, key=order.index)[0], (t, together)
