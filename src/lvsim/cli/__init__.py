"""The ``lvsim`` command line.

:mod:`lvsim.cli.main` holds the app, the error mapping and the exit codes,
:mod:`lvsim.cli.options` the shared option types and their checks,
:mod:`lvsim.cli.results` the writing and printing of one run's results; each
command family registers its commands on the app when its module is imported
here.
"""

# the import order is the order of the commands in `lvsim --help`
# isort: off
from lvsim.cli import run as _run  # noqa: F401  (run, vehicle, params)
from lvsim.cli import sweep as _sweep  # noqa: F401  (sweep, paper)
from lvsim.cli import fmu as _fmu  # noqa: F401  (fmu)
from lvsim.cli import measured as _measured  # noqa: F401  (analyze, synth, fit)
from lvsim.cli import track as _track  # noqa: F401  (curve, twist)
from lvsim.cli import advice as _advice  # noqa: F401  (advise, tolerance)

# isort: on
from lvsim.cli.main import app, main

__all__ = ["app", "main"]
