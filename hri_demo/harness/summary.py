"""Summaries of an evaluation: per split and policy, computed only from ``results.jsonl`` rows.

Decision metrics are micro averages (outcome counts summed over episodes, then divided); BLEU is
corpus-level over all decision steps of a policy's episodes; the speedup of an episode is
``T_alone / T - 1`` against the ``none`` row of the same task, split and seed, averaged over the
episodes where both completed.

The descriptions are scored on each family of references the rows carry (``references``, the
training family; ``references_heldout`` on the held-out splits) with BLEU-1..4, ROUGE-L and
CIDEr-D (:func:`hri_demo.scoring.captions.coco_scores`), each with the references' own agreement
beside it (``ceiling``), and by what they state (:mod:`hri_demo.scoring.facts`: precision, recall
and F1 of the facts against the recorded true state). A noisy split's policy rows also carry the
decision F1 of the same policy on the clean twin's episodes (``f1_clean``) and the drop.
"""

from __future__ import annotations

import statistics
from collections import defaultdict

from hri_demo.policies.options import LEARNED_NAMES
from hri_demo.scoring.captions import (
    COCO_METRICS,
    coco_scores,
    corpus_bleu_scores,
    intent_accuracy,
    reference_agreement,
)
from hri_demo.scoring.facts import fact_scores, scene_state_from_json
from hri_demo.scoring.outcomes import OUTCOMES, Counts, decision_metrics, speedup
from hri_demo.scoring.splits import NOISY_OF
from hri_demo.tasks.loader import load_tasks

PAPER = {"ViLing-MMT (paper, sim)": (0.838, 0.498), "ViLing-MMT (paper, real)": (0.857, 0.566)}


def row_key(row: dict) -> tuple:
    return (row["split"], row["task"], row["policy"], row["seed"])


def latest_rows(rows: list[dict]) -> list[dict]:
    """One row per episode (the last written), sorted by key: finishing order does not matter."""
    last = {row_key(r): r for r in rows}
    return [last[k] for k in sorted(last)]


def _speedups(rows: list[dict]) -> dict[tuple, float | None]:
    alone = {(r["split"], r["task"], r["seed"]): r for r in rows if r["policy"] == "none"}
    out = {}
    for r in rows:
        base = alone.get((r["split"], r["task"], r["seed"]))
        ok = base is not None and base["status"] == "ok" and r["status"] == "ok"
        out[row_key(r)] = speedup(base["completion_time_s"], r["completion_time_s"]) if ok else None
    return out


def _policy_summary(rows: list[dict], speedups: dict) -> dict:
    ok = [r for r in rows if r["status"] == "ok"]
    counts = Counts.of_rows(ok)
    metrics = decision_metrics(counts)
    captions = [c for r in ok for c in r["captions"]]
    describes = bool(captions) and captions[0]["generated"] is not None
    bleu = (
        corpus_bleu_scores([c["generated"] for c in captions], [c["references"] for c in captions])
        if describes
        else dict.fromkeys(("bleu1", "bleu2", "bleu3", "bleu4"))
    )
    intents = [c["predicted_intent"] for c in captions]
    gains = [speedups[row_key(r)] for r in ok if speedups[row_key(r)] is not None]
    return {
        "episodes": len(rows),
        "errors": len(rows) - len(ok),
        "precision": metrics.precision,
        "recall": metrics.recall,
        "f1": metrics.f1,
        "execution_success": metrics.execution_success,
        **bleu,
        "intent_accuracy": intent_accuracy(intents, [c["intent"] for c in captions])
        if captions and intents[0] is not None
        else None,
        "completion_rate": sum(r["completed"] for r in ok) / len(ok) if ok else None,
        "mean_speedup": statistics.fmean(gains) if gains else None,
        "counts": counts.to_json(),
        "requests_asked": sum(r["requests"]["asked"] for r in ok),
        "requests_fulfilled": sum(r["requests"]["fulfilled"] for r in ok),
        **(_description_scores(captions) if describes else {}),
    }


#: The two families of references a caption row may carry, and the summary key of each.
FAMILIES = {"references": "training_family", "references_heldout": "heldout_family"}


def fact_intents(captions: list[dict]) -> list[str]:
    """The intent phrases a description may name, for the fact parser: every task's intent
    and the captions' own (a task file outside the registry)."""
    intents = {t.intent for t in load_tasks().values()} | {c["intent"] for c in captions}
    return sorted(i for i in intents if i)


def _description_scores(captions: list[dict]) -> dict:
    """The description metrics beyond BLEU (module docstring) of a policy that describes."""
    generated = [c["generated"] for c in captions]
    out = {}
    for field, key in FAMILIES.items():
        if not all(field in c for c in captions):
            continue
        refs = [c[field] for c in captions]
        scores = coco_scores(generated, refs)
        out[key] = {**scores, "ceiling": reference_agreement(refs)}
    out["rouge_l"] = out["training_family"]["rouge_l"]
    out["cider_d"] = out["training_family"]["cider_d"]
    if all("state" in c for c in captions):
        states = [scene_state_from_json(c["state"]) for c in captions]
        facts = fact_scores(generated, states, fact_intents(captions))
        out |= {"fact_precision": facts.precision, "fact_recall": facts.recall}
        out["fact_f1"] = facts.f1
    return out


