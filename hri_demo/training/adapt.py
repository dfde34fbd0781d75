"""Teaching a trained checkpoint new tasks in minutes (:func:`adapt`, ``train --adapt``).

The new tasks' training episodes are generated (``options.episodes`` over the new tasks) beside
the first ``options.replay`` episodes of the training split of the checkpoint's own tasks (the
six in ``tasks/``: the replay that keeps what it knew). The vocabulary grows by the new words
(old words keep their ids; a new word's embedding starts at the mean of the old words'), the
relation prior adds the new episodes' co-occurrence counts, and every encoder-decoder of the
ensemble trains ``options.epochs`` more stage-two epochs on both, at a lower learning rate, with
its utterance words masked at a per-sample rate from U(0, ``options.word_dropout``), on the
checkpoint's frozen detector; with a thread for each (``options.threads``), the members train side
by side, one process each, as ``train`` trains an ensemble. The data go to ``OUT.adapt/`` beside
the output; running the same command again resumes: episodes on disk are kept and each member's
epochs so far too. Once ``OUT`` is written, the same command leaves it as it is
(:func:`already_adapted`), so results scored on that file still match its digest.
``options.seed`` (``--seed``) draws the fine-tuning's batches, word masks and dropout; the
episodes do not depend on it.

With ``options.detector_epochs`` the shared detector first fine-tunes that many stage-one epochs
on every third frame of both (new and replay), half of them randomised in image space as stage
one's are, at ``options.detector_lr``; the members then learn on its features. It is written to
``OUT.adapt/detector.pt`` and a resumed run takes it from there.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import torch

from hri_demo.data.dataset import SimDataset
from hri_demo.data.split import generate
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.vilingmmt import (
    CHECKPOINT_ERRORS,
    ViLingMMT,
    load_checkpoint,
    load_members,
    save_checkpoint,
)
from hri_demo.model.vocabulary import SPECIALS, Vocabulary
from hri_demo.tasks.loader import scan_tasks
from hri_demo.training.augment import Randomisation
from hri_demo.training.moves import merged, unasked_moves
from hri_demo.training.recipes import TrainConfig
from hri_demo.training.stages import (
    cache_split,
    detect_split,
    prior_from,
    train_detector,
    train_encoder_decoder,
)
from hri_demo.training.train import TrainingLog, build_vocabulary, in_processes, thread_shares
from hri_demo.vocab.errors import TrainingError, reason
from hri_demo.vocab.paths import TASKS_DIR

#: the work folder's files of one fine-tuning seed (a copy of its episodes for another seed
#: leaves them out: shutil.ignore_patterns(*FINE_TUNED))
FINE_TUNED = ("member*", "detector*")

#: state-dict entries with one row per vocabulary word (the utterance and output embeddings and
#: the tied output layer)
VOCAB_ROWS = ("language.token.weight", "decoder.embed.token.weight", "decoder.head.weight")


@dataclass(frozen=True)
class AdaptOptions:
    """How ``train --adapt`` teaches the new tasks (its flags)."""

    episodes: int = 48  # training episodes of the new tasks (they cycle through them)
    replay: int = 48  # episodes of the checkpoint's own tasks' training split
    epochs: int = 4  # stage-two epochs of each ensemble member
    lr: float = 5e-4  # peak learning rate (the recipe's is 1e-3)
    batch: int = 64
    threads: int = 2  # torch threads
    workers: int = 2  # data-generation processes
    seed: int = 0
    word_dropout: float | None = 0.6  # every member's word-masking rate (None: its recipe's)
    detector_epochs: int = 4  # stage-one epochs of the shared detector first (0: frozen)
    detector_lr: float = 5e-4  # their peak learning rate (stage one's is 2e-3)


def adapt(checkpoint: Path, tasks: list[str], out: Path, options: AdaptOptions = AdaptOptions()):
    """Write ``out``: ``checkpoint`` taught the registry's tasks ``tasks`` (see the module);
    an ``out`` this call already wrote is left as it is."""
    work = check_adapt(out, options)
    if already_adapted(checkpoint, tasks, out, options):
        return out
    started = time.perf_counter()
    torch.set_num_threads(options.threads)
    try:
        model, blob = load_checkpoint(Path(checkpoint))
    except CHECKPOINT_ERRORS as err:
        raise TrainingError(
            f"--adapt {checkpoint}: not a readable ViLing-MMT checkpoint ({reason(err)})"
        ) from None
    own = [t for t in scan_tasks(TASKS_DIR).tasks if t not in tasks]  # the tasks it knows
    new_data = _generate(work / "new", tasks, options.episodes, options.workers, "new tasks")
    data = new_data
    if options.replay:
        data = new_data + _generate(work / "replay", own, options.replay, options.workers, "replay")
    vocab = grown_vocabulary(Vocabulary(tuple(blob["vocab"])), build_vocabulary(data))
    members = [grown(m, len(vocab)) for m in load_members(model, blob)]
    for member in members[1:]:
        member.detector = members[0].detector
    rngs = np.random.default_rng(options.seed).spawn(len(members) + 1)  # the last: the detector's
    if options.detector_epochs:
        _fine_tune_detector(members[0], data, work, blob["extra"], options, rngs[-1])
    detected = detect_split(members[0], data)
    frames = len(new_data)  # the new episodes' frames come first
    prior = CooccurrenceCounts.from_dict(blob["prior"]) + prior_from(detected[:frames])
    cached = cache_split(members[0], data, vocab, prior, detected)
    dropouts = _word_dropouts(blob["extra"].get("train_config", {}), len(members), options)
    jobs = [
        (member, i, work, cached, vocab, prior, options, dropout, rng)
        for i, (member, dropout, rng) in enumerate(zip(members, dropouts, rngs[:-1], strict=True))
    ]
    if 2 <= len(members) <= options.threads:
        _side_by_side(jobs, options.threads)
    else:
        for job in jobs:
            _fine_tune(*job)
    extra = {
        **blob["extra"],
        "adapted_from": str(checkpoint),
        "adapted_tasks": list(tasks),
        "known_words": len(blob["vocab"]),  # ids before the growth (the policy's old_words)
        "adapt_options": asdict(options),
        "adapt_seconds": round(time.perf_counter() - started, 1),
    }
    before = blob["extra"].get("intent_moves")
    if before is not None or options.replay:  # else the own tasks' moves would be missing
        extra["intent_moves"] = merged(before, unasked_moves(data.episodes))
    save_checkpoint(out, members[0], vocab.to_json(), prior.to_dict(), extra, members=members[1:])
    return out


#: options that do not change the weights (side by side or in turn, the same episodes)
HOW_FAST = ("threads", "workers")


def already_adapted(checkpoint: Path, tasks: list[str], out: Path, options: AdaptOptions) -> bool:
    """Whether ``out`` is a readable checkpoint that :func:`adapt` wrote from ``checkpoint``
    for ``tasks`` with these options (but for threads and workers): nothing left to do."""
    if not Path(out).is_file():
        return False
    try:
        extra = load_checkpoint(Path(out))[1]["extra"]
    except CHECKPOINT_ERRORS:
        return False
    done, asked = dict(extra.get("adapt_options") or {}), asdict(options)
    for key in HOW_FAST:
        done.pop(key, None)
        asked.pop(key)
    return (
        extra.get("adapted_from") == str(checkpoint)
        and extra.get("adapted_tasks") == list(tasks)
        and done == asked
    )


def check_adapt(out: Path, options: AdaptOptions) -> Path:
    """``out``'s work folder, once the options' sizes are in range and the folder's members (of
    a run to resume) were fine-tuned with this seed: a :class:`TrainingError` before any work."""
    least = (("--episodes", options.episodes, 1), ("--epochs", options.epochs, 1))
    none = (("--replay", options.replay, 0), ("--detector-epochs", options.detector_epochs, 0))
    for flag, value, low in (*least, *none):
        if value < low:
            raise TrainingError(f"{flag}: must be >= {low}, got {value}")
    work = out.with_name(out.stem + ".adapt")
    _check_resumable(work, options)
    return work


def _word_dropouts(recipe: dict, members: int, options: AdaptOptions) -> list[float]:
    """Each member's word-masking rate: ``--word-dropout``'s, or (``recipe``) the one the
    checkpoint's recipe trained it with (0 for a member the recipe does not list)."""
    if options.word_dropout is not None:
        return [options.word_dropout] * members
    rates = [recipe.get("word_dropout", 0.0), *recipe.get("ensemble_word_dropout", ())]
    if len(rates) > members:
        raise TrainingError(
            f"--adapt: the checkpoint's recipe lists {len(rates)} members, the file holds {members}"
        )
    return rates + [0.0] * (members - len(rates))


