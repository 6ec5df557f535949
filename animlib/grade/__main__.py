"""``python -m animlib.grade SUBMISSIONS OUT``: see :mod:`animlib.grade.cli`."""
import sys

from animlib.grade.cli import main

if __name__ == "__main__":
    sys.exit(main())
