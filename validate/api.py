"""The Python API of `validate`: the bump, the random roads and the comparison as functions
that return the same typed results as the commands (`BumpResult`, `RandomResult`,
`CompareResult`), with the same checks: a mass outside the vehicle's design range is
refused unless `allow_mass_outside_range` (then a `UserWarning`), a controller designed for
another vehicle is refused unless `allow_foreign_gains` (then its note is on every result).

A controller may be given as:
  - a name: "passive", "state" / "output" (the published gains, on the paper's vehicle), or
    a built-in of `validate compare` ("paper-state", "paper-output", "lqr", "skyhook",
    "hinf"), computed for the vehicle;
  - a path to a controller file (static, lti or python);
  - a controller object (designer.Gains, designer.LTIController, designer.PythonController);
  - a python-control StateSpace or TransferFunction from the state (4 inputs) to the force,
    named `name` by `controller(system, name=..., C_y=...)` for any other measurement.

    import validate
    result = validate.bump(["passive", "state"], mass_kg=256, delay_s=0.05)
    result.outcomes[1].comparison.mujoco.peaks["sprung_accel_m_per_s2"]

Beyond the paper's loop, `bump` and `random_road` take what `--delay-profile`,
`--mass-estimator` and `--load-event` give on the command line: a `DelayProfile`
(validate.sim.delay; `delay_s` then defaults to its largest delay, which names the run), a
mass estimator ("rls" for the vehicle's RLS estimator, or an estimator object of
validate.sim.estimation) and `LoadEvent`s (validate.sim.load; on random roads their times
count from the start of the RMS window). With an estimator the same run with the mass known
runs beside it (`result.mass_references`). Such results are labelled outside the certificate.

    from validate.sim.delay import DelayProfile
    validate.bump(["state"], mass_kg=320, delay_profile=DelayProfile.sinusoidal(
        0.01, 0.05, rate_hz=2.0), mass_estimator="rls")
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from designer.controllers import LTIController, PythonController, controller_note, load_controller
from designer.errors import ParameterError
from designer.gains import Gains, paper_gains
from designer.parameters import DEFAULT_GAMMA2, N_STATES
from designer.vehicle import Vehicle, load_vehicle
from mjcf.quarter_car import Effects
from suite.errors import InputError
from validate.scenarios import compare as compare_scenario
from validate.scenarios.bump import BumpResult, BumpScenario, run_bump
from validate.scenarios.compare import CompareConfig, CompareResult, run_compare
from validate.scenarios.random import RandomResult, run_random, single_case_scenario
from validate.sim.controllers import Controller
from validate.sim.defaults import BUMP_TIMESTEP_S, RANDOM_N_ROADS, RANDOM_TIMESTEP_S
from validate.sim.delay import DelayProfile
from validate.sim.estimation import named_estimator
from validate.sim.load import LoadEvent
from validate.sim.roads import Bump, kmh_to_m_per_s

__all__ = ["bump", "random_road", "compare", "controller", "load_vehicle", "BumpResult",
           "RandomResult", "CompareResult", "Effects", "Bump"]

ControllerLike = str | os.PathLike | Gains | LTIController | PythonController | Controller | Any
_SPECS = (Gains, LTIController, PythonController)


def _as_vehicle(name_or_path: str | os.PathLike | Vehicle | None) -> Vehicle:
    """A preset name, a vehicle TOML file, a Vehicle, or None for the paper's."""
    if isinstance(name_or_path, Vehicle):
        return name_or_path
    return load_vehicle(None if name_or_path is None else str(name_or_path))


