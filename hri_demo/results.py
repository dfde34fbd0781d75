"""``python -m hri_demo.results``: see :mod:`hri_demo.cli.results`."""

import sys

from hri_demo.cli.results import main

if __name__ == "__main__":
    sys.exit(main())
