"""What both kinds of vehicle file share (designer.vehicles.quarter_car and .whole_car): the
tables every file may carry ([actuator], [effects], [scenario], [provenance]), the strict TOML
readers, the presets, and the scale the numerics are built for.

Scale (what the numerics are built for; an InputError naming the key). Each number lies
within `KEY_BOUNDS` (SI units): masses 1e-3 to 1e6 kg, stiffnesses 1e-3 to 1e10 N/m,
damping up to 1e9 N s/m, the travel limit 1e-4 to 10 m, the delay bound 1e-4 to 1 s, a
force limit 1e-3 to 1e9 N, a lag up to 10 s, a bump 1e-6 to 10 m high and 1e-3 to 1e4 m
long, speeds 1e-3 to 1000 km/h (a whole car's: inertias 1e-3 to 1e8 kg m^2, lengths 1e-3 to
100 m, positions within 100 m, anti-roll bars up to 1e10 N m/rad). Then the passive car at
each end of the mass range and at the nominal mass (`check_dynamics`), whose time scales are
what the integrators and the LMI scaling see: every eigenvalue of its A has a modulus in
[0.1, 1000] rad/s (RK4 at the random road's 1e-3 s step is stable up to 2.8 rad per step,
so 1000 rad/s leaves a factor 2.8 for the controller; below 0.1 rad/s a mode outlasts every
run), and each mode is damped by at least 0.1 % of critical (less rings for over 1000
periods, longer than any run). The delay bound tau_bar (`check_delay_bound`) is at least
1e-4 s and at most MAX_DELAY_RADIANS / omega_max (and 1 s), omega_max the largest of those
moduli: 28 rad is the longest delay for which designer.exact's Chebyshev generator (at most
88 rows: 21 nodes for the car's 4 states, 0.75 node per radian) resolves the rightmost
roots, and it bounds the work of the exact analysis (each stability interval up to
10 tau_bar costs a root computation, about 10 tau_bar omega / 2 pi of them per crossing
frequency). For the paper's car the cap is 0.381 s, 7.6 times its 50 ms. A car within all
of this can still be a poor car: the checks are for the numerics, not for sense.

The presets ship as data files in designer/data/vehicles/ (package data): each is read and
parsed once per process (`preset_tables`).
"""

from __future__ import annotations

import difflib
import functools
import math
import tomllib
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from typing import Any

import numpy as np

from designer.errors import ParameterError
from designer.parameters import MassRange, QuarterCar
from suite import files
from suite.errors import InputError

PRESET_PACKAGE = "designer.data.vehicles"
# A vehicle file with this table is a half or full car (designer.vehicles.whole_car).
WHOLE_CAR_TABLE = "whole_car"
QUARTER_CAR_TABLE = "quarter_car"
_ROAD_CLASSES = ("B", "C", "D")
EFFECT_KEYS = ("one_sided_tyre", "bump_stops", "actuator_force_limit", "actuator_lag")
# The effects that act through an [actuator] number, and that number.
_EFFECT_NEEDS = (("actuator_force_limit", "force_limit_n"), ("actuator_lag", "lag_s"))


@dataclass(frozen=True)
class Actuator:
    """What the actuator can do, when the vehicle says: force limit [N], first-order lag [s]."""

    force_limit_n: float | None = None
    lag_s: float | None = None


@dataclass(frozen=True)
class ScenarioDefaults:
    """The paper's bump (eq. (43)) and random road (Section 4) unless the vehicle says
    otherwise (a laboratory rig does not meet a 0.1 m bump at 45 km/h)."""

    bump_height_m: float = 0.1
    bump_length_m: float = 10.0
    bump_speed_kmh: float = 45.0
    random_road_class: str = "C"
    random_speed_kmh: float = 72.0


