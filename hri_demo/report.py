"""``python -m hri_demo.report``: see :mod:`hri_demo.cli.report`."""

import sys

from hri_demo.cli.report import main

if __name__ == "__main__":
    sys.exit(main())
