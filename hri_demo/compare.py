"""``python -m hri_demo.compare``: see :mod:`hri_demo.cli.compare`."""

import sys

from hri_demo.cli.compare import main

if __name__ == "__main__":
    sys.exit(main())
