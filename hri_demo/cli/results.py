"""``python -m hri_demo.results``: a results page (``RESULTS.md`` and ``RESULTS.json``), generated.

By default the page is written beside the evaluation (``EVAL/results.md``); the project's own
``docs/results.md`` is written with ``--out docs/results.md``.

Reads an evaluation folder written by ``python -m hri_demo.evaluate`` (its ``results.jsonl``; the
summary is recomputed from the rows), measures the shipped detector's mAP@0.5 per class on a
generated split, and writes the paper's Table 1 per split with our columns, the SPEC §8 targets
with the measured values, the graph ablation's gap, and the detector table. ``results.json``
keeps the summary and one compact row per learned-policy episode (no captions) so that CI can
rerun a few episodes and compare. ``--retrains FOLDER`` adds how much the recipe varies: an
evaluation folder of ``vilingmmt=FILE`` policies, each another training seed of the shipped file's
recipe on the same episodes, tabulated beside the shipped file with their mean and sd.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail, interruptible
from hri_demo.cli.loading import checkpoint_or_fail, evaluation_or_fail, warn_unfinished
from hri_demo.data.dataset import SimDataset
from hri_demo.harness.regression import compact_row
from hri_demo.harness.summary import latest_rows, summarize, to_markdown
from hri_demo.policies.options import LEARNED_NAMES
from hri_demo.scoring.splits import LIBRARY_DIR, UNSEEN_SPLITS, split_task_files
from hri_demo.tasks.loader import task_names
from hri_demo.training.adapt import HOW_FAST
from hri_demo.training.detection import detector_map
from hri_demo.training.recipes import same_recipe
from hri_demo.vocab.paths import POLICIES_DIR, RUNS_DIR, shown


def measure(s: dict, key: str) -> float | None:
    """A policy summary's value ``key``; ``METRIC/ceiling`` is the held-out reference family's
    ``METRIC`` over the references' own agreement on it."""
    if not key.endswith("/ceiling"):
        return s.get(key)
    metric, family = key.removesuffix("/ceiling"), s.get("heldout_family") or {}
    value, ceiling = family.get(metric), (family.get("ceiling") or {}).get(metric)
    return None if value is None or not ceiling else value / ceiling


#: SPEC §8's targets on the held-out splits: (label, policy, :func:`measure` key, ``>=`` or
#: ``<=``, threshold per split).
TARGETS = (
    ("proactive F1", "vilingmmt", "f1", ">=", {"test": 0.95, "shifted": 0.90, "unseen": 0.85}),
    ("F1 drop under speech noise", "vilingmmt", "f1_drop", "<=", {"test_noisy": 0.02}),
    ("BLEU-4", "vilingmmt", "bleu4", ">=", {"test": 0.70}),
    ("held-out phrasings: BLEU-4 / ceiling", "vilingmmt", "bleu4/ceiling", ">=", {"test": 0.9}),
    ("held-out phrasings: CIDEr-D / ceiling", "vilingmmt", "cider_d/ceiling", ">=", {"test": 0.9}),
    ("fact F1", "vilingmmt", "fact_f1", ">=", {"test": 0.95, "shifted": 0.90, "unseen": 0.90}),
    ("task completion", "vilingmmt", "completion_rate", ">=", {"test": 1.0, "shifted": 1.0}),
    ("execution success", "oracle", "execution_success", ">=", {"test": 0.99, "shifted": 0.99}),
    ("execution success", "vilingmmt", "execution_success", ">=", {"test": 0.98, "shifted": 0.98}),
    ("speedup", "vilingmmt", "mean_speedup", ">=", {"test": 0.30}),
)


#: The metrics :func:`spread_lines` gives per training seed.
SPREAD = (("f1", "F1"), ("fact_f1", "fact F1"), ("completion_rate", "completed"))


def _mean_sd(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), statistics.stdev(values)