@dataclass(frozen=True, kw_only=True)
class VehicleExtras:
    """What every vehicle file may add to its car, held alike by a quarter car (`Vehicle`)
    and a whole car (`WholeCar`): its actuator, the MuJoCo-only effects on by default
    (EFFECT_KEYS), the scenario defaults and the provenance (`read_extras` reads them)."""

    actuator: Actuator = Actuator()
    one_sided_tyre: bool = False
    bump_stops: bool = False
    actuator_force_limit: bool = False
    actuator_lag: bool = False
    scenario: ScenarioDefaults = ScenarioDefaults()
    unconfirmed: tuple[str, ...] = ()
    notes: dict[str, str] = field(default_factory=dict, compare=False, hash=False)

    def _check_extras(self, where: str) -> None:
        """ParameterError: an effect on without the [actuator] number it acts through, or an
        actuator or scenario number outside its scale (naming `where`)."""
        for name, needs in _EFFECT_NEEDS:
            if getattr(self, name) and getattr(self.actuator, needs) is None:
                raise ParameterError(f"{name} = true needs [actuator] {needs}")
        for key, value in {**asdict(self.actuator), **asdict(self.scenario)}.items():
            if key in KEY_BOUNDS and value is not None:
                try:
                    check_bounds(f"{where} {key}", key, value)
                except InputError as exc:
                    raise ParameterError(str(exc)) from None


# -- scale: what the numerics are built for (module docstring) ----------------------------------

# (lowest, highest) [SI] of the numbers of a vehicle file, by key, both inclusive (whether 0
# itself is allowed is the key's own check).
_MASS = (1e-3, 1e6)
KEY_BOUNDS: dict[str, tuple[float, float]] = {
    "sprung_mass_kg": _MASS, "unsprung_mass_kg": _MASS, "sprung_mass_range_kg": _MASS,
    "suspension_stiffness_n_per_m": (1e-3, 1e10), "tyre_stiffness_n_per_m": (1e-3, 1e10),
    "suspension_damping_n_s_per_m": (0.0, 1e9), "tyre_damping_n_s_per_m": (0.0, 1e9),
    "max_suspension_deflection_m": (1e-4, 10.0),
    "delay_bound_s": (1e-4, 1.0),
    "force_limit_n": (1e-3, 1e9), "lag_s": (1e-6, 10.0),
    "bump_height_m": (1e-6, 10.0), "bump_length_m": (1e-3, 1e4),
    "bump_speed_kmh": (1e-3, 1000.0), "random_speed_kmh": (1e-3, 1000.0),
    # whole cars (designer.vehicles.whole_car): the body, its axles, its load cases
    "pitch_inertia_kg_m2": (1e-3, 1e8), "roll_inertia_kg_m2": (1e-3, 1e8),
    "yaw_inertia_kg_m2": (1e-3, 1e8),
    "cg_to_front_axle_m": (1e-3, 100.0), "cg_to_rear_axle_m": (1e-3, 100.0),
    "cg_height_m": (1e-3, 100.0), "wheel_radius_m": (1e-3, 100.0),
    "front_track_m": (1e-3, 100.0), "rear_track_m": (1e-3, 100.0),
    "seat_x_m": (-100.0, 100.0), "seat_y_m": (-100.0, 100.0),
    "x_m": (-100.0, 100.0), "y_m": (-100.0, 100.0), "z_m": (-100.0, 100.0),
    "anti_roll_bar_n_m_per_rad": (0.0, 1e10), "mass_kg": _MASS,
    "front_sprung_mass_range_kg": _MASS, "rear_sprung_mass_range_kg": _MASS,
}
# Passive eigenvalue moduli [rad/s] and least damping ratio of a passive mode.
FREQUENCY_BOUNDS_RAD_PER_S = (0.1, 1000.0)
_MIN_DAMPING_RATIO = 1e-3
# tau_bar omega_max at most this [rad]: (GENERATOR_MAX_SIZE // 4 - 1) / CHEB_NODES_PER_RADIAN
# of designer.exact (tested to agree).
MAX_DELAY_RADIANS = 28.0
# Where the bounds live, for the messages that refuse a number.
SCALE_MODULE = "designer/vehicles/checks.py"


_UNITS = (("_n_s_per_m", " N s/m"), ("_n_per_m", " N/m"), ("_n_m_per_rad", " N m/rad"),
          ("_kg_m2", " kg m^2"), ("_kg", " kg"), ("_kmh", " km/h"), ("_m", " m"), ("_s", " s"),
          ("_n", " N"))


def unit_of(key: str) -> str:
    """The unit a key's name ends in, with a leading space ("" if none)."""
    return next((unit for suffix, unit in _UNITS if key.endswith(suffix)), "")


