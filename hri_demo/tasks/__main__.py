"""``python -m hri_demo.tasks``: see :mod:`hri_demo.cli.tasks`."""

import sys

from hri_demo.cli.tasks import main

if __name__ == "__main__":
    sys.exit(main())
