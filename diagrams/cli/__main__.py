"""``python -m diagrams.cli``: the ``redundant-arm`` command."""

from diagrams.cli import run

run()
