"""``python -m hri_demo.evaluate``: see :mod:`hri_demo.cli.evaluate`."""

import sys

from hri_demo.cli.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
