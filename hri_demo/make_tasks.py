"""``python -m hri_demo.make_tasks``: see :mod:`hri_demo.cli.make_tasks`."""

import sys

from hri_demo.cli.make_tasks import main

if __name__ == "__main__":
    sys.exit(main())
