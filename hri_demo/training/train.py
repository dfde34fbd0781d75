"""Generated data -> a ViLing-MMT checkpoint, in two stages (:func:`train`).

A checkpoint is written after every stage-two epoch; training again into the same ``out``
resumes from it. ``dagger`` folders add the ``learner`` episodes of ``generate_data
--learner``'s folders to stage two's data (DAgger's aggregated data set; stage one still trains
on ``data`` alone). An ensemble's members train stage two side by side, one process each, when
the threads cover them (:func:`train_side_by_side`), else one after another. Errors are
:class:`~hri_demo.vocab.errors.TrainingError` with a one-line message naming the flag at fault.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np
import torch

from hri_demo.data.card import split_digest
from hri_demo.data.dataset import SimDataset
from hri_demo.data.generate import GENERATOR_VERSION, look_of, version_of
from hri_demo.model.detector import fit_anchors
from hri_demo.model.inputs import CLASSES
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.suggestion import target_words
from hri_demo.model.vilingmmt import (
    CHECKPOINT_ERRORS,
    ViLingMMT,
    load_checkpoint,
    load_members,
    save_checkpoint,
)
from hri_demo.model.vocabulary import Vocabulary
from hri_demo.training.detection import detector_map
from hri_demo.training.moves import unasked_moves
from hri_demo.training.recipes import (
    CONFIGS,
    TrainConfig,
    member_configs,
    recipe_of,
    same_recipe,
)
from hri_demo.training.stages import (
    cache_split,
    detect_split,
    prior_from,
    train_detector,
    train_encoder_decoder,
)
from hri_demo.vocab.errors import HriError, TrainingError, reason
from hri_demo.vocab.processes import ignore_interrupt, stop_processes


@dataclass(frozen=True)
class Options:
    """How one run trains, beside its recipe (``python -m hri_demo.train``'s flags)."""

    config: str = "default"  # the recipe's name in CONFIGS
    no_graph: bool = False  # ViLing-MMT-G: no relation embedding
    threads: int = 2  # torch threads in all (members side by side share them out)
    detector: Path | None = None  # take stage one from this checkpoint
    detector_only: bool = False  # train stage one alone and keep it
    members_in_turn: bool = False  # an ensemble's members one after another
    seed: int | None = None  # replaces the recipe's seed


@dataclass(frozen=True)
class Data:
    """What a run trains on: stage one (anchors, detector) on ``train``, stage two (vocabulary,
    prior, cache) on ``stage_two``: ``train`` plus the ``--dagger`` folders' learner episodes."""

    root: Path  # the --data folder (its test split, when there, gets the detector's report)
    train: SimDataset
    stage_two: SimDataset
    dagger: list[dict]  # per --dagger folder: the folder, its learner checkpoint, its episodes
    digests: dict[str, str]  # per folder (--data, then --dagger): its train split's digest


def train(data: Path, out: Path, options: Options = Options(), dagger: tuple[Path, ...] = ()):
    """Train ``options.config``'s recipe on ``data`` (``generate_data``'s ``--out``) into the
    checkpoint ``out``; an ensemble's further members go beside it (:func:`member_path`) and
    ``out`` becomes the ensemble."""
    if options.threads < 1:
        raise TrainingError("--threads: must be >= 1")
    if options.config not in CONFIGS:
        raise TrainingError(f"--config {options.config!r}: use one of {', '.join(CONFIGS)}")
    cfg = CONFIGS[options.config]
    if options.seed is not None:
        cfg = replace(cfg, seed=options.seed)
    inputs = load_data(data, dagger, cfg, options.config)
    members = member_configs(cfg)
    shared: dict = {}  # stage two's inputs, computed once for the members that share them
    paths = [member_path(out, i) for i in range(1, len(members))]
    if side_by_side(options, members):
        train_side_by_side(members, options, inputs, [out, *paths], shared)
    else:
        train_member(cfg, options, inputs, out, options.detector, shared)
        if options.detector_only:
            return
        for path, member in zip(paths, members[1:], strict=True):
            train_member(member, options, inputs, path, out, shared)  # the first one's detector
    if paths:
        combine(out, paths)


def load_data(root: Path, dagger: tuple[Path, ...], cfg: TrainConfig, config: str) -> Data:
    """The run's :class:`Data`: ``root``'s training split, plus each ``dagger`` folder's."""
    train = training_split("--data", root, cfg, config)
    stage_two, rounds = train, []
    for folder in dagger:
        more = training_split("--dagger", folder, cfg, config, ("learner",))
        learner = more.episodes[0]["meta"]["learner"]["checkpoint"]  # one learner per folder
        stage_two = stage_two + more
        rounds.append({"folder": str(folder), "learner": learner, "episodes": len(more.episodes)})
    digests = {str(f): split_digest(f / "train") for f in (root, *dagger)}
    return Data(root, train, stage_two, rounds, digests)


def training_split(
    flag: str, root: Path, cfg: TrainConfig, config: str, behaviours: tuple[str, ...] | None = None
) -> SimDataset:
    """``root``'s training split; a :class:`TrainingError` naming ``flag`` when it is missing or
    was generated with another look share or generator version than the recipe needs."""
    try:
        data = SimDataset(root, "train", behaviours)
    except FileNotFoundError as err:
        raise TrainingError(f"{flag}: {err}") from None
    look = look_of(root / "train" / "episodes")
    if look != cfg.randomise_look:
        raise TrainingError(
            f"{flag} {root}: its training split was generated with --randomise-look {look},"
            f" --config {config} needs {cfg.randomise_look} (generate it into another --out)"
        )
    version = version_of(root / "train" / "episodes")
    if version != GENERATOR_VERSION:
        raise TrainingError(
            f"{flag} {root}: its training split was written by generator version {version},"
            f" this checkout's is {GENERATOR_VERSION} (its targets differ: generate it again"
            " into another --out)"
        )
    return data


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


def ship(out: Path, shipped: Path) -> int:
    """Write the compact (float16) copy of the trained ``out``, ensemble members included;
    its size in bytes."""
    model, blob = load_checkpoint(out)
    members = load_members(model, blob)[1:]
    save_checkpoint(
        shipped, model, blob["vocab"], blob["prior"], blob["extra"], half=True, members=members
    )
    return shipped.stat().st_size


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
            raise TrainingError(f"{path}: not trained on the same data and detector as {out}")
        members.append(member)
        seconds = other["extra"].get("train_seconds", 0.0)
        blob["extra"].setdefault("member_train_seconds", {})[path.name] = seconds
    save_checkpoint(out, model, blob["vocab"], blob["prior"], blob["extra"], members=members)


def cache_key(cfg: TrainConfig) -> TrainConfig:
    """``cfg`` without what :func:`member_configs` varies between the members of one ensemble
    (their word dropout, which stage two applies after the cache), so they share one key."""
    return replace(cfg, word_dropout=0.0, ensemble_word_dropout=())


def stage_two_inputs(model, cfg: TrainConfig, data: Data, vocab, prior, inputs: dict):
    """(prior, cached frames) of stage two: the detector's pass over ``data.stage_two`` (the
    relation prior counted from it when ``prior`` is None) and :func:`cache_split`. ``inputs``
    keeps them for the next member on the same detector under :func:`cache_key`: the pass draws
    nothing at random, so a member gets the very tensors its own pass would give, and the
    ensemble's second pass (about 2 min) is saved."""
    key = cache_key(cfg)
    if key not in inputs:
        detected = detect_split(model, data.stage_two)
        if prior is None:
            prior = prior_from(detected)
        cached = cache_split(model, data.stage_two, vocab, prior, detected)
        inputs[key] = (prior, cached)
    return inputs[key]


def side_by_side(options: Options, members: list[TrainConfig]) -> bool:
    """Whether the members' stage two run side by side (:func:`train_side_by_side`): an ensemble,
    at least one thread each, not ``members_in_turn`` or ``detector_only``."""
    alone = options.members_in_turn or options.detector_only
    return not alone and 2 <= len(members) <= options.threads


def in_processes(calls: list[tuple[Callable, tuple]]) -> list[int]:
    """Each ``fn(*args)`` of ``calls`` in a forked process of its own (it inherits what this
    process holds), all at once; their exit codes, 0 for done. An error in one is one line on
    stderr and exit code 2, as the command line gives it. Interrupted (Ctrl-C, SIGTERM), this
    process terminates them before it raises (their epochs so far stay in their files)."""
    fork = multiprocessing.get_context("fork")
    procs = [fork.Process(target=_in_process, args=call) for call in calls]
    try:
        for proc in procs:
            proc.start()
        for proc in procs:
            proc.join()
    except BaseException:
        stop_processes(procs)
        raise
    return [proc.exitcode for proc in procs]


def _in_process(fn: Callable, args: tuple) -> None:
    ignore_interrupt()
    try:
        fn(*args)
    except HriError as err:
        sys.stderr.write(f"error: {err}\n")
        sys.exit(2)


def train_side_by_side(members, options: Options, data: Data, paths: list[Path], inputs):
    """Stage one of ``members[0]`` (or ``options.detector``'s) and stage two's shared inputs in
    this process, then each member's stage two in a process of its own (forked: it inherits the
    inputs) with the threads shared out between them (:func:`thread_shares`). With one thread
    each, the members come out exactly as ``threads=1, members_in_turn=True`` trains them (every
    member draws from its own seeded streams, and the first resumes the stage-one checkpoint
    written here). A member whose process fails is named in the error; its epochs so far stay
    in its file, and the same command resumes every member."""
    train_member(members[0], options, data, paths[0], options.detector, inputs, stage_two=False)
    each = [replace(options, threads=n) for n in thread_shares(options.threads, len(members))]
    codes = in_processes(
        [
            (train_member, (m, o, data, p, paths[0], inputs, True, i))
            for i, (m, o, p) in enumerate(zip(members, each, paths, strict=True))
        ]
    )
    failed = [(p, code) for p, code in zip(paths, codes, strict=True) if code]
    if failed:
        path, code = failed[0]
        raise TrainingError(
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


class TrainingLog:
    """Writes a training log row (with the seconds since start) as a JSON line to ``path`` and,
    with ``echo``, to stdout."""

    def __init__(self, path: Path, echo: bool = True):
        self.path, self.echo, self.started = path, echo, time.perf_counter()

    def seconds(self) -> float:
        return time.perf_counter() - self.started

    def __call__(self, row: dict) -> None:
        row = {**row, "elapsed_s": round(self.seconds(), 1)}
        if self.echo:
            print(json.dumps(row))
        with self.path.open("a") as f:
            f.write(json.dumps(row) + "\n")


@dataclass
class _Run:
    """One member's model and where its training stands (fresh or resumed from ``out``)."""

    model: ViLingMMT
    start_epoch: int
    prior: CooccurrenceCounts | None
    earlier_seconds: float


def _resume(out: Path, cfg: TrainConfig, options: Options, data: Data, log) -> _Run:
    model, blob = load_checkpoint(out)
    extra = blob["extra"]
    if not same_recipe(extra.get("train_config"), recipe_of(cfg)):
        raise TrainingError(
            f"--out {out}: trained with --config {extra.get('config_name')} --seed "
            f"{extra.get('train_config', {}).get('seed')}, not --config {options.config}"
            f" --seed {cfg.seed} (use another --out)"
        )
    start_epoch = extra.get("epoch", 0)
    # a stage-one-only checkpoint (epoch 0) holds no prior yet: it is counted later
    prior = CooccurrenceCounts.from_dict(blob["prior"]) if start_epoch else None
    if extra.get("dagger", []) != data.dagger:
        raise TrainingError(f"--out {out}: trained with other --dagger data (use another --out)")
    log({"resumed_from_epoch": start_epoch})
    return _Run(model, start_epoch, prior, extra.get("train_seconds", 0.0))


def _stage_one(cfg, options: Options, data: Data, vocab, detector, rngs, log) -> _Run:
    """A fresh model with its anchors fitted and stage one trained (or taken from ``detector``)."""
    anchor_rng, detector_rng = rngs
    boxes = anchor_boxes(data.train)
    anchors = fit_anchors(boxes, k=9, rng=anchor_rng) if boxes else cfg.model.anchors
    mcfg = replace(
        cfg.model,
        vocab_size=len(vocab),
        use_graph=not options.no_graph,
        anchors=tuple(tuple(float(v) for v in a) for a in anchors),
        num_classes=len(CLASSES),
    )
    if detector is None:
        model = ViLingMMT(mcfg)
        args = (cfg.detector_epochs, cfg.detector_stride, cfg.detector_batch, cfg.detector_lr)
        train_detector(model, data.train, *args, detector_rng, log, cfg.detector_randomisation)
        report_detector(model, data.root, log)
        return _Run(model, 0, None, 0.0)
    with torch.random.fork_rng():  # loading builds a model: keep the init stream as is
        try:
            source, _ = load_checkpoint(Path(detector))
        except CHECKPOINT_ERRORS as err:
            raise TrainingError(
                f"--detector {detector}: not a readable ViLing-MMT checkpoint ({reason(err)})"
            ) from None
    model = ViLingMMT(replace(mcfg, anchors=source.config.anchors))
    try:
        model.detector.load_state_dict(source.detector.state_dict())
    except RuntimeError:
        raise TrainingError(
            f"--detector {detector}: its detector does not fit --config {options.config}"
        ) from None
    model.detector.eval()  # frozen from here on, as after stage one
    log({"stage": "detector", "from": str(detector)})
    return _Run(model, 0, None, 0.0)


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


def train_member(
    cfg: TrainConfig,
    options: Options,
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
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(options.threads)
    # one stream per use: stage two draws the same with or without a detector given
    anchor_rng, detector_rng, stage2_rng = np.random.default_rng(cfg.seed).spawn(3)
    log = TrainingLog(log_path_of(out))
    vocab = build_vocabulary(data.stage_two)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        run = _resume(out, cfg, options, data, log)
    else:
        run = _stage_one(cfg, options, data, vocab, detector, (anchor_rng, detector_rng), log)
    checkpoint = partial(_save, out, run, vocab, _extra(cfg, options, data), log)
    if options.detector_only:
        _keep_stage_one(out, run, checkpoint, log)
        return
    remaining = max(0, cfg.epochs - run.start_epoch)
    if remaining:
        # one detector pass serves prior and cache; a fresh model counts its prior there
        run.prior, cached = stage_two_inputs(run.model, cfg, data, vocab, run.prior, inputs)
        if not stage_two:
            if not out.exists():
                checkpoint(0)
            return
        log({"stage_two_threads": options.threads, "pid": os.getpid()})
        bar = (out.stem if line is not None else "encoder-decoder", line)
        _stage_two(run, cfg, cached, remaining, stage2_rng, log, checkpoint, bar)
    log({"checkpoint": str(out)})


def _stage_two(run: _Run, cfg: TrainConfig, cached, epochs: int, rng, log, checkpoint, bar):
    """``epochs`` more stage-two epochs of ``run`` on ``cached``, checkpointed after each."""
    train_encoder_decoder(
        run.model,
        cached,
        epochs,
        cfg.batch,
        cfg.lr,
        rng,
        log,
        checkpoint,
        done_epochs=run.start_epoch,
        word_dropout=cfg.word_dropout,
        bar=bar,
    )


def _extra(cfg: TrainConfig, options: Options, data: Data) -> dict:
    """What a checkpoint records of its training beside the weights (``extra``)."""
    extra = {"train_config": recipe_of(cfg), "config_name": options.config}
    extra["data_digests"] = data.digests
    extra["intent_moves"] = unasked_moves(data.stage_two.episodes)  # the policy's intent_moves
    if data.dagger:
        extra["dagger"] = data.dagger
    return extra


def _keep_stage_one(out: Path, run: _Run, checkpoint, log) -> None:
    """``detector_only``: stage one written as an epoch-0 checkpoint with an empty prior (a
    checkpoint already there is left as it is)."""
    if not out.exists():
        run.prior = CooccurrenceCounts.zeros(len(CLASSES))
        checkpoint(0)
    log({"checkpoint": str(out), "stage": "detector_only"})


def _save(out: Path, run: _Run, vocab, extra: dict, log: TrainingLog, epoch: int) -> None:
    """Checkpoint ``run`` after stage-two epoch ``epoch`` of this call."""
    save_checkpoint(
        out,
        run.model,
        vocab.to_json(),
        run.prior.to_dict(),
        {
            **extra,
            "epoch": run.start_epoch + epoch,
            "train_seconds": round(run.earlier_seconds + log.seconds(), 1),
        },
    )
