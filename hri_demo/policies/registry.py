"""The one registry of robot policies, looped over by the CLI, the evaluation and the tests."""

from __future__ import annotations

from pathlib import Path

from hri_demo.policies.base import Policy
from hri_demo.policies.handcrafted import HandcraftedPolicy
from hri_demo.policies.reactive import ReactivePolicy
from hri_demo.policies.simple import NonePolicy, OraclePolicy, RandomPolicy

POLICIES: dict[str, type[Policy]] = {
    p.name: p for p in (OraclePolicy, HandcraftedPolicy, ReactivePolicy, RandomPolicy, NonePolicy)
}
DEFAULT_POLICY = "vilingmmt"  # the shipped learned policy (policies/vilingmmt.pt)


class UnknownPolicyError(ValueError):
    pass


def learned_policies() -> dict[str, Path]:
    """The learned policies whose checkpoint is in ``policies/`` (name -> file)."""
    from hri_demo.policies.learned import CHECKPOINTS

    return {name: path for name, path in CHECKPOINTS.items() if path.exists()}


def policy_names() -> list[str]:
    return [*POLICIES, *learned_policies()]


#: Switches of the learned policy's decision rules (``hri_demo.policies.learned.ViLingPolicy``)
#: and its whole-number options (their smallest value).
LEARNED_OPTIONS = (
    "intent_first",
    "once_per_move",
    "stem_words",
    "skip_unknown",
    "busy_agrees",
    "started_agrees",
)
#: name -> (smallest, largest or None): agree is a count of decisions, near_words and near_margin
#: percentages
LEARNED_COUNTS: dict[str, tuple[int, int | None]] = {
    "agree": (1, None),
    "near_words": (0, 100),
    "near_margin": (0, 99),
}


def in_count_range(key: str, value: int) -> bool:
    """Whether ``value`` is allowed for the learned policy's whole-number option ``key``."""
    low, high = LEARNED_COUNTS[key]
    return low <= value and (high is None or value <= high)


def count_range(key: str) -> str:
    """``key``'s allowed values in words, e.g. ``"N >= 1"`` or ``"0 <= N <= 100"``."""
    low, high = LEARNED_COUNTS[key]
    return f"N >= {low}" if high is None else f"{low} <= N <= {high}"


def _count_forms() -> str:
    return " or ".join(f"{k}=N ({count_range(k)})" for k in LEARNED_COUNTS)


def _option(part: str) -> tuple[str, bool | int]:
    key, _, value = part.partition("=")
    if key in LEARNED_OPTIONS and value in ("0", "1"):
        return key, value == "1"
    if key in LEARNED_COUNTS and value.isdigit() and in_count_range(key, int(value)):
        return key, int(value)
    raise UnknownPolicyError(
        f"policy option {part!r}: use {' or '.join(LEARNED_OPTIONS)} with =0 or =1, or"
        f" {_count_forms()}"
    )


def learned_options(text: str) -> dict[str, bool | int]:
    """``"intent_first=0+agree=2"`` -> keyword arguments of the learned policy (``+`` joins
    options: a comma separates policies in ``--policies``)."""
    return dict(_option(part) for part in filter(None, text.split("+")))


def make_policy(name: str) -> Policy:
    """A policy by name. Learned ones also take ``vilingmmt=PATH`` (another checkpoint) and
    ``vilingmmt:intent_first=0`` (decision-rule switches, see :data:`LEARNED_OPTIONS`)."""
    if name in POLICIES:
        return POLICIES[name]()
    name, _, options = name.partition(":")
    base, _, path = name.partition("=")
    checkpoint = Path(path) if path else learned_policies().get(base)
    if base in ("vilingmmt", "vilingmmt_nograph") and checkpoint is not None:
        if not checkpoint.exists():
            raise UnknownPolicyError(f"policy {base!r}: checkpoint {checkpoint} does not exist")
        from hri_demo.cli.errors import reason
        from hri_demo.data.word_neighbours import EmbeddingMissingError
        from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS
        from hri_demo.policies.learned import ViLingPolicy

        settings = learned_options(options)
        try:
            return ViLingPolicy(checkpoint, **settings)
        except EmbeddingMissingError as err:
            raise UnknownPolicyError(f"policy {base!r}: {err}") from None
        except CHECKPOINT_ERRORS as err:
            raise UnknownPolicyError(
                f"policy {base!r}: {checkpoint} is not a readable ViLing-MMT checkpoint"
                f" ({reason(err)})"
            ) from None
    hint = (
        " (learned policies need their checkpoint in policies/)"
        if base.startswith("viling")
        else ""
    )
    raise UnknownPolicyError(f"unknown policy {name!r} (known: {', '.join(policy_names())}){hint}")
