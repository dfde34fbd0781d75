"""Scoring of proactive interventions (SPEC §6), as pure functions over plain data.

All times are seconds of *simulation* time since the episode started, never wall-clock time.
Nothing here imports the simulator or the task loader: callers pass the few facts scoring needs
(:class:`StepSpec`, :class:`StepTimes`, :class:`Intervention`).

Rules, beyond the table in SPEC §6:

* Every helpable step is an opportunity. Its window opens at ``t_open``, the latest ``done`` time
  of its ``ready_after`` steps (``0.0`` if it has none, ``math.inf`` if one of them never
  completed), and closes at ``t_close``, the time the person began reaching for its object
  (``t_end`` if never).
* An intervention matches a helpable step with the same object and destination. Matching nothing,
  or only non-helpable steps, is ``wrong``.
* Outcome against a matched step, checked in this order: ``too_early`` if ``t < t_open``; ``late``
  if ``t >= t_close``, or the step was already done (``done[step] <= t``), or the step was already
  *claimed*; else ``correct``. So ``t == t_open`` is correct and ``t == t_close`` is late.
* Duplicates: a step is claimed by an earlier ``correct`` or ``too_early`` intervention on it whose
  skill succeeded (``skill_ok is True``). A later intervention on a claimed step is ``late``. A
  failed or unfinished skill (``False`` / ``None``) claims nothing, so a retry can still be
  ``correct``.
* If several helpable steps share the object and destination, the intervention is given to the one
  where it scores best (``correct`` > ``too_early`` > ``late``), the earliest in task order on ties.
* Interventions are processed in time order; equal times keep their input order.
* Opportunity outcome: ``helped`` if any correct intervention matched it, else ``pre_empted`` if a
  too-early one did, else ``missed``.
* Decision metrics (micro average: sum :class:`Counts` over episodes first): precision =
  correct / interventions, recall = helped / opportunities, F1 their harmonic mean. While every
  opportunity gets at most one correct intervention, ``helped == correct`` and F1 equals
  ``2 * correct / (interventions + opportunities)``; counting opportunities (not interventions) in
  recall keeps it within [0, 1] when a failed skill is retried correctly.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

OUTCOMES = ("correct", "too_early", "late", "wrong")
OPPORTUNITY_OUTCOMES = ("helped", "pre_empted", "missed")

# Preference when an intervention matches several helpable steps: lower is better.
_PREFERENCE = {"correct": 0, "too_early": 1, "late": 2}


# --- inputs -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StepSpec:
    """What scoring needs of one task step."""

    id: str
    object: str
    destination: str
    helpable: bool
    ready_after: tuple[str, ...] = ()


@dataclass(frozen=True)
class StepTimes:
    """What happened to the steps in one episode, in seconds of simulation time.

    ``started``: step id -> time the *person* began reaching for its object (absent: never).
    ``done``: step id -> time the step was completed, by the person or the robot (absent: never).
    ``t_end``: time the episode ended.
    """

    started: dict[str, float]
    done: dict[str, float]
    t_end: float


@dataclass(frozen=True)
class Intervention:
    """The robot starting a pick-and-place it chose itself, at decision time ``t`` (seconds).

    ``skill_ok`` is the skill's result: True (succeeded), False (failed), None (unfinished).
    """

    t: float
    object: str
    destination: str
    skill_ok: bool | None = None


# --- outputs ------------------------------------------------------------------------------------


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Opportunity:
    """A helpable step and its window ``[t_open, t_close)`` in seconds of simulation time."""

    step: str
    object: str
    destination: str
    t_open: float
    t_close: float


@dataclass(frozen=True)
class OpportunityResult:
    """An opportunity with its outcome (one of :data:`OPPORTUNITY_OUTCOMES`); times in seconds."""

    step: str
    object: str
    destination: str
    t_open: float
    t_close: float
    outcome: str

    def to_json(self) -> dict[str, Any]:
        """Plain dict; ``t_open`` is None when infinite (a prerequisite never completed)."""
        d = dataclasses.asdict(self)
        d["t_open"] = _finite_or_none(self.t_open)
        d["t_close"] = _finite_or_none(self.t_close)
        return d


@dataclass(frozen=True)
class InterventionResult:
    """An intervention with its outcome (one of :data:`OUTCOMES`) and the step it matched.

    ``step`` is None for ``wrong``; ``t`` is the decision time in seconds.
    """

    t: float
    object: str
    destination: str
    outcome: str
    step: str | None
    skill_ok: bool | None

    def to_json(self) -> dict[str, Any]:
        """Plain dict with keys t, object, destination, outcome, step, skill_ok."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Counts:
    """Summable tallies. ``Counts()`` is the zero; ``a + b`` and ``sum(list_of_counts)`` work.

    ``executed_ok`` counts correct interventions whose skill succeeded, ``unfinished`` those
    whose skill was still running when the episode ended (:func:`decision_metrics` leaves them
    out of execution success).
    """

    interventions: int = 0
    correct: int = 0
    too_early: int = 0
    late: int = 0
    wrong: int = 0
    opportunities: int = 0
    helped: int = 0
    pre_empted: int = 0
    missed: int = 0
    executed_ok: int = 0
    unfinished: int = 0

    @classmethod
    def zero(cls) -> Counts:
        """The neutral element of ``+``."""
        return cls()

    @classmethod
    def total(cls, counts: Iterable[Counts]) -> Counts:
        """Sum of several counts (micro average: sum first, then :func:`decision_metrics`)."""
        return sum(counts, cls())

    @classmethod
    def of_rows(cls, rows: Iterable[Mapping]) -> Counts:
        """Sum of result rows' ``"counts"`` (the harness's episode rows; filter them first)."""
        return cls.total(cls(**r["counts"]) for r in rows)

    def __add__(self, other: Counts) -> Counts:
        if not isinstance(other, Counts):
            return NotImplemented
        fields = dataclasses.fields(self)
        return Counts(**{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields})

    def __radd__(self, other: object) -> Counts:
        # Lets the builtin sum() start from its default 0.
        if other == 0:
            return self
        return NotImplemented

    def to_json(self) -> dict[str, int]:
        """Plain dict of the tallies."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class DecisionMetrics:
    """Precision, recall, F1 and execution success, each in [0, 1] or None when undefined."""

    precision: float | None
    recall: float | None
    f1: float | None
    execution_success: float | None

    def to_json(self) -> dict[str, float | None]:
        """Plain dict of the metrics."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class EpisodeScore:
    """Scored interventions (in time order), scored opportunities (in task order) and counts."""

    interventions: tuple[InterventionResult, ...]
    opportunities: tuple[OpportunityResult, ...]
    counts: Counts

    @property
    def metrics(self) -> DecisionMetrics:
        """This episode's own decision metrics (for an evaluation, sum counts first)."""
        return decision_metrics(self.counts)

    def to_json(self) -> dict[str, Any]:
        """Plain dicts/lists for ``episode.json``: interventions, opportunities, counts."""
        return {
            "interventions": [r.to_json() for r in self.interventions],
            "opportunities": [r.to_json() for r in self.opportunities],
            "counts": self.counts.to_json(),
        }


