"""How far apart two policies' proactive F1 is on the same episodes, beyond episode noise.

A paired bootstrap: the episodes (task, seed) that both policies ran in a split are resampled
with replacement, the same draw for both, and each resample's micro F1 (outcome counts summed
over its episodes, as :mod:`hri_demo.harness.summary` computes it) is taken for each policy.
The spread of the difference tells a gap that the choice of episodes alone could make from one
that it could not. Training noise (another seed of the same recipe) comes on top of this.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hri_demo.scoring.outcomes import Counts, decision_metrics

#: the outcome tallies that precision and recall are made of (scoring.decision_metrics)
TALLIES = ("correct", "interventions", "helped", "opportunities")


@dataclass(frozen=True)
class PairedGap:
    """F1 of policy ``a`` and ``b`` on ``episodes`` shared episodes of a split; ``low`` and
    ``high`` bound the middle 95 % of the resampled differences ``a - b``; ``share_not_above``
    is the share of resamples where ``a``'s F1 is not above ``b``'s."""

    episodes: int
    f1_a: float
    f1_b: float
    low: float
    high: float
    share_not_above: float

    @property
    def gap(self) -> float:
        return self.f1_a - self.f1_b


def _tallies(rows: list[dict]) -> np.ndarray:
    """(N, 4) :data:`TALLIES` per episode."""
    return np.array([[r["counts"][k] for k in TALLIES] for r in rows], dtype=float)


def _f1(sums: np.ndarray) -> np.ndarray:
    """(R,) micro F1 from (R, 4) summed tallies; 0 where precision or recall is undefined or 0
    (with hundreds of windows per split, a resample without any does not occur in practice)."""
    correct, interventions, helped, opportunities = sums.T
    with np.errstate(divide="ignore", invalid="ignore"):
        p, r = correct / interventions, helped / opportunities
        f1 = 2 * p * r / (p + r)
    return np.nan_to_num(f1, nan=0.0)


def shared_episodes(rows: list[dict], a: str, b: str, split: str) -> tuple[list, list]:
    """The rows of ``a`` and of ``b`` (status ok) for the (task, seed) episodes of ``split`` that
    both ran, in the same order."""
    by = {a: {}, b: {}}
    for r in rows:
        if r["split"] == split and r["policy"] in by and r["status"] == "ok":
            by[r["policy"]][(r["task"], r["seed"])] = r
    keys = sorted(by[a].keys() & by[b].keys())
    return [by[a][k] for k in keys], [by[b][k] for k in keys]


def paired_gap(
    rows_a: list[dict], rows_b: list[dict], rng: np.random.Generator, resamples: int = 10000
) -> PairedGap:
    """:class:`PairedGap` of two policies' rows of the same episodes (same order,
    :func:`shared_episodes`), from ``resamples`` paired resamplings drawn from ``rng``."""
    if not rows_a or len(rows_a) != len(rows_b):
        raise ValueError("paired_gap needs the same, non-empty list of episodes for both")
    ta, tb = _tallies(rows_a), _tallies(rows_b)
    draws = rng.integers(0, len(ta), size=(resamples, len(ta)))  # (R, N) episode indices
    diff = _f1(ta[draws].sum(axis=1)) - _f1(tb[draws].sum(axis=1))  # (R,)
    f1 = [decision_metrics(Counts.of_rows(x)).f1 for x in (rows_a, rows_b)]
    low, high = np.percentile(diff, [2.5, 97.5])
    return PairedGap(
        episodes=len(ta),
        f1_a=f1[0] or 0.0,
        f1_b=f1[1] or 0.0,
        low=float(low),
        high=float(high),
        share_not_above=float(np.mean(diff <= 0)),
    )
