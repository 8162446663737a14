"""``python -m fbdsl``: the same entry point as the ``fbdsl`` console script."""

import sys

from fbdsl.cli import main

sys.exit(main())
