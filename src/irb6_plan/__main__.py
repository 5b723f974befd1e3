"""``python -m irb6_plan``: the command line, as ``irb6-plan`` (see :mod:`irb6_plan.cli`)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
