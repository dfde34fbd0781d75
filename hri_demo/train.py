"""``python -m hri_demo.train``: see :mod:`hri_demo.cli.train`."""

import sys

from hri_demo.cli.train import main

if __name__ == "__main__":
    sys.exit(main())
