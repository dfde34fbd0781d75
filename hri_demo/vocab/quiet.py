"""C code that writes to stderr past ``sys.stderr``, held back where what it says is known noise:
pybullet's build-time banner, OpenCV's note that WebM keeps no codec tag."""

from __future__ import annotations

import os
from contextlib import contextmanager


@contextmanager
def quiet_stderr():
    """File descriptor 2 sent to /dev/null (C code writes there, past ``sys.stderr``)."""
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to hold back
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
