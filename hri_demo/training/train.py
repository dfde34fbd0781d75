"""``python -m hri_demo.train``: generated data -> a ViLing-MMT checkpoint, in two stages.

``--config default`` is the shipped model's recipe; ``--config tiny`` trains in about a minute
(tests). ``--no-graph`` trains the ViLing-MMT-G ablation (no relation embedding). A checkpoint
is written after every stage-two epoch; running again with the same ``--out`` resumes from it.
``--dagger FOLDER`` adds the ``learner`` episodes of ``generate_data --learner``'s folder to stage
two's data (DAgger's aggregated data set; stage one still trains on ``--data`` alone). An
ensemble's members train stage two side by side, one process each, when ``--threads`` covers them
(:func:`train_side_by_side`), else one after another.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np
import torch

from hri_demo.cli.errors import checkpoint_or_fail, fail
from hri_demo.data.card import split_digest
from hri_demo.data.dataset import SimDataset, Vocabulary
from hri_demo.data.generate import GENERATOR_VERSION, look_of, version_of
from hri_demo.evaluation.detection import detector_map
from hri_demo.locations import POLICIES_DIR, RUNS_DIR
from hri_demo.model.config import ModelConfig
from hri_demo.model.detector import fit_anchors, fit_anchors_per_head
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.suggestion import target_words
from hri_demo.model.vilingmmt import (
    ViLingMMT,
    load_checkpoint,
    load_members,
    save_checkpoint,
)
from hri_demo.training.augment import ImageJitter, Randomisation
from hri_demo.training.stages import (
    CLASSES,
    cache_split,
    detect_split,
    prior_from,
    train_detector,
    train_encoder_decoder,
)


@dataclass(frozen=True)
class TrainConfig:
    detector_epochs: int = 3
    detector_stride: int = 3  # train the detector on every n-th frame
    detector_batch: int = 16
    detector_lr: float = 2e-3
    epochs: int = 8  # encoder-decoder epochs
    batch: int = 64
    lr: float = 1e-3
    # stage two's loss weights of the description, intent and suggestion tokens
    loss_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    word_dropout: float = 0.0  # largest per-sample rate of utterance tokens masked to <unk>
    image_jitter: ImageJitter | None = None  # jitter of the stage-two cache's frames (augment.py)
    # leave the suggestion of robot-busy frames out of stage two's loss (stages.cache_split)
    ignore_busy_moves: bool = False
    # hold each move's stage-two target back until the oracle chose it at this many frames
    # before (stages.settled_moves): the model learns to propose a move after its window opens
    settle_frames: int = 0
    # fit three anchors per head to the boxes of its size range (detector.fit_anchors_per_head)
    # instead of nine to all boxes, split by rank
    anchors_per_head: bool = False
    # domain randomisation (augment.Randomisation) of stage one's frames and boxes, and of the
    # frames whose detections feed stage two's cache
    detector_randomisation: Randomisation | None = None
    cache_randomisation: Randomisation | None = None
    # the training data's share of randomised looks (generate_data --randomise-look) the recipe
    # is meant for: train refuses data generated with another
    randomise_look: float = 0.0
    # an ensemble: after this recipe's model, one more encoder-decoder per entry, trained the
    # same way on its frozen detector but with that word dropout; the checkpoint holds them all
    # and the policy decodes with their mean log-probabilities (vilingmmt.load_members)
    ensemble_word_dropout: tuple[float, ...] = ()
    seed: int = 0
    model: ModelConfig = ModelConfig()


# robot-busy frames' moves out of the loss, the robot's own state (idle / carrying out a move)
# as a visual token, training data with randomised looks (generate_data's default for the train
# split, --randomise-look 0.5: half the episodes re-coloured, lit and seen from a moved camera,
# at 1.5 times the shifted splits' ranges) and a detector trained 5 epochs on it
SINGLE = TrainConfig(
    ignore_busy_moves=True,
    detector_epochs=5,
    randomise_look=0.5,
    model=ModelConfig(robot_state=True),
)

# SINGLE's model, then an ensemble of two encoder-decoders on its detector: SINGLE's and one
# with utterance words masked to <unk> (rate per sample from U(0, 0.6)); the shipped recipe of
# sessions 9 to 21 (with DAgger since session 17)
ENSEMBLE = replace(SINGLE, ensemble_word_dropout=(0.6,))

# ENSEMBLE with stage one 8 epochs long and half its frames randomised in image space
# (augment.Randomisation) on top of the data's randomised looks, against the detector's loss
# under the shifted look (session 21); the shipped checkpoints' recipe since session 22, trained
# as --config shift_detector_long (below), the same
SHIFT_DETECTOR_LONG = replace(
    ENSEMBLE, detector_epochs=8, detector_randomisation=Randomisation(probability=0.5)
)

CONFIGS = {
    # the shipped checkpoints' recipe (session 22), SHIFT_DETECTOR_LONG
    "default": SHIFT_DETECTOR_LONG,
    # the recipe shipped in sessions 9 to 21 (the default experiments of those sessions ran on)
    "ensemble": ENSEMBLE,
    # ensemble's first member alone: shipped in session 8 (trained as --config looks, the same)
    "single": SINGLE,
    # ensemble's second member alone: SINGLE with words masked, so that the model reads the scene
    # where the words say nothing it knows, as with the held-out paraphrases (session 9)
    "default_words": replace(SINGLE, word_dropout=0.6),
    # ensemble on plain training data (--randomise-look 0), 3 detector epochs: shipped in session 7
    "plain": TrainConfig(ignore_busy_moves=True, model=ModelConfig(robot_state=True)),
    # plain without the robot-state token: the recipe shipped before session 7; its model
    # takes the robot for busy after a move it was blocked from starting (policies/README.md)
    "stateless": TrainConfig(ignore_busy_moves=True),
    # the recipe shipped before stateless: robot-busy frames' "no move" targets learned
    "unmasked": TrainConfig(),
    # unmasked plus stage two's augmentations and token weights: tried for the held-out
    # paraphrases and the shifted look, and not shipped (worse on val; policies/README.md)
    "augmented": TrainConfig(
        loss_weights=(1.0, 2.0, 4.0), word_dropout=0.8, image_jitter=ImageJitter()
    ),
    # stateless plus utterance words masked to <unk> (rate per sample from U(0, 0.8)): for the
    # held-out paraphrases, whose content words are mostly outside the vocabulary
    "words": TrainConfig(ignore_busy_moves=True, word_dropout=0.8),
    # stateless with stage one twice as long: tried because a clean-checkout run of the
    # stateless recipe gave a weaker detector than the one shipped then (policies/README.md)
    "long_detector": TrainConfig(ignore_busy_moves=True, detector_epochs=6),
    # stateless with three anchors per head, fitted to its size range: cups and mugs (about 9 px)
    # stay on the stride-8 grid; tried, better detector mAP, worse val F1 (policies/README.md)
    "head_anchors": TrainConfig(ignore_busy_moves=True, anchors_per_head=True),
    # plain plus image-space randomisation: the detector trained on randomised frames (8 epochs:
    # they are harder to learn), and half the frames feeding stage two's cache randomised; tried
    # in session 8 for the shifted look, not shipped (policies/README.md)
    "randomised": TrainConfig(
        ignore_busy_moves=True,
        detector_epochs=8,
        detector_randomisation=Randomisation(),
        cache_randomisation=Randomisation(probability=0.5),
        model=ModelConfig(robot_state=True),
    ),
    "tiny": TrainConfig(
        detector_epochs=1,
        detector_stride=4,
        detector_batch=8,
        epochs=8,
        batch=16,
        lr=3e-3,
        ignore_busy_moves=True,
        randomise_look=0.5,
        model=ModelConfig.tiny(robot_state=True),
    ),
}

# ensemble with each move's target held back 2 frames (1 s) after its window opens, against the
# moves a step too early (session 10)
CONFIGS["settled"] = replace(CONFIGS["ensemble"], settle_frames=2)

# ensemble with the object of the robot's own current move added to its state token (session 13):
# against the model taking the milk it carries for the sugar (policies/README.md)
CONFIGS["carried"] = replace(
    CONFIGS["ensemble"], model=ModelConfig(robot_state=True, robot_object=True)
)
CONFIGS["tiny_carried"] = replace(
    CONFIGS["tiny"], epochs=2, model=ModelConfig.tiny(robot_state=True, robot_object=True)
)

# ensemble with stage one's frames also randomised in image space (augment.Randomisation, half
# the frames) on top of the data's randomised looks: against the detector's loss under the
# shifted look, the camera's move above all (session 21: val_shifted mAP, policies/README.md)
CONFIGS["shift_detector"] = replace(
    CONFIGS["ensemble"], detector_randomisation=Randomisation(probability=0.5)
)
# shift_detector with stage one 8 epochs long: randomised frames are harder to learn; the
# shipped files' recipe (session 22: they were trained under this name), now the default
CONFIGS["shift_detector_long"] = SHIFT_DETECTOR_LONG
# the default with 6 stage-two epochs instead of 8, for SPEC §8's 90 minutes: 77 min on 2 cores
# from a clean checkout, but test F1 0.930 against the shipped pair's 0.967 (one draw; session
# 24, trained as commit 5f08d54's --config default; not adopted, policies/README.md)
CONFIGS["short_stage_two"] = replace(SHIFT_DETECTOR_LONG, epochs=6)
# ensemble with stage one 8 epochs long instead of 5: its detector underfits the randomised
# half of its own training frames (session 21: train mAP 0.75 there, 0.90 on the plain half)
CONFIGS["long_stage_one"] = replace(CONFIGS["ensemble"], detector_epochs=8)

# tiny as a two-member ensemble, shorter: for the tests of ensemble training
CONFIGS["tiny_ensemble"] = replace(CONFIGS["tiny"], epochs=2, ensemble_word_dropout=(0.5,))


def build_vocabulary(data: SimDataset) -> Vocabulary:
    """From the training split only: its texts and every target sequence's words."""
    targets = (
        " ".join(
            w
            for w in target_words(r["references"][0], r["intent"], r["suggestion"])
            if w != "<sep>"
        )
        for ep in data.episodes
        for r in ep["records"]
    )
    return Vocabulary.build([*data.texts(), *targets])


