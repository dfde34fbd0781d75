"""Tests for hri_demo.scoring.outcomes on hand-made timelines (seconds of simulation time)."""

import dataclasses
import json
import math

import pytest

from hri_demo.scoring.outcomes import (
    OPPORTUNITY_OUTCOMES,
    OUTCOMES,
    Counts,
    Intervention,
    StepSpec,
    StepTimes,
    decision_metrics,
    opportunities,
    score_episode,
    speedup,
)

# A tea-like task. Opportunity windows with TIMES below:
#   kettle  [0, 2)    cup [0, 8)    teabag [5, 20)    sugar [14, 30)
#   pour is not helpable, so it is no opportunity.
STEPS = (
    StepSpec("kettle", "kettle", "stove", helpable=True, ready_after=()),
    StepSpec("cup", "cup", "counter", helpable=True, ready_after=()),
    StepSpec("pour", "kettle", "counter_left", helpable=False, ready_after=("kettle", "cup")),
    StepSpec("teabag", "teabag", "cup", helpable=True, ready_after=("kettle",)),
    StepSpec("sugar", "sugar", "tray", helpable=True, ready_after=("pour",)),
)
TIMES = StepTimes(
    started={"kettle": 2.0, "cup": 8.0, "pour": 11.0, "teabag": 20.0},
    done={"kettle": 5.0, "cup": 10.0, "pour": 14.0, "teabag": 22.0},
    t_end=30.0,
)


def iv(t, obj, dest, ok=True):
    return Intervention(t=t, object=obj, destination=dest, skill_ok=ok)


def score(interventions, steps=STEPS, times=TIMES):
    return score_episode(steps, times, interventions)


def outcomes(result):
    return [r.outcome for r in result.interventions]


def opp_outcomes(result):
    return {r.step: r.outcome for r in result.opportunities}


# --- opportunities ------------------------------------------------------------------------------


def test_opportunity_windows():
    got = {o.step: (o.t_open, o.t_close) for o in opportunities(STEPS, TIMES)}
    assert got == {
        "kettle": (0.0, 2.0),
        "cup": (0.0, 8.0),
        "teabag": (5.0, 20.0),
        "sugar": (14.0, 30.0),
    }


def test_ready_after_never_completed_is_too_early_forever():
    times = StepTimes(started={"kettle": 2.0}, done={"kettle": 5.0}, t_end=30.0)  # pour never done
    (sugar,) = [o for o in opportunities(STEPS, times) if o.step == "sugar"]
    assert sugar.t_open == math.inf
    result = score([iv(29.9, "sugar", "tray"), iv(30.0, "sugar", "tray")], times=times)
    assert outcomes(result) == ["too_early", "too_early"]
    assert opp_outcomes(result)["sugar"] == "pre_empted"


@pytest.mark.parametrize(
    "steps, message",
    [
        pytest.param(
            (StepSpec("a", "x", "y", True, ()), StepSpec("a", "x", "z", True, ())),
            "duplicate",
            id="duplicate-ids",
        ),
        pytest.param(
            (StepSpec("a", "x", "y", True, ("nope",)),), "unknown", id="unknown-ready_after"
        ),
    ],
)
def test_bad_steps_raise(steps, message):
    with pytest.raises(ValueError, match=message):
        opportunities(steps, StepTimes({}, {}, 1.0))


# --- intervention outcomes ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "intervention, outcome, step",
    [
        pytest.param(iv(10.0, "teabag", "cup"), "correct", "teabag", id="correct-inside-window"),
        pytest.param(iv(5.0, "teabag", "cup"), "correct", "teabag", id="tie-at-t_open-is-correct"),
        pytest.param(iv(0.0, "kettle", "stove"), "correct", "kettle", id="t_open-zero-at-start"),
        pytest.param(iv(3.0, "teabag", "cup"), "too_early", "teabag", id="too_early"),
        pytest.param(iv(20.0, "teabag", "cup"), "late", "teabag", id="tie-at-t_close-is-late"),
        pytest.param(iv(21.0, "teabag", "cup"), "late", "teabag", id="late-person-begun"),
        pytest.param(iv(25.0, "teabag", "cup"), "late", "teabag", id="late-person-done"),
        pytest.param(iv(30.0, "sugar", "tray"), "late", "sugar", id="late-at-episode-end"),
        pytest.param(iv(9.0, "spoon", "sink"), "wrong", None, id="wrong-no-such-step"),
        pytest.param(iv(9.0, "teabag", "tray"), "wrong", None, id="wrong-destination"),
        pytest.param(iv(9.0, "kettle", "counter_left"), "wrong", None, id="wrong-non-helpable"),
    ],
)
def test_single_intervention_outcome(intervention, outcome, step):
    (result,) = score([intervention]).interventions
    assert (result.outcome, result.step) == (outcome, step)
    assert result.outcome in OUTCOMES


