"""The ``icarus`` command (click + rich): ``icarus_lang.cli:main``, also ``python -m icarus_lang``.

Each module adds its commands to the group :data:`main` of ``app.py``.
"""

from . import drive, experiments, lsp, plans, train  # noqa: F401  (importing them adds their commands to main)
from .app import main

__all__ = ["main"]