def targets_table(summary: dict, retrains: list[dict] | None = None) -> list[str]:
    """A row per target and split the evaluation holds (with the target's policy); with
    ``retrains`` (:func:`retrain_runs`), the shipped policy's targets on the splits they ran
    also as the mean over the training seeds."""
    out = ["| split | metric | policy | target | value | met |", "|---|---|---|---|---|---|"]
    seeds = len(retrains or ())
    for label, policy, key, sense, thresholds in TARGETS:
        for split, threshold in thresholds.items():
            if policy not in summary.get(split, {}):
                continue
            rows = [(label, policy, measure(summary[split][policy], key))]
            values = [measure(r["summary"].get(split, {}), key) for r in retrains or ()]
            if policy == "vilingmmt" and seeds > 1 and None not in values:
                mean, sd = _mean_sd(values)
                over = f"{label}, mean of {seeds} {_seeds_word(retrains)} (sd {sd:.3f})"
                rows.append((over, policy, mean))
            out += [_target_row(split, *r, sense, threshold) for r in rows]
    return out


def _seeds_word(retrains: list[dict]) -> str:
    """What the retrains' seeds are: an adapt's (one base file) or the whole training's."""
    return "adapt seeds" if retrains[0].get("adapted") else "training seeds"


def _target_row(split, label, policy, value, sense, threshold) -> str:
    ok = value is not None and (value >= threshold if sense == ">=" else value <= threshold)
    met = "—" if value is None else ("yes" if ok else "**no**")
    shown = "—" if value is None else f"{value:.3f}"
    sign = "≥" if sense == ">=" else "≤"
    return f"| {split} | {label} | {policy} | {sign} {threshold:.2f} | {shown} | {met} |"


def _recipe(blob: dict) -> dict:
    """A checkpoint's stored training config (``extra["train_config"]``; empty when none)."""
    return (blob.get("extra") or {}).get("train_config", {})


#: ``adapt_options`` fields that do not change what an adapt learns (how many processes ran it)
#: or that tell its retrains apart (the seed).
_NOT_RECIPE = ("seed", *HOW_FAST)


def _adapt(blob: dict) -> dict | None:
    """A ``train --adapt`` file's adapt recipe (its options but the seed, and the tasks it was
    taught); ``None`` for a file ``train`` wrote."""
    extra = blob.get("extra") or {}
    if "adapt_options" not in extra:
        return None
    options = {k: v for k, v in extra["adapt_options"].items() if k not in _NOT_RECIPE}
    return {**options, "tasks": list(extra.get("adapted_tasks", ()))}


def _compared(blob: dict, adapted: bool) -> dict:
    """The training config retrains must share: without its seed, unless they are adapts of one
    base file (whose training seed each holds)."""
    return _recipe(blob) if adapted else dict(_recipe(blob), seed=None)


def _differing(a: dict, b: dict) -> list[str]:
    """The fields whose values differ between ``a`` and ``b`` (tuples and lists alike), sorted."""

    def text(d: dict, key: str) -> str:
        return json.dumps(d.get(key), sort_keys=True)

    return sorted(k for k in a.keys() | b.keys() if text(a, k) != text(b, k))


def _seed(blob: dict) -> int | None:
    """The seed that tells a file from its retrains: an adapted file's ``--seed`` (its base is
    the same file for each), else its training seed."""
    if _adapt(blob) is not None:
        return blob["extra"]["adapt_options"].get("seed")
    return _recipe(blob).get("seed")


