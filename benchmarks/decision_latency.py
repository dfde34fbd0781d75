"""Decision latency of ViLing-MMT, split into its parts, and the detector's FLOP rate.

Per decision (median and p95 over ``--decisions`` frames of a make_tea episode): render, detector,
region features, words (reading the utterance), encoder, decoder (greedy), parsing; ``decision``
is frame to skill call (all but the render, which the env does anyway), ``total`` includes the
render. Before that, the cost of reading words outside the vocabulary (``near_words``: the
first loads the embedding model, then each new word is embedded once). Then the detector's
achieved FLOP rate (forward FLOPs counted with torch.utils.flop_counter) as a ratio of a large
matrix multiply's rate measured in the same run.

    python benchmarks/decision_latency.py --checkpoint policies/vilingmmt.pt [--decisions 40]
        [--threads 1,2] [--load both]

One pass per torch thread count in ``--threads``, in the same run, each without and with a
competing CPU load (``--load``: off, on or both): a busy-loop process that this script starts
and stops, holding one core as another engineer's job would. ``run``, ``evaluate``'s workers and
the Ray workers use one thread each; with more threads than free cores the decision waits on
the loaded core (oversubscription). The machine's load average is printed beside each pass, and
a table at the end puts median and p95 of the decision side by side.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from hri_demo.cli.describe import load_policy
from hri_demo.cli.errors import ArgumentParser, counts_or_fail, fail
from hri_demo.cli.evaluate import MAX_PROCESSES
from hri_demo.envs.collab import CollabEnv
from hri_demo.model.detector import decode
from hri_demo.model.inputs import images_tensor, utterance_ids
from hri_demo.model.regions import motion_features
from hri_demo.model.relation import relation_matrix
from hri_demo.model.suggestion import decode_words, parse_output
from hri_demo.policies.learned import CHECKPOINTS, ViLingPolicy

SAID = "I'll boil some water."  # what the person says at every timed decision (all known words)
#: Words outside the vocabulary, none in a task file, for the timing of ``word_reading``.
NEW_WORDS = ("americano", "biscuit", "saucer", "teapot", "ladle", "crumbs", "muffin", "waffle")


def timed(parts: dict, key: str, fn):
    t0 = time.perf_counter()
    out = fn()
    parts.setdefault(key, []).append(time.perf_counter() - t0)
    return out


@torch.no_grad()
def one_decision(policy: ViLingPolicy, env: CollabEnv, parts: dict) -> None:
    m, cfg = policy.model, policy.model.config
    image = timed(parts, "render", lambda: env.state.world.render().rgb)
    x = images_tensor([image], cfg.image_size)
    outputs, feats = timed(parts, "detector", lambda: m.detector(x))
    ((boxes, _, classes),) = timed(parts, "detector", lambda: decode(outputs, cfg))
    pooled = timed(parts, "regions", lambda: m.regions.pool(feats, [boxes]))
    policy.counts.add_frame(classes.tolist())
    rel = torch.from_numpy(relation_matrix(policy.prior + policy.counts))[None]
    vocab, limit, stems = policy.vocab, cfg.max_utterance_tokens, policy.stem_words

    def read() -> torch.Tensor:  # (1, L): what is heard of the words, read as ids
        return utterance_ids(vocab, policy.heard(SAID), limit, stems, near=policy.near)[None]

    words = timed(parts, "words", read)
    motion = timed(
        parts,
        "regions",
        lambda: motion_features(boxes, classes, *policy.before, cfg.image_size),
    )
    policy.before = (boxes, classes)
    inputs = (pooled[0], boxes, classes, rel, words, None, None, motion)
    memories = timed(parts, "encoder", lambda: policy.memories(*inputs))  # every member's
    ids = timed(parts, "decoder", lambda: policy.decode(memories))  # drafted greedy decoding
    timed(parts, "parsing", lambda: parse_output(decode_words(ids, policy.vocab)))


def word_reading(policy: ViLingPolicy) -> str:
    """Reading words outside the vocabulary (``near_words``): the first one, which loads the
    embedding model (once per process), then the median over new words, then over the same
    words again, now remembered."""
    if policy.near is None:
        return "words outside the vocabulary: near_words=0, read as <unk> or by their stem"

    def seconds(word: str) -> float:
        t0 = time.perf_counter()
        policy.near(word)
        return time.perf_counter() - t0

    first = seconds(NEW_WORDS[0])
    new = statistics.median(seconds(w) for w in NEW_WORDS[1:])
    again = statistics.median(seconds(w) for w in NEW_WORDS[1:])
    return (
        f"words outside the vocabulary (near_words={policy.near_words}): the first {first:.2f} s "
        f"(loads the embedding model), a new word {new * 1e3:.1f} ms, "
        f"a word already read {again * 1e6:.1f} us (medians)"
    )


def matmul_rate(n: int = 1024, reps: int = 5) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    a @ b
    t0 = time.perf_counter()
    for _ in range(reps):
        a @ b
    return 2 * n**3 * reps / (time.perf_counter() - t0)


def detector_rate(policy: ViLingPolicy, reps: int = 10) -> float:
    x = torch.rand(1, 3, policy.model.config.image_size, policy.model.config.image_size)
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        policy.model.detector(x)
    flops = counter.get_total_flops()
    with torch.no_grad():
        t0 = time.perf_counter()
        for _ in range(reps):
            policy.model.detector(x)
    return flops * reps / (time.perf_counter() - t0)


def latency(policy: ViLingPolicy, decisions: int) -> dict[str, list[float]]:
    """Seconds per part of each of ``decisions`` decisions of a make_tea episode (seed 0)."""
    env = CollabEnv("make_tea")
    env.reset(seed=0)
    policy.reset(env.task, np.random.default_rng(0))
    parts: dict[str, list[float]] = {}
    for _ in range(decisions):
        t0 = time.perf_counter()
        one_decision(policy, env, parts)
        total = time.perf_counter() - t0
        parts.setdefault("total", []).append(total)
        parts.setdefault("decision", []).append(total - parts["render"][-1])
        env.step(0)
    env.close()
    return parts


@contextmanager
def busy_loop():
    """A competing CPU load: a Python process spinning on one core, stopped on leaving."""
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(1.0)  # (let it take its core)
        yield proc
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def print_parts(parts: dict[str, list[float]]) -> None:
    for key, values in parts.items():
        ms = np.array(values) * 1e3
        if key == "detector":  # forward and decoding were timed as two entries per decision
            ms = ms.reshape(-1, 2).sum(1)
        print(
            f"{key:>9}: median {np.median(ms):7.1f} ms  p95 {np.percentile(ms, 95):7.1f} ms"
            f"  mean {ms.mean():7.1f} ms"
        )


def one_pass(policy: ViLingPolicy, threads: int, loaded: bool, decisions: int) -> tuple:
    """Median and p95 of the decision (ms) with ``threads`` torch threads, under the busy loop
    or not, and the load average then; prints the parts."""
    torch.set_num_threads(threads)
    with busy_loop() if loaded else nullcontext():
        load = os.getloadavg()[0]
        parts = latency(policy, decisions)
    what = "with a busy-loop process on one core" if loaded else "no competing load"
    print(f"torch threads {threads}, {what} (load average {load:.2f}):")
    print_parts(parts)
    ms = np.array(parts["decision"]) * 1e3
    return float(np.median(ms)), float(np.percentile(ms, 95)), load


def thread_counts(text: str) -> list[int]:
    """``--threads``' comma-separated counts, each 1..MAX_PROCESSES, or a one-line error."""
    counts = []
    for item in text.split(","):
        try:
            count = int(item)
        except ValueError:
            fail(f"--threads: {item.strip()!r} is not a whole number (give e.g. 1,2)")
        if not 1 <= count <= MAX_PROCESSES:
            fail(f"--threads: each count must be 1..{MAX_PROCESSES}, got {count}")
        counts.append(count)
    return list(dict.fromkeys(counts))


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", type=Path, default=CHECKPOINTS["vilingmmt"])
    ap.add_argument("--decisions", type=int, default=40)
    ap.add_argument("--threads", default="1,2", help="torch thread counts, one pass each")
    ap.add_argument("--load", choices=("off", "on", "both"), default="both")
    args = ap.parse_args(argv)
    counts_or_fail({"--decisions": args.decisions})
    counts = thread_counts(args.threads)
    loads = {"off": (False,), "on": (True,), "both": (False, True)}[args.load]
    policy = load_policy(args.checkpoint)  # a one-line error naming --checkpoint
    print(word_reading(policy))
    table = {}
    for threads in counts:
        for loaded in loads:
            table[threads, loaded] = one_pass(policy, threads, loaded, args.decisions)
        torch.set_num_threads(threads)
        det, mm = detector_rate(policy), matmul_rate()
        print(
            f"detector {det / 1e9:.2f} GFLOP/s vs 1024^2 matmul {mm / 1e9:.2f} GFLOP/s: "
            f"ratio {det / mm:.2f}; threads {threads}, no competing load"
        )
    print(f"decision (frame to skill call), ms, {os.cpu_count()} cores, target <= 100 ms:")
    for threads in dict.fromkeys(t for t, _ in table):
        cells = [
            f"{'with' if loaded else 'without'} busy loop: median {m:7.1f} p95 {p95:7.1f}"
            f" (load {load:.1f})"
            for (t, loaded), (m, p95, load) in table.items()
            if t == threads
        ]
        print(f"  threads {threads}:  " + "  |  ".join(cells))


if __name__ == "__main__":
    main()
