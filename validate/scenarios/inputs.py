"""What every scenario factory checks, once, for both entry points.

A scenario factory (validate.scenarios.bump.bump_scenario, random.random_road_scenario,
whole_car.whole_car_bump_scenario / whole_car_random_scenario) takes keyword values in SI
units and does every domain check of them here, naming the keyword. The Python API calls it
as it is (`mass_kg must be finite and > 0, got nan`); the command line calls the same factory
with `Names` that spell each keyword as its option, in the option's unit (`--delay-ms 3.5 is
not a whole number of time steps of 0.001 s`). So both doors refuse the same values.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

from designer.errors import ParameterError
from mjcf.quarter_car import Effects, check_timestep
from suite import checks
from suite.errors import InputError
from validate.errors import ScenarioError
from validate.sim import budget, timegrid


@dataclass(frozen=True)
class Option:
    """How the command line spells a keyword: its option, and the option's unit (the value
    shown is the SI value times `scale`, followed by `unit`)."""

    name: str
    scale: float = 1.0
    unit: str = ""


class Names:
    """The names a factory's messages give its keywords: the keyword itself (the API), or the
    option of `options` (the command line)."""

    def __init__(self, options: Mapping[str, Option | str] | None = None):
        self._options = {k: v if isinstance(v, Option) else Option(v)
                         for k, v in (options or {}).items()}

    def __call__(self, keyword: str) -> str:
        option = self._options.get(keyword)
        return keyword if option is None else option.name

    def shown(self, keyword: str, value: float) -> str:
        """The value with its unit as a bound's message shows it: in the option's unit (the
        command line) or as the SI number (the API)."""
        option = self._options.get(keyword)
        if option is None:
            return repr(value)
        return f"{value * option.scale:g}{option.unit}"

    def given(self, keyword: str, value: float) -> str:
        """The value as the user gave it, without a unit: the option's number (3.5 for
        --delay-ms 3.5, without the float noise of 0.0035 * 1e3), or the SI number."""
        option = self._options.get(keyword)
        if option is None or option.scale == 1.0:
            return repr(value)
        return repr(float(f"{value * option.scale:.12g}"))

    def integer(self, keyword: str, value: Any, *, minimum: int,
                maximum: int | None = None) -> int:
        """An integer (not a boolean, not a float) in [minimum, maximum]."""
        n = checks.integer(self(keyword), value)
        if n < minimum or (maximum is not None and n > maximum):
            bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
            raise InputError(f"{self(keyword)} must be {bound}, got {checks.show(n)}")
        return n

    def number(self, keyword: str, value: Any, *, positive: bool = False,
               nonnegative: bool = False) -> float:
        """A finite number (> 0, >= 0 where asked) as a float, or InputError naming it."""
        name = self(keyword)
        if not checks.is_number(value):
            checks.number(name, value)  # raises: not a number at all
        bound = " and > 0" if positive else " and >= 0" if nonnegative else ""
        try:
            x = float(value)
        except (OverflowError, ValueError):  # an int beyond the largest float: show it, not nan
            raise InputError(f"{name} must be finite{bound}, got {checks.show(value)}") from None
        if not (math.isfinite(x) and (not positive or x > 0) and (not nonnegative or x >= 0)):
            raise InputError(f"{name} must be finite{bound}, got {self.given(keyword, x)}")
        return x

    def flag(self, keyword: str) -> str:
        """How to turn a flag on: its option, or `keyword=True`."""
        return self(keyword) if keyword in self._options else f"{keyword}=True"

    def item(self, keyword: str, index: int) -> str:
        """The name of item `index` of a list keyword (the command line: the SPEC it came
        from, when it was given as `keyword[index]`)."""
        option = self._options.get(f"{keyword}[{index}]")
        return f"{self(keyword)}[{index}]" if option is None else option.name

    def optional(self, keyword: str, value: Any, **kwargs: Any) -> float | None:
        return None if value is None else self.number(keyword, value, **kwargs)

    def bounded(self, keyword: str, value: float, key: str, *, key_per_si: float = 1.0) -> float:
        """`value` [SI] within the vehicle file's scale of `key` (designer.vehicles.KEY_BOUNDS;
        `key_per_si`: the key's unit per SI unit, 3.6 for a key in km/h); returns it."""
        from designer.vehicles import check_bounds, unit_of

        shown = (self.shown(keyword, value) if keyword in self._options
                 else f"{value * key_per_si:g}{unit_of(key)}")
        # in the key's unit without the float noise of the conversion (0.001 km/h -> m/s ->
        # km/h is 0.0009999999999999998, under a bound of 0.001)
        check_bounds(self(keyword), key, float(f"{value * key_per_si:.12g}"), shown=shown)
        return value

    def prefixed(self, keyword: str, check: Callable[[], Any]) -> Any:
        """`check()`, an InputError it raises prefixed by the keyword's name."""
        return checks.prefixed(self(keyword), check)


