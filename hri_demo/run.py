"""``python -m hri_demo.run``: see :mod:`hri_demo.cli.run`."""

import sys

from hri_demo.cli.run import main

if __name__ == "__main__":
    sys.exit(main())
