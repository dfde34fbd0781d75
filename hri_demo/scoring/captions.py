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

**COCO caption metrics** (:func:`coco_scores`): ROUGE-L (LCS F-measure with beta = 1.2, per step
the best precision and best recall over its references, averaged over steps) and CIDEr-D (TF-IDF
n-gram cosine, n = 1..4, with the Gaussian length penalty sigma = 6 and clipped candidate counts,
IDF from the scored steps' references, times 10: the COCO scale, 0-10) from ``pycocoevalcap``
(the maintained COCO caption evaluation; the optional extra ``captions``). They are fed the
project's tokenization joined by spaces, not COCO's PTB tokenizer (a Java program). Its other two
metrics are left out: METEOR runs a Java jar (a Java runtime is present on the development
machine, but no other part of the project needs one, and METEOR's paraphrase tables make it the
least transparent of the five), and SPICE downloads Stanford CoreNLP at its first call, which
cannot be done here. Without the extra, ROUGE-L and CIDEr-D are ``None``.

**Repeated steps.** Consecutive decision steps mostly repeat the same description and the same
references (over an evaluation, about one step in six is new). Each metric scores every distinct
(candidate, references) step once and counts it as often as it occurs: BLEU sums NLTK's
per-sentence counts (``modified_precision``, ``closest_ref_length``) with those weights and ends as
NLTK's ``corpus_bleu`` does (the same floats); CIDEr-D's document frequencies count a step as often
as it occurs, as they do when every step is fed in. Both equal a direct call of the library on all
steps (tested).

**The references' own agreement** (:func:`reference_agreement`): each step's reference ``k``
scored as a candidate against the step's other references, with every metric above, averaged over
``k``: the score a describer as good as the reference writer reaches, its ceiling. (It has one
reference fewer than a candidate, so it slightly understates that ceiling.)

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

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from nltk.translate.bleu_score import (
    Fraction,
    SmoothingFunction,
    brevity_penalty,
    closest_ref_length,
    modified_precision,
)

from hri_demo.vocab.text import NEUTRAL_INTENT, tokenize

try:  # the optional extra "captions": pip install -e '.[captions]'
    from pycocoevalcap.cider.cider_scorer import CiderScorer
    from pycocoevalcap.rouge.rouge import Rouge
except ImportError:  # the metrics are None without it
    CiderScorer = Rouge = None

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
    for i, step_refs in enumerate(references):
        if isinstance(step_refs, str) or not step_refs:
            raise ValueError(
                f"corpus_bleu_scores: step {i}: references must be a non-empty list of strings"
            )
    numerators, denominators = Counter(), Counter()
    hyp_length = ref_length = 0
    orders = range(1, max(len(w) for w in BLEU_WEIGHTS.values()) + 1)
    for (candidate, step_refs), times in distinct_steps(candidates, references):
        refs = [tokenize(r) for r in step_refs]
        hyp = tokenize(candidate)  # type: ignore[arg-type]  # no None left
        for n in orders:
            p = modified_precision(refs, hyp, n)
            numerators[n] += times * p.numerator
            denominators[n] += times * p.denominator
        hyp_length += times * len(hyp)
        ref_length += times * closest_ref_length(refs, len(hyp))
    # from here as nltk's corpus_bleu, for the four weights at once (the same floats)
    if numerators[1] == 0:
        return dict.fromkeys(BLEU_WEIGHTS, 0.0)
    bp = brevity_penalty(ref_length, hyp_length)
    p_n = [Fraction(numerators[n], denominators[n], _normalize=False) for n in orders]
    p_n = SMOOTHING(p_n, hyp_len=hyp_length)
    scores = {}
    for key, weights in BLEU_WEIGHTS.items():  # zip stops at the weights' length, as nltk's
        logs = (w * math.log(p) for w, p in zip(weights, p_n, strict=False) if p > 0)
        scores[key] = float(bp * math.exp(math.fsum(logs)))
    return scores


def distinct_steps(
    candidates: Sequence[str | None], references: Sequence[Sequence[str]]
) -> list[tuple[tuple[str | None, tuple[str, ...]], int]]:
    """Each distinct ``(candidate, references)`` step, in first-seen order, with the number of
    steps it stands for."""
    return list(Counter(zip(candidates, map(tuple, references), strict=True)).items())


#: Every metric of :func:`coco_scores`, in table order.
COCO_METRICS = (*BLEU_WEIGHTS, "rouge_l", "cider_d")


def coco_available() -> bool:
    """Whether ``pycocoevalcap`` (ROUGE-L and CIDEr-D) is installed."""
    return Rouge is not None


def rouge_l(candidates: Sequence[str], references: Sequence[Sequence[str]]) -> float | None:
    """Mean ROUGE-L of the steps (module docstring); ``None`` without pycocoevalcap or steps.
    What ``Rouge().compute_score`` returns (the mean of its per-step ``calc_score``) on the
    project's tokens joined by spaces, each distinct step scored once (a quadratic-time longest
    common subsequence in pure Python)."""
    if Rouge is None or not candidates:
        return None
    scorer, total = Rouge(), 0.0
    for (candidate, refs), times in distinct_steps(candidates, references):
        total += times * scorer.calc_score([_joined(candidate)], [_joined(r) for r in refs])
    return float(total / len(candidates))


def cider_d(candidates: Sequence[str], references: Sequence[Sequence[str]]) -> float | None:
    """CIDEr-D of the steps, 0-10 (module docstring); ``None`` without pycocoevalcap or steps.
    Its IDF comes from the steps' references, so it needs at least two steps to be non-zero.

    pycocoevalcap's ``CiderScorer`` on the distinct steps, its document frequencies counted per
    step (``Cider().compute_score`` on every step gives the same)."""
    if CiderScorer is None or not candidates:
        return None
    steps = distinct_steps(candidates, references)
    scorer = CiderScorer(n=4, sigma=6.0)
    for (candidate, refs), _ in steps:
        scorer += (_joined(candidate), [_joined(r) for r in refs])
    for cooked, (_, times) in zip(scorer.crefs, steps, strict=True):
        for ngram in {ngram for ref in cooked for ngram in ref}:
            scorer.document_frequency[ngram] += times
    # compute_cider takes log(len(crefs)) for the number of steps: give it all of them
    scorer.crefs = _Steps(scorer.crefs, len(candidates))
    scores = scorer.compute_cider()
    return float(
        sum(times * v for (_, times), v in zip(steps, scores, strict=True)) / len(candidates)
    )


class _Steps(list):
    """The distinct steps' cooked references, as long as the number of steps they stand for."""

    def __init__(self, items: list, steps: int) -> None:
        super().__init__(items)
        self.steps = steps

    def __len__(self) -> int:
        return self.steps


def _joined(text: str) -> str:
    """A text as pycocoevalcap is fed here: the project's tokens joined by spaces."""
    return " ".join(tokenize(text))


def coco_scores(
    candidates: Sequence[str | None], references: Sequence[Sequence[str]]
) -> dict[str, float | None]:
    """BLEU-1..4 (:func:`corpus_bleu_scores`), ROUGE-L and CIDEr-D (keys :data:`COCO_METRICS`);
    all ``None`` for a policy that does not describe (``None`` at every step)."""
    bleu = corpus_bleu_scores(candidates, references)
    if bleu["bleu1"] is None:
        return dict.fromkeys(COCO_METRICS)
    texts = list(candidates)  # no None left: corpus_bleu_scores raised for a mix
    return {**bleu, "rouge_l": rouge_l(texts, references), "cider_d": cider_d(texts, references)}


def reference_agreement(references: Sequence[Sequence[str]]) -> dict[str, float | None]:
    """Each reference against the step's others, every metric of :func:`coco_scores`, averaged
    over the reference's index (module docstring). Every step needs the same number (at least
    two) of references; no steps: all ``None``."""
    if not references:
        return dict.fromkeys(COCO_METRICS)
    sizes = {len(refs) for refs in references}
    if len(sizes) != 1 or min(sizes) < 2:
        raise ValueError(
            f"reference_agreement: every step needs the same number (>= 2) of references, got "
            f"{sorted(sizes)}"
        )
    runs = []
    for k in range(sizes.pop()):
        held = [refs[k] for refs in references]
        rest = [[r for j, r in enumerate(refs) if j != k] for refs in references]
        runs.append(coco_scores(held, rest))
    return {
        key: None if runs[0][key] is None else sum(r[key] for r in runs) / len(runs)
        for key in COCO_METRICS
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
