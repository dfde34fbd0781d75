"""The readable timeline ``run`` prints: time, who, what, and each intervention's outcome."""

from __future__ import annotations

PERSON_VERBS = {
    "started": "starts {step}",
    "placed": "finishes {step}",
    "skipped": "skips {step} ({text})",
    "waiting": "waits before {step}: {text}",
    "resumed": "resumes {step}",
    "failed": "gives up {step}: {text}",
}


def format_event(event: dict, outcomes: dict[float, str]) -> str:
    t, actor, kind, step, text = (event[k] for k in ("t", "actor", "kind", "step", "text"))
    if actor == "person":
        line = PERSON_VERBS.get(kind, kind + " {step}").format(step=step, text=text)
        if kind == "started" and text:
            line += f' and says "{text}"'
    elif actor == "robot" and kind == "decides":
        line = f"decides {text}" + (f"  -> {outcomes[t]}" if t in outcomes else "")
    elif actor == "robot":
        line = text
    elif kind == "step_done":
        line = f"{step} is done {text}"
    elif kind == "returned":
        line = text
    else:
        line = f"task {kind} {text}"
    return f"{t:7.2f} s  {actor:<6}  {line}"


def format_timeline(events: list[dict], record: dict) -> list[str]:
    outcomes = {iv["t"]: iv["outcome"] for iv in record["interventions"]}
    return [format_event(e, outcomes) for e in events]


def format_summary(record: dict) -> list[str]:
    m, c = record["metrics"], record["counts"]

    def num(v, fmt="{:.3f}"):
        return "—" if v is None else fmt.format(v)

    done = (
        f"completed in {record['completion_time_s']:.2f} s"
        if record["completed"]
        else (f"NOT completed within {record['time_limit_s']:.0f} s")
    )
    lines = [
        f"task {record['task']}, policy {record['policy']}, seed {record['seed']}: {done}",
        f"  person alone: {num(record.get('alone_completion_time_s'), '{:.2f} s')}, "
        f"speedup {num(m['speedup'])}",
        f"  interventions {c['interventions']}: correct {c['correct']}, "
        f"too early {c['too_early']}, late {c['late']}, wrong {c['wrong']}",
        f"  opportunities {c['opportunities']}: helped {c['helped']}, pre-empted "
        f"{c['pre_empted']}, missed {c['missed']}",
        f"  precision {num(m['precision'])}, recall {num(m['recall'])}, F1 {num(m['f1'])}, "
        f"execution success {num(m['execution_success'])}",
    ]
    for opp in record["opportunities"]:
        if opp.get("why_missed"):
            lines.append(f"  missed {opp['step']}: {opp['why_missed']}")
    return lines
