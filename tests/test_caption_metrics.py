"""ROUGE-L, CIDEr-D and the references' own agreement (hri_demo.scoring.captions)."""

import math

import pytest
from nltk.translate.bleu_score import SmoothingFunction, corpus_bleu

from hri_demo.scoring.captions import (
    BLEU_WEIGHTS,
    COCO_METRICS,
    cider_d,
    coco_scores,
    corpus_bleu_scores,
    reference_agreement,
    rouge_l,
)
from hri_demo.vocab.text import tokenize

pytest.importorskip("pycocoevalcap")
from pycocoevalcap.cider.cider import Cider  # noqa: E402
from pycocoevalcap.rouge.rouge import Rouge  # noqa: E402

BETA = 1.2


def _f(p, r):
    return (1 + BETA**2) * p * r / (r + BETA**2 * p)


def test_rouge_l_by_hand_on_one_step():
    # LCS of "a b c d" and "a c d e" is "a c d": precision 3/4, recall 3/4
    assert rouge_l(["a b c d"], [["a c d e"]]) == pytest.approx(_f(0.75, 0.75))
    # two references: best precision (3/3 from "a b c e") and best recall (3/3 from "a b c")
    assert rouge_l(["a b c"], [["a b c e", "x a b c"]]) == pytest.approx(_f(1.0, 0.75))
    assert rouge_l(["a b"], [["c d"]]) == 0.0


def test_cider_d_by_hand_on_two_steps():
    # every n-gram occurs in one of the two steps' references: idf = log 2 for all; a candidate
    # equal to its reference has cosine 1 for n = 1, 2 and nothing for n = 3, 4 (two words):
    # mean over n = 0.5, times 10
    assert cider_d(["a b", "c d"], [["a b"], ["c d"]]) == pytest.approx(5.0)
    # "b a" has the right unigrams but no right bigram: 2.5 on its step
    assert cider_d(["b a", "c d"], [["a b"], ["c d"]]) == pytest.approx((2.5 + 5.0) / 2)
    # the Gaussian length penalty: "a b c" against "a b" (a length difference of one bigram)
    unigram = 2 / math.sqrt(3 * 2)  # clipped counts: a, b; |c| = sqrt 3, |r| = sqrt 2
    want = 10 * (unigram + 1 / math.sqrt(2)) / 4 * math.exp(-1 / (2 * 6.0**2))
    got = cider_d(["a b c", "d e"], [["a b"], ["d e"]])
    assert got == pytest.approx((want + 5.0) / 2)


CANDIDATES = ["The kettle is on the stove.", "The mug, please!", "the cup is on the tray"]
REFERENCES = [
    ["The kettle is on the stove.", "On the stove there is the kettle.", "The stove has a kettle."],
    ["The mug is on the left counter.", "Someone wants the mug.", "A mug is there."],
    ["The cup is on the tray.", "On the tray is the cup.", "The tray holds the cup."],
]


def _library_inputs(candidates, references):
    gts = {i: [" ".join(tokenize(r)) for r in refs] for i, refs in enumerate(references)}
    res = {i: [" ".join(tokenize(c))] for i, c in enumerate(candidates)}
    return gts, res


def test_rouge_l_and_cider_d_equal_a_direct_call_of_the_library():
    gts, res = _library_inputs(CANDIDATES, REFERENCES)
    assert rouge_l(CANDIDATES, REFERENCES) == pytest.approx(Rouge().compute_score(gts, res)[0])
    assert cider_d(CANDIDATES, REFERENCES) == pytest.approx(Cider().compute_score(gts, res)[0])


def test_repeated_steps_score_as_a_direct_call_of_the_libraries_on_every_step():
    """Each distinct step is scored once and counted as often as it occurs (the module
    docstring): the same as feeding the libraries every step, repeats and all."""
    order = [0, 1, 0, 0, 2, 1, 0, 2, 2, 2]
    candidates = [CANDIDATES[i] for i in order]
    references = [REFERENCES[i] for i in order]
    candidates[-1] = REFERENCES[2][1]  # the same references with another candidate
    gts, res = _library_inputs(candidates, references)
    assert rouge_l(candidates, references) == pytest.approx(Rouge().compute_score(gts, res)[0])
    assert cider_d(candidates, references) == pytest.approx(Cider().compute_score(gts, res)[0])
    assert cider_d(candidates, references) != pytest.approx(cider_d(CANDIDATES, REFERENCES))
    bleu = corpus_bleu_scores(candidates, references)
    direct = corpus_bleu(
        [[tokenize(r) for r in refs] for refs in references],
        [tokenize(c) for c in candidates],
        weights=list(BLEU_WEIGHTS.values()),
        smoothing_function=SmoothingFunction().method1,
    )
    assert [bleu[k] for k in BLEU_WEIGHTS] == direct  # the same floats


def test_coco_scores_hold_bleu_rouge_and_cider_and_none_for_a_silent_policy():
    scores = coco_scores(CANDIDATES, REFERENCES)
    assert set(scores) == set(COCO_METRICS)
    bleu = corpus_bleu_scores(CANDIDATES, REFERENCES)
    assert all(scores[k] == bleu[k] for k in bleu)
    assert scores["rouge_l"] == rouge_l(CANDIDATES, REFERENCES)
    assert coco_scores([None] * 3, REFERENCES) == dict.fromkeys(COCO_METRICS)


def test_reference_agreement_is_each_reference_against_the_others():
    got = reference_agreement(REFERENCES)
    runs = [
        coco_scores(
            [refs[k] for refs in REFERENCES],
            [[r for j, r in enumerate(refs) if j != k] for refs in REFERENCES],
        )
        for k in range(3)
    ]
    for key in COCO_METRICS:
        assert got[key] == pytest.approx(sum(r[key] for r in runs) / 3)
    identical = [["a b c d"] * 3, ["e f g h"] * 3]
    assert reference_agreement(identical)["bleu4"] == pytest.approx(1.0)
    assert reference_agreement(identical)["rouge_l"] == pytest.approx(1.0)


def test_reference_agreement_needs_as_many_references_on_every_step():
    with pytest.raises(ValueError, match="same number"):
        reference_agreement([["a", "b"], ["a"]])
    assert reference_agreement([]) == dict.fromkeys(COCO_METRICS)