# --- scoring ------------------------------------------------------------------------------------


def _check_steps(steps: Sequence[StepSpec]) -> None:
    ids = [s.id for s in steps]
    if len(set(ids)) != len(ids):
        raise ValueError(f"duplicate step ids: {ids}")
    for s in steps:
        unknown = set(s.ready_after) - set(ids)
        if unknown:
            raise ValueError(f"step {s.id!r}: ready_after names unknown steps {sorted(unknown)}")


def t_open(step: StepSpec, done: dict[str, float]) -> float:
    """Time (s) the last ``ready_after`` step was done; 0.0 if none; inf if one never was
    (``step``: anything with ``ready_after``, a task's step too)."""
    return max((done.get(r, math.inf) for r in step.ready_after), default=0.0)


def opportunities(steps: Sequence[StepSpec], times: StepTimes) -> list[Opportunity]:
    """The helpable steps with their windows (seconds of simulation time), in task order."""
    _check_steps(steps)
    return [
        Opportunity(
            step=s.id,
            object=s.object,
            destination=s.destination,
            t_open=t_open(s, times.done),
            t_close=times.started.get(s.id, times.t_end),
        )
        for s in steps
        if s.helpable
    ]


def _outcome(opp: Opportunity, t: float, done: dict[str, float], claimed: set[str]) -> str:
    """Outcome of an intervention at time ``t`` (s) against one matching opportunity."""
    if t < opp.t_open:
        return "too_early"
    if t >= opp.t_close or done.get(opp.step, math.inf) <= t or opp.step in claimed:
        return "late"
    return "correct"