def anchor_boxes(data: SimDataset, every: int = 4) -> list:
    """The ground-truth boxes the anchors are fitted to: those of every ``every``-th frame."""
    return [b for s in (data[i] for i in range(0, len(data), every)) for b in s.boxes]


#: model config fields that come from the data or the flags, not from the recipe
DERIVED_MODEL_FIELDS = ("vocab_size", "anchors", "num_classes", "use_graph", "extra")


def recipe_of(cfg: TrainConfig) -> dict:
    """The training config as checkpoints store it (``extra["train_config"]``); of the model
    config only the fields the recipe chooses (not :data:`DERIVED_MODEL_FIELDS`)."""
    recipe = {k: v for k, v in asdict(cfg).items() if k != "model"}
    model = asdict(cfg.model)
    return {**recipe, "model": {k: v for k, v in model.items() if k not in DERIVED_MODEL_FIELDS}}


def same_recipe(a: dict | None, b: dict | None) -> bool:
    """Whether two stored training configs are equal (tuples and lists alike); a field missing
    from one (a checkpoint written before the field existed) counts as its default."""
    if a is None or b is None:
        return a is b
    base = recipe_of(TrainConfig())
    full = lambda r: {**base, **r, "model": {**base["model"], **r.get("model", {})}}  # noqa: E731
    return json.dumps(full(a), sort_keys=True) == json.dumps(full(b), sort_keys=True)


