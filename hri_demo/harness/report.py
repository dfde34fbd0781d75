"""The evaluation report: one HTML page over an ``evaluate`` folder, offline (no URL).

``write_report`` writes ``report.html`` and, beside it, ``report_files/`` with the PNG plots and
copies of the episode videos, so the folder can be moved or opened offline: the page loads nothing
from the network (styles inline, no scripts). Sections: the Table 1 summary (``summary.json``, each
number with its exact value in ``data-value``), outcome plots per policy, the relation prior of
the learned policy's checkpoint as a heatmap, and one row per episode (``results.jsonl``) with its
outcomes, a timeline drawn from the record, the scene descriptions per decision where the policy
gives them, and the video and printed timeline of a ``run`` of the same episode where one was given;
for the learned policy's runs, its co-attention at the decisions the run kept (``attention.json``):
on the policy's frame, each detected region shaded by how much the words attended to it, and the
words under it shaded by how much the regions attended to them.
"""

from __future__ import annotations

import html
import json
import shutil
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch

from hri_demo.harness.summary import PAPER, latest_rows, row_key
from hri_demo.model.inputs import CLASSES
from hri_demo.model.relation import CooccurrenceCounts, relation_matrix, scale_relations
from hri_demo.scoring.outcomes import OUTCOMES, speedup
from hri_demo.sim.camera import CameraConfig
from hri_demo.vocab.errors import EvaluationError, reason

FILES = "report_files"  # folder beside report.html with its images and videos
COLUMNS = (  # (summary.json key, header) of the Table 1 columns, in the order of summary.md
    ("precision", "P"),
    ("recall", "R"),
    ("f1", "F1"),
    ("bleu4", "BLEU-4"),
    ("intent_accuracy", "intent acc."),
    ("completion_rate", "completed"),
    ("mean_speedup", "speedup"),
    ("execution_success", "exec. ok"),
)
KINDS = (*OUTCOMES, "helped", "pre_empted", "missed")  # outcome counts shown per episode
COLOURS = {
    "correct": "#3a9d48",
    "request": "#4a7fd0",
    "too_early": "#d99a2b",
    "late": "#c77a1c",
    "wrong": "#c8413b",
    "person": "#5a7fa8",
    "robot": "#e08a3c",
}
STYLE = """
body{font:14px/1.4 system-ui,sans-serif;margin:24px;color:#222;max-width:1400px}
h1{font-size:22px}h2{font-size:18px;margin-top:32px}
table{border-collapse:collapse;margin:8px 0}th,td{border:1px solid #ccc;padding:3px 7px}
th{background:#f0f0f0}td.num{text-align:right;font-variant-numeric:tabular-nums}
tr.paper td{color:#777}.plots img{max-width:400px;margin:4px}
.episode td{vertical-align:top}.episode td:first-child{min-width:170px}
video{width:640px;background:#000}
pre{font-size:12px;max-height:300px;overflow:auto;background:#f7f7f7;padding:6px}
.note{color:#666}
.attention{display:inline-block;vertical-align:top;width:270px;margin:4px;font-size:12px}
.attention .frame{position:relative;width:256px;height:256px}
.attention img{width:256px;height:256px;image-rendering:pixelated}
.attention svg{position:absolute;left:0;top:0}
.word{padding:0 2px;border-radius:3px}
"""


LEGEND = (
    "<div class=note>bars: a step, from its start to done by the "
    f'<span style="color:{COLOURS["person"]}">person</span> or the '
    f'<span style="color:{COLOURS["robot"]}">robot</span>; ticks: robot moves by outcome</div>'
)


def key_of(record: dict) -> tuple:
    """(split, task, policy, seed) of a results row or an ``episode.json`` record."""
    return row_key(record)


def find_runs(paths: Iterable[Path]) -> dict[tuple, Path]:
    """``run`` output folders by episode key: each path is a run folder (it holds
    ``episode.json``) or a folder of run folders."""
    found = {}
    for path in map(Path, paths):
        if not path.is_dir():
            raise EvaluationError(f"--runs {path}: not a folder")
        folders = [path] if (path / "episode.json").exists() else sorted(path.iterdir())
        for folder in folders:
            file = folder / "episode.json"
            if not file.is_file():
                continue
            try:
                record = json.loads(file.read_text())
                found[key_of(record)] = folder
            except (json.JSONDecodeError, KeyError, TypeError) as err:
                raise EvaluationError(f"{file}: not a run's episode.json ({reason(err)})") from None
    return found