def _score_one(
    iv: Intervention, opps: Sequence[Opportunity], done: dict[str, float], claimed: set[str]
) -> InterventionResult:
    """Score one intervention against the opportunities; updates ``claimed`` in place."""
    matches = [o for o in opps if (o.object, o.destination) == (iv.object, iv.destination)]
    if not matches:
        return InterventionResult(iv.t, iv.object, iv.destination, "wrong", None, iv.skill_ok)
    scored = [(_outcome(o, iv.t, done, claimed), o) for o in matches]
    outcome, opp = min(scored, key=lambda pair: _PREFERENCE[pair[0]])  # min() keeps the first
    if outcome in ("correct", "too_early") and iv.skill_ok is True:
        claimed.add(opp.step)
    return InterventionResult(iv.t, iv.object, iv.destination, outcome, opp.step, iv.skill_ok)


def _opportunity_outcome(step: str, results: Sequence[InterventionResult]) -> str:
    got = {r.outcome for r in results if r.step == step}
    if "correct" in got:
        return "helped"
    if "too_early" in got:
        return "pre_empted"
    return "missed"


def _count(
    results: Sequence[InterventionResult], opp_results: Sequence[OpportunityResult]
) -> Counts:
    iv = [r.outcome for r in results]
    op = [r.outcome for r in opp_results]
    return Counts(
        interventions=len(iv),
        correct=iv.count("correct"),
        too_early=iv.count("too_early"),
        late=iv.count("late"),
        wrong=iv.count("wrong"),
        opportunities=len(op),
        helped=op.count("helped"),
        pre_empted=op.count("pre_empted"),
        missed=op.count("missed"),
        executed_ok=sum(r.outcome == "correct" and r.skill_ok is True for r in results),
        unfinished=sum(r.outcome == "correct" and r.skill_ok is None for r in results),
    )


def score_episode(
    steps: Sequence[StepSpec], times: StepTimes, interventions: Sequence[Intervention]
) -> EpisodeScore:
    """Score one episode's interventions and opportunities (times in seconds of simulation)."""
    opps = opportunities(steps, times)
    claimed: set[str] = set()
    ordered = sorted(interventions, key=lambda iv: iv.t)  # sorted() is stable
    results = tuple(_score_one(iv, opps, times.done, claimed) for iv in ordered)
    opp_results = tuple(
        OpportunityResult(**dataclasses.asdict(o), outcome=_opportunity_outcome(o.step, results))
        for o in opps
    )
    return EpisodeScore(results, opp_results, _count(results, opp_results))


# --- metrics ------------------------------------------------------------------------------------


def _ratio(num: int, den: int) -> float | None:
    return num / den if den else None


def _harmonic_mean(p: float | None, r: float | None) -> float | None:
    """F1 of precision and recall; 0.0 if only one is defined (its count of correct is 0)."""
    if p is None and r is None:
        return None
    if p is None or r is None or p + r == 0:
        return 0.0
    return 2 * p * r / (p + r)


def decision_metrics(counts: Counts) -> DecisionMetrics:
    """Precision, recall, F1 and execution success from (summed) counts.

    precision = correct / interventions (None with no interventions); recall = helped /
    opportunities (None with no opportunities); F1 their harmonic mean (None when both are None,
    0.0 when only one is); execution_success = executed_ok / (correct - unfinished): of the
    correct interventions whose skill ended, the share that succeeded (None with none). A skill
    still running when the episode ended (the person finished the task first) is neither a
    success nor a failure of the skill, so it is left out (``docs/decisions.md``).
    """
    precision = _ratio(counts.correct, counts.interventions)
    recall = _ratio(counts.helped, counts.opportunities)
    return DecisionMetrics(
        precision=precision,
        recall=recall,
        f1=_harmonic_mean(precision, recall),
        execution_success=_ratio(counts.executed_ok, counts.correct - counts.unfinished),
    )


def speedup(t_alone: float | None, t: float | None) -> float | None:
    """``T_alone / T - 1`` from completion times in seconds; None if either task was not completed.

    Positive means the collaboration finished faster than the person alone.
    """
    if t_alone is None or t is None:
        return None
    if t <= 0 or t_alone <= 0:
        raise ValueError(f"completion times must be positive, got t_alone={t_alone}, t={t}")
    return t_alone / t - 1.0