def retrain_runs(
    folder: Path, rows: list[dict], summary: dict, shipped: dict, checkpoint: Path
) -> list[dict]:
    """The shipped file and each other training seed of its recipe that ``folder`` (an
    ``evaluate --out`` of ``vilingmmt=FILE`` policies) ran, shipped first then by seed: each
    ``{"policy", "file", "seed", "summary"}``, ``summary`` per split. A one-line error for a
    policy that is not such a file, a file of another recipe, a seed given twice, or other
    episodes than the shipped file's rows in ``--eval`` ran on that split. ``summary`` is
    ``summarize(rows)``: the shipped file's figures are taken from it."""
    flag = f"--retrains {folder}"
    theirs = latest_rows(evaluation_or_fail(folder, "--retrains"))

    adapt = _adapt(shipped)
    recipe = _compared(shipped, adapt is not None)
    runs = [{"policy": "vilingmmt", "file": shown(checkpoint), "seed": _seed(shipped)}]
    for policy in sorted({r["policy"] for r in theirs} - {"none"}):  # none: evaluate's baseline
        base, _, path = policy.partition("=")
        if base != "vilingmmt" or not path or ":" in path:
            fail(f"{flag}: policy {policy!r} is not vilingmmt=FILE (a retrain of the shipped file)")
        _, blob = checkpoint_or_fail(Path(path), "--retrains")
        config = _compared(blob, adapt is not None)
        if not same_recipe(recipe, config):
            differ = _differing(recipe, config)
            field = f"train_config {differ[0]!r}" if differ else "train_config"
            fail(f"{flag}: {path}: {field} differs from {checkpoint}'s recipe")
        theirs_adapt = _adapt(blob)
        if (theirs_adapt is None) != (adapt is None):
            was = (
                "not written by train --adapt, as" if adapt else "written by train --adapt, not as"
            )
            fail(f"{flag}: {path}: {was} {checkpoint} is")
        if adapt is not None and (differ := _differing(adapt, theirs_adapt)):
            fail(f"{flag}: {path}: adapt {differ[0]!r} differs from {checkpoint}'s recipe")
        seed = _seed(blob)
        twin = next((r["file"] for r in runs if r["seed"] == seed), None)
        if twin is not None:
            fail(f"{flag}: {path} has training seed {seed}, as {twin} does")
        for split in sorted({r["split"] for r in theirs if r["policy"] == policy}):
            if _episodes(theirs, split, policy) != _episodes(rows, split):
                fail(f"{flag}: {policy} ran other {split} episodes than vilingmmt in --eval")
        runs.append({"policy": policy, "file": path, "seed": seed})
    for run in runs:
        run["adapted"] = adapt is not None
    ran = sorted({r["split"] for r in theirs})
    by_policy = summarize(theirs)
    for run in runs:
        source = summary if run["policy"] == "vilingmmt" else by_policy
        run["summary"] = {s: source[s][run["policy"]] for s in ran if run["policy"] in source[s]}
    return [runs[0], *sorted(runs[1:], key=lambda r: r["seed"])]


def spread_lines(retrains: list[dict]) -> list[str]:
    """Per split and :data:`SPREAD` metric: each training seed's value, their mean and sd."""
    heads = [f"seed {r['seed']}" + (" (shipped)" if i == 0 else "") for i, r in enumerate(retrains)]
    out = [
        "| split | metric | " + " | ".join(heads) + " | mean ± sd |",
        "|---|---|" + "---|" * (len(heads) + 1),
    ]
    for split in retrains[0]["summary"]:
        for key, label in SPREAD:
            values = [r["summary"].get(split, {}).get(key) for r in retrains]
            if None in values:
                continue
            mean, sd = _mean_sd(values)
            cells = " | ".join(f"{v:.3f}" for v in values)
            out.append(f"| {split} | {label} | {cells} | **{mean:.3f} ± {sd:.3f}** |")
    return out


def ablation_lines(summary: dict) -> list[str]:
    out = [
        "| split | metric | vilingmmt | vilingmmt_nograph | gap (graph − no graph) |",
        "|---|---|---|---|---|",
    ]
    for split, by_policy in summary.items():
        if not all(p in by_policy for p in LEARNED_NAMES):
            continue
        for key, label in (("f1", "F1"), ("bleu4", "BLEU-4"), ("mean_speedup", "speedup")):
            a, b = (by_policy[p][key] for p in LEARNED_NAMES)
            gap = "—" if a is None or b is None else f"{a - b:+.3f}"
            fa, fb = ("—" if v is None else f"{v:.3f}" for v in (a, b))
            out.append(f"| {split} | {label} | {fa} | {fb} | {gap} |")
    return out


