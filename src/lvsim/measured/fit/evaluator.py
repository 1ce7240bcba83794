"""Residuals of many parameter sets over all targets, in worker processes
(:class:`Evaluator`)."""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

import numpy as np

from lvsim.measured.fit.options import FitOptions
from lvsim.measured.fit.residuals import FAILED_RESIDUAL, block_size, residual_block
from lvsim.measured.fit.targets import FitTarget
from lvsim.model.vehicle.params import Vehicle, VehicleError
from lvsim.output.simulation import simulate
from lvsim.scenarios.lateral_test import LateralLoadTest

_WORKER: dict[str, Any] = {}


def _worker_init(vehicle_data: dict, targets: list[FitTarget], options: FitOptions) -> None:
    _WORKER["vehicle"] = Vehicle.from_dict(vehicle_data)
    _WORKER["targets"] = targets
    _WORKER["options"] = options
    # load the compiled model now (numba cache), not during the first evaluation
    simulate(_WORKER["vehicle"], LateralLoadTest(duration=1.0, end_window=1.0))


def _worker_eval(task: tuple[dict[str, float], int, str]) -> tuple[np.ndarray, str]:
    values, k, stage = task
    target, options = _WORKER["targets"][k], _WORKER["options"]
    try:
        veh = _WORKER["vehicle"].with_values(values)
    except VehicleError as exc:
        return np.full(block_size(target, options, stage), FAILED_RESIDUAL), str(exc)
    return residual_block(veh, target, options, stage)


class Evaluator:
    """Residuals of parameter sets over all targets, in worker processes.

    Parameters
    ----------
    vehicle : Vehicle
        Base vehicle; the fitted values replace its fields.
    targets : list of FitTarget
    options : FitOptions
    workers : int
        Worker processes; 1 evaluates in this process.

    Notes
    -----
    Use as a context manager; :meth:`evaluate` takes a list of parameter
    dicts (dotted name -> value) and returns one residual vector each.
    """

    def __init__(
        self, vehicle: Vehicle, targets: list[FitTarget], options: FitOptions, workers: int
    ) -> None:
        self.vehicle = vehicle
        self.targets = targets
        self.options = options
        self.workers = workers
        self.runs = 0
        self.failed_runs = 0
        self.first_failure = ""
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> Evaluator:
        if self.workers > 1:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=get_context("spawn"),
                initializer=_worker_init,
                initargs=(self.vehicle.to_dict(), self.targets, self.options),
            )
        else:
            _worker_init(self.vehicle.to_dict(), self.targets, self.options)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def evaluate(
        self,
        points: Sequence[dict[str, float]],
        stage: str = "all",
        subset: Sequence[int] | None = None,
    ) -> list[np.ndarray]:
        """One residual vector per point over the targets (or the targets ``subset``,
        by index, in that order)."""
        which = range(len(self.targets)) if subset is None else list(subset)
        tasks = [(dict(v), k, stage) for v in points for k in which]
        if self._pool is not None:
            results = list(self._pool.map(_worker_eval, tasks))
        else:
            results = [_worker_eval(t) for t in tasks]
        self.runs += len(results)
        failures = [msg for _, msg in results if msg]
        self.failed_runs += len(failures)
        if failures and not self.first_failure:
            self.first_failure = failures[0]
        nt = len(which)
        return [
            np.concatenate([r for r, _ in results[i * nt : (i + 1) * nt]])
            for i in range(len(points))
        ]