def _noisy_drops(summary: dict) -> None:
    """A noisy split's rows get the clean twin's F1 of the same policy (``f1_clean``) and the
    drop ``f1_clean - f1`` (``f1_drop``), where both splits were evaluated."""
    for noisy, clean in NOISY_OF.items():
        for pol, s in summary.get(noisy, {}).items():
            twin = summary.get(clean, {}).get(pol)
            if twin is None:
                continue
            s["f1_clean"] = twin["f1"]
            both = s["f1"] is not None and twin["f1"] is not None
            s["f1_drop"] = twin["f1"] - s["f1"] if both else None


def summarize(rows: list[dict]) -> dict:
    """``{split: {policy: summary}}`` from the episode rows."""
    rows = latest_rows(rows)
    speedups = _speedups(rows)
    groups: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        groups[r["split"]][r["policy"]].append(r)
    summary = {
        split: {pol: _policy_summary(rs, speedups) for pol, rs in sorted(by_policy.items())}
        for split, by_policy in sorted(groups.items())
    }
    _noisy_drops(summary)
    return summary


def _fmt(v, digits: int = 3) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def to_markdown(summary: dict) -> str:
    """One table per split in the form of the paper's Table 1, widened with our columns."""
    cols = (
        "precision",
        "recall",
        "f1",
        "bleu4",
        "intent_accuracy",
        "completion_rate",
        "mean_speedup",
        "execution_success",
    )
    head = [
        "policy",
        "P",
        "R",
        "F1",
        "BLEU-4",
        "intent acc.",
        "completed",
        "speedup",
        "exec. ok",
        *OUTCOMES,
        "missed",
        "requests done",
        "episodes",
        "errors",
    ]
    out = []
    for split, by_policy in summary.items():
        out += [f"## split: {split}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for pol, s in by_policy.items():
            c = s["counts"]
            cells = [
                pol,
                *(_fmt(s[k]) for k in cols),
                *(str(c[o]) for o in OUTCOMES),
                str(c["missed"]),
                f"{s['requests_fulfilled']}/{s['requests_asked']}",
                str(s["episodes"]),
                str(s["errors"]),
            ]
            out.append("| " + " | ".join(cells) + " |")
        learned = any(p.split("=")[0].split(":")[0] in LEARNED_NAMES for p in by_policy)
        for name, (f1, bleu) in PAPER.items() if learned else ():  # beside a learned row only
            out.append(f"| {name} | — | — | {f1:.3f} | {bleu:.3f} |" + " — |" * (len(head) - 5))
        out.append("")
        out += _descriptions_markdown(by_policy)
    return "\n".join(out)


_METRIC_NAMES = ("BLEU-1", "BLEU-2", "BLEU-3", "BLEU-4", "ROUGE-L", "CIDEr-D")


def _descriptions_markdown(by_policy: dict) -> list[str]:
    """The description table of one split: per policy and reference family the caption metrics
    with the references' own agreement beside each (value / ceiling); on each policy's first row
    its fact scores, its decision F1 and, on a noisy split, the clean twin's F1 and the drop."""
    describing = {pol: s for pol, s in by_policy.items() if "training_family" in s}
    if not describing:
        return []
    extra = ("fact_precision", "fact_recall", "fact_f1", "f1", "f1_clean", "f1_drop")
    head = ["policy, references", *_METRIC_NAMES]
    head += ["fact P", "fact R", "fact F1", "decision F1", "F1 clean twin", "F1 drop"]
    out = ["Descriptions: each score / the references' own agreement (ceiling).", ""]
    out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for pol, s in describing.items():
        families = [f for f in ("training_family", "heldout_family") if f in s]
        for i, family in enumerate(families):
            f = s[family]
            cells = [f"{_fmt(f[k])} / {_fmt(f['ceiling'][k])}" for k in COCO_METRICS]
            cells += [_fmt(s.get(k)) if i == 0 else "" for k in extra]
            label = f"{pol}, {family.replace('_', ' ')}"
            out.append(f"| {label} | " + " | ".join(cells) + " |")
    return [*out, ""]


def plot_outcomes(summary: dict, path) -> None:
    """Bar chart of intervention outcomes and missed opportunities per policy, a panel a split."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = (*OUTCOMES, "missed")
    fig, axes = plt.subplots(1, len(summary), figsize=(6 * len(summary), 4), squeeze=False)
    for ax, (split, by_policy) in zip(axes[0], summary.items(), strict=True):
        policies = list(by_policy)
        width = 0.8 / len(kinds)
        for i, kind in enumerate(kinds):
            values = [by_policy[p]["counts"][kind] for p in policies]
            ax.bar([x + i * width for x in range(len(policies))], values, width, label=kind)
        ax.set_xticks([x + 0.4 - width / 2 for x in range(len(policies))], policies)
        ax.set_title(f"outcomes per policy, split {split}")
        ax.set_ylabel("count")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