def report_detector(model: ViLingMMT, root: Path, log) -> None:
    """Stage one's report: mAP@0.5 per class on the generated test split, when it is there
    (a report only: nothing is selected or tuned on it)."""
    try:
        test = SimDataset(root, "test")
    except FileNotFoundError:
        log({"stage": "detector_map", "skipped": f"no test split under {root}"})
        return
    result = detector_map(model, test)
    log({"stage": "detector_map", "split": "test", "mAP": result["mAP"], "ap": result["ap"]})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hri_demo.train", description=__doc__)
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
        " checkpoint)",
    )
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
        " all draw from it",
    )
    args = ap.parse_args(argv)
    if args.detector_only and (args.detector or args.ship is not None):
        flag = "--detector" if args.detector else "--ship"
        fail(f"--detector-only: {flag} does not go with it (stage one alone is trained and kept)")
    cfg = CONFIGS[args.config]
    if args.seed is not None:
        cfg = replace(cfg, seed=args.seed)
    name = "vilingmmt_nograph" if args.no_graph else "vilingmmt"
    out = args.out or RUNS_DIR / "train" / f"{name}-{args.config}.pt"
    train = training_split("--data", args.data, cfg, args.config)
    stage_two, rounds = train, []
    for folder in args.dagger:
        more = training_split("--dagger", folder, cfg, args.config, ("learner",))
        learner = more.episodes[0]["meta"]["learner"]["checkpoint"]  # one learner per folder
        stage_two = stage_two + more
        rounds.append({"folder": str(folder), "learner": learner, "episodes": len(more.episodes)})
    digests = {str(f): split_digest(f / "train") for f in (args.data, *args.dagger)}
    data = Data(train, stage_two, rounds, digests)
    members = member_configs(cfg)
    inputs: dict = {}  # stage two's inputs, computed once for the members that share them
    paths = [member_path(out, i) for i in range(1, len(members))]
    if side_by_side(args, members):
        train_side_by_side(members, args, data, [out, *paths], inputs)
    else:
        train_member(cfg, args, data, out, args.detector, inputs)
        if args.detector_only:
            return 0
        for path, member in zip(paths, members[1:], strict=True):
            train_member(member, args, data, path, out, inputs)  # on the first member's detector
    if paths:
        combine(out, paths)
    if args.ship is not None:
        ship(out, Path(args.ship) if args.ship else POLICIES_DIR / f"{name}.pt")
    return 0


