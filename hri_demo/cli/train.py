"""``python -m hri_demo.train``: generated data -> a ViLing-MMT checkpoint, in two stages.

``--config default`` is the shipped model's recipe; ``--config tiny`` trains in about a minute
(tests). ``--no-graph`` trains the ViLing-MMT-G ablation (no relation embedding). A checkpoint
is written after every stage-two epoch; running again with the same ``--out`` resumes from it.
``--dagger FOLDER`` adds the ``learner`` episodes of ``generate_data --learner``'s folder to stage
two's data (DAgger's aggregated data set; stage one still trains on ``--data`` alone).
``--adapt CKPT --tasks A,FILE.toml --out FILE`` teaches a trained checkpoint new tasks in minutes
(:mod:`hri_demo.training.adapt`): their episodes are generated, and the ensemble fine-tunes on
them with a replay of its own tasks' episodes.
"""

from __future__ import annotations

import json
import sys
from argparse import ArgumentTypeError
from pathlib import Path

from hri_demo.cli.errors import RESUMES, ArgumentParser, fail, file_or_fail, interruptible
from hri_demo.cli.loading import checkpoint_or_fail
from hri_demo.cli.tasks import resolve_tasks, trainable_or_fail
from hri_demo.tasks.loader import scan_tasks
from hri_demo.training.adapt import AdaptOptions, adapt, already_adapted, check_adapt
from hri_demo.training.recipes import CONFIGS
from hri_demo.training.train import Options, ship, train
from hri_demo.vocab.errors import HriError
from hri_demo.vocab.paths import POLICIES_DIR, RUNS_DIR


def parser() -> ArgumentParser:
    ap = ArgumentParser(prog="python -m hri_demo.train", description=__doc__)
    ap.add_argument("--config", choices=list(CONFIGS), default="default")
    ap.add_argument("--data", type=Path, default=RUNS_DIR / "data", help="generate_data's --out")
    ap.add_argument("--out", type=Path, help="checkpoint file (default runs/train/NAME.pt)")
    ap.add_argument("--no-graph", action="store_true", help="train ViLing-MMT-G (no R_emb)")
    ap.add_argument(
        "--threads", type=int, default=2, help="torch threads (default 2: the 2-core budget)"
    )
    ap.add_argument(
        "--ship",
        nargs="?",
        const="",
        metavar="FILE",
        help="also write the compact (float16) copy, by default to policies/NAME.pt (the shipped"
        " checkpoint; with --adapt, NAME is the base file's: vilingmmt or vilingmmt_nograph)",
    )
    _stage_flags(ap)
    _adapt_flags(ap)
    return ap


def _adapt_flags(ap: ArgumentParser) -> None:
    """``--adapt`` and the flags that go with it."""
    ap.add_argument(
        "--adapt",
        type=Path,
        metavar="CKPT",
        help="teach this trained checkpoint the --tasks (names or task files) and write --out",
    )
    ap.add_argument(
        "--tasks",
        help="with --adapt: the new tasks, comma-separated names, task files, folders of them and"
        " library:train (the generated library's training tasks)",
    )
    d = AdaptOptions()
    for flag, default, what in (
        ("--episodes", d.episodes, "training episodes of the new tasks"),
        ("--replay", d.replay, "episodes of the checkpoint's own tasks, trained on beside them"),
        ("--epochs", d.epochs, "stage-two epochs of each ensemble member"),
        ("--workers", d.workers, "data-generation processes"),
        (
            "--detector-epochs",
            d.detector_epochs,
            "stage-one epochs of the shared detector on"
            " the new and replayed frames first (0: the detector stays frozen)",
        ),
    ):
        ap.add_argument(
            flag, type=int, default=default, help=f"with --adapt: {what} (default {default})"
        )
    ap.add_argument(
        "--word-dropout",
        type=_dropout,
        metavar="P|recipe",
        default=d.word_dropout,
        help="with --adapt: every member's utterance words masked at a per-sample rate from"
        f" U(0, P) (default {d.word_dropout}; chosen on val, docs/decisions.md); recipe: each"
        " member at its own recipe's rate",
    )


def _dropout(text: str) -> float | None:
    """``--word-dropout``: a number, or ``recipe`` (None: each member's recipe rate)."""
    if text == "recipe":
        return None
    try:
        return float(text)
    except ValueError:
        raise ArgumentTypeError(f"{text!r} is not a number or recipe") from None


def _stage_flags(ap: ArgumentParser) -> None:
    """The flags that choose what each stage starts from and trains on."""
    ap.add_argument(
        "--detector",
        type=Path,
        help="take stage one (detector and its anchors) from this checkpoint instead of training it"
        " (same data and seed give the same detector, so the ablation can share it)",
    )
    ap.add_argument(
        "--detector-only",
        action="store_true",
        help="train stage one only and write its checkpoint (no stage-two epoch, an empty"
        " relation prior): a later run takes it as --detector, or resumes it with the same --out",
    )
    ap.add_argument(
        "--dagger",
        type=Path,
        action="append",
        default=[],
        metavar="FOLDER",
        help="also train stage two on the learner episodes of this generate_data --learner --out"
        " folder (DAgger: the oracle's labels of the states the learned robot reached); repeat"
        " for more rounds",
    )
    ap.add_argument(
        "--members-in-turn",
        action="store_true",
        help="train an ensemble's members' stage two one after another with all --threads (by"
        " default they train side by side, one process each, when --threads covers them: faster"
        " on 2 cores, where one stage-two process gains only about 1.4 times from a second thread)",
    )
    ap.add_argument(
        "--seed",
        type=int,
        help="the recipe's seed (default: the config's, 0): anchors, detector, stage two and init"
        " all draw from it; with --adapt, the fine-tuning's (default 0)",
    )