def detector_lines(result: dict, checkpoint: Path, data: Path, split: str) -> list[str]:
    out = [
        f"Checkpoint `{checkpoint.name}`, split `{split}` of `{data}` ({result['frames']} frames); "
        f"mAP@0.5 over classes with ground truth: **{result['mAP']:.3f}**.",
        "",
        "| class | AP@0.5 | boxes |",
        "|---|---|---|",
    ]
    for cls, ap in result["ap"].items():
        out.append(f"| {cls} | {'—' if ap is None else f'{ap:.3f}'} | {result['boxes'][cls]} |")
    return out


def _span(indices: list[int]) -> str:
    """Episode indices as ``--seeds`` takes them: ``0-15`` or ``0,2,5``."""
    if len(indices) > 1 and indices == list(range(indices[0], indices[-1] + 1)):
        return f"{indices[0]}-{indices[-1]}"
    return ",".join(map(str, indices))


def commands(rows: list[dict], args, retrains: list[dict] | None = None) -> list[str]:
    """The commands that wrote the rows and this document: one ``evaluate`` per group of splits
    that ran the same tasks, policies and seeds (an unseen split runs other tasks), and with
    ``retrains`` the one that evaluated them."""
    evaluate = _evaluates(rows, args.eval)
    if retrains:
        splits, theirs = retrains[0]["summary"], [r["policy"] for r in retrains[1:]]
        mine = [r for r in rows if r["policy"] == "vilingmmt" and r["split"] in splits]
        evaluate += _evaluates([dict(r, policy=p) for r in mine for p in theirs], args.retrains)
    also = f" --retrains {args.retrains}" if retrains else ""
    if args.out != default_out(args.eval):
        also += f" --out {shown(args.out)}"
    return [
        "```",
        f"python -m hri_demo.generate_data --split {args.split} --episodes "
        f"{args.map_episodes or 'N'} --out {args.data}",
        *evaluate,
        f"python -m hri_demo.results --eval {args.eval} --data {args.data} --split {args.split}"
        + also,
        "```",
    ]


def _episodes(rows: list[dict], split: str, policy: str = "vilingmmt") -> set[tuple]:
    """The (task, index) episodes ``policy`` ran on ``split``."""
    return {(r["task"], r["index"]) for r in rows if (r["policy"], r["split"]) == (policy, split)}


def _task_arg(name: str, registry: tuple[str, ...]) -> str:
    """How ``evaluate --tasks`` names a task of the rows: a registry task by name, a library
    task by its file; another task file by its name (rows keep no path)."""
    library = LIBRARY_DIR / f"{name}.toml"
    return shown(library) if library.is_file() and name not in registry else name


def _evaluates(rows: list[dict], folder: Path) -> list[str]:
    runs: dict[tuple, list[str]] = {}
    registry = task_names()
    for split in sorted({r["split"] for r in rows}):
        mine = [r for r in rows if r["split"] == split]
        names = sorted({r["task"] for r in mine})
        if split in UNSEEN_SPLITS and names == sorted(p.stem for p in split_task_files(split)):
            names = ["all"]  # the generated library's tasks of that split
        tasks = ",".join(_task_arg(name, registry) for name in names)
        policies = ",".join(sorted({r["policy"] for r in mine}))
        seeds = _span(sorted({r["index"] for r in mine}))
        runs.setdefault((tasks, policies, seeds), []).append(split)
    evaluate = []
    for (tasks, policies, seeds), splits in runs.items():
        evaluate.append(
            f"python -m hri_demo.evaluate --tasks {tasks} --policies {policies} "
            f"--seeds {seeds} --split {','.join(splits)} --out {folder}"
        )
    return evaluate