def ship(out: Path, shipped: Path) -> None:
    """Write the compact (float16) copy of the trained ``out``, ensemble members included."""
    model, blob = load_checkpoint(out)
    members = load_members(model, blob)[1:]
    save_checkpoint(
        shipped, model, blob["vocab"], blob["prior"], blob["extra"], half=True, members=members
    )
    print(json.dumps({"shipped": str(shipped), "bytes": shipped.stat().st_size}))


@dataclass(frozen=True)
class Data:
    """What a run trains on: stage one (anchors, detector) on ``train``, stage two (vocabulary,
    prior, cache) on ``stage_two``: ``train`` plus the ``--dagger`` folders' learner episodes."""

    train: SimDataset
    stage_two: SimDataset
    dagger: list[dict]  # per --dagger folder: the folder, its learner checkpoint, its episodes
    digests: dict[str, str]  # per folder (--data, then --dagger): its train split's digest


def training_split(
    flag: str, root: Path, cfg: TrainConfig, config: str, behaviours: tuple[str, ...] | None = None
) -> SimDataset:
    """``root``'s training split, or a one-line error naming ``flag`` when it is missing or was
    generated with another look share or generator version than the recipe needs."""
    try:
        data = SimDataset(root, "train", behaviours)
    except FileNotFoundError as err:
        fail(f"{flag}: {err}")
    look = look_of(root / "train" / "episodes")
    if look != cfg.randomise_look:
        fail(
            f"{flag} {root}: its training split was generated with --randomise-look {look},"
            f" --config {config} needs {cfg.randomise_look} (generate it into another --out)"
        )
    version = version_of(root / "train" / "episodes")
    if version != GENERATOR_VERSION:
        fail(
            f"{flag} {root}: its training split was written by generator version {version},"
            f" this checkout's is {GENERATOR_VERSION} (its targets differ: generate it again"
            " into another --out)"
        )
    return data


def member_configs(cfg: TrainConfig) -> list[TrainConfig]:
    """The recipe of each ensemble member: ``cfg`` itself, then one per
    ``cfg.ensemble_word_dropout`` entry (``cfg`` with that word dropout, as a single model)."""
    extra = (
        replace(cfg, word_dropout=w, ensemble_word_dropout=()) for w in cfg.ensemble_word_dropout
    )
    return [cfg, *extra]


def member_path(out: Path, i: int) -> Path:
    """Where member ``i`` (1, 2, ...) of the ensemble written to ``out`` is trained."""
    return out.with_name(f"{out.stem}.member{i}{out.suffix}")


def combine(out: Path, paths: list[Path]) -> None:
    """Rewrite ``out`` (the first member, trained) as the ensemble of it and ``paths``."""
    model, blob = load_checkpoint(out)
    members = []
    for path in paths:
        member, other = load_checkpoint(path)
        if other["vocab"] != blob["vocab"] or other["prior"] != blob["prior"]:
            fail(f"{path}: not trained on the same data and detector as {out}")
        members.append(member)
        seconds = other["extra"].get("train_seconds", 0.0)
        blob["extra"].setdefault("member_train_seconds", {})[path.name] = seconds
    save_checkpoint(out, model, blob["vocab"], blob["prior"], blob["extra"], members=members)
    print(json.dumps({"ensemble": str(out), "members": 1 + len(members)}))