def check_bounds(where: str, key: str, value: float, *, shown: str | None = None) -> float:
    """`value` [SI] within KEY_BOUNDS[key], or InputError naming `where` and the value
    (`shown`: the value as the user wrote it, in the option's unit); returns it."""
    lo, hi = KEY_BOUNDS[key]
    unit = unit_of(key)
    if not (math.isfinite(value) and value >= lo and value <= hi):
        text = shown if shown is not None else f"{value:g}{unit}"
        raise InputError(f"{where} {text} is outside [{lo:g}, {hi:g}]{unit}, the scale the "
                         f"suite's numerics are built for ({SCALE_MODULE})")
    return value


def _passive_modes(car: QuarterCar) -> tuple[np.ndarray, np.ndarray]:
    """(moduli [rad/s], damping ratios) of the eigenvalues of the passive quarter car's A."""
    from designer.model import plant

    ev = np.linalg.eigvals(plant(car).A)
    moduli = np.abs(ev)
    return moduli, -ev.real / np.where(moduli > 0, moduli, 1.0)


def max_delay_bound_s(car: QuarterCar, mass_range: MassRange) -> float:
    """The largest delay bound [s] the suite takes for the car over its range: 1 s, or
    MAX_DELAY_RADIANS over the largest passive eigenvalue modulus if that is less."""
    omega = max(float(np.max(_passive_modes(car.with_sprung_mass(m))[0]))
                for m in range_masses(car, mass_range))
    return min(KEY_BOUNDS["delay_bound_s"][1], MAX_DELAY_RADIANS / omega)


def range_masses(car: QuarterCar, mass_range: MassRange) -> tuple[float, float, float]:
    """The masses the scale is checked at: the ends of the range and the car's own."""
    return (mass_range.min_kg, car.sprung_mass_kg, mass_range.max_kg)


def check_dynamics(car: QuarterCar, masses: Sequence[float], *, where: str,
                   names: dict[str, str] | None = None) -> None:
    """The passive car's time scales at each of `masses` [kg] (module docstring), or
    InputError naming `where` and the keys the offending mode is made of (`names` renames a
    key, e.g. to the command-line option that set it)."""
    def name(key: str) -> str:
        return (names or {}).get(key, key)

    lo, hi = FREQUENCY_BOUNDS_RAD_PER_S
    for m in masses:
        at = car.with_sprung_mass(m)
        moduli, ratios = _passive_modes(at)
        keys = (f"{name('sprung_mass_kg')} {m:g}, unsprung_mass_kg {at.unsprung_mass_kg:g}, "
                f"suspension_stiffness_n_per_m {at.suspension_stiffness_n_per_m:g}, "
                f"tyre_stiffness_n_per_m {at.tyre_stiffness_n_per_m:g}, "
                f"suspension_damping_n_s_per_m {at.suspension_damping_n_s_per_m:g}, "
                f"tyre_damping_n_s_per_m {at.tyre_damping_n_s_per_m:g}")
        if not (np.all(np.isfinite(moduli)) and moduli.min() >= lo and moduli.max() <= hi):
            raise InputError(f"{where}: the passive car has a mode of {_extreme(moduli, lo, hi):.3g} "
                             f"rad/s, outside [{lo:g}, {hi:g}] rad/s (the time scales the "
                             f"integrators and the LMI scaling are built for; "
                             f"{SCALE_MODULE}): {keys}")
        if ratios.min() < _MIN_DAMPING_RATIO:
            raise InputError(f"{where}: the passive car has a mode damped {ratios.min():.3g} of "
                             f"critical, below {_MIN_DAMPING_RATIO:g} (it would ring through "
                             f"every run): {keys}")


def _extreme(moduli: np.ndarray, lo: float, hi: float) -> float:
    bad = moduli[~((moduli >= lo) & (moduli <= hi))]
    return float(bad[0]) if bad.size else float("nan")