API = Names()


def sprung_mass(vehicle, names: Names, keyword: str, mass_kg: Any, *, allow: bool,
                warn: Callable[[str], None]) -> float:
    """A sprung mass [kg] of the vehicle: finite and > 0, inside its design range, or outside
    it with `allow` (then `warn` says the gains are extrapolated)."""
    mass_kg = names.number(keyword, mass_kg, positive=True)
    allow = checks.boolean(names("allow_mass_outside_range"), allow)
    try:
        warning = vehicle.check_mass(names(keyword), mass_kg, allow=allow,
                                     allow_flag=names.flag("allow_mass_outside_range"))
    except ParameterError as exc:
        raise InputError(str(exc)) from None
    if warning:
        warn(warning)
    return mass_kg


def time_step(names: Names, timestep_s: Any) -> float:
    """The simulation time step [s], in (0, mjcf.quarter_car.MAX_TIMESTEP_S]."""
    from mjcf.quarter_car import MAX_TIMESTEP_S

    x = names.number("timestep_s", timestep_s)
    if not x > 0:
        raise InputError(f"{names('timestep_s')}: timestep must be in (0, {MAX_TIMESTEP_S}] s, "
                         f"got {x!r}")
    names.prefixed("timestep_s", lambda: check_timestep(x))
    return x


def delay(names: Names, delay_s: Any, timestep_s: float, delay_profile) -> tuple[float, int]:
    """(delay_s, its steps on the grid): finite, >= 0, within the suite's cap and a whole
    number of steps (ScenarioError otherwise); None: the profile's largest delay, else 0."""
    from validate.sim.delay import DelayProfile

    checks.instance(names("delay_profile"), delay_profile, DelayProfile,
                    "a validate.sim.delay.DelayProfile")
    if delay_s is None:
        delay_s = 0.0 if delay_profile is None else delay_profile.upper_delay_s
    else:
        delay_s = names.number("delay_s", delay_s, nonnegative=True)
    name, shown = names("delay_s"), names.given("delay_s", delay_s)
    if delay_s > budget.MAX_DELAY_S:
        raise ScenarioError(f"{name} {shown} is over the cap of "
                            f"{names.shown('delay_s', budget.MAX_DELAY_S)} (the largest delay "
                            f"the suite simulates)")
    if not timegrid.is_whole_steps(delay_s, timestep_s):
        raise ScenarioError(f"{name} {shown} is not a whole number of time steps of "
                            f"{timestep_s!r} s")
    return delay_s, timegrid.delay_steps(delay_s, timestep_s)


def effects_of(vehicle, names: Names, effects: Any, *, tyre_damping_n_s_per_m: float) -> Effects:
    """The MuJoCo-only effects (None: the vehicle's), each number within the vehicle file's
    scale, and a one-sided tyre only with c_t = 0 (tyre_damping_n_s_per_m)."""
    effects = checks.instance(names("effects"), effects, Effects, "an mjcf.quarter_car.Effects")
    effects = Effects.of_vehicle(vehicle) if effects is None else effects
    if effects.actuator_force_limit_n is not None:
        names.bounded("actuator_force_limit_n", effects.actuator_force_limit_n, "force_limit_n")
    if effects.actuator_lag_s is not None:
        names.bounded("actuator_lag_s", effects.actuator_lag_s, "lag_s")
    if effects.one_sided_tyre and tyre_damping_n_s_per_m != 0.0:
        raise InputError(f"{names('one_sided_tyre')} needs c_t = 0 (MuJoCo's tendon damping also "
                         f"acts off the ground), got {names('tyre_damping_n_s_per_m')} "
                         f"{tyre_damping_n_s_per_m:g}")
    return effects


def quarter_car(vehicle, names: Names, *, mass_kg: Any, tyre_damping_n_s_per_m: Any,
                allow_mass_outside_range: bool, warn: Callable[[str], None]):
    """The true quarter car: the vehicle at mass_kg [kg], with its tyre damping [N s/m] or
    tyre_damping_n_s_per_m (>= 0, within the file's scale, a car whose modes the suite
    resolves)."""
    if mass_kg is None:
        raise InputError(f"{names('mass_kg')} is required for a quarter car (vehicle "
                         f"{vehicle.name!r})")
    mass = sprung_mass(vehicle, names, "mass_kg", mass_kg, allow=allow_mass_outside_range,
                       warn=warn)
    car = vehicle.at_mass(mass)
    if tyre_damping_n_s_per_m is not None:
        ct = names.number("tyre_damping_n_s_per_m", tyre_damping_n_s_per_m, nonnegative=True)
        names.bounded("tyre_damping_n_s_per_m", ct, "tyre_damping_n_s_per_m")
        car = replace(car, tyre_damping_n_s_per_m=ct)
        from designer.vehicles import check_dynamics

        check_dynamics(car, (mass,), where=f"{names('tyre_damping_n_s_per_m')} {ct:g} at "
                                           f"{names('mass_kg')} {mass:g}")
    return car


