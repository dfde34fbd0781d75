"""The training recipes: what ``--config`` names, and how a checkpoint records the one it used.

``default`` is the shipped checkpoints' recipe; ``tiny`` trains in about a minute (tests) and
``tiny_ensemble`` is its two-member form (tests of ensemble training). Recipes tried and not
adopted are listed in ``docs/decisions.md`` with the commit where each can still be run.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace

from hri_demo.model.config import ModelConfig
from hri_demo.training.augment import Randomisation


@dataclass(frozen=True)
class TrainConfig:
    detector_epochs: int = 3
    detector_stride: int = 3  # train the detector on every n-th frame
    detector_batch: int = 16
    detector_lr: float = 2e-3
    epochs: int = 8  # encoder-decoder epochs
    batch: int = 64
    lr: float = 1e-3
    word_dropout: float = 0.0  # largest per-sample rate of utterance tokens masked to <unk>
    # domain randomisation (augment.Randomisation) of stage one's frames and boxes
    detector_randomisation: Randomisation | None = None
    # the training data's share of randomised looks (generate_data --randomise-look) the recipe
    # is meant for: train refuses data generated with another
    randomise_look: float = 0.0
    # an ensemble: after this recipe's model, one more encoder-decoder per entry, trained the
    # same way on its frozen detector but with that word dropout; the checkpoint holds them all
    # and the policy decodes with their mean log-probabilities (vilingmmt.load_members)
    ensemble_word_dropout: tuple[float, ...] = ()
    seed: int = 0
    model: ModelConfig = ModelConfig()


# the robot's own state (idle / carrying out a move) as a visual token, each region token also
# reading how its box moved since the previous frame (ModelConfig.motion), training data with
# randomised looks (generate_data's default for the train split: half the episodes re-coloured,
# lit and seen from a moved camera), stage one 8 epochs with half its frames randomised in image
# space as well, and an ensemble of two encoder-decoders on its detector: this one and one with
# utterance words masked to <unk> (rate per sample from U(0, 0.6)). Every recipe leaves the
# moves of robot-busy frames out of stage two's loss (stages.cache_split).
DEFAULT = TrainConfig(
    detector_epochs=8,
    detector_randomisation=Randomisation(probability=0.5),
    randomise_look=0.5,
    ensemble_word_dropout=(0.6,),
    model=ModelConfig(robot_state=True, motion=True),
)

TINY = TrainConfig(
    detector_epochs=1,
    detector_stride=4,
    detector_batch=8,
    epochs=8,
    batch=16,
    lr=3e-3,
    randomise_look=0.5,
    model=ModelConfig.tiny(robot_state=True),
)

CONFIGS: dict[str, TrainConfig] = {
    "default": DEFAULT,
    "tiny": TINY,
    "tiny_ensemble": replace(TINY, epochs=2, ensemble_word_dropout=(0.5,)),
}

#: model config fields that come from the data or the flags, not from the recipe
DERIVED_MODEL_FIELDS = ("vocab_size", "anchors", "num_classes", "use_graph", "extra")

#: fields of retired recipes that older checkpoints store, at the value every kept recipe has
RETIRED_FIELDS = {
    "loss_weights": [1.0, 1.0, 1.0],
    "image_jitter": None,
    "settle_frames": 0,
    "anchors_per_head": False,
    "cache_randomisation": None,
    "ignore_busy_moves": True,
}


def recipe_of(cfg: TrainConfig) -> dict:
    """The training config as checkpoints store it (``extra["train_config"]``); of the model
    config only the fields the recipe chooses (not :data:`DERIVED_MODEL_FIELDS`)."""
    recipe = {k: v for k, v in asdict(cfg).items() if k != "model"}
    model = asdict(cfg.model)
    return {**recipe, "model": {k: v for k, v in model.items() if k not in DERIVED_MODEL_FIELDS}}


def _full(recipe: dict) -> dict | None:
    """``recipe`` with every field of :class:`TrainConfig` (a missing one at its default), or
    None when it sets a retired field (:data:`RETIRED_FIELDS`) to what no kept recipe does."""
    base = recipe_of(TrainConfig())
    kept = {k: v for k, v in recipe.items() if k not in RETIRED_FIELDS}
    retired = {k: v for k, v in recipe.items() if k in RETIRED_FIELDS}
    if any(json.dumps(v) != json.dumps(RETIRED_FIELDS[k]) for k, v in retired.items()):
        return None
    return {**base, **kept, "model": {**base["model"], **recipe.get("model", {})}}


def same_recipe(a: dict | None, b: dict | None) -> bool:
    """Whether two stored training configs are equal (tuples and lists alike); a field missing
    from one (a checkpoint written before the field existed) counts as its default."""
    if a is None or b is None:
        return a is b
    full_a, full_b = _full(a), _full(b)
    if full_a is None or full_b is None:
        return False
    return json.dumps(full_a, sort_keys=True) == json.dumps(full_b, sort_keys=True)


def member_configs(cfg: TrainConfig) -> list[TrainConfig]:
    """The recipe of each ensemble member: ``cfg`` itself, then one per
    ``cfg.ensemble_word_dropout`` entry (``cfg`` with that word dropout, as a single model)."""
    extra = (
        replace(cfg, word_dropout=w, ensemble_word_dropout=()) for w in cfg.ensemble_word_dropout
    )
    return [cfg, *extra]