def test_late_when_robot_already_did_the_step():
    # The robot finished "cup" at 4.0 (so the person never started it; the window runs to t_end).
    times = StepTimes(started={"kettle": 2.0}, done={"kettle": 5.0, "cup": 4.0}, t_end=30.0)
    result = score([iv(3.0, "cup", "counter", ok=None), iv(6.0, "cup", "counter")], times=times)
    assert [o.t_close for o in result.opportunities if o.step == "cup"] == [30.0]
    assert outcomes(result) == ["correct", "late"]


def test_duplicate_after_successful_correct_is_late():
    result = score([iv(6.0, "teabag", "cup", ok=True), iv(7.0, "teabag", "cup", ok=True)])
    assert outcomes(result) == ["correct", "late"]
    assert result.counts.executed_ok == 1


def test_duplicate_after_successful_too_early_is_late():
    result = score([iv(3.0, "teabag", "cup", ok=True), iv(7.0, "teabag", "cup")])
    assert outcomes(result) == ["too_early", "late"]
    assert opp_outcomes(result)["teabag"] == "pre_empted"


def test_duplicate_after_unfinished_skill_is_still_correct():
    result = score([iv(6.0, "teabag", "cup", ok=None), iv(7.0, "teabag", "cup", ok=True)])
    assert outcomes(result) == ["correct", "correct"]


def test_an_unfinished_skill_is_left_out_of_execution_success():
    # correct and unfinished (the person ended the episode first), then correct and succeeded
    result = score([iv(6.0, "teabag", "cup", ok=None), iv(7.0, "teabag", "cup", ok=True)])
    c = result.counts
    assert (c.correct, c.executed_ok, c.unfinished) == (2, 1, 1)
    assert decision_metrics(c).execution_success == 1.0
    alone = score([iv(6.0, "teabag", "cup", ok=None)]).counts
    assert decision_metrics(alone).execution_success is None  # no skill on a correct move ended


def test_failed_correct_then_retry():
    result = score([iv(6.0, "teabag", "cup", ok=False), iv(9.0, "teabag", "cup", ok=True)])
    assert outcomes(result) == ["correct", "correct"]
    assert opp_outcomes(result)["teabag"] == "helped"
    c = result.counts
    assert (c.correct, c.helped, c.executed_ok) == (2, 1, 1)
    m = decision_metrics(c)
    assert m.execution_success == 0.5
    assert m.recall == 1 / 4  # one of four opportunities helped, the retry does not count twice
    assert m.precision == 1.0


def test_interventions_are_processed_in_time_order():
    result = score([iv(7.0, "teabag", "cup"), iv(6.0, "teabag", "cup")])
    assert [(r.t, r.outcome) for r in result.interventions] == [(6.0, "correct"), (7.0, "late")]


def test_equal_times_keep_input_order():
    result = score([iv(6.0, "teabag", "cup", ok=True), iv(6.0, "teabag", "cup", ok=False)])
    assert [(r.skill_ok, r.outcome) for r in result.interventions] == [
        (True, "correct"),
        (False, "late"),
    ]


def test_shared_object_and_destination_goes_to_best_step():
    steps = (
        StepSpec("cup1", "cup", "tray", helpable=True, ready_after=()),
        StepSpec("mid", "plate", "tray", helpable=False, ready_after=()),
        StepSpec("cup2", "cup", "tray", helpable=True, ready_after=("mid",)),
    )
    times = StepTimes(
        started={"cup1": 1.0, "mid": 2.0, "cup2": 9.0}, done={"cup1": 2.0, "mid": 4.0}, t_end=20.0
    )
    ivs = [iv(3.0, "cup", "tray", ok=False), iv(5.0, "cup", "tray"), iv(9.5, "cup", "tray")]
    result = score(ivs, steps, times)
    assert [(r.outcome, r.step) for r in result.interventions] == [
        ("too_early", "cup2"),  # too early for cup2 beats late for cup1
        ("correct", "cup2"),  # correct for cup2 beats late for cup1
        ("late", "cup1"),  # late for both: the first in task order
    ]


# --- opportunity outcomes -----------------------------------------------------------------------


def test_every_opportunity_outcome():
    result = score(
        [
            iv(1.0, "kettle", "stove"),  # kettle: correct -> helped
            iv(3.0, "teabag", "cup", ok=False),  # teabag: too early -> pre_empted
            iv(9.0, "cup", "counter"),  # cup: late -> missed
        ]
    )
    got = opp_outcomes(result)
    assert got == {"kettle": "helped", "cup": "missed", "teabag": "pre_empted", "sugar": "missed"}
    assert set(got.values()) == set(OPPORTUNITY_OUTCOMES)


def test_correct_after_too_early_makes_helped():
    result = score([iv(3.0, "teabag", "cup", ok=False), iv(6.0, "teabag", "cup")])
    assert outcomes(result) == ["too_early", "correct"]
    assert opp_outcomes(result)["teabag"] == "helped"


# --- counts and metrics -------------------------------------------------------------------------


