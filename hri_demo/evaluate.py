"""Entry point of ``python -m hri_demo.evaluate`` (the code is in :mod:`hri_demo.cli.evaluate`)."""

import sys

from hri_demo.cli.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
