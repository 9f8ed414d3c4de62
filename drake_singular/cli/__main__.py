"""``python -m drake_singular.cli``: the same entry point as the ``drake-singular`` script."""

import sys

from drake_singular.cli import main

sys.exit(main())
