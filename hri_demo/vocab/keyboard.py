"""The QWERTY keyboard's neighbouring keys: which letter a slip of the finger turns into which.

Shared by the speech noise the harness applies (``hri_demo.scoring.noise``) and the learned
policy's reading of a typed request (``hri_demo.model.speech.typing_slip_of``).
"""

from __future__ import annotations

ROWS = ("qwertyuiop", "asdfghjkl", "zxcvbnm")


def _keyboard_neighbours() -> dict[str, str]:
    """Each letter's neighbours on a QWERTY keyboard: left and right in its row, and the keys
    touching it in the rows above and below (a row is offset half a key to the right)."""
    out = {}
    for r, row in enumerate(ROWS):
        for i, ch in enumerate(row):
            near = [row[j] for j in (i - 1, i + 1) if 0 <= j < len(row)]
            if r > 0:  # the row above: keys i and i + 1
                near += [ROWS[r - 1][j] for j in (i, i + 1) if j < len(ROWS[r - 1])]
            if r < len(ROWS) - 1:  # the row below: keys i - 1 and i
                near += [ROWS[r + 1][j] for j in (i - 1, i) if 0 <= j < len(ROWS[r + 1])]
            out[ch] = "".join(sorted(set(near)))
    return out


#: letter -> its QWERTY neighbours ("s" -> "adewxz").
KEYBOARD_NEIGHBOURS: dict[str, str] = _keyboard_neighbours()
