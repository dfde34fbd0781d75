"""Entry point of ``python -m hri_demo.run`` (the code is in :mod:`hri_demo.cli.run`)."""

import sys

from hri_demo.cli.run import main

if __name__ == "__main__":
    sys.exit(main())