def check_delay_bound(where: str, delay_bound_s: float, car: QuarterCar, mass_range: MassRange,
                      *, shown: str | None = None) -> float:
    """`delay_bound_s` within [1e-4 s, `max_delay_bound_s`], or InputError naming `where` and
    the value (`shown`: as the user wrote it); returns it."""
    lo = KEY_BOUNDS["delay_bound_s"][0]
    cap = max_delay_bound_s(car, mass_range)
    text = shown if shown is not None else f"{delay_bound_s:g} s"
    if not (math.isfinite(delay_bound_s) and delay_bound_s >= lo):
        raise InputError(f"{where} {text} is below the smallest delay bound {lo:g} s (the bump's "
                         f"time step; eq. (31) divides by tau_bar)")
    if delay_bound_s > cap:
        why = ("the largest the suite takes" if cap == KEY_BOUNDS["delay_bound_s"][1] else
               f"{MAX_DELAY_RADIANS:g} rad of its fastest passive mode, "
               f"{MAX_DELAY_RADIANS / cap:.4g} rad/s: the longest delay designer.exact resolves")
        raise InputError(f"{where} {text} is over the cap of {cap:.4g} s for this car ({why}; "
                         f"{SCALE_MODULE})")
    return delay_bound_s


def check_scale(car: QuarterCar, mass_range: MassRange, delay_bound_s: float, *,
                where: str) -> None:
    """Every scale check of the module docstring on a car, its range and delay bound (keys
    named as in a vehicle file, after `where`): ParameterError (an InputError)."""
    try:
        for key, value in asdict(car).items():
            check_bounds(f"{where} {key}", key, value)
        for value in (mass_range.min_kg, mass_range.max_kg):
            check_bounds(f"{where} sprung_mass_range_kg", "sprung_mass_range_kg", value)
        check_dynamics(car, range_masses(car, mass_range), where=where)
        check_delay_bound(f"{where} delay_bound_s", delay_bound_s, car, mass_range)
    except InputError as exc:
        raise ParameterError(str(exc)) from None


# -- reading ------------------------------------------------------------------------------------


