"""``lvsim fmu``: build the FMI 2.0 co-simulation FMU (docs/fmu.md).

Registered into :data:`lvsim.cli.main.app` when :mod:`lvsim.cli` is imported.
"""

from __future__ import annotations

from typing import Annotated

import typer

from lvsim.cli.main import EXIT_FAILED, _fail, app, handle_errors
from lvsim.cli.options import OverwriteFileOpt, RodsOpt, VehicleOpt, load_vehicle, parse_rods
from lvsim.errors import InputError
from lvsim.output.files import OutputFile, output_path


@app.command("fmu")
@handle_errors
def fmu_cmd(
    out: Annotated[
        str, typer.Option("--out", help="FMU file to write (.fmu)")
    ] = "lvsim_suspension.fmu",
    vehicle: VehicleOpt = None,
    rods: RodsOpt = "0,0,0,0",
    overwrite: OverwriteFileOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Build an FMI 2.0 co-simulation FMU of the four air-spring corners (docs/fmu.md).

    An existing --out file is kept unless --overwrite is given.
    """
    rods_mm = parse_rods(rods)
    if output_path(out).suffix.lower() != ".fmu":
        raise InputError(f"--out {out}: the FMU file name must end in .fmu")
    veh = load_vehicle(vehicle)
    target = OutputFile(out, overwrite=overwrite)
    from lvsim.fmu import FmuBuildError, build_fmu

    try:
        with target.staging() as tmp:
            build_fmu(tmp, veh, rods_mm)
        path = target.path
    except FmuBuildError as exc:
        _fail(str(exc), EXIT_FAILED)
    if not quiet:
        typer.echo(
            f"written: {path} (FMI 2.0 co-simulation; vehicle {veh.name!r}, rods {list(rods_mm)} "
            "mm; the host needs Python with lvsim installed)"
        )