RECIPE_FLAGS = (
    "no_graph",
    "detector",
    "detector_only",
    "dagger",
    "members_in_turn",
)


@interruptible(RESUMES)
def main(argv=None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    if args.seed is not None and not 0 <= args.seed < 2**63:
        ap.error("argument --seed: must be >= 0 and < 2**63")
    if args.word_dropout is not None and not 0 <= args.word_dropout <= 1:
        ap.error("argument --word-dropout: must be between 0 and 1, or recipe")
    if args.adapt is not None or args.tasks is not None:
        return adapt_main(args)
    if args.detector_only and (args.detector or args.ship is not None):
        flag = "--detector" if args.detector else "--ship"
        fail(f"--detector-only: {flag} does not go with it (stage one alone is trained and kept)")
    name = "vilingmmt_nograph" if args.no_graph else "vilingmmt"
    out = args.out or RUNS_DIR / "train" / f"{name}-{args.config}.pt"
    options = Options(
        config=args.config,
        no_graph=args.no_graph,
        threads=args.threads,
        detector=args.detector,
        detector_only=args.detector_only,
        members_in_turn=args.members_in_turn,
        seed=args.seed,
    )
    try:
        train(args.data, out, options, tuple(args.dagger))
    except HriError as err:
        fail(str(err))
    if args.ship is not None and not args.detector_only:
        return _ship_copy(out, shipped_path(args.ship, name))
    return 0


def shipped_path(ship_arg: str, name: str) -> Path:
    """Where ``--ship [FILE]`` writes the compact copy: FILE, else ``policies/NAME.pt``."""
    return Path(ship_arg) if ship_arg else POLICIES_DIR / f"{name}.pt"


def _ship_copy(out: Path, shipped: Path | None) -> int:
    """``--ship``: the compact copy of the trained or adapted ``out`` (none: nothing to do)."""
    if shipped is not None:
        try:
            print(json.dumps({"shipped": str(shipped), "bytes": ship(out, shipped)}))
        except HriError as err:
            fail(str(err))
    return 0


def listed(tasks: list[str], most: int = 4) -> str:
    """``tasks`` for a line: all of a few, else how many and the first ``most``."""
    if len(tasks) <= most:
        return ", ".join(tasks)
    return f"{len(tasks)} tasks ({', '.join(tasks[:most])}, …)"


def adapt_main(args) -> int:
    """``train --adapt CKPT --tasks LIST --out FILE``."""
    if args.adapt is None or args.tasks is None or args.out is None:
        fail("--adapt, --tasks and --out go together (train --adapt CKPT --tasks A,B --out FILE)")
    given = [f for f in RECIPE_FLAGS if getattr(args, f) not in (None, False, [])]
    if given:
        fail(f"--adapt: --{given[0].replace('_', '-')} does not go with it (it keeps the recipe)")
    base, _ = checkpoint_or_fail(args.adapt, "--adapt")
    tasks = resolve_tasks(args.tasks, scan_tasks(), "--tasks")
    trainable_or_fail(tasks, "--tasks")
    file_or_fail(args.out, "--out")
    shipped = None
    if args.ship is not None:  # the adapted file's compact copy, as the base's name by default
        name = "vilingmmt" if base.config.use_graph else "vilingmmt_nograph"
        shipped = file_or_fail(shipped_path(args.ship, name), "--ship")
    options = AdaptOptions(
        episodes=args.episodes,
        replay=args.replay,
        epochs=args.epochs,
        threads=args.threads,
        workers=args.workers,
        seed=0 if args.seed is None else args.seed,
        word_dropout=args.word_dropout,
        detector_epochs=args.detector_epochs,
    )
    epochs = options.detector_epochs
    detector = f"{epochs} detector epoch{'s' * (epochs > 1)}, " if epochs else ""
    try:
        work = check_adapt(args.out, options)
        if already_adapted(args.adapt, tasks, args.out, options):
            print(
                f"train --adapt: {args.out} already holds {args.adapt} taught these tasks with"
                " these flags: left as it is (delete it to adapt afresh)",
                file=sys.stderr,
            )
            print(json.dumps({"adapted": str(args.out), "tasks": tasks}))
            return _ship_copy(args.out, shipped)
        print(
            f"train --adapt: teaching {args.adapt} {listed(tasks)}: {options.episodes} new"
            f" episodes, {options.replay} replayed, {detector}{options.epochs} epochs a member,"
            f" in {work}",
            file=sys.stderr,
            flush=True,
        )
        out = adapt(args.adapt, tasks, args.out, options)
    except HriError as err:
        fail(str(err))
    print(json.dumps({"adapted": str(out), "tasks": tasks}))
    return _ship_copy(out, shipped)
