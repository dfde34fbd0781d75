"""The robot's skill vocabulary: no action, or ``move(object, destination)``.

Action ids index :data:`ACTIONS`: 0 is no action, then every (object, destination) pair of the
catalogue in sorted order. The list is built from the catalogue, so a new object URDF extends it.
"""

from __future__ import annotations

from dataclasses import dataclass

from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS


@dataclass(frozen=True)
class Move:
    """Pick ``object`` up wherever it is and put it down at the place ``destination``."""

    object: str
    destination: str

    def __str__(self) -> str:
        return f"move({self.object}, {self.destination})"


ACTIONS: tuple[Move | None, ...] = (None,) + tuple(
    Move(o, d) for o in OBJECTS for d in DESTINATIONS
)
_INDEX = {a: i for i, a in enumerate(ACTIONS)}


def encode(move: Move | None) -> int:
    """Action id of a move (0 for None); ValueError for a move outside the vocabulary."""
    try:
        return _INDEX[move]
    except KeyError:
        raise ValueError(f"{move} is not in the skill vocabulary") from None


def decode(action: int) -> Move | None:
    return ACTIONS[int(action)]
