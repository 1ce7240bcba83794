"""Writing and resuming a sweep's output folder: atomic writes, the ``sweep.json``
manifest checked on resume, and the Parquet parts (one per finished chunk)."""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path
from typing import Any

import pandas as pd

from lvsim.errors import SweepError
from lvsim.model.params import Vehicle
from lvsim.studies.sweep.case import SweepSettings

_PARTS = "parts"
_MANIFEST = "sweep.json"
#: What a sweep writes into its output folder (the lvsim output manifest lists these).
SWEEP_OUTPUTS = ("cases.parquet", "correlation.json", _MANIFEST, _PARTS)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # disk full, no permission: no stray file, the file's name
        tmp.unlink(missing_ok=True)
        if exc.filename is None or Path(os.fsdecode(exc.filename)) == tmp:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    except BaseException:  # interrupted: no stray temporary file
        tmp.unlink(missing_ok=True)
        raise


def _atomic_write_parquet(path: Path, table: pd.DataFrame) -> None:
    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    _atomic_write_bytes(path, buf.getvalue())


def _atomic_write_json(path: Path, data: Any) -> None:
    _atomic_write_bytes(path, (json.dumps(data, indent=2) + "\n").encode("utf-8"))


def _cases_digest(cases: pd.DataFrame) -> str:
    h = hashlib.sha256()
    h.update(json.dumps([str(c) for c in cases.columns]).encode())
    h.update(json.dumps([str(t) for t in cases.dtypes]).encode())
    h.update(pd.util.hash_pandas_object(cases, index=False).to_numpy().tobytes())
    return h.hexdigest()


def _manifest(cases: pd.DataFrame, vehicle: Vehicle, settings: SweepSettings) -> dict[str, Any]:
    from lvsim._version import __version__

    return {
        "lvsim_version": __version__,
        "n_cases": len(cases),
        "cases_sha256": _cases_digest(cases),
        "vehicle_name": vehicle.name,
        "vehicle": vehicle.to_dict(),
        "settings": settings.to_dict(),
    }


def _part_name(first_row: int, n: int) -> str:
    return f"part-{first_row:08d}-{n:05d}.parquet"


def _prepare_out(
    out: Path, manifest: dict[str, Any], resume: bool, overwrite: bool
) -> dict[Any, pd.DataFrame]:
    """Make the folder ready; return the finished parts (``name -> table``) to keep."""
    parts_dir = out / _PARTS
    out.mkdir(parents=True, exist_ok=True)
    old_manifest = out / _MANIFEST
    has_old = old_manifest.exists() or (parts_dir.exists() and any(parts_dir.iterdir()))
    if has_old and not (resume or overwrite):
        raise SweepError(
            f"{out} already holds a sweep; pass --resume to continue it, --overwrite to "
            "start it again, or choose another --out"
        )
    if has_old and overwrite and not resume:
        for p in parts_dir.glob("*") if parts_dir.exists() else []:
            p.unlink()
        for name in ("cases.parquet", "correlation.json", _MANIFEST):
            (out / name).unlink(missing_ok=True)
    parts_dir.mkdir(exist_ok=True)
    kept: dict[Any, pd.DataFrame] = {}
    if resume and has_old and not old_manifest.exists():
        raise SweepError(f"--resume: {out} has sweep parts but no {_MANIFEST}; use --overwrite")
    if resume and old_manifest.exists():
        try:
            previous = json.loads(old_manifest.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise SweepError(f"{old_manifest}: unreadable ({exc}); use --overwrite") from None
        for key, what in (
            ("cases_sha256", "case table"),
            ("vehicle", "vehicle"),
            ("settings", "settings (peak force, loading rate, duration, end window, solver)"),
            ("lvsim_version", "lvsim version"),
        ):
            if previous.get(key) != manifest[key]:
                raise SweepError(
                    f"--resume: the sweep in {out} was made with another {what}; rerun it "
                    "with the same inputs, or use --overwrite"
                )
    for tmp in parts_dir.glob(".*.tmp"):
        tmp.unlink(missing_ok=True)
    if resume:
        for part in sorted(parts_dir.glob("part-*.parquet")):
            try:
                kept[part.name] = pd.read_parquet(part)
            except Exception:  # a damaged part is recomputed
                part.unlink(missing_ok=True)
    _atomic_write_json(out / _MANIFEST, manifest)
    return kept
