"""Studies built on many simulations: sweeps (local and Dask), the paper's
study, rod advice from records and rod tolerances.

Subpackages and modules
    :mod:`lvsim.studies.sweep` (case tables, :func:`run_sweep`),
    :mod:`lvsim.studies.paper` (:func:`run_paper_study`),
    :mod:`lvsim.studies.advice` (:func:`advise`),
    :mod:`lvsim.studies.rod_estimate` (:func:`estimate_rods`) and
    :mod:`lvsim.studies.tolerance` (:func:`run_tolerance`).

Their main names are attributes of this package too; each loads its module on
first use (pandas, scipy.optimize and matplotlib stay unloaded until then)::

    >>> from lvsim.studies import random_cases, run_sweep   # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import Any

# name -> the module that defines or presents it
_API = {
    "OUTPUT_COLUMNS": "lvsim.studies.sweep",
    "ROD_COLUMNS": "lvsim.studies.sweep",
    "SweepResult": "lvsim.studies.sweep",
    "SweepSettings": "lvsim.studies.sweep",
    "random_cases": "lvsim.studies.sweep",
    "read_cases_csv": "lvsim.studies.sweep",
    "run_sweep": "lvsim.studies.sweep",
    "table3_cases": "lvsim.studies.sweep",
    "validate_cases": "lvsim.studies.sweep",
    "Finding": "lvsim.studies.paper",
    "PaperPlan": "lvsim.studies.paper",
    "PaperStudy": "lvsim.studies.paper",
    "compare_with_paper": "lvsim.studies.paper",
    "run_paper_study": "lvsim.studies.paper",
    "Advice": "lvsim.studies.advice",
    "AdviceSettings": "lvsim.studies.advice",
    "advise": "lvsim.studies.advice",
    "RestObservation": "lvsim.studies.rod_estimate",
    "RodEstimate": "lvsim.studies.rod_estimate",
    "estimate_rods": "lvsim.studies.rod_estimate",
    "ToleranceResult": "lvsim.studies.tolerance",
    "run_tolerance": "lvsim.studies.tolerance",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'lvsim.studies' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
