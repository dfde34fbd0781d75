"""``python -m hri_demo.generate_data``: see :mod:`hri_demo.cli.generate_data`."""

import sys

from hri_demo.cli.generate_data import main

if __name__ == "__main__":
    sys.exit(main())