def estimate(vehicle, names: Names, *, estimated_mass_kg: Any, mass_estimator: Any,
             allow_mass_outside_range: bool, warn: Callable[[str], None]):
    """(estimated_mass_kg or None, the mass estimator or None): the mass K(alpha) is
    scheduled on (inside the design range as a true mass is), or an online estimator ("rls"
    on the vehicle's design range, or an estimator object), not both."""
    from validate.sim.defaults import ESTIMATOR_NAMES
    from validate.sim.estimation import named_estimator

    if estimated_mass_kg is not None:
        estimated_mass_kg = sprung_mass(vehicle, names, "estimated_mass_kg", estimated_mass_kg,
                                        allow=allow_mass_outside_range, warn=warn)
    if mass_estimator is None:
        return estimated_mass_kg, None
    if isinstance(mass_estimator, str):
        checks.string(names("mass_estimator"), mass_estimator, choices=ESTIMATOR_NAMES)
        estimator = named_estimator(mass_estimator, vehicle.mass_range)
    elif all(callable(getattr(mass_estimator, a, None)) for a in ("start", "describe")):
        estimator = mass_estimator
    else:
        raise InputError(f"{names('mass_estimator')} must be one of "
                         f"{', '.join(map(repr, ESTIMATOR_NAMES))}, a mass estimator object "
                         f"(start(), describe()) or None, got {checks.show(mass_estimator)}")
    if estimated_mass_kg is not None:
        given = f" {mass_estimator}" if isinstance(mass_estimator, str) else ""
        raise InputError(f"give {names('mass_estimator')}{given} or "
                         f"{names('estimated_mass_kg')} {estimated_mass_kg:g}, not both: the "
                         f"estimator makes its own estimate")
    return None, estimator


def load_events(names: Names, events: Any, *, initial_mass_kg: float, duration_s: float,
                timestep_s: float, counted_from: str) -> tuple:
    """The LoadEvents of a run of duration_s [s]: each a LoadEvent within the run (its time
    and a ramp's end counted from `counted_from`, for the messages), and every sprung mass
    they reach > 0 and within the vehicle file's scale."""
    from designer.vehicles import check_bounds
    from validate.sim.load import LoadEvent, mass_schedule

    out = checks.sequence(names("load_events"), events, nonempty=False)
    for i, e in enumerate(out):
        where = names.item("load_events", i)
        checks.instance(where, e, LoadEvent, "a validate.sim.load.LoadEvent", optional=False)
        end_s = e.time_s + e.ramp_duration_s
        if e.time_s > duration_s:
            raise ScenarioError(f"{where}: time_s={e.time_s:g} is after the end of the run, "
                                f"{duration_s:g} s from {counted_from}")
        if end_s > duration_s:
            raise ScenarioError(f"{where}: the ramp ends at {end_s:g} s, after the end of the "
                                f"run, {duration_s:g} s from {counted_from}")
    if out:
        schedule = names.prefixed("load_events", lambda: mass_schedule(
            out, initial_mass_kg, n_steps=timegrid.n_steps(duration_s, timestep_s),
            timestep_s=timestep_s))
        for m in schedule.masses_kg:
            check_bounds(f"{names('load_events')}: a sprung mass of", "sprung_mass_kg", float(m))
    return tuple(out)


def speed(names: Names, keyword: str, speed_m_per_s: Any, key: str) -> float:
    """A speed [m/s], finite and > 0, within the vehicle file's scale of `key` (in km/h)."""
    from validate.sim.roads import kmh_to_m_per_s

    v = names.number(keyword, speed_m_per_s, positive=True)
    names.bounded(keyword, v, key, key_per_si=1.0 / kmh_to_m_per_s(1.0))
    return v


def road_class(names: Names, road_class: Any, default: str) -> str:
    """An ISO 8608 road class of paper Table 3 ("B", "C" or "D", any case; None: default)."""
    from validate.sim.roads import ROAD_CLASS_ROUGHNESS_M3

    text = default if road_class is None else checks.string(names("road_class"), road_class)
    if text.strip().upper() not in ROAD_CLASS_ROUGHNESS_M3:
        raise InputError(f"{names('road_class')}: unknown road class {text!r}; valid classes: "
                         f"{', '.join(ROAD_CLASS_ROUGHNESS_M3)}")
    return text.strip().upper()