def shown_rows(summary: dict, rows: list[dict]) -> list[dict]:
    """The rows the page shows: the latest of each episode, of the summary's splits and policies."""
    wanted = {(split, pol) for split, by_policy in summary.items() for pol in by_policy}
    return [r for r in latest_rows(rows) if (r["split"], r["policy"]) in wanted]


def unshown_runs(summary: dict, rows: list[dict], runs: dict[tuple, Path]) -> list[Path]:
    """The ``runs`` folders whose episode the page does not show, or that hold no video."""
    shown = {key_of(r) for r in shown_rows(summary, rows)}
    return [p for k, p in runs.items() if k not in shown or not (p / "video.webm").is_file()]


def write_report(
    folder: Path,
    summary: dict,
    rows: list[dict],
    runs: dict[tuple, Path] | None = None,
    prior: CooccurrenceCounts | None = None,
    prior_source: str = "",
) -> Path:
    """Write ``folder/report.html`` (and ``folder/report_files/``); returns the page's path.

    ``summary``: ``summary.json``; ``rows``: ``results.jsonl``'s rows (the episodes of the
    summary's splits and policies are shown); ``runs``: :func:`find_runs`; ``prior``: the learned
    policy's relation prior, from ``prior_source`` (a checkpoint path, for the caption)."""
    folder = Path(folder)
    files = folder / FILES
    files.mkdir(parents=True, exist_ok=True)
    rows = shown_rows(summary, rows)
    parts = [
        "<h1>Evaluation report</h1>",
        f"<p class=note>{html.escape(folder.resolve().name)}: {len(rows)} episodes</p>",
        summary_tables(summary),
        outcome_plots(summary, files),
        relation_section(prior, prior_source, files),
        episodes_section(rows, runs or {}, files),
    ]
    page = (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        "<title>hri_demo evaluation report</title>"
        f"<style>{STYLE}</style></head><body>{''.join(parts)}</body></html>\n"
    )
    out = folder / "report.html"
    out.write_text(page)
    return out


def _num(value, digits: int = 3) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def _cell(split: str, policy: str, key: str, value) -> str:
    exact = "" if value is None else f' data-value="{value!r}"'
    where = f'data-split="{html.escape(split)}" data-policy="{html.escape(policy)}"'
    return f'<td class=num {where} data-key="{key}"{exact}>{_num(value)}</td>'


def summary_tables(summary: dict) -> str:
    """Table 1 per split, the columns of ``summary.md``, the paper's rows below ours."""
    head = ["policy", *(h for _, h in COLUMNS), *OUTCOMES, "missed", "episodes", "errors"]
    out = ["<h2>Summary (Table 1)</h2>"]
    for split, by_policy in summary.items():
        out.append(f"<h3>split: {html.escape(split)}</h3><table class=summary><tr>")
        out.append("".join(f"<th>{h}</th>" for h in head) + "</tr>")
        for pol, s in by_policy.items():
            cells = [_cell(split, pol, k, s[k]) for k, _ in COLUMNS]
            counts = [s["counts"][o] for o in (*OUTCOMES, "missed")]
            cells += [f"<td class=num>{c}</td>" for c in (*counts, s["episodes"], s["errors"])]
            out.append(f"<tr><td>{html.escape(pol)}</td>{''.join(cells)}</tr>")
        for name, (f1, bleu) in PAPER.items():
            gap = "<td>—</td>" * (len(head) - 5)
            out.append(
                f"<tr class=paper><td>{name}</td><td>—</td><td>—</td>"
                f"<td class=num>{f1:.3f}</td><td class=num>{bleu:.3f}</td>{gap}</tr>"
            )
        out.append("</table>")
    return "".join(out)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def outcome_plots(summary: dict, files: Path) -> str:
    """One bar chart per policy: intervention outcomes and opportunities, a bar group a split."""
    plt = _pyplot()
    kinds = (*OUTCOMES, "helped", "pre_empted", "missed")
    policies = sorted({pol for by_policy in summary.values() for pol in by_policy})
    out = ["<h2>Outcomes per policy</h2><div class=plots>"]
    for pol in policies:
        fig, ax = plt.subplots(figsize=(5.0, 3.0))
        splits = [sp for sp in summary if pol in summary[sp]]
        width = 0.8 / len(splits)
        for i, split in enumerate(splits):
            counts = summary[split][pol]["counts"]
            xs = np.arange(len(kinds)) + i * width
            ax.bar(xs, [counts[k] for k in kinds], width, label=f"split {split}")
        ax.set_xticks(np.arange(len(kinds)) + 0.4 - width / 2, kinds, rotation=30, ha="right")
        ax.set_ylabel("count")
        ax.set_title(f"policy {pol}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        name = f"outcomes-{_slug(pol)}.png"
        fig.savefig(files / name, dpi=80)
        plt.close(fig)
        out.append(f'<img src="{FILES}/{name}" alt="outcomes of {html.escape(pol)}">')
    return "".join(out) + "</div>"


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in text)


