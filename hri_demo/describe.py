"""``python -m hri_demo.describe``: see :mod:`hri_demo.cli.describe`."""

import sys

from hri_demo.cli.describe import main

if __name__ == "__main__":
    sys.exit(main())
