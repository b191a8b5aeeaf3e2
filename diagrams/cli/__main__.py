"""``python -m diagrams.cli``: the ``redundant-arm`` command."""

from diagrams.cli.main import run

run()
