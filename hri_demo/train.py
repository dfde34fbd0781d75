"""Entry point of ``python -m hri_demo.train`` (the code is in :mod:`hri_demo.training.train`)."""

import sys

from hri_demo.training.train import main

if __name__ == "__main__":
    sys.exit(main())
