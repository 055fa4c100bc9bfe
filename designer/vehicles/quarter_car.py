"""Vehicles: a quarter car, the sprung-mass range and delay bound it is designed for, and the
defaults its scenarios start from, read from a TOML file in SI units.

    name = "paper-table-1"
    source = "where the numbers come from"
    [quarter_car]
    sprung_mass_kg = 320.0              # the nominal car
    unsprung_mass_kg = 40.0
    suspension_stiffness_n_per_m = 18000.0
    suspension_damping_n_s_per_m = 1000.0
    tyre_stiffness_n_per_m = 200000.0
    tyre_damping_n_s_per_m = 0.0
    max_suspension_deflection_m = 0.08
    [design]
    sprung_mass_range_kg = [256.0, 384.0]
    delay_bound_s = 0.05
    [actuator]                          # optional
    force_limit_n = 1000.0              # what `validate envelope` and `compare` judge saturation by
    lag_s = 0.0167                      # a first-order lag of the actuator, if it has one
    [effects]                           # optional: MuJoCo-only effects on by default
    one_sided_tyre = false
    bump_stops = false
    actuator_force_limit = false        # saturate at [actuator] force_limit_n
    actuator_lag = false                # the [actuator] lag_s after the delay
    [scenario]                          # optional: where the paper's defaults do not fit the car
    bump_height_m = 0.1
    bump_length_m = 10.0
    bump_speed_kmh = 45.0
    random_road_class = "C"
    random_speed_kmh = 72.0
    [provenance]                        # optional: where each number comes from
    unconfirmed = ["max_suspension_deflection_m"]
    notes = { max_suspension_deflection_m = "assumed, not in the source" }

Every key is checked: an unknown key (a misspelt one, or a unit other than the name's), a
missing key, a string or boolean where a number belongs, a non-finite or non-positive value,
a nominal mass outside its range is an InputError naming the file, the table and the key.
The presets in designer/data/vehicles/ ship with the package, each with its provenance;
designer.vehicles.load reads a preset or a file of either kind.

Scale: each number within designer.vehicles.checks.KEY_BOUNDS, the passive car's time
scales at the ends of the range and at the nominal mass, and the delay bound under its cap
(designer.vehicles.checks says why each bound is what it is; the whole car shares them).

A vehicle's `digest` (SHA-256 of its numbers) is what a gains file designed for it records,
so that gains are never silently run on a car they were not designed for.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from designer.errors import ParameterError
from designer.parameters import MassRange, QuarterCar
from designer.vehicles.checks import (
    EFFECT_KEYS,
    WHOLE_CAR_TABLE,
    VehicleExtras,
    check_bounds,
    check_delay_bound,
    check_dynamics,
    check_scale,
    missing_keys,
    parse,
    preset_tables,
    range_masses,
    read_extras,
    read_header,
    read_mass_range,
    read_table,
    scaled_number,
    unknown_keys,
)
from suite import files
from suite.errors import InputError

PAPER_VEHICLE_NAME = "paper-table-1"


@dataclass(frozen=True)
class Vehicle(VehicleExtras):
    """A quarter car (at its nominal sprung mass), the range and delay bound it is designed
    for, and its extras (VehicleExtras: actuator, default MuJoCo-only effects, scenario
    defaults, provenance)."""

    name: str
    source: str
    car: QuarterCar
    mass_range: MassRange
    delay_bound_s: float

    def __post_init__(self) -> None:
        if not self.mass_range.contains(self.car.sprung_mass_kg):
            raise ParameterError(f"vehicle {self.name!r}: the nominal sprung mass "
                                 f"{self.car.sprung_mass_kg:g} kg is outside its range "
                                 f"{self.mass_range.min_kg:g}-{self.mass_range.max_kg:g} kg")
        if not (math.isfinite(self.delay_bound_s) and self.delay_bound_s > 0):
            raise ParameterError(f"vehicle {self.name!r}: delay_bound_s must be finite and > 0, "
                                 f"got {self.delay_bound_s!r}")
        where = f"vehicle {self.name!r}"
        check_scale(self.car, self.mass_range, self.delay_bound_s, where=where)
        self._check_extras(where)

    @property
    def is_paper(self) -> bool:
        """The paper's Table 1 car, range and delay bound: Tables 2/4 and the published gains
        apply."""
        return self.digest == PAPER_VEHICLE.digest

    @property
    def digest(self) -> str:
        """SHA-256 of the numbers a design depends on: the quarter car, the mass range and the
        delay bound (not the name, the provenance or the scenario defaults)."""
        numbers = {"quarter_car": asdict(self.car),
                   "sprung_mass_range_kg": [self.mass_range.min_kg, self.mass_range.max_kg],
                   "delay_bound_s": self.delay_bound_s}
        return hashlib.sha256(json.dumps(numbers, sort_keys=True).encode()).hexdigest()

    def record(self) -> dict[str, Any]:
        """What a gains or controller file records of the vehicle it was designed for."""
        return {"name": self.name, "sha256": self.digest,
                "mass_range_kg": [self.mass_range.min_kg, self.mass_range.max_kg],
                "delay_bound_s": self.delay_bound_s}

    @property
    def table_masses_kg(self) -> tuple[float, float, float]:
        """The masses a report tabulates: the ends of the range and the nominal car (for the
        paper, the 256 / 320 / 384 kg of Tables 2 and 4)."""
        return (self.mass_range.min_kg, self.car.sprung_mass_kg, self.mass_range.max_kg)

    def at_mass(self, sprung_mass_kg: float) -> QuarterCar:
        return self.car.with_sprung_mass(sprung_mass_kg)

    def check_mass(self, what: str, sprung_mass_kg: float, *, allow: bool,
                   allow_flag: str = "--allow-mass-outside-range") -> str | None:
        """None for a mass in the design range; outside it ParameterError naming `what`, or
        with `allow` the warning the caller must show (the gains are extrapolated there)."""
        r = self.mass_range
        if r.contains(sprung_mass_kg):
            return None
        check_bounds(what, "sprung_mass_kg", sprung_mass_kg)
        try:
            check_dynamics(self.car, (sprung_mass_kg,), where=f"vehicle {self.name!r} at {what}",
                           names={"sprung_mass_kg": what})
        except InputError as exc:
            raise ParameterError(str(exc)) from None
        where = f"{r.min_kg:g}-{r.max_kg:g} kg"
        if not allow:
            raise ParameterError(f"{what} {sprung_mass_kg:g} kg is outside the design range "
                                 f"{where} of {self.name!r} (pass {allow_flag} to run it anyway)")
        return (f"{what} {sprung_mass_kg:g} kg is outside the design range {where}: the gains "
                f"are extrapolated and the paper's guarantees do not hold there")

    def to_toml(self) -> str:
        """The vehicle file of this vehicle (round-trips through `vehicle_from_toml`)."""
        def value(v: Any) -> str:
            if isinstance(v, bool):
                return "true" if v else "false"
            if isinstance(v, str):
                return json.dumps(v)
            if isinstance(v, (list, tuple)):
                return "[" + ", ".join(value(x) for x in v) + "]"
            return repr(float(v))

        lines = [f"name = {value(self.name)}", f"source = {value(self.source)}", "",
                 "[quarter_car]"]
        lines += [f"{k} = {value(v)}" for k, v in asdict(self.car).items()]
        lines += ["", "[design]",
                  f"sprung_mass_range_kg = {value([self.mass_range.min_kg, self.mass_range.max_kg])}",
                  f"delay_bound_s = {value(self.delay_bound_s)}"]
        actuator = {k: v for k, v in asdict(self.actuator).items() if v is not None}
        if actuator:
            lines += ["", "[actuator]", *(f"{k} = {value(v)}" for k, v in actuator.items())]
        lines += ["", "[effects]", *(f"{k} = {value(getattr(self, k))}" for k in EFFECT_KEYS),
                  "", "[scenario]"]
        lines += [f"{k} = {value(v)}" for k, v in asdict(self.scenario).items()]
        lines += ["", "[provenance]", f"unconfirmed = {value(list(self.unconfirmed))}"]
        if self.notes:
            lines.append("[provenance.notes]")
            lines += [f"{k} = {value(v)}" for k, v in self.notes.items()]
        return "\n".join(lines) + "\n"


# -- reading ------------------------------------------------------------------------------------

_TOP = {"name", "source", "quarter_car", "design", "actuator", "effects", "scenario", "provenance"}
_DESIGN = {"sprung_mass_range_kg", "delay_bound_s"}


def vehicle_from_toml(text: str, *, source: str) -> Vehicle:
    """A `Vehicle` from the text of a vehicle file; InputError naming `source`, the table and
    the key for anything wrong."""
    return vehicle_from_tables(parse(text, source), source=source)


def vehicle_from_tables(data: dict, *, source: str) -> Vehicle:
    """A `Vehicle` from the parsed tables of a vehicle file (`vehicle_from_toml`)."""
    name = read_header(data, source, _TOP, foreign_table=WHOLE_CAR_TABLE, foreign=(
        f"{source} is a whole car ([{WHOLE_CAR_TABLE}]): this command takes a quarter car "
        f"(validate bump, random and road and designer certify take a whole car)"))
    where = f"{source} [quarter_car]"
    qc = read_table(data, "quarter_car", source, required=True)
    car_keys = {f.name for f in fields(QuarterCar)}
    unknown_keys(where, set(qc), car_keys)
    missing_keys(where, set(qc), car_keys)
    numbers = {k: scaled_number(qc[k], f"{where} {k}", k, nonnegative=True)
               for k in sorted(car_keys)}
    try:
        car = QuarterCar(**numbers)
    except ParameterError as exc:
        raise InputError(f"{where}: {exc}") from None
    where = f"{source} [design]"
    design = read_table(data, "design", source, required=True)
    unknown_keys(where, set(design), _DESIGN)
    for key in sorted(_DESIGN - set(design)):
        raise InputError(f"{where}: missing key {key!r}")
    mass_range = read_mass_range(design, "sprung_mass_range_kg", where)
    if not mass_range.contains(car.sprung_mass_kg):
        raise InputError(f"{source}: [quarter_car] sprung_mass_kg {car.sprung_mass_kg:g} is "
                         f"outside [design] sprung_mass_range_kg [{mass_range.min_kg:g}, "
                         f"{mass_range.max_kg:g}]")
    delay = files.number(design["delay_bound_s"], f"{where} delay_bound_s", positive=True)
    check_dynamics(car, range_masses(car, mass_range), where=source)
    check_delay_bound(f"{where} delay_bound_s", delay, car, mass_range)
    extras = read_extras(data, source)
    try:
        return Vehicle(name=name, source=files.string(data["source"], f"{source}: source"),
                       car=car, mass_range=mass_range, delay_bound_s=delay, **extras)
    except ParameterError as exc:
        raise InputError(f"{source}: {exc}") from None


# The paper's vehicle is its preset file, whose numbers are designer.parameters' (tested).
PAPER_VEHICLE = vehicle_from_tables(preset_tables()[PAPER_VEHICLE_NAME],
                                    source=f"vehicle preset {PAPER_VEHICLE_NAME!r}")
