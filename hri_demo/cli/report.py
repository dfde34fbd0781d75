"""``python -m hri_demo.report``: one HTML page over an evaluation folder, offline (no URL).

Writes ``EVAL/report.html`` and ``EVAL/report_files/`` (plots, copies of the videos): the Table 1
summary, outcome plots per policy, the learned policy's relation prior as a heatmap, and a row
per episode with outcomes, timeline and descriptions. Give ``run`` folders of the same episodes
(``--runs``) to show their videos in the rows.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, fail, interruptible, warn
from hri_demo.cli.loading import checkpoint_or_fail, results_or_fail
from hri_demo.harness.report import FILES, find_runs, unshown_runs, write_report
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.policies.registry import learned_policies
from hri_demo.vocab.errors import EvaluationError, reason


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="python -m hri_demo.report", description=__doc__)
    ap.add_argument("--eval", type=Path, required=True, help="evaluate's --out folder")
    ap.add_argument(
        "--runs",
        type=Path,
        nargs="*",
        default=[],
        help="run output folders, or folders of them, whose videos the episode rows show",
    )
    ap.add_argument(
        "--checkpoint",
        type=Path,
        help="checkpoint whose relation prior to draw (default: the learned policy evaluated,"
        " else the shipped vilingmmt)",
    )
    return ap


def read_summary(folder: Path) -> dict:
    path = folder / "summary.json"
    if not path.is_file():
        fail(f"--eval {folder}: no summary.json (write it with python -m hri_demo.evaluate)")
    try:
        summary = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        fail(f"{path}: not JSON ({reason(err)})")
    if not isinstance(summary, dict) or not all(isinstance(v, dict) for v in summary.values()):
        fail(f"{path}: not an evaluation summary ({{split: {{policy: ...}}}})")
    return summary


def default_checkpoint(summary: dict) -> Path | None:
    """The first learned policy's checkpoint in the summary, else the shipped one (or None)."""
    shipped = learned_policies()
    for by_policy in summary.values():
        for name in by_policy:
            base, _, path = name.partition(":")[0].partition("=")
            if path:
                return Path(path)
            if base in shipped:
                return shipped[base]
    return shipped.get("vilingmmt")


@interruptible()
def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    summary = read_summary(args.eval)
    rows = results_or_fail(args.eval)
    checkpoint = args.checkpoint or default_checkpoint(summary)
    prior = None
    if checkpoint is not None:
        _, blob = checkpoint_or_fail(checkpoint, "--checkpoint")
        prior = CooccurrenceCounts.from_dict(blob["prior"]) if "prior" in blob else None
    try:
        runs = find_runs(args.runs)
        page = write_report(args.eval, summary, rows, runs, prior, str(checkpoint or ""))
    except EvaluationError as err:
        fail(str(err))
    except (KeyError, TypeError) as err:
        fail(f"--eval {args.eval}: a results row or summary entry lacks a field ({reason(err)})")
    unshown = unshown_runs(summary, rows, runs)
    videos = f"; {len(runs) - len(unshown)} videos from --runs" if args.runs else ""
    print(f"wrote {page} and {page.parent / FILES}/ ({len(rows)} episodes{videos})")
    if unshown:
        listed = ", ".join(map(str, unshown[:3])) + (", …" if len(unshown) > 3 else "")
        warn(
            f"--runs: {len(unshown)} of {len(runs)} run folders show no video ({listed}): a run"
            " shows beside the evaluated episode of its task, policy and split with `run"
            " --episode N` (evaluate's seed N), and without --no-video"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