def _check_resumable(work: Path, options: AdaptOptions) -> None:
    """Before any work: every member and the detector ``work`` holds is readable and was
    fine-tuned with this ``--seed`` and ``--detector-epochs`` (a run resumes only its own)."""
    seed, epochs = options.seed, options.detector_epochs
    saved = [(p, "member") for p in sorted(work.glob("member*.pt"))]
    saved += [(p, "detector") for p in [work / "detector.pt"] if p.exists()]
    for path, what in saved:
        try:
            extra = (
                _read_detector(path) if what == "detector" else load_checkpoint(path)[1]["extra"]
            )
        except CHECKPOINT_ERRORS as err:
            raise TrainingError(
                f"{path}: not a readable {what} ({reason(err)}): delete it to fine-tune it afresh"
            ) from None
        done = {
            "--seed": extra.get("seed", 0),
            "--detector-epochs": extra.get("detector_epochs", 0),
        }
        asked = {"--seed": seed, "--detector-epochs": epochs}
        other = [flag for flag in asked if done[flag] != asked[flag]]
        if other:
            then = " ".join(f"{f} {done[f]}" for f in other)
            now = " ".join(f"{f} {asked[f]}" for f in other)
            raise TrainingError(
                f"{path}: fine-tuned with {then}, not {now}: give this run another --out, or"
                " the same flags to resume"
            )


