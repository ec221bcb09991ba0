"""``python -m auvbench.experiments.cli``: the ``auvbench`` command line."""

import sys

from auvbench.experiments.cli import main

sys.exit(main())
