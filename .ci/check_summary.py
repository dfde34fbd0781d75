"""Check the small CI evaluation's summary.json: the reference policies behave as they must."""

import json
import sys

summary = json.load(open(sys.argv[1]))["test"]
problems = []
oracle = summary["oracle"]
if oracle["precision"] != 1.0 or oracle["recall"] < 0.9 or oracle["completion_rate"] != 1.0:
    problems.append(
        f"oracle: {oracle['precision']=} {oracle['recall']=} {oracle['completion_rate']=}"
    )
for name in ("none", "reactive"):
    if summary[name]["counts"]["interventions"] != 0:
        problems.append(f"{name} made proactive interventions")
if any(s["errors"] for s in summary.values()):
    problems.append("episodes raised errors")
print("\n".join(problems) or "summary checks passed")
sys.exit(1 if problems else 0)
