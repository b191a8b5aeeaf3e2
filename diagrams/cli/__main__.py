"""``python -m diagrams.cli``: the ``redundant-arm`` command."""

import sys

from diagrams.cli import main

sys.exit(main())
