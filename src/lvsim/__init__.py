"""lvsim: railway vehicle air suspensions with leveling valves.

Pipeline: vehicle parameters -> scenario -> simulate -> Result.

    >>> import lvsim
    >>> result = lvsim.simulate(lvsim.Vehicle.default(),
    ...                         lvsim.LateralLoadTest(peak_force=20e3),
    ...                         rods_mm=(4.9, 0, 0, 4.9))   # doctest: +SKIP
    >>> result.summary()["variation_pa"]                     # doctest: +SKIP
"""

__version__ = "0.2.0"

from lvsim.params import Vehicle, VehicleError  # noqa: E402
from lvsim.results import Result  # noqa: E402
from lvsim.scenarios import ForcePattern, LateralLoadTest, ScenarioError  # noqa: E402
from lvsim.simulation import SimulationError, SolverOptions, simulate  # noqa: E402
from lvsim.track import CurvePassage, SpeedProfile, Track, TwistTest  # noqa: E402

__all__ = [
    "CurvePassage",
    "ForcePattern",
    "LateralLoadTest",
    "Result",
    "ScenarioError",
    "SimulationError",
    "SolverOptions",
    "SpeedProfile",
    "Track",
    "TwistTest",
    "Vehicle",
    "VehicleError",
    "__version__",
    "simulate",
]