def _spread_section(retrains: list[dict]) -> list[str]:
    files = ", ".join(f"seed {r['seed']}: `{r['file']}`" for r in retrains)
    if retrains[0].get("adapted"):
        how = f"The shipped file's adapt run with {len(retrains)} seeds on one base file and"
    else:
        how = f"The shipped file's recipe trained with {len(retrains)} seeds on"
    return [
        f"## How much a retrain varies ({_seeds_word(retrains)})",
        "",
        f"{how} the same data, each evaluated on the shipped file's episodes ({files}); sd over"
        " the seeds.",
        "",
        *spread_lines(retrains),
        "",
    ]


def default_out(folder: Path) -> Path:
    """Where the page goes without ``--out``: beside the evaluation it reports."""
    return folder / "results.md"


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="python -m hri_demo.results", description=__doc__)
    ap.add_argument("--eval", type=Path, default=RUNS_DIR / "results", help="evaluate's --out")
    ap.add_argument("--checkpoint", type=Path, default=POLICIES_DIR / "vilingmmt.pt")
    ap.add_argument("--data", type=Path, default=RUNS_DIR / "data", help="generate_data's --out")
    ap.add_argument("--split", default="test", help="generated split for the detector's mAP")
    ap.add_argument(
        "--out",
        type=Path,
        help="the page, FILE.md (and FILE.json beside it); default: EVAL/results.md; the"
        " project's page: docs/results.md",
    )
    ap.add_argument(
        "--retrains",
        type=Path,
        help="evaluate's --out of vilingmmt=FILE policies: other training seeds of the recipe",
    )
    return ap


@interruptible()
def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.out is None:
        args.out = default_out(args.eval)
    elif args.out.suffix != ".md":
        fail(f"--out {args.out}: name the page's file, FILE.md (FILE.json is written beside it)")
    rows = latest_rows(evaluation_or_fail(args.eval))
    try:
        data = SimDataset(args.data, args.split)
    except FileNotFoundError as err:
        fail(f"--data: {err}")
    args.map_episodes = len(data.episodes)
    model, shipped = checkpoint_or_fail(args.checkpoint, "--checkpoint")
    summary = summarize(rows)
    retrains = None
    if args.retrains:
        retrains = retrain_runs(args.retrains, rows, summary, shipped, args.checkpoint)
    warn_unfinished(args.eval)
    if args.retrains:
        warn_unfinished(args.retrains, "--retrains")
    detection = detector_map(model, data)
    lines = [
        "# Results",
        "",
        "Generated by `python -m hri_demo.results`; do not edit by hand. Reproduce with:",
        "",
        *commands(rows, args, retrains),
        "",
        "Every episode here uses seeds of the held-out splits (SPEC §7): never used in training; "
        "models are chosen on the val splits, and the model card (`policies/README.md`) names "
        "any choice that held-out episodes decided. Decision metrics are micro averages; BLEU is "
        "corpus-level over all decision steps; speedup is against the `none` row of the same "
        "task and seed.",
        "",
        "## Targets",
        "",
        *targets_table(summary, retrains),
        "",
        "## Table 1 on our splits",
        "",
        to_markdown(summary).replace("## split:", "### split:"),
        "## Graph ablation (ViLing-MMT vs ViLing-MMT-G)",
        "",
        *ablation_lines(summary),
        "",
        *(_spread_section(retrains) if retrains else []),
        "## Detector (stage one): AP@0.5 per class",
        "",
        *detector_lines(detection, args.checkpoint, args.data, args.split),
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    blob = {
        "summary": summary,
        **({"retrains": retrains} if retrains else {}),
        "detector": detection,
        "episodes": [compact_row(r) for r in rows if r["policy"] in LEARNED_NAMES],
    }
    args.out.with_suffix(".json").write_text(json.dumps(blob, indent=1) + "\n")
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
