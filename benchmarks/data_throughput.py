"""Training-data generation throughput: frames per second with 1 and 2 workers.

Generates the same few episodes into two fresh folders, with one and with two worker processes,
side by side in one run, and prints frames per second for each and their ratio.

    python benchmarks/data_throughput.py [--episodes 4]
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from hri_demo.cli.errors import ArgumentParser, counts_or_fail
from hri_demo.cli.generate_data import main as generate_data


def frames_per_second(episodes: int, workers: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        generate_data(
            [
                "--split",
                "train",
                "--episodes",
                str(episodes),
                "--out",
                tmp,
                "--workers",
                str(workers),
            ]
        )
        seconds = time.perf_counter() - t0
        frames = json.loads((Path(tmp) / "train" / "card.json").read_text())["frames"]
    return frames / seconds


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=4)
    args = ap.parse_args(argv)
    counts_or_fail({"--episodes": args.episodes})  # here, not by the first generate_data run
    one = frames_per_second(args.episodes, 1)
    two = frames_per_second(args.episodes, 2)
    print(
        f"{args.episodes} episodes: {one:.1f} frames/s with 1 worker, {two:.1f} frames/s with "
        f"2 workers, ratio {two / one:.2f}"
    )


if __name__ == "__main__":
    main()