def parse(text: str, source: str) -> dict[str, Any]:
    """The tables of a vehicle file's text (the one place a vehicle file is parsed), or
    InputError naming `source`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source} is not TOML: {exc}") from None
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        raise InputError(f"{source} is not a vehicle file: {str(exc).split(';')[0]}") from None


def unknown_keys(where: str, keys: set[str], known: set[str]) -> None:
    """InputError naming the first key of `keys` not in `known`, with the closest known one."""
    for key in sorted(keys - known):
        close = difflib.get_close_matches(key, sorted(known), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else f"; known keys: {', '.join(sorted(known))}"
        raise InputError(f"{where}: unknown key {key!r}{hint}")


def missing_keys(where: str, keys: set[str], required: set[str]) -> None:
    """InputError naming every key of `required` not in `keys`."""
    missing = sorted(required - keys)
    if missing:
        raise InputError(f"{where}: missing key(s) {', '.join(missing)}")


def read_header(data: dict, source: str, top_keys: set[str], *, foreign_table: str,
                foreign: str) -> str:
    """The name of any parsed vehicle file: no unknown top-level key, `name` and `source`
    present; a file with `foreign_table` (the other kind of vehicle) is InputError(`foreign`)."""
    if foreign_table in data:
        raise InputError(foreign)
    unknown_keys(source, set(data), top_keys)
    for key in ("name", "source"):
        if key not in data:
            raise InputError(f"{source}: missing key {key!r}")
    name = files.string(data["name"], f"{source}: name")
    if not name.strip():
        raise InputError(f"{source}: name must not be empty")
    return name


def read_table(data: dict, key: str, where: str, *, required: bool) -> dict:
    """The table `key` of a parsed file ({} when optional and absent), or InputError."""
    if key not in data:
        if required:
            raise InputError(f"{where}: missing table [{key}]")
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise InputError(f"{where}: {key} must be a table [{key}], got {value!r}")
    return value


def read_mass_range(design: dict, key: str, where: str) -> MassRange:
    """The [design] sprung-mass range `key` ([lo, hi] kg, each within KEY_BOUNDS[key]), or
    InputError naming `where` and the key."""
    lo, hi = files.number_list(design[key], f"{where} {key}", length=2, positive=True)
    for i, m in enumerate((lo, hi)):
        check_bounds(f"{where} {key}[{i}]", key, m)
    try:
        return MassRange(lo, hi)
    except ParameterError as exc:
        raise InputError(f"{where} {key}: {exc}") from None


def scaled_number(value: Any, where: str, key: str, **kwargs: bool) -> float:
    """`files.number` (with its keywords) within KEY_BOUNDS[key], or InputError naming
    `where`."""
    return check_bounds(where, key, files.number(value, where, **kwargs))


def _boolean(value: Any, where: str) -> bool:
    """A TOML boolean, or InputError naming `where`."""
    if not isinstance(value, bool):
        raise InputError(f"{where} must be true or false, got {value!r}")
    return value


def read_extras(data: dict, source: str) -> dict[str, Any]:
    """The optional tables of any vehicle file (quarter or whole car), checked: [actuator],
    [effects], [scenario] and [provenance], as the keyword arguments of `VehicleExtras`
    (actuator, the effect flags, scenario, unconfirmed, notes)."""
    where = f"{source} [actuator]"
    act = read_table(data, "actuator", source, required=False)
    unknown_keys(where, set(act), {f.name for f in fields(Actuator)})
    actuator = Actuator(**{k: scaled_number(v, f"{where} {k}", k, positive=True)
                           for k, v in act.items()})
    where = f"{source} [effects]"
    eff = read_table(data, "effects", source, required=False)
    unknown_keys(where, set(eff), set(EFFECT_KEYS))
    effects = {k: _boolean(v, f"{where} {k}") for k, v in eff.items()}
    for key, needs in _EFFECT_NEEDS:
        if effects.get(key) and getattr(actuator, needs) is None:
            raise InputError(f"{where} {key} = true needs [actuator] {needs}")
    where = f"{source} [scenario]"
    sc = read_table(data, "scenario", source, required=False)
    unknown_keys(where, set(sc), {f.name for f in fields(ScenarioDefaults)})
    scenario_values: dict[str, Any] = {}
    for key, value in sc.items():
        if key == "random_road_class":
            cls = files.string(value, f"{where} {key}").strip().upper()
            if cls not in _ROAD_CLASSES:
                raise InputError(f"{where} {key} must be one of {', '.join(_ROAD_CLASSES)}, "
                                 f"got {value!r}")
            scenario_values[key] = cls
        else:
            scenario_values[key] = scaled_number(value, f"{where} {key}", key, positive=True)
    where = f"{source} [provenance]"
    prov = read_table(data, "provenance", source, required=False)
    unknown_keys(where, set(prov), {"unconfirmed", "notes"})
    unconfirmed = prov.get("unconfirmed", [])
    if not isinstance(unconfirmed, list) or not all(isinstance(k, str) for k in unconfirmed):
        raise InputError(f"{where} unconfirmed must be a list of key names, got {unconfirmed!r}")
    notes = prov.get("notes", {})
    if not isinstance(notes, dict) or not all(isinstance(v, str) for v in notes.values()):
        raise InputError(f"{where} notes must be a table of strings, got {notes!r}")
    return {"actuator": actuator, "scenario": replace(ScenarioDefaults(), **scenario_values),
            "unconfirmed": tuple(unconfirmed), "notes": dict(notes), **effects}


# -- presets ------------------------------------------------------------------------------------


@functools.cache
def preset_tables() -> dict[str, dict]:
    """Every preset file (designer/data/vehicles/NAME.toml), parsed once: name -> its tables.
    Callers must not change them."""
    folder = resources.files(PRESET_PACKAGE)
    return {p.name.removesuffix(".toml"): parse(p.read_text(), f"vehicle preset "
                                                               f"{p.name.removesuffix('.toml')!r}")
            for p in sorted(folder.iterdir(), key=lambda p: p.name) if p.name.endswith(".toml")}


def is_whole_car(data: dict) -> bool:
    """Whether a parsed vehicle file describes a whole car (it has a [whole_car] table) rather
    than a quarter car."""
    return isinstance(data, dict) and WHOLE_CAR_TABLE in data


def preset_names() -> tuple[str, ...]:
    """The quarter cars that ship with the package (the presets without a [whole_car] table)."""
    return tuple(n for n, data in preset_tables().items() if not is_whole_car(data))


def whole_car_preset_names() -> tuple[str, ...]:
    """The whole cars that ship with the package (the presets with a [whole_car] table)."""
    return tuple(n for n, data in preset_tables().items() if is_whole_car(data))
