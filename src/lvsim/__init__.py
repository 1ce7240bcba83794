"""lvsim: railway vehicle air suspensions with leveling valves.

Pipeline: vehicle parameters -> scenario -> simulate -> Result.

    >>> import lvsim
    >>> result = lvsim.simulate(lvsim.Vehicle.default(),
    ...                         lvsim.LateralLoadTest(peak_force=20e3),
    ...                         rods_mm=(4.9, 0, 0, 4.9))   # doctest: +SKIP
    >>> result.summary()["variation_pa"]                     # doctest: +SKIP
"""

__version__ = "0.2.0"

from lvsim.advice import Advice, AdviceError, AdviceSettings, advise  # noqa: E402
from lvsim.params import Vehicle, VehicleError  # noqa: E402
from lvsim.results import Result  # noqa: E402
from lvsim.rod_estimate import RestObservation, RodEstimate, estimate_rods  # noqa: E402
from lvsim.scenarios import ForcePattern, LateralLoadTest, ScenarioError  # noqa: E402
from lvsim.simulation import SimulationError, SolverOptions, simulate  # noqa: E402
from lvsim.tolerance import ToleranceResult, run_tolerance  # noqa: E402
from lvsim.track import CurvePassage, SpeedProfile, Track, TwistTest  # noqa: E402

__all__ = [
    "Advice",
    "AdviceError",
    "AdviceSettings",
    "CurvePassage",
    "ForcePattern",
    "LateralLoadTest",
    "RestObservation",
    "Result",
    "RodEstimate",
    "ScenarioError",
    "SimulationError",
    "SolverOptions",
    "SpeedProfile",
    "Track",
    "ToleranceResult",
    "TwistTest",
    "Vehicle",
    "VehicleError",
    "__version__",
    "advise",
    "estimate_rods",
    "run_tolerance",
    "simulate",
]
