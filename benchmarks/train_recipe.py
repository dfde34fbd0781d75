"""The whole training recipe, from a clean checkout, timed part by part (default: the shipped one).

python benchmarks/train_recipe.py [--out runs/recipe] [--config default] [--twin]

SPEC §8: ``python -m hri_demo.train --config default`` from a clean checkout, data included,
within 90 minutes on 2 cores. The parts, each a command of README and the model card, run one
after another (never two at once, so each has both cores):

1. the training split (``generate_data --split train``, 240 episodes);
2. 24 test episodes, on which stage one reports its mAP@0.5 per class;
3. the DAgger round: 64 episodes driven by an earlier checkpoint, taken from git (commit
   ``a4b2abf``; the model card), labelled by the oracle;
4. ``train --config CONFIG --data ... --dagger ...``: stage one, then each ensemble member's
   stage two, and the float16 copy (``--ship``) that ``--policy vilingmmt=FILE`` runs.

``--twin`` then trains the ``--no-graph`` ablation on the same detector (not part of the 90
minutes). The times, with the 1024² matrix multiply's rate on 2 threads measured first (which
tells machines apart), go to ``OUT/times.json``; a part that fails stops the run with its
exit code, and the times of the parts before it are kept.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import torch
from decision_latency import matmul_rate  # benchmarks/ is the script's folder

from hri_demo.cli.errors import ArgumentParser, fail

LEARNER_COMMIT = "a4b2abf"  # its policies/vilingmmt.pt is the DAgger round's learner


def parts(out: Path, config: str, twin: bool) -> list[tuple[str, list[str]]]:
    """(name, command) of each part, in order."""
    py, data, dagger = [sys.executable, "-m"], out / "data", out / "dagger"
    learner = out / "s11-vilingmmt.pt"
    gen = [*py, "hri_demo.generate_data", "--workers", "2"]
    train = [*py, "hri_demo.train", "--config", config, "--data", str(data)]
    train += ["--dagger", str(dagger)]
    test = ["--split", "test", "--episodes", "24", "--out", str(data)]
    rollouts = ["--split", "train", "--out", str(dagger), "--learner", str(learner)]
    files = ["--out", str(out / "vilingmmt.pt"), "--ship", str(out / "vilingmmt.f16.pt")]
    steps = [
        ("training split", [*gen, "--split", "train", "--out", str(data)]),
        ("test episodes for the mAP", [*gen, *test]),
        ("DAgger episodes", [*gen, *rollouts, "--learner-only"]),
        ("train", [*train, *files]),
    ]
    if twin:
        ablation = ["--no-graph", "--detector", str(out / "vilingmmt.pt")]
        twin_files = ["--out", str(out / "vilingmmt_nograph.pt")]
        twin_files += ["--ship", str(out / "vilingmmt_nograph.f16.pt")]
        steps.append(
            ("twin (--no-graph, not in the recipe's time)", [*train, *ablation, *twin_files])
        )
    return steps


def main(argv=None) -> int:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/recipe"))
    ap.add_argument("--config", default="default")
    ap.add_argument("--twin", action="store_true", help="also train the --no-graph ablation")
    args = ap.parse_args(argv)
    if (args.out / "data").exists():
        fail(f"--out {args.out}: holds an earlier run (data/): pick an empty folder")
    args.out.mkdir(parents=True, exist_ok=True)
    learner = subprocess.run(
        ["git", "show", f"{LEARNER_COMMIT}:policies/vilingmmt.pt"], capture_output=True
    )
    if learner.returncode:
        fail(f"git show {LEARNER_COMMIT}: {learner.stderr.decode().strip()}", 1)
    (args.out / "s11-vilingmmt.pt").write_bytes(learner.stdout)
    torch.set_num_threads(2)
    rate = matmul_rate(reps=50) / 1e9  # GFLOP/s
    report = {"config": args.config, "matmul_gflops_2_threads": round(rate, 1)}
    report["parts_s"], recipe_s = {}, 0.0
    for name, cmd in parts(args.out, args.config, args.twin):
        print(json.dumps({"part": name, "command": " ".join(cmd)}), flush=True)
        start = time.perf_counter()
        code = subprocess.run(cmd).returncode
        seconds = round(time.perf_counter() - start, 1)
        report["parts_s"][name] = seconds
        if not name.startswith("twin"):
            recipe_s += seconds
        report["recipe_min"] = round(recipe_s / 60, 1)
        (args.out / "times.json").write_text(json.dumps(report, indent=2) + "\n")
        if code:
            print(f"{name}: exit code {code} (times so far in {args.out / 'times.json'})")
            return code
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
