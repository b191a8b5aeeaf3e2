"""The ``redundant-arm`` command line (:mod:`diagrams.cli.main`)."""