def relation_section(prior: CooccurrenceCounts | None, source: str, files: Path) -> str:
    """The learned policy's relation prior (co-occurrence over its training frames) as a heatmap
    of what its relation encoder reads: ``log1p(w / mean non-zero w)`` (model.relation)."""
    out = ["<h2>Relation graph (co-occurrence prior)</h2>"]
    if prior is None:
        return "".join(out) + "<p class=note>no learned checkpoint given or found</p>"
    matrix = torch.from_numpy(relation_matrix(prior))[None]  # (1, C, C)
    scaled = scale_relations(matrix)[0].numpy()  # (C, C)
    names = list(CLASSES[: prior.num_classes])
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    im = ax.imshow(scaled, cmap="viridis")
    ax.set_xticks(range(len(names)), names, rotation=90, fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    fig.colorbar(im, ax=ax, label="log1p(w / mean non-zero w)")
    ax.set_title("w(c1, c2) = N(c1 ∩ c2) / (N(c1) N(c2)), scaled")
    fig.tight_layout()
    fig.savefig(files / "relations.png", dpi=80)
    plt.close(fig)
    frames = int(prior.n.max()) if prior.num_classes else 0
    note = f"prior of {html.escape(source)}; the most seen class is in {frames} frames"
    return "".join(out) + f'<img src="{FILES}/relations.png" alt="relation heatmap"><p>{note}</p>'


def episodes_section(rows: list[dict], runs: dict[tuple, Path], files: Path) -> str:
    """One table row per episode; a run of the same episode adds its video and timeline."""
    alone = {(r["split"], r["task"], r["seed"]): r for r in rows if r["policy"] == "none"}
    out = [
        "<h2>Episodes</h2>",
        "<p class=note>a video appears where a <code>run</code> of the same task, policy, seed"
        " and split was given with <code>--runs</code></p>",
        "<table class=episodes><tr><th>episode</th><th>outcomes</th><th>timeline</th>"
        "<th>video</th></tr>",
    ]
    for r in rows:
        base = alone.get((r["split"], r["task"], r["seed"]))
        out.append(episode_row(r, base, runs.get(key_of(r)), files))
    return "".join(out) + "</table>"


def episode_row(row: dict, alone: dict | None, run: Path | None, files: Path) -> str:
    name = f"{row['split']} · {row['task']} · {row['policy']} · seed {row['seed']}"
    head = f"<td><b>{html.escape(name)}</b>"
    if row["status"] != "ok":
        return f"<tr class=episode>{head}<br>error: {html.escape(row['error'])}</td></tr>"
    done = (
        f"completed in {row['completion_time_s']:.1f} s"
        if row["completed"]
        else f"not completed in {row['time_limit_s']:.0f} s"
    )
    ok = alone is not None and alone["status"] == "ok"
    gain = speedup(alone["completion_time_s"], row["completion_time_s"]) if ok else None
    head += f"<br>{done}<br>speedup {_num(gain)}</td>"
    return (
        f"<tr class=episode>{head}<td>{outcomes_cell(row)}</td>"
        f"<td>{timeline_svg(row)}{captions_details(row)}{run_timeline(run)}</td>"
        f"<td>{video_cell(row, run, files)}{attention_details(row, run, files)}</td></tr>"
    )


def outcomes_cell(row: dict) -> str:
    counts = row["counts"]
    tally = ", ".join(f"{k.replace('_', ' ')} {counts[k]}" for k in KINDS)
    items = "".join(
        f'<li style="color:{COLOURS.get(iv["outcome"], "#222")}">{iv["t"]:.1f} s '
        f"{html.escape(iv['object'])} → {html.escape(iv['destination'])}: {iv['outcome']}</li>"
        for iv in row["interventions"]
    )
    return f"{tally}<ul>{items}</ul>"


def timeline_svg(row: dict, width: int = 460, lane: int = 16) -> str:
    """Steps as bars from start to done (coloured by who did them), interventions as ticks
    (coloured by outcome) on the top lane; x is simulated time."""
    end = max(row["episode_time_s"], 1e-6)
    steps = row["steps"]
    height = lane * (len(steps) + 2)

    def x(t: float) -> float:  # px of simulated time t
        return 90 + (width - 100) * t / end

    # a step the robot did (the person never started it) runs from the robot's decision
    by_robot = {iv["step"]: iv["t"] for iv in row["interventions"] if iv["step"]}
    out = [f'<svg class=timeline width="{width}" height="{height}" role="img">']
    for iv in row["interventions"]:
        colour = COLOURS.get(iv["outcome"], "#222")
        out.append(f'<rect x="{x(iv["t"]) - 2:.1f}" y="2" width="4" height="{lane - 4}" ')
        out.append(f'fill="{colour}"><title>{iv["t"]:.1f} s {iv["outcome"]}</title></rect>')
    out.append(f'<text x="2" y="{lane - 4}" font-size="11">robot moves</text>')
    for i, st in enumerate(steps, 1):
        y = lane * i + 2
        out.append(
            f'<text x="2" y="{y + lane - 6}" font-size="11">{html.escape(st["step"])}</text>'
        )
        start = st["started"] if st["started"] is not None else by_robot.get(st["step"])
        if start is not None:
            stop = st["done"] if st["done"] is not None else end
            out.append(_bar(x(start), x(stop), y, lane - 4, st, start, stop))
    axis = lane * (len(steps) + 1) + 12
    out.append(f'<text x="90" y="{axis}" font-size="10">0 s</text>')
    out.append(f'<text x="{width - 40}" y="{axis}" font-size="10">{end:.0f} s</text></svg>')
    return "".join(out) + LEGEND


def _bar(x0: float, x1: float, y: int, height: int, step: dict, start: float, stop: float) -> str:
    colour = COLOURS.get(step["done_by"] or "", "#aaa")
    tip = f"{step['step']}: {start:.1f}–{stop:.1f} s, {step['done_by'] or 'not done'}"
    return (
        f'<rect x="{x0:.1f}" y="{y}" width="{max(1.0, x1 - x0):.1f}" height="{height}"'
        f' fill="{colour}"><title>{html.escape(tip)}</title></rect>'
    )


def captions_details(row: dict) -> str:
    """The policy's description and intent at each decision, beside the truth."""
    captions = [c for c in row.get("captions", []) if c["generated"] is not None]
    if not captions:
        return ""
    lines = "".join(
        f"<tr><td class=num>{c['t']:.1f}</td><td>{html.escape(c['generated'])}</td>"
        f"<td>{html.escape(c['predicted_intent'] or '—')}</td>"
        f"<td>{html.escape(c['intent'])}</td></tr>"
        for c in captions
    )
    return (
        f"<details><summary>descriptions at {len(captions)} decisions</summary><table>"
        "<tr><th>t (s)</th><th>description</th><th>intent</th><th>true intent</th></tr>"
        f"{lines}</table></details>"
    )


def run_timeline(run: Path | None) -> str:
    file = None if run is None else run / "timeline.txt"
    if file is None or not file.is_file():
        return ""
    text = html.escape(file.read_text())
    return f"<details><summary>timeline.txt of the run</summary><pre>{text}</pre></details>"


ATTENTION_KEYS = {"t": (int, float), "frame": str, "regions": list, "words": list}
FRAME_PX = 256  # px, side of an attention frame on the page


def read_attention(run: Path) -> list[dict]:
    """A run's ``attention.json`` (none: []); a malformed one raises :class:`EvaluationError`
    naming the file and what is wrong."""
    file = run / "attention.json"
    if not file.is_file():
        return []
    try:
        entries = json.loads(file.read_text(encoding="utf-8"))
        if not isinstance(entries, list):
            raise TypeError(f"a JSON {type(entries).__name__}, not a list")
        for i, e in enumerate(entries):
            for key, kind in ATTENTION_KEYS.items():
                if not isinstance(e, dict) or not isinstance(e.get(key), kind):
                    raise TypeError(f"entry {i}: {key!r} missing or of the wrong type")
            regions = [
                (str(r["class"]), [float(v) for v in r["box"]], float(r["weight"]))
                for r in e["regions"]
            ]
            if any(len(box) != 4 for _, box, _ in regions):
                raise ValueError(f"entry {i}: a region's box is not 4 numbers")
            e["regions"] = regions
            e["words"] = [(str(w["word"]), float(w["weight"])) for w in e["words"]]
            if not (run / e["frame"]).resolve().is_relative_to(run.resolve()):
                raise ValueError(f"entry {i}: frame {e['frame']!r} is outside the run folder")
    except (OSError, UnicodeDecodeError, ValueError, TypeError, KeyError, RecursionError) as err:
        raise EvaluationError(f"{file}: not a run's attention.json ({reason(err)})") from None
    return entries


def attention_details(row: dict, run: Path | None, files: Path) -> str:
    """The run's co-attention figures (:func:`read_attention`), the frames copied beside."""
    entries = [] if run is None else read_attention(run)
    figures = []
    for i, e in enumerate(entries):
        frame = run / e["frame"]
        if not frame.is_file():
            continue
        name = "attention-" + _slug("-".join(str(v) for v in key_of(row))) + f"-{i}.png"
        shutil.copyfile(frame, files / name)
        figures.append(attention_figure(e, f"{FILES}/{name}"))
    if not figures:
        return ""
    return (
        f"<details open><summary>co-attention at {len(figures)} decisions</summary>"
        f"{''.join(figures)}</details>"
    )


def attention_figure(entry: dict, src: str, image_px: int = CameraConfig().width) -> str:
    """One decision: the frame with its regions outlined and shaded by weight, the words
    shaded by weight (both scaled so the largest is fully shaded), the output below."""
    k = FRAME_PX / image_px
    top = max((w for _, _, w in entry["regions"]), default=1.0) or 1.0
    boxes = []
    for cls, (x0, y0, x1, y1), w in entry["regions"]:
        a = w / top
        boxes.append(
            f'<rect x="{x0 * k:.1f}" y="{y0 * k:.1f}" width="{(x1 - x0) * k:.1f}"'
            f' height="{(y1 - y0) * k:.1f}" fill="rgba(255,140,0,{0.45 * a:.2f})"'
            f' stroke="rgba(255,90,0,{0.3 + 0.7 * a:.2f})" stroke-width="2">'
            f"<title>{html.escape(cls)} {w:.2f}</title></rect>"
            f'<text x="{x0 * k + 2:.1f}" y="{y0 * k + 12:.1f}" font-size="11" fill="#fff"'
            f' stroke="#000" stroke-width="0.4">{html.escape(cls)} {w:.2f}</text>'
        )
    top_w = max((w for _, w in entry["words"]), default=1.0) or 1.0
    words = " ".join(
        f'<span class=word style="background:rgba(255,140,0,{0.8 * w / top_w:.2f})"'
        f' title="{w:.2f}">{html.escape(word)}</span>'
        for word, w in entry["words"]
    )
    said = " · ".join(
        html.escape(f"{label}: {entry.get(key) or '—'}")
        for label, key in (("move", "move"), ("intent", "intent"), ("description", "description"))
    )
    return (
        f"<div class=attention><b>{entry['t']:.1f} s</b><div class=frame>"
        f'<img src="{src}" alt="the policy\'s frame at {entry["t"]:.1f} s">'
        f'<svg width="{FRAME_PX}" height="{FRAME_PX}">{"".join(boxes)}</svg></div>'
        f"<div>words: {words}</div><div class=note>{said}</div></div>"
    )


def video_cell(row: dict, run: Path | None, files: Path) -> str:
    video = None if run is None else run / "video.webm"
    if video is None or not video.is_file():
        return "<span class=note>no run given</span>"
    name = "video-" + _slug("-".join(str(v) for v in key_of(row))) + ".webm"
    shutil.copyfile(video, files / name)
    return f'<video src="{FILES}/{name}" controls muted preload="auto" playsinline></video>'