def controller(obj: ControllerLike, *, name: str | None = None, C_y: Any = None,
               vehicle: str | os.PathLike | Vehicle | None = None,
               allow_foreign_gains: bool = False) -> Controller:
    """One controller (module docstring) checked against the vehicle (default the paper's):
    designed for it, or recording no vehicle (a note), or foreign (refused unless
    `allow_foreign_gains`, then a note). `name` renames it; `C_y` (p, 4) is the measurement
    of a python-control system (default the whole state)."""
    v = _as_vehicle(vehicle)
    if isinstance(obj, Controller):
        return obj
    if isinstance(obj, str) and obj == "passive":
        return Controller("passive", None)
    if isinstance(obj, str) and obj in ("state", "output"):
        if not v.is_paper:
            raise InputError(f"there are no published {obj}-feedback gains for vehicle "
                             f"{v.name!r}: use 'paper-{obj}' (designed for it) or a controller")
        return Controller(name or obj, paper_gains(obj))
    if isinstance(obj, str) and obj in compare_scenario.BUILTIN_CONTROLLERS:
        c = compare_scenario.builtin_controller(obj, v)
        return Controller(name or c.name, c.spec, c.note)
    if isinstance(obj, str | os.PathLike):
        if not Path(obj).is_file():
            raise InputError(f"controller {str(obj)!r} is neither a built-in (passive, state, "
                             f"output, {', '.join(compare_scenario.BUILTIN_CONTROLLERS)}) nor "
                             f"a controller file")
        spec, source = load_controller(obj), f"controller file {str(obj)!r}"
    elif isinstance(obj, _SPECS):
        spec, source = obj, f"controller {obj.name!r}"
    else:
        from designer.controllers import lti_from_control

        C_y = np.eye(N_STATES) if C_y is None else C_y
        spec = lti_from_control(obj, name=name or "controller", C_y=C_y, vehicle=v)
        source = f"controller {spec.name!r}"
    note = controller_note(spec, v, allow_foreign=allow_foreign_gains, source=source,
                           allow_flag="allow_foreign_gains=True")
    return Controller(name or spec.name, spec, note)


def _controllers(items: Sequence[ControllerLike], v: Vehicle, allow_foreign: bool
                 ) -> tuple[Controller, ...]:
    if isinstance(items, str | os.PathLike) or not isinstance(items, Sequence):
        items = [items]
    out = tuple(controller(c, vehicle=v, allow_foreign_gains=allow_foreign) for c in items)
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise InputError(f"controller names must differ, got {names} (rename with "
                         f"validate.controller(obj, name=...))")
    return out


def _check_mass(v: Vehicle, what: str, mass_kg: float, allow: bool) -> None:
    try:
        warning = v.check_mass(what, mass_kg, allow=allow, allow_flag="allow_mass_outside_range=True")
    except ParameterError as exc:
        raise InputError(str(exc)) from None
    if warning:
        warnings.warn(warning, UserWarning, stacklevel=3)


def _run_delay(delay_s: float | None, profile: DelayProfile | None) -> float:
    """The delay that names a run: the one given, else the profile's largest, else 0."""
    if delay_s is not None:
        return delay_s
    return 0.0 if profile is None else profile.upper_delay_s


def _estimator(estimator: Any, v: Vehicle):
    """None, a name ("rls": the estimator of --mass-estimator rls, on the vehicle's design
    range) or an estimator object, as given."""
    return named_estimator(estimator, v.mass_range) if isinstance(estimator, str) else estimator


def bump(controllers: Sequence[ControllerLike] = ("passive", "state", "output"), *,
         mass_kg: float, delay_s: float | None = None, vehicle: str | os.PathLike | Vehicle | None = None,
         road: Bump | None = None, timestep_s: float = BUMP_TIMESTEP_S,
         effects: Effects | None = None, estimated_mass_kg: float | None = None,
         delay_profile: DelayProfile | None = None, mass_estimator: Any = None,
         load_events: Sequence[LoadEvent] = (),
         allow_mass_outside_range: bool = False, allow_foreign_gains: bool = False,
         progress: Callable[[str], None] | None = None) -> BumpResult:
    """`validate bump`: the controllers on the vehicle's bump (or `road`) at `mass_kg` and
    `delay_s` (whole time steps), on MuJoCo and on the linear model; delay_profile,
    mass_estimator and load_events as in the module docstring."""
    v = _as_vehicle(vehicle)
    _check_mass(v, "mass_kg", mass_kg, allow_mass_outside_range)
    if estimated_mass_kg is not None:
        _check_mass(v, "estimated_mass_kg", estimated_mass_kg, allow_mass_outside_range)
    d = v.scenario
    road = road or Bump(height_m=d.bump_height_m, length_m=d.bump_length_m,
                        speed_m_per_s=kmh_to_m_per_s(d.bump_speed_kmh))
    scenario = BumpScenario(car=v.at_mass(mass_kg), delay_s=_run_delay(delay_s, delay_profile),
                            bump=road, timestep_s=timestep_s,
                            controllers=_controllers(controllers, v, allow_foreign_gains),
                            effects=effects or Effects.of_vehicle(v),
                            estimated_mass_kg=estimated_mass_kg, vehicle_name=v.name,
                            delay_profile=delay_profile,
                            mass_estimator=_estimator(mass_estimator, v),
                            load_events=tuple(load_events))
    return run_bump(scenario, progress=progress, mass_references=True)


