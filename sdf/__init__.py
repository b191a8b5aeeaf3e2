"""The arm's SDFormat model, shipped as package data of ``diagrams.sdf``.

This folder sits at the top of the repository (``sdf/``) and is mapped into the
wheel as the subpackage ``diagrams.sdf`` by ``pyproject.toml``, so that
``importlib.resources.files("diagrams.sdf")`` finds the model both in a checkout
(editable install) and in an installed, non-editable wheel.
"""
