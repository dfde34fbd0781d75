"""``python -m hri_demo.play``: see :mod:`hri_demo.cli.play`."""

import sys

from hri_demo.cli.play import main

if __name__ == "__main__":
    sys.exit(main())
