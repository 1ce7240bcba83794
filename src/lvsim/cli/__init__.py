"""The ``lvsim`` command line.

:mod:`lvsim.cli.main` holds the app, the shared option types and the error
mapping; each command family registers its commands on the app when its
module is imported here.
"""

from lvsim.cli import advice as _advice  # noqa: E402, F401  (advise, tolerance)
from lvsim.cli.main import app, main

__all__ = ["app", "main"]