def cache_key(cfg: TrainConfig) -> TrainConfig:
    """``cfg`` without what :func:`member_configs` varies between the members of one ensemble
    (their word dropout, which stage two applies after the cache), so they share one key."""
    return replace(cfg, word_dropout=0.0, ensemble_word_dropout=())


def stage_two_inputs(model, cfg: TrainConfig, data: Data, vocab, prior, rng, inputs: dict):
    """(prior, cached frames) of stage two: the detector's pass over ``data.stage_two`` (the
    relation prior counted from it when ``prior`` is None) and :func:`cache_split`. ``inputs``
    keeps them for the next member on the same detector under :func:`cache_key`: the pass
    draws only from ``rng``, which each member seeds alike, so a member gets the very tensors
    its own pass would give, and the ensemble's second pass (about 2 min) is saved."""
    key = cache_key(cfg)
    if key not in inputs:
        detected = detect_split(
            model,
            data.stage_two,
            jitter=cfg.image_jitter,
            rng=rng,
            randomisation=cfg.cache_randomisation,
        )
        if prior is None:
            prior = prior_from(detected)
        cached = cache_split(
            model, data.stage_two, vocab, prior, detected, cfg.ignore_busy_moves, cfg.settle_frames
        )
        inputs[key] = (prior, cached)
    return inputs[key]


def side_by_side(args, members: list[TrainConfig]) -> bool:
    """Whether the members' stage two run side by side (:func:`train_side_by_side`): an ensemble,
    at least one thread each, not ``--members-in-turn`` or ``--detector-only``."""
    alone = args.members_in_turn or args.detector_only
    return not alone and 2 <= len(members) <= args.threads


def train_side_by_side(members: list[TrainConfig], args, data: Data, paths: list[Path], inputs):
    """Stage one of ``members[0]`` (or ``--detector``'s) and stage two's shared inputs in this
    process, then each member's stage two in a process of its own (forked: it inherits the
    inputs) with ``--threads`` shared out between them (:func:`thread_shares`). With one thread
    each, the members come out exactly as ``--threads 1 --members-in-turn`` trains them (every
    member draws from its own seeded streams, and the first resumes the stage-one checkpoint
    written here). A member whose process fails is named in a one-line error; its epochs so far
    stay in its file, and the same command resumes every member."""
    train_member(members[0], args, data, paths[0], args.detector, inputs, stage_two=False)
    shares = thread_shares(args.threads, len(members))
    each = [argparse.Namespace(**{**vars(args), "threads": n}) for n in shares]
    fork = multiprocessing.get_context("fork")
    jobs = [
        fork.Process(target=train_member, args=(m, a, data, p, paths[0], inputs, True, i))
        for i, (m, a, p) in enumerate(zip(members, each, paths, strict=True))
    ]
    for job in jobs:
        job.start()
    for job in jobs:
        job.join()
    failed = [(p, job.exitcode) for p, job in zip(paths, jobs, strict=True) if job.exitcode]
    if failed:
        path, code = failed[0]
        fail(
            f"--out {path}: its stage two stopped (exit code {code}; log {log_path_of(path)}):"
            " run the same command again to resume every member"
        )


