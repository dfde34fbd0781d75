"""Entry point of ``python -m hri_demo.breakdown`` (code: :mod:`hri_demo.cli.breakdown`)."""

import sys

from hri_demo.cli.breakdown import main

if __name__ == "__main__":
    sys.exit(main())
