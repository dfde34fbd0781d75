"""The one registry of robot policies, looped over by the CLI, the evaluation and the tests."""

from __future__ import annotations

from hri_demo.policies.base import Policy
from hri_demo.policies.handcrafted import HandcraftedPolicy
from hri_demo.policies.reactive import ReactivePolicy
from hri_demo.policies.simple import NonePolicy, OraclePolicy, RandomPolicy

POLICIES: dict[str, type[Policy]] = {
    p.name: p for p in (OraclePolicy, HandcraftedPolicy, ReactivePolicy, RandomPolicy, NonePolicy)
}
DEFAULT_POLICY = "oracle"  # until the learned policy ships


class UnknownPolicyError(ValueError):
    pass


def make_policy(name: str) -> Policy:
    try:
        return POLICIES[name]()
    except KeyError:
        known = ", ".join(POLICIES)
        raise UnknownPolicyError(f"unknown policy {name!r} (known: {known})") from None
