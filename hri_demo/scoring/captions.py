"""Caption scores (SPEC §6 "Captions"): corpus BLEU-1..4 of descriptions, and intent accuracy.

At every decision step a policy's description is scored against the five references that
:func:`hri_demo.scoring.descriptions.references` writes from the true simulator state.

Tokenization is :func:`hri_demo.vocab.text.tokenize`, the project's one rule.

**BLEU** (:func:`corpus_bleu_scores`): NLTK's ``corpus_bleu`` over all decision steps at once (one
corpus, not an average of sentence scores), 0-1 scale, weights ``(1, 0, 0, 0)``, ``(.5, .5, 0, 0)``,
``(1/3,)*3`` and ``(.25,)*4`` for BLEU-1..4. Smoothing: ``SmoothingFunction().method1`` (Chen &
Cherry 2014: an n-gram order with no match gets a precision of ``epsilon = 0.1`` over its count
instead of 0). Unsmoothed BLEU is 0 (and NLTK warns) as soon as one higher-order n-gram never
matches anywhere in the corpus, which would turn an almost-right small evaluation into 0; at corpus
level with many steps the correction is tiny. A policy that writes no descriptions passes ``None``
for every step: its scores are ``None`` (shown as "—" in tables, never 0). Mixing ``None`` with
text is an error: a policy either describes or it does not.

**Intent** (:func:`intent_accuracy`). At each decision step a policy's intent prediction is

* an intent phrase, e.g. ``"making tea"`` (the task's phrase that completes "the person is ...";
  a leading "the person is" is accepted and ignored), or
* ``""`` for "not yet known" (the neutral phrase :data:`~hri_demo.scoring.descriptions.
  NEUTRAL_INTENT` is read the same way), or
* ``None``: "this policy does not infer intent". Such a policy passes ``predicted=None`` (or
  ``None`` at every step); its accuracy is ``None``, never 0.

The truth per step is the intent phrase once it can be known, else ``None`` or ``""``. A step is
correct when both are "not yet known", or both name the same intent (compared after
:func:`tokenize`, so case and punctuation do not matter). Accuracy is the share of correct steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from nltk.translate.bleu_score import SmoothingFunction, corpus_bleu

from hri_demo.vocab.text import NEUTRAL_INTENT, tokenize

#: BLEU-n weights, n = 1..4.
BLEU_WEIGHTS: dict[str, tuple[float, ...]] = {
    "bleu1": (1.0, 0.0, 0.0, 0.0),
    "bleu2": (0.5, 0.5, 0.0, 0.0),
    "bleu3": (1 / 3,) * 3,
    "bleu4": (0.25,) * 4,
}

#: The smoothing every BLEU here uses (see the module docstring for why).
SMOOTHING = SmoothingFunction().method1

_NONE_SCORES: dict[str, float | None] = dict.fromkeys(BLEU_WEIGHTS)


@dataclass(frozen=True)
class CaptionScores:
    """Caption metrics over an evaluation; ``None`` where the policy gives no such output."""

    bleu1: float | None
    bleu2: float | None
    bleu3: float | None
    bleu4: float | None
    intent_accuracy: float | None
    n: int  # decision steps scored


def corpus_bleu_scores(
    candidates: Sequence[str | None], references: Sequence[Sequence[str]]
) -> dict[str, float | None]:
    """Corpus BLEU-1..4 (keys ``bleu1``..``bleu4``) of ``candidates`` against ``references``.

    ``references[i]`` are the reference texts of step ``i`` (five, usually). Returns ``None`` for
    all four when there are no steps or every candidate is ``None``; raises ``ValueError`` when
    only some are ``None``, when the lengths differ, or when a step has no reference.
    """
    if len(candidates) != len(references):
        raise ValueError(
            f"corpus_bleu_scores: {len(candidates)} candidates but {len(references)} reference sets"
        )
    if not candidates:
        return dict(_NONE_SCORES)
    n_none = sum(c is None for c in candidates)
    if n_none == len(candidates):
        return dict(_NONE_SCORES)
    if n_none:
        raise ValueError(
            f"corpus_bleu_scores: {n_none} of {len(candidates)} candidates are None; a policy "
            "either describes every decision step or none"
        )
    refs = []
    for i, step_refs in enumerate(references):
        if isinstance(step_refs, str) or not step_refs:
            raise ValueError(
                f"corpus_bleu_scores: step {i}: references must be a non-empty list of strings"
            )
        refs.append([tokenize(r) for r in step_refs])
    hyps = [tokenize(c) for c in candidates]  # type: ignore[arg-type]  # no None left
    return {
        key: float(corpus_bleu(refs, hyps, weights=weights, smoothing_function=SMOOTHING))
        for key, weights in BLEU_WEIGHTS.items()
    }


_NEUTRAL_TOKENS = tokenize(NEUTRAL_INTENT)
_PREFIX = ["the", "person", "is"]


def normalize_intent(intent: str | None) -> tuple[str, ...] | None:
    """An intent as compared: its tokens (without a leading "the person is"), or ``None`` for
    "not yet known" (``None``, ``""``, or :data:`NEUTRAL_INTENT`)."""
    if intent is None:
        return None
    tokens = tokenize(intent)
    if not tokens or tokens == _NEUTRAL_TOKENS:
        return None
    if tokens[: len(_PREFIX)] == _PREFIX:
        tokens = tokens[len(_PREFIX) :]
    return tuple(tokens) or None


def intent_accuracy(
    predicted: Sequence[str | None] | None, truth: Sequence[str | None]
) -> float | None:
    """Share of decision steps whose predicted intent equals the true one (see module docstring).

    ``predicted=None``, or ``None`` at every step, means the policy does not infer intent: returns
    ``None``. No steps: ``None``. Raises ``ValueError`` when the lengths differ or ``None`` is mixed
    with predictions (use ``""`` for "not yet known").
    """
    if predicted is None:
        return None
    if len(predicted) != len(truth):
        raise ValueError(
            f"intent_accuracy: {len(predicted)} predictions but {len(truth)} true intents"
        )
    if not predicted:
        return None
    n_none = sum(p is None for p in predicted)
    if n_none == len(predicted):
        return None
    if n_none:
        raise ValueError(
            f"intent_accuracy: {n_none} of {len(predicted)} predictions are None; use '' for "
            "'not yet known' (None means the policy does not infer intent at all)"
        )
    correct = sum(
        normalize_intent(p) == normalize_intent(t) for p, t in zip(predicted, truth, strict=True)
    )
    return correct / len(predicted)


def caption_scores(
    candidates: Sequence[str | None],
    references: Sequence[Sequence[str]],
    predicted_intents: Sequence[str | None] | None,
    true_intents: Sequence[str | None],
) -> CaptionScores:
    """All caption metrics of one evaluation (all decision steps of all episodes, in one list)."""
    bleu = corpus_bleu_scores(candidates, references)
    return CaptionScores(
        bleu1=bleu["bleu1"],
        bleu2=bleu["bleu2"],
        bleu3=bleu["bleu3"],
        bleu4=bleu["bleu4"],
        intent_accuracy=intent_accuracy(predicted_intents, true_intents),
        n=len(candidates),
    )