def test_counts_of_an_episode():
    result = score(
        [
            iv(1.0, "kettle", "stove", ok=True),
            iv(3.0, "teabag", "cup"),
            iv(9.0, "cup", "counter"),
            iv(9.0, "spoon", "sink"),
            iv(15.0, "sugar", "tray", ok=False),
        ]
    )
    assert result.counts == Counts(
        interventions=5,
        correct=2,
        too_early=1,
        late=1,
        wrong=1,
        opportunities=4,
        helped=2,
        pre_empted=1,
        missed=1,
        executed_ok=1,
    )
    m = result.metrics
    assert (m.precision, m.recall, m.execution_success) == (2 / 5, 2 / 4, 1 / 2)
    assert m.f1 == pytest.approx(2 * 2 / (5 + 4))  # helped == correct here


@pytest.mark.parametrize(
    "steps, interventions, expected",
    [
        pytest.param(STEPS, [], (None, 0.0, 0.0, None), id="no-interventions"),
        pytest.param(
            (StepSpec("pour", "kettle", "cup", helpable=False),),
            [iv(1.0, "kettle", "cup")],
            (0.0, None, 0.0, None),
            id="no-opportunities",
        ),
        pytest.param(
            (StepSpec("pour", "kettle", "cup", helpable=False),), [], (None,) * 4, id="both-empty"
        ),
        pytest.param((), [], (None,) * 4, id="no-steps-at-all"),
    ],
)
def test_metrics_edge_cases(steps, interventions, expected):
    m = score(interventions, steps=steps).metrics
    assert (m.precision, m.recall, m.f1, m.execution_success) == expected


def test_micro_average_differs_from_mean_of_episodes():
    one_step = (StepSpec("teabag", "teabag", "cup", helpable=True),)
    perfect = score([iv(6.0, "teabag", "cup")], steps=one_step)  # P = R = 1
    poor = score([iv(t, "spoon", "sink") for t in (1.0, 2.0, 3.0)])  # P = R = 0
    assert perfect.metrics.f1 == 1.0 and poor.metrics.f1 == 0.0
    total = perfect.counts + poor.counts
    micro = decision_metrics(total)
    assert (micro.precision, micro.recall) == (1 / 4, 1 / 5)
    assert micro.f1 == pytest.approx(2 * (1 / 4) * (1 / 5) / (1 / 4 + 1 / 5))
    assert micro.precision != (perfect.metrics.precision + poor.metrics.precision) / 2
    assert micro.f1 != pytest.approx((perfect.metrics.f1 + poor.metrics.f1) / 2)


def test_counts_sum_forms_agree():
    a = Counts(interventions=1, correct=1, opportunities=2, helped=1, missed=1)
    b = Counts(interventions=2, wrong=2, opportunities=1, missed=1)
    assert a + Counts.zero() == a
    assert sum([a, b]) == Counts.total([a, b]) == a + b
    assert (a + b).missed == 2 and (a + b).interventions == 3
    assert Counts.total([]) == Counts()
    rows = [{"counts": dataclasses.asdict(c), "status": "ok"} for c in (a, b)]
    assert Counts.of_rows(rows) == a + b and Counts.of_rows([]) == Counts()


# --- serialization ------------------------------------------------------------------------------


def test_to_json_is_plain_and_finite():
    times = StepTimes(started={}, done={}, t_end=30.0)  # nothing ever done: several infinite t_open
    result = score([iv(1.0, "teabag", "cup", ok=None), iv(2.0, "spoon", "sink")], times=times)
    data = json.loads(json.dumps(result.to_json(), allow_nan=False))
    assert data["interventions"] == [
        {
            "t": 1.0,
            "object": "teabag",
            "destination": "cup",
            "outcome": "too_early",
            "step": "teabag",
            "skill_ok": None,
        },
        {
            "t": 2.0,
            "object": "spoon",
            "destination": "sink",
            "outcome": "wrong",
            "step": None,
            "skill_ok": True,
        },
    ]
    opps = {o["step"]: o for o in data["opportunities"]}
    assert opps["teabag"] == {
        "step": "teabag",
        "object": "teabag",
        "destination": "cup",
        "t_open": None,
        "t_close": 30.0,
        "outcome": "pre_empted",
    }
    assert opps["kettle"]["t_open"] == 0.0
    assert data["counts"]["too_early"] == 1


# --- speedup ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "t_alone, t, expected",
    [
        pytest.param(100.0, 80.0, 0.25, id="faster"),
        pytest.param(100.0, 100.0, 0.0, id="same"),
        pytest.param(80.0, 100.0, -0.2, id="slower"),
        pytest.param(None, 80.0, None, id="alone-not-completed"),
        pytest.param(100.0, None, None, id="with-robot-not-completed"),
        pytest.param(None, None, None, id="neither-completed"),
    ],
)
def test_speedup(t_alone, t, expected):
    got = speedup(t_alone, t)
    assert got == (None if expected is None else pytest.approx(expected))


def test_speedup_rejects_non_positive_time():
    with pytest.raises(ValueError):
        speedup(100.0, 0.0)
