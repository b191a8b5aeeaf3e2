"""Sweep specs shipped with the package (``redundant-arm sweep NAME``); see :mod:`diagrams.studies.sweeps`."""
