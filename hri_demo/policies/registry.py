"""The one registry of robot policies, looped over by the CLI, the evaluation and the tests."""

from __future__ import annotations

from pathlib import Path

from hri_demo.model.vilingmmt import CHECKPOINT_ERRORS
from hri_demo.model.word_neighbours import EmbeddingMissingError
from hri_demo.policies.base import Policy
from hri_demo.policies.handcrafted import HandcraftedPolicy
from hri_demo.policies.learned import CHECKPOINTS, ViLingPolicy
from hri_demo.policies.options import LEARNED_NAMES, UnknownPolicyError, learned_options
from hri_demo.policies.reactive import ReactivePolicy
from hri_demo.policies.simple import NonePolicy, OraclePolicy, RandomPolicy
from hri_demo.vocab.errors import reason

POLICIES: dict[str, type[Policy]] = {
    p.name: p for p in (OraclePolicy, HandcraftedPolicy, ReactivePolicy, RandomPolicy, NonePolicy)
}
DEFAULT_POLICY = "vilingmmt"  # the shipped learned policy (policies/vilingmmt.pt)


def learned_policies() -> dict[str, Path]:
    """The learned policies whose checkpoint is in ``policies/`` (name -> file)."""
    return {name: path for name, path in CHECKPOINTS.items() if path.exists()}


def policy_names() -> list[str]:
    return [*POLICIES, *learned_policies()]


def checkpoint_of(name: str) -> Path | None:
    """The checkpoint a learned policy's name loads (``vilingmmt=PATH:options`` -> PATH; a
    shipped name -> its file in ``policies/``), None for the others."""
    base, _, path = name.partition(":")[0].partition("=")
    return Path(path) if path else learned_policies().get(base)


def make_policy(name: str) -> Policy:
    """A policy by name. Learned ones also take ``vilingmmt=PATH`` (another checkpoint) and
    ``vilingmmt:intent_first=0`` (decision-rule switches, see :data:`LEARNED_OPTIONS`)."""
    if name in POLICIES:
        return POLICIES[name]()
    checkpoint = checkpoint_of(name)
    name, _, options = name.partition(":")
    base = name.partition("=")[0]
    if base in LEARNED_NAMES and checkpoint is not None:
        if not checkpoint.exists():
            raise UnknownPolicyError(f"policy {base!r}: checkpoint {checkpoint} does not exist")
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