def random_road(controllers: Sequence[ControllerLike] = ("passive", "state", "output"), *,
                mass_kg: float, delay_s: float | None = None,
                vehicle: str | os.PathLike | Vehicle | None = None,
                road_class: str | None = None, speed_kmh: float | None = None,
                n_roads: int = RANDOM_N_ROADS, seed: int = 0,
                timestep_s: float = RANDOM_TIMESTEP_S, effects: Effects | None = None,
                estimated_mass_kg: float | None = None,
                delay_profile: DelayProfile | None = None, mass_estimator: Any = None,
                load_events: Sequence[LoadEvent] = (), allow_mass_outside_range: bool = False,
                allow_foreign_gains: bool = False,
                progress: Callable[[str], None] | None = None) -> RandomResult:
    """`validate random`: the controllers on `n_roads` seeded random roads of the vehicle's
    class and speed (or the given ones) at `mass_kg` and `delay_s`, on both models;
    delay_profile, mass_estimator and load_events as in the module docstring."""
    v = _as_vehicle(vehicle)
    _check_mass(v, "mass_kg", mass_kg, allow_mass_outside_range)
    if estimated_mass_kg is not None:
        _check_mass(v, "estimated_mass_kg", estimated_mass_kg, allow_mass_outside_range)
    d = v.scenario
    scenario = single_case_scenario(
        _controllers(controllers, v, allow_foreign_gains), car=v.at_mass(mass_kg),
        delay_s=_run_delay(delay_s, delay_profile),
        road_class=(road_class or d.random_road_class).strip().upper(),
        speed_m_per_s=kmh_to_m_per_s(d.random_speed_kmh if speed_kmh is None else speed_kmh),
        n_roads=n_roads, seed=seed, timestep_s=timestep_s,
        effects=effects or Effects.of_vehicle(v), estimated_mass_kg=estimated_mass_kg,
        vehicle_name=v.name, delay_profile=delay_profile,
        mass_estimator=_estimator(mass_estimator, v), load_events=tuple(load_events))
    return run_random(scenario, progress=progress, mass_references=True)


def compare(controllers: Sequence[ControllerLike] = compare_scenario.BUILTIN_CONTROLLERS, *,
            vehicle: str | os.PathLike | Vehicle | None = None, masses_kg: Sequence[float] | None = None,
            delays_s: Sequence[float] | None = None, n_roads: int = compare_scenario.DEFAULT_N_ROADS,
            seed: int = 0, gamma2: float = DEFAULT_GAMMA2, effects: Effects | None = None,
            allow_mass_outside_range: bool = False, allow_foreign_gains: bool = False,
            progress: Callable[[str], None] | None = None) -> CompareResult:
    """`validate compare`: the controllers (passive added as the reference) at every mass
    (default the range's ends and nominal) and delay (default 0, half the bound, the bound),
    on both models, with exact analysis and certificates; `result.standings` is the
    leaderboard."""
    v = _as_vehicle(vehicle)
    for m in masses_kg or ():
        _check_mass(v, "masses_kg", m, allow_mass_outside_range)
    chosen = tuple(c for c in _controllers(controllers, v, allow_foreign_gains)
                   if not c.is_passive)
    config = CompareConfig(controllers=chosen, vehicle=v,
                           masses_kg=None if masses_kg is None else tuple(masses_kg),
                           delays_s=None if delays_s is None else tuple(delays_s),
                           effects=effects or Effects.of_vehicle(v), n_roads=n_roads, seed=seed,
                           gamma2=gamma2)
    config.check()
    return run_compare(config, progress=progress)

