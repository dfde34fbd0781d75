"""``python -m hri_demo.breakdown``: see :mod:`hri_demo.cli.breakdown`."""

import sys

from hri_demo.cli.breakdown import main

if __name__ == "__main__":
    sys.exit(main())
