"""lvsim's air suspension as an FMI 2.0 co-simulation FMU for multibody codes.

>>> from lvsim.fmu import build_fmu
>>> build_fmu("lvsim_suspension.fmu", rods_mm=(4.9, 0, 0, 4.9))   # doctest: +SKIP

The FMU wraps :class:`lvsim.model.corner.CornerModel` (the four air-spring corners
driven by prescribed heights) with pythonfmu; see docs/fmu.md for the interface,
the conventions and what the host needs.
"""

from lvsim.fmu.builder import FmuBuildError, build_fmu, variable_units

__all__ = ["FmuBuildError", "build_fmu", "variable_units"]
