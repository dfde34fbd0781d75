"""The learned policy's options as ``--policy`` spells them (``vilingmmt:agree=2``)."""

from __future__ import annotations

from hri_demo.vocab.errors import HriError

#: The learned policies, by name: ViLing-MMT and its ablation without the relation graph (each
#: ships as ``policies/NAME.pt``, :data:`hri_demo.policies.learned.CHECKPOINTS`).
LEARNED_NAMES = ("vilingmmt", "vilingmmt_nograph")


class UnknownPolicyError(HriError, ValueError):
    pass


#: Switches of the learned policy's decision rules (``hri_demo.policies.learned.ViLingPolicy``)
#: and its whole-number options (their smallest value).
LEARNED_OPTIONS = (
    "intent_first",
    "once_per_move",
    "stem_words",
    "busy_agrees",
    "clean_speech",
    "typo_words",
    "old_words",
    "intent_moves",
    "requests_first",
)
#: name -> (smallest, largest or None): agree is a count of decisions, near_words a percentage
LEARNED_COUNTS: dict[str, tuple[int, int | None]] = {
    "agree": (1, None),
    "near_words": (0, 100),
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