def thread_shares(threads: int, members: int) -> list[int]:
    """Torch threads of each member side by side: ``threads`` shared out as evenly as they go,
    the first members taking one more where they do not divide (3 between 2: 2 and 1), so no
    thread is left idle."""
    return [threads // members + (i < threads % members) for i in range(members)]


def log_path_of(out: Path) -> Path:
    """The loss log (JSON lines) written beside checkpoint ``out``."""
    return out.with_suffix(".log.jsonl")


def train_member(
    cfg: TrainConfig,
    args,
    data: Data,
    out: Path,
    detector: Path | None,
    inputs: dict,
    stage_two: bool = True,
    line: int | None = None,
):
    """Stage one (or ``detector``'s) and stage two of one model, into ``out`` (resumable);
    ``inputs``: stage two's inputs shared between the members of one run
    (:func:`stage_two_inputs`). ``stage_two=False`` stops once those inputs are ready, with
    stage one kept in ``out`` (epoch 0) for the members' processes; ``line``: the progress
    bar's line (members side by side)."""
    train = data.train
    torch.manual_seed(cfg.seed)
    if args.threads < 1:
        fail("--threads: must be >= 1")
    torch.set_num_threads(args.threads)
    # one stream per use: stage two draws the same with or without --detector
    anchor_rng, detector_rng, stage2_rng, jitter_rng = np.random.default_rng(cfg.seed).spawn(4)
    log_path = log_path_of(out)
    started = time.perf_counter()

    def log(row: dict) -> None:
        row = {**row, "elapsed_s": round(time.perf_counter() - started, 1)}
        print(json.dumps(row))
        with log_path.open("a") as f:
            f.write(json.dumps(row) + "\n")

    vocab = build_vocabulary(data.stage_two)
    out.parent.mkdir(parents=True, exist_ok=True)
    recipe = recipe_of(cfg)
    if out.exists():
        model, blob = load_checkpoint(out)
        if not same_recipe(blob["extra"].get("train_config"), recipe):
            fail(
                f"--out {out}: trained with --config {blob['extra'].get('config_name')} --seed "
                f"{blob['extra'].get('train_config', {}).get('seed')}, not --config {args.config}"
                f" --seed {cfg.seed} (use another --out)"
            )
        start_epoch = blob["extra"].get("epoch", 0)
        # a stage-one-only checkpoint (epoch 0) holds no prior yet: it is counted below
        prior = CooccurrenceCounts.from_dict(blob["prior"]) if start_epoch else None
        if blob["extra"].get("dagger", []) != data.dagger:
            fail(f"--out {out}: trained with other --dagger data (use another --out)")
        earlier_seconds = blob["extra"].get("train_seconds", 0.0)
        log({"resumed_from_epoch": start_epoch})
    else:
        boxes = anchor_boxes(train)
        fit = fit_anchors_per_head if cfg.anchors_per_head else partial(fit_anchors, k=9)
        anchors = fit(boxes, rng=anchor_rng) if boxes else cfg.model.anchors
        mcfg = replace(
            cfg.model,
            vocab_size=len(vocab),
            use_graph=not args.no_graph,
            anchors=tuple(tuple(float(v) for v in a) for a in anchors),
            num_classes=len(CLASSES),
        )
        if detector:
            with torch.random.fork_rng():  # loading builds a model: keep the init stream as is
                source, _ = checkpoint_or_fail(detector, "--detector")
            mcfg = replace(mcfg, anchors=source.config.anchors)
        model, start_epoch, prior, earlier_seconds = ViLingMMT(mcfg), 0, None, 0.0
        if detector:
            try:
                model.detector.load_state_dict(source.detector.state_dict())
            except RuntimeError:
                fail(f"--detector {detector}: its detector does not fit --config {args.config}")
            model.detector.eval()  # frozen from here on, as after stage one
            log({"stage": "detector", "from": str(detector)})
        else:
            train_detector(
                model,
                train,
                cfg.detector_epochs,
                cfg.detector_stride,
                cfg.detector_batch,
                cfg.detector_lr,
                detector_rng,
                log,
                cfg.detector_randomisation,
            )
            report_detector(model, args.data, log)
    extra = {"train_config": recipe, "config_name": args.config, "data_digests": data.digests}
    if data.dagger:
        extra["dagger"] = data.dagger

    def checkpoint(epoch: int) -> None:
        save_checkpoint(
            out,
            model,
            vocab.to_json(),
            prior.to_dict(),
            {
                **extra,
                "epoch": start_epoch + epoch,
                "train_seconds": round(earlier_seconds + time.perf_counter() - started, 1),
            },
        )

    if args.detector_only:
        if not out.exists():
            prior = CooccurrenceCounts.zeros(len(CLASSES))
            checkpoint(0)
        log({"checkpoint": str(out), "stage": "detector_only"})
        return
    remaining = max(0, cfg.epochs - start_epoch)
    if remaining:
        # one detector pass serves prior and cache; a fresh model counts its prior there
        prior, cached = stage_two_inputs(model, cfg, data, vocab, prior, jitter_rng, inputs)
        if not stage_two:
            if not out.exists():
                checkpoint(0)
            return
        log({"stage_two_threads": args.threads, "pid": os.getpid()})
        train_encoder_decoder(
            model,
            cached,
            remaining,
            cfg.batch,
            cfg.lr,
            stage2_rng,
            log,
            checkpoint,
            done_epochs=start_epoch,
            loss_weights=cfg.loss_weights,
            word_dropout=cfg.word_dropout,
            bar=(out.stem if line is not None else "encoder-decoder", line),
        )
    log({"checkpoint": str(out)})


if __name__ == "__main__":
    sys.exit(main())
