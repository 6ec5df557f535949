"""``python -m animlib.lessons.site SRC DST [--workers N]``: see :mod:`animlib.lessons.site`."""
import sys

from .build import main

sys.exit(main())