def _read_detector(path: Path) -> dict:
    """``detector.pt``'s record (its ``detector`` state dict, ``seed``, ``detector_epochs``)."""
    return torch.load(path, map_location="cpu", weights_only=True)


def _fine_tune_detector(model, data, work: Path, extra: dict, options, rng) -> None:
    """The shared detector's ``options.detector_epochs`` stage-one epochs on ``data``, written to
    ``work/detector.pt`` (taken from there when a run resumes)."""
    path = work / "detector.pt"
    if path.exists():
        model.detector.load_state_dict(_read_detector(path)["detector"])
        return
    recipe, d = extra.get("train_config", {}), TrainConfig()  # the checkpoint's stage one
    looks = recipe.get("detector_randomisation")
    looks = Randomisation(**looks) if looks else None
    stride = recipe.get("detector_stride", d.detector_stride)
    batch = recipe.get("detector_batch", d.detector_batch)
    log = TrainingLog(work / "detector.log.jsonl", echo=False)
    args = (stride, batch, options.detector_lr, rng, log, looks)
    train_detector(model, data, options.detector_epochs, *args)
    state = {"seed": options.seed, "detector_epochs": options.detector_epochs}
    torch.save({**state, "detector": model.detector.state_dict()}, path)


def _generate(root: Path, tasks: list[str], episodes: int, workers: int, label: str) -> SimDataset:
    generate("train", episodes, root, workers, tasks=tasks, label=label)
    return SimDataset(root, "train")


def grown_vocabulary(old: Vocabulary, new: Vocabulary) -> Vocabulary:
    """``old`` with the words of ``new`` it lacks appended (sorted): old ids are kept."""
    more = sorted(set(new.words) - set(old.words) - set(SPECIALS))
    return Vocabulary((*old.words, *more))


def grown(model: ViLingMMT, size: int) -> ViLingMMT:
    """A copy of ``model`` with ``size`` vocabulary rows: the old rows, then each new one the
    mean of the old words' rows (so a new word starts as an average word, not as noise)."""
    state = model.state_dict()
    old = model.config.vocab_size
    for key in VOCAB_ROWS:
        rows = state[key]
        mean = rows[len(SPECIALS) :].mean(0, keepdim=True)  # (1, d)
        state[key] = torch.cat([rows, mean.expand(size - old, -1)], dim=0)  # (size, d)
    bigger = ViLingMMT(replace(model.config, vocab_size=size))
    bigger.load_state_dict(state)
    return bigger.eval()


def _side_by_side(jobs: list[tuple], threads: int) -> None:
    """Each job's :func:`_fine_tune` in a process of its own (:func:`in_processes`: it inherits
    the cached inputs), ``threads`` shared out between them; then each member takes the weights
    its process wrote. A member whose process failed is named in the error; its epochs so far
    stay in its file and the same command resumes it."""
    shares = thread_shares(threads, len(jobs))
    codes = in_processes([(_fine_tune_with, (job, n)) for job, n in zip(jobs, shares, strict=True)])
    for job, code in zip(jobs, codes, strict=True):
        member, i, work = job[:3]
        if code:
            raise TrainingError(
                f"{work}: member {i + 1}'s fine-tuning stopped (exit code {code}; log"
                f" {work / f'member{i}.log.jsonl'}): run the same command again to resume it"
            )
        member.load_state_dict(load_checkpoint(work / f"member{i}.pt")[0].state_dict())


def _fine_tune_with(job: tuple, threads: int) -> None:
    """One member's fine-tuning with ``threads`` torch threads, its bar on line ``i``."""
    torch.set_num_threads(threads)
    _fine_tune(*job, position=job[1])


def _fine_tune(member, i, work, cached, vocab, prior, options, dropout, rng, position=None) -> None:
    """Member ``i``'s stage-two epochs, checkpointed after each into ``work/member{i}.pt``
    (a run that stopped resumes from the last epoch written)."""
    path = work / f"member{i}.pt"
    done = 0
    if path.exists():
        saved, blob = load_checkpoint(path)
        if saved.config.vocab_size == len(vocab):
            member.load_state_dict(saved.state_dict())
            done = blob["extra"].get("epoch", 0)
    if done >= options.epochs:
        return
    log = TrainingLog(work / f"member{i}.log.jsonl", echo=False)  # a bar per member instead
    torch.manual_seed(int(rng.integers(2**62)))  # the model's dropout: from the one seed too

    def save(epoch: int) -> None:
        extra = {"epoch": done + epoch, "seed": options.seed}
        extra["detector_epochs"] = options.detector_epochs
        save_checkpoint(path, member, vocab.to_json(), prior.to_dict(), extra)

    train_encoder_decoder(
        member,
        cached,
        options.epochs - done,
        options.batch,
        options.lr,
        rng,
        log,
        save,
        done_epochs=done,
        word_dropout=dropout,
        bar=(f"member {i + 1}", position),
    )
