"""Rerun episodes against the recorded results (``docs/results.json``): CI's check that the
shipped checkpoints still behave as the model card says.

Compared per group of episodes: task completion (must be equal), decision F1 over the summed
counts and the mean per-episode BLEU-4, each within a tolerance (another CPU may round a logit
differently and flip one greedy token).
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from hri_demo.scoring.captions import corpus_bleu_scores
from hri_demo.scoring.outcomes import Counts, decision_metrics
from hri_demo.vocab.paths import ROOT

RESULTS_JSON = ROOT / "docs" / "results.json"
KEY = ("split", "task", "policy", "index")


def compact_row(row: dict) -> dict:
    """What is compared for one episode: outcome counts, completion and its BLEU-4."""
    captions = row.get("captions") or []
    bleu = (
        corpus_bleu_scores([c["generated"] for c in captions], [c["references"] for c in captions])
        if captions
        else {"bleu4": None}
    )
    keys = ("split", "task", "policy", "index", "seed", "status", "completed", "completion_time_s")
    return {**{k: row.get(k) for k in keys}, "counts": row.get("counts"), "bleu4": bleu["bleu4"]}


def recorded_rows(path: Path = RESULTS_JSON) -> dict[tuple, dict]:
    """The recorded compact rows by (split, task, policy, index)."""
    rows = json.loads(Path(path).read_text())["episodes"]
    return {tuple(r[k] for k in KEY): r for r in rows}


def _aggregate(rows: list[dict]) -> tuple[float | None, float | None]:
    counts = Counts.of_rows(rows)
    bleus = [r["bleu4"] for r in rows if r["bleu4"] is not None]
    return decision_metrics(counts).f1, statistics.fmean(bleus) if bleus else None


def compare(
    rows: list[dict], recorded: dict[tuple, dict], f1_tol: float = 0.15, bleu_tol: float = 0.05
) -> list[str]:
    """Problems (empty when the rerun ``rows``, compact, agree with ``recorded``)."""
    problems, then = [], []
    for r in rows:
        key = tuple(r[k] for k in KEY)
        if key not in recorded:
            problems.append(f"{key}: not in the recorded results")
            continue
        then.append(recorded[key])
        if r["status"] != "ok" or r["completed"] != recorded[key]["completed"]:
            problems.append(
                f"{key}: completed {r['completed']} (recorded {recorded[key]['completed']})"
            )
    if not then or problems:
        return problems or ["no episodes to compare"]
    (f1, bleu), (f1_then, bleu_then) = _aggregate(rows), _aggregate(then)
    if (f1 is None) != (f1_then is None) or (f1 is not None and abs(f1 - f1_then) > f1_tol):
        problems.append(f"F1 {f1:.3f} vs recorded {f1_then:.3f} (tolerance {f1_tol})")
    if (bleu is None) != (bleu_then is None) or (
        bleu is not None and abs(bleu - bleu_then) > bleu_tol
    ):
        problems.append(f"BLEU-4 {bleu} vs recorded {bleu_then} (tolerance {bleu_tol})")
    return problems
