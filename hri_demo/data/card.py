"""The dataset card written next to generated data: what is in a split, and why these sizes."""

from __future__ import annotations

import hashlib
import json
import platform
from collections import Counter
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from hri_demo.data.generate import GENERATOR_VERSION

SIZES_RATIONALE = (
    "Default sizes: train 240 episodes (40 per task), val 24, test 48, shifted 48, val_shifted "
    "24; about 62 decision frames each at 128x128. Chosen to fit the 90-minute retraining "
    "budget of SPEC §8 on 2 CPU cores: data generation (2 workers) and `train --config "
    "default` take about 63 minutes in all from a clean checkout on 2 cores (policies/README.md)."
)


#: the packages whose versions can change what the generator writes for one seed: numpy's
#: ``Generator`` streams are not guaranteed across its releases (NEP 19), and pybullet's physics
PACKAGES = ("numpy", "pybullet")


def package_versions() -> dict[str, str]:
    """The Python version and each of :data:`PACKAGES`'s installed versions."""

    def installed(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    return {"python": platform.python_version(), **{n: installed(n) for n in PACKAGES}}


def machine_description() -> dict[str, object]:
    """The CPU that wrote the data and the SIMD extensions numpy dispatches to on it. Float64
    ``sin``, ``exp`` and the like take other code paths (last-bit different results) on CPUs
    with other extensions, numpy's by the extensions listed here and the C library's (called by
    pybullet and :mod:`math`) by the CPU, so two machines with the same packages may write
    slightly different episodes."""
    simd = np.show_config(mode="dicts").get("SIMD Extensions", {})
    return {"cpu": cpu_model(), "numpy_simd": list(simd.get("found", []))}


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name from ``cpuinfo`` (Linux), else what :mod:`platform` says."""
    try:
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def episode_digests(split_dir: Path) -> dict[str, str]:
    """Per episode file name (without ``.json``): the first 16 hex digits of the SHA-256 of its
    record file, which holds every state, box, utterance and target of the episode."""
    paths = sorted((split_dir / "episodes").glob("*.json"))
    return {p.stem: hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in paths}


def combined_digest(digests: dict[str, str]) -> str:
    """One SHA-256 (16 hex digits) over :func:`episode_digests`' answer."""
    return hashlib.sha256(json.dumps(digests, sort_keys=True).encode()).hexdigest()[:16]


def split_digest(split_dir: Path) -> str:
    """The digest of a split: equal for two folders exactly when every episode's file is, so a
    regenerated split can be checked against the one a checkpoint was trained on
    (``extra["data_digests"]``). The file holds the episode's meta too: a ``--learner`` folder
    made with the same learner saved under another path has the same records but another
    digest (``meta.learner.checkpoint`` is the path as given)."""
    return combined_digest(episode_digests(split_dir))


def build_card(split_dir: Path) -> dict:
    episodes = sorted((split_dir / "episodes").glob("*.json"))
    tasks, behaviours, boxes, suggestions = Counter(), Counter(), Counter(), Counter()
    frames, looks = 0, Counter()
    for path in episodes:
        ep = json.loads(path.read_text())
        tasks[ep["meta"]["task"]] += 1
        behaviours[ep["meta"]["behaviour"]] += 1
        looks[ep["meta"].get("look_scale", 0.0)] += 1
        for r in ep["records"]:
            frames += 1
            boxes.update(b["cls"] for b in r["boxes"])
            suggestions[r["suggestion"] or "none"] += 1
    size = sum(p.stat().st_size for p in (split_dir / "episodes").iterdir())
    digests = episode_digests(split_dir)
    return {
        "split": split_dir.name,
        "generator_version": GENERATOR_VERSION,
        "episodes": len(episodes),
        "frames": frames,
        "episodes_per_task": dict(sorted(tasks.items())),
        "behaviours": dict(sorted(behaviours.items())),
        # episodes per look: 0 plain, 1 the shifted splits' ranges, more a randomised look
        "looks": {str(k): v for k, v in sorted(looks.items())},
        "boxes_per_class": dict(sorted(boxes.items())),
        "suggestions": dict(suggestions.most_common()),
        "bytes_on_disk": size,
        "sizes_rationale": SIZES_RATIONALE,
        "packages": package_versions(),
        "machine": machine_description(),
        "digest": combined_digest(digests),
        "episode_digests": digests,
    }


def write_card(split_dir: Path) -> dict:
    card = build_card(split_dir)
    (split_dir / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    lines = [
        f"# Dataset card: split `{card['split']}`",
        "",
        f"- generator version {card['generator_version']}",
        f"- {card['episodes']} episodes, {card['frames']} frames, "
        f"{card['bytes_on_disk'] / 1e6:.1f} MB on disk",
        f"- digest {card['digest']} (per episode in card.json: `episode_digests`)",
        "- written with " + ", ".join(f"{k} {v}" for k, v in card["packages"].items()),
        f"- on {card['machine']['cpu']} (numpy SIMD: "
        f"{', '.join(card['machine']['numpy_simd']) or 'baseline only'})",
        "",
        card["sizes_rationale"],
        "",
    ]
    for key in ("episodes_per_task", "behaviours", "looks", "boxes_per_class", "suggestions"):
        lines += [f"## {key.replace('_', ' ')}", "", "| value | count |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in card[key].items()] + [""]
    (split_dir / "card.md").write_text("\n".join(lines))
    return card
