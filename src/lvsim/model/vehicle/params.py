"""Vehicle parameters: typed, validated, SI units (docs/model.md section 8).

A :class:`Vehicle` groups one section per physical part
(:mod:`lvsim.model.vehicle.parts`). Every field carries its unit in its
description and its allowed range in its constraints; unknown keys, non-finite
numbers and values out of range are rejected when the vehicle is built, with
the field's dotted name and the offending value in the message. The ranges
are physical plausibility ranges with their sources
(:mod:`lvsim.model.vehicle.plausibility`), and the fields together pass the derived
checks there (static spring pressure below the main tank, heights positive,
dead zone within reach); a switch takes only true or false, a number only a
number.

A vehicle records where its values came from (:attr:`Vehicle.source`,
:attr:`Vehicle.label`): a built-in vehicle, a built-in base with the fields
changed from it, or a file.

The built-in default vehicle (:meth:`Vehicle.default`) is an *assumed* one:
the seed paper's Tables 1 and 2 are not available, so docs/model.md section 8 fills
them in. Every value is configurable.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from lvsim.errors import VehicleError
from lvsim.limits import MAX_VEHICLE_FILE_BYTES, read_regular_bytes
from lvsim.model.vehicle import plausibility
from lvsim.model.vehicle.parts import (
    SECTIONS,
    AirSpring,
    AntiRollBar,
    BodyTorsion,
    Bogie,
    CarBody,
    DifferentialPressureValve,
    EmergencySpring,
    LateralDamper,
    LateralStopper,
    LevelingValve,
    Pneumatics,
    ProportionalValve,
    ShearSpring,
    SubTank,
    TractionLink,
    WheelLoadLimits,
    reject_non_numbers,
)
from lvsim.text import printable

__all__ = [
    "BUILTIN_VEHICLES",
    "Vehicle",
    "VehicleError",
]


BUILTIN_VEHICLES: dict[str, str] = {
    "default": "the car as built: bogie frames on their primary springs and dampers, "
    "a laminar resistance in each sub-tank connection, lateral dampers, traction links",
    "seed": "the paper's model exactly: frames fixed, the pure nozzle orifice, no lateral "
    "dampers, no traction links",
}


class Vehicle(BaseModel):
    """All data of one car: car body, air springs, sub tanks, pneumatics, LVs, stoppers.

    Build it from keyword sections, from a TOML file (:meth:`from_toml`) or as
    the default (:meth:`default`). Change values with :meth:`with_values`,
    which takes dotted names such as ``"leveling_valve.inlet_area"``.
    """

    model_config = ConfigDict(
        extra="forbid", frozen=True, allow_inf_nan=False, validate_default=True
    )

    def __init__(self, **data: Any) -> None:
        """Build a vehicle from keyword sections; wrong types or values raise
        :class:`lvsim.errors.VehicleError` with the message of a vehicle file."""
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise VehicleError(_describe(exc, data)) from None

    name: str = Field("default (the car as built)", description="label")
    gravity: float = Field(9.80665, **plausibility.field_bounds("gravity"), description="g [m/s^2]")
    car_body: CarBody = CarBody()
    air_spring: AirSpring = AirSpring()
    sub_tank: SubTank = SubTank()
    pneumatics: Pneumatics = Pneumatics()
    leveling_valve: LevelingValve = LevelingValve()
    shear_spring: ShearSpring = ShearSpring()
    lateral_stopper: LateralStopper = LateralStopper()
    bogie: Bogie = Bogie()
    wheel_load_limits: WheelLoadLimits = WheelLoadLimits()
    differential_pressure_valve: DifferentialPressureValve = DifferentialPressureValve()
    anti_roll_bar: AntiRollBar = AntiRollBar()
    lateral_damper: LateralDamper = LateralDamper()
    traction_link: TractionLink = TractionLink()
    body_torsion: BodyTorsion = BodyTorsion()
    proportional_valve: ProportionalValve = ProportionalValve()
    emergency_spring: EmergencySpring = EmergencySpring()

    @field_validator("gravity", mode="before")
    @classmethod
    def _gravity_is_a_number(cls, value: Any, info: ValidationInfo) -> Any:
        return reject_non_numbers(cls, value, info.field_name)

    # where the values came from (not a field: equal values are equal vehicles)
    _base: str | None = PrivateAttr(None)
    _file: str | None = PrivateAttr(None)
    # the flat values (:func:`_flat`) and the field values they were taken from: the
    # summary of every run asks for the provenance, and model_dump costs ~0.5 ms; a
    # copy with other fields (model_copy(update=...)) carries the private attributes
    # along, so the cache is used only while the fields are the same
    _flat_values: tuple[tuple[Any, ...], dict[str, Any]] | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _check_consistency(self) -> Vehicle:
        plausibility.check_derived(self)
        return self

    def __eq__(self, other: object) -> bool:
        """Equal values are equal vehicles, wherever they came from."""
        if not isinstance(other, BaseModel):
            return NotImplemented
        return type(other) is type(self) and self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash((type(self), *self.__dict__.values()))

    # -- provenance -----------------------------------------------------------------
    def _provenance(self, base: str | None, file: str | None) -> Vehicle:
        self._base = base
        self._file = file
        return self

    @property
    def base(self) -> str:
        """The built-in vehicle (``default`` or ``seed``) this one's values are based on:
        the one named as ``base``, else the one it differs from in fewest values."""
        if self._base is not None:
            return self._base
        counts = {key: len(_changed(self, _builtin_values(key))) for key in BUILTIN_VEHICLES}
        return min(counts, key=lambda key: (counts[key], key != "default"))

    @property
    def source_file(self) -> str | None:
        """The vehicle file the values were read from, if any."""
        return self._file

    def changed_fields(self) -> tuple[str, ...]:
        """Dotted names of the parameters whose values differ from :attr:`base`
        (the name not counted)."""
        return _changed(self, _builtin_values(self.base))

    @property
    def source(self) -> str:
        """Where the values came from, in words, e.g. ``"built-in seed (the paper's
        model) with 2 changed values: bogie.primary_damping, sub_tank.volume"`` or
        ``"file car.toml: built-in default (the car as built), unchanged"``."""
        base = self.base
        text = f"built-in {base} ({_BASE_WORDS[base]})"
        changed = self.changed_fields()
        if changed:
            text += " " + _changed_words(changed)
        elif self._file is not None:
            text += ", unchanged"
        if self._file is not None:
            text = f"file {self._file}: {text}"
        return text

    @property
    def label(self) -> str:
        """The vehicle's name with its provenance where the name alone would mislead:
        the name of an unchanged built-in vehicle; the built-in name plus the
        changed fields (``"seed (the paper's model) with 2 changed values:
        ..."``); a user's own name plus :attr:`source`. Raw text: escape it with
        :func:`lvsim.text.printable` before printing."""
        base = self.base
        changed = self.changed_fields()
        if self.name == _builtin_values(base)["name"]:
            if not changed and self._file is None:
                return self.name
            text = self.name + (" " + _changed_words(changed) if changed else "")
            return text + (f" (file {self._file})" if self._file is not None else "")
        return f"{self.name} ({self.source})"

    # -- construction -------------------------------------------------------------
    @classmethod
    def default(cls) -> Vehicle:
        """The built-in vehicle ``default``: the car as built (docs/model.md section 13).

        The seed's assumed car (docs/model.md section 8) with bogie frames on their
        primary springs, a laminar resistance in each sub-tank connection,
        lateral dampers and a traction link per bogie.
        """
        return cls()._provenance("default", None)

    @classmethod
    def seed(cls) -> Vehicle:
        """The built-in vehicle ``seed``: the paper's model exactly (docs/model.md sections 1-8).

        Frames fixed to the track, the pure nozzle orifice to the sub tank, no
        lateral dampers, no traction links; every other value as in :meth:`default`.
        """
        data = cls().model_dump()
        data["name"] = "seed (the paper's model)"
        data["bogie"]["frames_on_primary"] = False
        data["sub_tank"]["laminar_resistance"] = 0.0
        data["lateral_damper"]["damping"] = 0.0
        data["traction_link"]["stiffness"] = 0.0
        data["traction_link"]["damping"] = 0.0
        return cls.model_validate(data)._provenance("seed", None)

    @classmethod
    def builtin(cls, name: str) -> Vehicle:
        """A built-in vehicle by name (:data:`BUILTIN_VEHICLES`)."""
        key = str(name).strip().lower()
        if key not in BUILTIN_VEHICLES:
            raise VehicleError(
                f"unknown built-in vehicle {_short(name)}; built-in: " + ", ".join(BUILTIN_VEHICLES)
            )
        return cls.seed() if key == "seed" else cls.default()

    @classmethod
    def load(cls, name_or_path: str | Path | None) -> Vehicle:
        """A built-in vehicle by name, or a vehicle TOML file; ``None`` gives ``default``.

        A name without a path separator and without the ``.toml`` suffix is taken
        as a built-in name (``default``, ``seed``).
        """
        if name_or_path is None:
            return cls.default()
        text = str(name_or_path)
        if text.strip().lower() in BUILTIN_VEHICLES:
            return cls.builtin(text)
        path = Path(text)
        if path.suffix.lower() != ".toml" and not os.path.lexists(path):
            raise VehicleError(
                f"vehicle {_short(text)} is neither a built-in vehicle ("
                + ", ".join(BUILTIN_VEHICLES)
                + ") nor a .toml file"
            )
        return cls.from_toml(path)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Vehicle:
        """Build and validate from a nested mapping; raise :class:`VehicleError`.

        An optional top-level key ``base`` (``"default"`` or ``"seed"``) names the
        built-in vehicle whose values fill the keys the mapping leaves out;
        without it they come from ``default``.
        """
        if not isinstance(data, dict):
            raise VehicleError(
                f"vehicle data must be a mapping of sections, not {type(data).__name__}"
            )
        data = dict(data)
        base = data.pop("base", None)
        base_key = None
        if base is not None:
            if not isinstance(base, str) or base.strip().lower() not in BUILTIN_VEHICLES:
                raise VehicleError(
                    f"base = {_short(base)}: must name a built-in vehicle ("
                    + ", ".join(BUILTIN_VEHICLES)
                    + ")"
                )
            base_key = base.strip().lower()
            merged = cls.builtin(base).model_dump()
            for key, value in data.items():
                if isinstance(value, dict) and isinstance(merged.get(key), dict):
                    merged[key] = {**merged[key], **value}
                else:
                    merged[key] = value
            data = merged
        try:
            return cls.model_validate(data)._provenance(base_key, None)
        except ValidationError as exc:
            raise VehicleError(_describe(exc, data)) from None

    @classmethod
    def from_toml(cls, path: str | Path) -> Vehicle:
        """Read a vehicle from a TOML file (missing keys take the default, or ``base``).

        The file must be a regular file (a FIFO, device or directory is refused
        without being opened for reading) of at most
        :data:`lvsim.limits.MAX_VEHICLE_FILE_BYTES`, UTF-8 text (a leading byte
        order mark is accepted) in TOML with strict types.
        """
        path = Path(path)
        shown = printable(str(path))
        raw = read_regular_bytes(path, "vehicle file", VehicleError, MAX_VEHICLE_FILE_BYTES)
        try:
            data = tomllib.loads(raw.decode("utf-8-sig"))
        except UnicodeDecodeError:
            raise VehicleError(f"vehicle file {shown} is not UTF-8 text") from None
        except tomllib.TOMLDecodeError as exc:
            raise VehicleError(f"vehicle file {shown} is not valid TOML: {exc}") from None
        except RecursionError:
            raise VehicleError(
                f"vehicle file {shown}: arrays or tables nested too deeply to read"
            ) from None
        try:
            vehicle = cls.from_dict(data)
        except VehicleError as exc:
            raise VehicleError(f"{shown}: {exc}") from None
        return vehicle._provenance(vehicle._base, str(path))

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump()

    def to_toml(self, path: str | Path | None = None) -> str:
        """TOML text of this vehicle, with units as comments; written to ``path`` if given."""
        lines = [
            "# lvsim vehicle file. SI units; each value's unit is in its comment.",
            f"name = {tomli_w.dumps({'n': self.name})[4:].strip()}",
            f"gravity = {self.gravity!r}  # g [m/s^2]",
        ]
        for section, model in SECTIONS.items():
            lines.append("")
            lines.append(f"[{section}]")
            values = getattr(self, section)
            for field_name, info in model.model_fields.items():
                value = getattr(values, field_name)
                text_value = (
                    ("true" if value else "false") if isinstance(value, bool) else repr(value)
                )
                lines.append(f"{field_name} = {text_value}  # {info.description}")
        text = "\n".join(lines) + "\n"
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text

    # -- access by dotted names ----------------------------------------------------
    @staticmethod
    def numeric_fields() -> dict[str, tuple[float | None, float | None, str]]:
        """Every numeric parameter as ``dotted name -> (lower, upper, description)``.

        Bounds are the allowed range (exclusive or inclusive as the field says).
        """
        out: dict[str, tuple[float | None, float | None, str]] = {}
        out["gravity"] = _bounds(Vehicle.model_fields["gravity"])
        for section, model in SECTIONS.items():
            for field_name, info in model.model_fields.items():
                if info.annotation is float:
                    out[f"{section}.{field_name}"] = _bounds(info)
        return out

    @staticmethod
    def bounds_included() -> dict[str, tuple[bool, bool]]:
        """Whether each numeric parameter's lower and upper bound is itself allowed.

        ``dotted name -> (lower included, upper included)``, e.g. ``car_body.mass``
        -> (False, True): the mass must be > 0 and may be 1e6 kg.
        """
        out = {"gravity": _bounds_included(Vehicle.model_fields["gravity"])}
        for section, model in SECTIONS.items():
            for field_name, info in model.model_fields.items():
                if info.annotation is float:
                    out[f"{section}.{field_name}"] = _bounds_included(info)
        return out

    @staticmethod
    def switch_fields() -> dict[str, str]:
        """Every on/off (bool) parameter as ``dotted name -> description``."""
        return {
            f"{section}.{field_name}": info.description or ""
            for section, model in SECTIONS.items()
            for field_name, info in model.model_fields.items()
            if info.annotation is bool
        }

    def value(self, dotted: str) -> float:
        """Value of a parameter by dotted name, e.g. ``"sub_tank.volume"``."""
        _check_name(dotted)
        if "." not in dotted:
            return float(getattr(self, dotted))
        section, field_name = dotted.split(".", 1)
        return float(getattr(getattr(self, section), field_name))

    def with_values(self, values: dict[str, float]) -> Vehicle:
        """A copy with parameters changed by dotted name; validated like any vehicle."""
        data = self.model_dump()
        for dotted, val in values.items():
            _check_name(dotted)
            if "." in dotted:
                section, field_name = dotted.split(".", 1)
                data[section][field_name] = val
            else:
                data[dotted] = val
        return Vehicle.from_dict(data)._provenance(self._base, self._file)


def _bounds(info: Any) -> tuple[float | None, float | None, str]:
    lower = upper = None
    for meta in info.metadata:
        for attr in ("gt", "ge"):
            if getattr(meta, attr, None) is not None:
                lower = float(getattr(meta, attr))
        for attr in ("lt", "le"):
            if getattr(meta, attr, None) is not None:
                upper = float(getattr(meta, attr))
    return lower, upper, info.description or ""


def _bounds_included(info: Any) -> tuple[bool, bool]:
    lower = upper = True
    for meta in info.metadata:
        if getattr(meta, "gt", None) is not None:
            lower = False
        if getattr(meta, "lt", None) is not None:
            upper = False
    return lower, upper


def _check_name(dotted: str) -> None:
    known = {**Vehicle.numeric_fields(), **Vehicle.switch_fields()}
    if dotted not in known:
        raise VehicleError(
            f"unknown vehicle parameter {dotted!r}; known: " + ", ".join(sorted(known))
        )


def _plain(value: Any) -> str:
    """A given value as the user wrote it (no numpy reprs; floats as ``repr``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float) or hasattr(value, "dtype"):
        try:
            return repr(float(value))
        except (TypeError, ValueError):
            return str(value)
    return repr(value)


def _lookup(data: Any, loc: tuple[Any, ...]) -> Any:
    for key in loc:
        if isinstance(data, dict) and key in data:
            data = data[key]
        else:
            return None
    return data


_RANGE_ERRORS = frozenset({"greater_than", "greater_than_equal", "less_than", "less_than_equal"})
#: Most problems named in one error message; the rest are counted.
_MAX_PROBLEMS = 5


def _describe(exc: ValidationError, data: dict[str, Any], prefix: tuple[str, ...] = ()) -> str:
    """One readable line: per problem the dotted field, the given value and what is
    allowed (a range with its reason); at most :data:`_MAX_PROBLEMS` problems named,
    each name and value cut short, the others counted. ``prefix``: the section whose
    constructor raised (its errors name fields without it)."""
    parts = []
    unknown: list[str] = []
    errors = exc.errors()
    for err in errors:
        loc = prefix + tuple(err.get("loc", ()))
        name = printable(".".join(str(x) for x in loc) or "vehicle", 60)
        kind = err.get("type", "")
        if kind == "extra_forbidden":
            section = loc[0] if len(loc) > 1 else None
            model = SECTIONS.get(str(section)) if section else Vehicle
            allowed = ", ".join(model.model_fields) if model else ""
            unknown.append(name)
            if len(unknown) == 1:
                parts.append(f"unknown key {name!r} (allowed: {allowed})")
            continue
        msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
        if kind == "value_error" and (
            not loc or msg.startswith(".".join(str(x) for x in loc) + ".")
        ):  # the vehicle's own check, or a section's VehicleError naming its fields
            parts.append(msg)
            continue
        value = err.get("input", _lookup(data, loc))
        dotted = ".".join(str(x) for x in loc)
        ranged = plausibility.out_of_range_message(dotted, value) if kind in _RANGE_ERRORS else None
        parts.append(ranged or f"{name} = {printable(_plain(value), 60)}: {msg}")
    if len(unknown) > 1:
        more = ", ".join(repr(n) for n in unknown[1:4])
        rest = f" and {len(unknown) - 4} more" if len(unknown) > 4 else ""
        parts.append(f"{len(unknown) - 1} more unknown keys: {more}{rest}")
    if len(parts) > _MAX_PROBLEMS:
        parts = [*parts[:_MAX_PROBLEMS], f"and {len(parts) - _MAX_PROBLEMS} more problems"]
    return "; ".join(parts)


def section_error_message(model: type, exc: ValidationError, data: dict[str, Any]) -> str:
    """The one-line message of a vehicle section built with wrong values (e.g.
    ``CarBody(mass=-1)``): as a vehicle file's, the fields named ``section.field``."""
    key = next((k for k, m in SECTIONS.items() if m is model), model.__name__)
    return _describe(exc, {key: data}, (key,))


def _short(value: Any) -> str:
    """A given value quoted for a message: control characters escaped, cut at 60."""
    return printable(repr(value), 60)


# -- provenance helpers ---------------------------------------------------------------
_BASE_WORDS = {"default": "the car as built", "seed": "the paper's model"}
_BUILTIN_CACHE: dict[str, dict[str, Any]] = {}


def _flat(vehicle: Vehicle) -> dict[str, Any]:
    data = vehicle.model_dump()
    out: dict[str, Any] = {"name": data.pop("name")}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def _builtin_values(key: str) -> dict[str, Any]:
    """The flat values of a built-in vehicle (cached: built-ins never change)."""
    if key not in _BUILTIN_CACHE:
        _BUILTIN_CACHE[key] = _flat(Vehicle.builtin(key))
    return _BUILTIN_CACHE[key]


def _changed(vehicle: Vehicle, reference: dict[str, Any]) -> tuple[str, ...]:
    fields = tuple(vehicle.__dict__.values())
    cached = vehicle._flat_values
    if cached is None or cached[0] != fields:  # the same objects compare by identity first
        cached = vehicle._flat_values = (fields, _flat(vehicle))
    return tuple(k for k, v in cached[1].items() if k != "name" and reference.get(k) != v)


def _changed_words(changed: tuple[str, ...], shown: int = 5) -> str:
    n = len(changed)
    names = ", ".join(changed[:shown]) + (f", ... ({n - shown} more)" if n > shown else "")
    return f"with {n} changed value{'s' if n != 1 else ''}: {names}"
