"""The Python API of `validate`: the bump, the random roads, the comparison and the frequency
response (`frf`) as functions that return the same typed results as the commands
(`BumpResult`, `RandomResult`, `CompareResult`, `FrfResult`), with the same checks: a mass
outside the vehicle's design range is refused unless `allow_mass_outside_range` (then a
`UserWarning`), a controller designed for another vehicle is refused unless
`allow_foreign_gains` (then its note is on every result).

A controller may be given as:
  - a name: "passive", "state" / "output" (the published gains: on the paper's vehicle, or
    on another with `allow_foreign_gains`, noted as foreign on every result), or
    a built-in of `validate compare` ("paper-state", "paper-output", "lqr", "skyhook",
    "hinf"), computed for the vehicle;
  - a path to a controller file (static or lti: a file is data and never names code);
  - a controller object (designer.Gains, designer.LTIController, designer.PythonController);
  - a python-control StateSpace or TransferFunction from the state (4 inputs) to the force,
    named `name` by `controller(system, name=..., C_y=...)` for any other measurement; it
    must be proper, and continuous (dt 0 or None) or discrete with its sample time in
    seconds (dt=True is refused);
  - a Python controller: a class (built with no arguments for each simulation) or an object
    (copied for each) with reset() and step(t_s, y) -> u [N], checked by building, resetting
    and stepping it once before any simulation (designer.python_controller). Code runs only
    when it is given here as code.

    import validate
    result = validate.bump(["passive", "state"], mass_kg=256, delay_s=0.05)
    result.outcomes[1].comparison.mujoco.peaks["sprung_accel_m_per_s2"]

A whole car (`vehicle` "paper-half-car", "paper-full-car", a WholeCar or a file with a
[whole_car] table) takes `load_case` (and `bump_side`, `coherence`) instead of `mass_kg` and
gives what `validate bump|random --vehicle WHOLE_CAR` gives, per corner and body:

    result = validate.bump(["passive", "state"], vehicle="paper-full-car", load_case="full",
                           bump_side="left")
    result.outcomes[1].corners[0].metrics_of("mujoco").peaks["sprung_accel_m_per_s2"]

Every scenario is built by the factory the command line uses (validate.scenarios.bump,
random, whole_car), which checks every keyword once.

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

Every argument is checked before any simulation (suite.checks): a wrong type or value raises
an InputError (or one of its subclasses) naming the keyword and the value. A number is an int
or a float (numpy scalars too), never a boolean or a string; `seed` an integer >= 0.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import validate.present.plots  # noqa: F401  (registers the results' .plot())
from designer import api as designer_api
from designer.controllers import LTIController, PythonController, controller_note
from designer.errors import ParameterError
from designer.gains import Gains, paper_gains
from designer.parameters import DEFAULT_GAMMA2, N_STATES
from designer.vehicles import Vehicle, WholeCar, whole_car_of
from mjcf.quarter_car import Effects
from suite import checks
from suite.errors import InputError
from validate.scenarios import compare as compare_scenario
from validate.scenarios import frf as frf_scenario
from validate.scenarios.bump import BumpResult, bump_scenario, run_bump
from validate.scenarios.compare import CompareConfig, CompareResult, run_compare
from validate.scenarios.inputs import Names, Option
from validate.scenarios.random import RandomResult, random_road_scenario, run_random
from validate.scenarios.road import DEFAULT_LEAD_IN_S, RoadResult, road_scenario, run_road
from validate.scenarios.whole_car import (
    WholeCarBumpResult,
    WholeCarRandomResult,
    run_whole_car_bump,
    run_whole_car_random,
    whole_car_bump_scenario,
    whole_car_random_scenario,
)
from validate.sim.controllers import Controller, published_refusal
from validate.sim.defaults import BUMP_TIMESTEP_S, RANDOM_N_ROADS, RANDOM_TIMESTEP_S
from validate.sim.delay import DelayProfile
from validate.sim.load import LoadEvent
from validate.sim.profiles import RoadProfile
from validate.sim.roads import Bump, kmh_to_m_per_s
from validate.sim.timegrid import delay_steps

__all__ = ["bump", "random_road", "road", "frf", "compare", "controller", "load_vehicle", "BumpResult",
           "RandomResult", "CompareResult", "Effects", "Bump"]

load_vehicle = designer_api.load_vehicle

ControllerLike = str | os.PathLike | Gains | LTIController | PythonController | Controller | Any
VehicleLike = str | os.PathLike | Vehicle | None
_SPECS = (Gains, LTIController, PythonController)
_KINDS_TEXT = ("a controller name, the path of a controller file, a controller object (Gains, "
               "LTIController, PythonController), a python-control StateSpace or "
               "TransferFunction, or a Python controller (a class or an object with reset() and "
               "step())")


def _vehicle(vehicle: Any) -> Vehicle:
    return designer_api.vehicle_of(vehicle, error=InputError)


def _whole_car(vehicle: Any) -> WholeCar | None:
    """The vehicle as a WholeCar when it names one (designer.vehicles.whole_car_of)."""
    return whole_car_of(vehicle)


def _is_control_system(obj: Any) -> bool:
    return type(obj).__module__.partition(".")[0] == "control"


def _is_python_controller(obj: Any) -> bool:
    return isinstance(obj, type) or any(callable(getattr(obj, m, None)) for m in ("reset", "step"))


def _controller(obj: Any, keyword: str, v: Vehicle, *, name: str | None = None,
                C_y: np.ndarray | None = None, allow_foreign: bool = False) -> Controller:
    """One controller (module docstring) given as `keyword`, checked against vehicle `v`."""
    if C_y is not None and not (_is_control_system(obj) or _is_python_controller(obj)):
        raise InputError(f"C_y applies to a python-control system or a Python controller, not "
                         f"to {checks.show(obj)}")
    if isinstance(obj, Controller):
        return obj if name is None else Controller(name, obj.spec, obj.note)
    if isinstance(obj, str) and obj == "passive":
        return Controller("passive", None)
    if isinstance(obj, str) and obj in ("state", "output"):
        if not (v.is_paper or allow_foreign):
            raise published_refusal(keyword, (obj,), v.name, allow_flag="allow_foreign_gains=True",
                                    files_flag=f"'paper-{obj}' (designed for it) or a controller")
        spec = paper_gains(obj)
        return Controller(name or obj, spec, controller_note(
            spec, v, allow_foreign=allow_foreign, source=f"the published {obj}-feedback gains",
            allow_flag="allow_foreign_gains=True"))
    if isinstance(obj, str) and obj in compare_scenario.BUILTIN_CONTROLLERS:
        c = compare_scenario.builtin_controller(obj, v)
        return Controller(name or c.name, c.spec, c.note)
    if checks.is_path(obj):
        checks.path(keyword, obj)
        if not Path(obj).is_file():
            raise InputError(f"{keyword} {str(obj)!r} is neither a built-in (passive, state, "
                             f"output, {', '.join(compare_scenario.BUILTIN_CONTROLLERS)}) nor "
                             f"a controller file")
        spec, source = designer_api.load_controller(obj), f"controller file {str(obj)!r}"
    elif isinstance(obj, _SPECS):
        spec, source = obj, f"controller {obj.name!r}"
    elif _is_control_system(obj):
        C_y = np.eye(N_STATES) if C_y is None else C_y
        system = designer_api.control_system(obj, n_inputs=C_y.shape[0], keyword=keyword)
        spec = designer_api.lti_from_control(system, name=name or "controller", C_y=C_y,
                                             vehicle=v)
        source = f"controller {spec.name!r}"
    elif _is_python_controller(obj):
        from designer.controllers import python_controller

        spec = checks.prefixed(keyword, lambda: python_controller(
            obj, name=name, C_y=None if C_y is None else C_y.tolist()))
        source = f"python controller {spec.name!r}"
    else:
        raise InputError(f"{keyword} must be {_KINDS_TEXT}, got {checks.show(obj)}")
    note = controller_note(spec, v, allow_foreign=allow_foreign, source=source,
                           allow_flag="allow_foreign_gains=True")
    return Controller(name or spec.name, spec, note)


def controller(obj: ControllerLike, *, name: str | None = None, C_y: Any = None,
               vehicle: VehicleLike = None, allow_foreign_gains: bool = False) -> Controller:
    """One controller checked against the vehicle: designed for it, recording no vehicle (a
    note), or foreign (refused unless `allow_foreign_gains`, then a note).

    Parameters
    ----------
    obj : str, os.PathLike, a controller object, a python-control system or a Python controller
        The controller, in any of the forms of the module docstring (a Controller as is).
    name : str or None
        Its name in every result (default None: its own).
    C_y : array_like or None
        The measurement y = C_y x (p x 4, finite, not all zeros) of a python-control system
        (default None: the whole state) or of a Python controller (default: its class's).
    vehicle : str, os.PathLike, Vehicle or None
        A preset name, a vehicle file or a Vehicle (default None: the paper's).
    allow_foreign_gains : bool
        Accept a controller designed for another vehicle (with a note).

    Returns
    -------
    validate.sim.controllers.Controller

    Raises
    ------
    InputError
        Naming the keyword, before any simulation: another type or value, a controller that is
        neither a built-in nor a file, an improper or `dt=True` python-control system, foreign
        gains (GainsFileError); a Python controller that cannot be built, reset or stepped.
    """
    if name is not None:
        checks.string("name", name)
    C_y = designer_api.measurement(C_y, keyword="C_y", error=InputError)
    allow = checks.boolean("allow_foreign_gains", allow_foreign_gains)
    return _controller(obj, "obj", _vehicle(vehicle), name=name, C_y=C_y, allow_foreign=allow)


def _labelled(items: Any) -> list[tuple[str, Any]]:
    if checks.is_path(items) or not isinstance(items, Sequence):
        return [("controllers", items)]
    return [(f"controllers[{i}]", c) for i, c in enumerate(checks.sequence("controllers", items))]


def _distinct(out: tuple[Controller, ...]) -> tuple[Controller, ...]:
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise InputError(f"controllers: their names must differ, got {names} (rename with "
                         f"validate.controller(obj, name=...))")
    return out


def _default_controllers(published: bool) -> tuple[str, ...]:
    """`controllers=None`: the passive suspension and the published gains where they may run
    (the paper's vehicle, or allow_foreign_gains), else the passive suspension alone."""
    return ("passive", "state", "output") if published else ("passive",)


def _controllers(items: Any, v: Vehicle, allow_foreign: bool) -> tuple[Controller, ...]:
    """The controllers of a `controllers=` argument: a non-empty list (or one controller),
    each checked as `controllers[i]`, their names distinct."""
    if items is None:
        items = _default_controllers(v.is_paper or allow_foreign)
    return _distinct(tuple(_controller(c, where, v, allow_foreign=allow_foreign)
                           for where, c in _labelled(items)))


def _whole_car_controllers(items: Any, car: WholeCar, allow_foreign: bool
                           ) -> tuple[Controller, ...]:
    """The controllers of a `controllers=` argument for a whole car, as the command line
    takes them: the published gains designed for every corner (car.corners_are_paper), or
    allowed with the car's foreign note; any other controller checked against each distinct
    corner's quarter-car vehicle, its notes joined."""
    if items is None:
        items = _default_controllers(car.corners_are_paper or allow_foreign)
    vehicles = car.corner_vehicles
    out = []
    for where, obj in _labelled(items):
        if isinstance(obj, str) and obj in ("state", "output"):
            if not (car.corners_are_paper or allow_foreign):
                raise published_refusal(where, (obj,), car.name,
                                        allow_flag="allow_foreign_gains=True",
                                        files_flag="a controller designed for its corners")
            out.append(Controller(obj, paper_gains(obj), car.published_gains_note))
            continue
        c = _controller(obj, where, vehicles[0], allow_foreign=allow_foreign)
        if c.spec is None:
            out.append(c)
            continue
        notes = [c.note] + [controller_note(c.spec, v, allow_foreign=allow_foreign,
                                            source=f"{where} {c.name!r}",
                                            allow_flag="allow_foreign_gains=True")
                            for v in vehicles[1:]]
        out.append(Controller(c.name, c.spec, "; ".join(dict.fromkeys(n for n in notes if n))
                              or None))
    return _distinct(tuple(out))


def _warn(message: str) -> None:
    warnings.warn(message, UserWarning, stacklevel=4)


def _mass(v: Vehicle, what: str, mass_kg: float, allow: bool) -> None:
    """A mass inside the vehicle's design range, or outside it with `allow` (a warning)."""
    try:
        warning = v.check_mass(what, mass_kg, allow=allow, allow_flag="allow_mass_outside_range=True")
    except ParameterError as exc:
        raise InputError(str(exc)) from None
    if warning:
        warnings.warn(warning, UserWarning, stacklevel=3)


def _common(*, allow_foreign_gains: Any, progress: Any) -> tuple[bool, Any]:
    return (checks.boolean("allow_foreign_gains", allow_foreign_gains),
            checks.function("progress", progress))


def _refuse_whole_car_keywords(vehicle: Vehicle, **given: Any) -> None:
    for keyword, value in given.items():
        if value is not None:
            raise InputError(f"{keyword} applies to a whole car (a half or full car), not to the "
                             f"quarter car {vehicle.name!r}")


def bump(controllers: Sequence[ControllerLike] | None = None, *,
         mass_kg: float | None = None, delay_s: float | None = None,
         vehicle: VehicleLike = None, road: Bump | None = None,
         timestep_s: float = BUMP_TIMESTEP_S, effects: Effects | None = None,
         estimated_mass_kg: float | None = None, delay_profile: DelayProfile | None = None,
         mass_estimator: Any = None, load_events: Sequence[LoadEvent] = (),
         load_case: str | None = None, bump_side: str | None = None,
         allow_mass_outside_range: bool = False, allow_foreign_gains: bool = False,
         progress: Callable[[str], None] | None = None) -> BumpResult | WholeCarBumpResult:
    """`validate bump`: the controllers on the vehicle's bump (or `road`), on MuJoCo and on
    the linear model; for a whole car (`vehicle` a half or full car: a WholeCar, a whole-car
    preset such as "paper-full-car" or a file with a [whole_car] table) on a two-track bump,
    each corner against its quarter car, as `validate bump --vehicle WHOLE_CAR` gives it.
    The scenario comes from the factory the command line uses
    (validate.scenarios.bump.bump_scenario, whole_car.whole_car_bump_scenario).

    Parameters
    ----------
    controllers : list of controllers, one, or None
        A non-empty list of controllers in the forms of the module docstring, names distinct
        (default None: passive, state and output where the published gains may run, i.e. on
        the paper's vehicle or with `allow_foreign_gains`; passive alone otherwise).
    mass_kg : float or None
        The true sprung mass [kg] of a quarter car (required for one), finite and > 0, inside
        the vehicle's design range unless `allow_mass_outside_range`; refused for a whole car
        (its load case sets every corner's mass).
    delay_s : float or None
        The actuator delay [s], in [0, 1] and whole time steps (default None: the delay
        profile's largest delay, else 0).
    vehicle : str, os.PathLike, Vehicle, WholeCar or None
        A preset name, a vehicle file, a Vehicle or a WholeCar (default None: the paper's).
    road : Bump or None
        The bump (default None: the vehicle's); for a whole car its height, length and speed.
    timestep_s : float
        The simulation time step [s], in (0, 0.01].
    effects : Effects or None
        MuJoCo-only effects (default None: the vehicle's).
    estimated_mass_kg : float or None
        The mass [kg] K(alpha) is scheduled on, finite and > 0 (default None: the true mass;
        a quarter car only).
    delay_profile : DelayProfile or None
        A time-varying delay (validate.sim.delay) instead of the constant delay_s (a quarter
        car only).
    mass_estimator : str, a mass estimator object, or None
        "rls", or an estimator of validate.sim.estimation, scheduling K(alpha) online (a
        quarter car only).
    load_events : list of LoadEvent
        Changes of the sprung mass during the run (times [s] from its start; a quarter car
        only).
    load_case : str or None
        A whole car's load case (default None: "empty", nothing added).
    bump_side : str or None
        A whole car's bump track: "left", "right" or "both" (default None: both; a half car
        has both only).
    allow_mass_outside_range : bool
        Run masses outside the design range (with a UserWarning); for a whole car, schedule a
        corner outside its axle's range at its own mass instead of clipping it.
    allow_foreign_gains : bool
        Run controllers designed for another vehicle, the published gains included (with a
        note on every result).
    progress : callable or None
        Called with one line of text as each run starts.

    Returns
    -------
    BumpResult, or WholeCarBumpResult for a whole car
        A whole car's result has one outcome per controller with every corner's comparison
        and the body's metrics (validate.scenarios.whole_car).

    Raises
    ------
    InputError
        Naming the keyword and the value, before any simulation (ScenarioError, RoadError,
        GainsFileError ... for the checks of the scenario, the road and the controllers).
    """
    allow_foreign, progress = _common(allow_foreign_gains=allow_foreign_gains, progress=progress)
    checks.instance("road", road, Bump, "a validate.sim.roads.Bump")
    geometry = {} if road is None else dict(bump_height_m=road.height_m,
                                            bump_length_m=road.length_m,
                                            speed_m_per_s=road.speed_m_per_s)
    whole = _whole_car(vehicle)
    if whole is not None:
        scenario = whole_car_bump_scenario(
            whole, _whole_car_controllers(controllers, whole, allow_foreign),
            load_case=load_case, bump_side=bump_side, delay_s=delay_s, timestep_s=timestep_s,
            effects=effects, allow_mass_outside_range=allow_mass_outside_range,
            mass_kg=mass_kg, estimated_mass_kg=estimated_mass_kg, delay_profile=delay_profile,
            mass_estimator=mass_estimator, load_events=load_events, **geometry)
        for line in scenario.warnings:
            _warn(line)
        return run_whole_car_bump(scenario, progress=progress)
    v = _vehicle(vehicle)
    _refuse_whole_car_keywords(v, load_case=load_case, bump_side=bump_side)
    scenario = bump_scenario(
        v, _controllers(controllers, v, allow_foreign), mass_kg=mass_kg, delay_s=delay_s,
        timestep_s=timestep_s, effects=effects, estimated_mass_kg=estimated_mass_kg,
        delay_profile=delay_profile, mass_estimator=mass_estimator, load_events=load_events,
        allow_mass_outside_range=allow_mass_outside_range, warn=_warn, **geometry)
    return run_bump(scenario, progress=progress, mass_references=True)


def random_road(controllers: Sequence[ControllerLike] | None = None, *,
                mass_kg: float | None = None, delay_s: float | None = None,
                vehicle: VehicleLike = None, road_class: str | None = None,
                speed_kmh: float | None = None, n_roads: int = RANDOM_N_ROADS, seed: int = 0,
                timestep_s: float = RANDOM_TIMESTEP_S, effects: Effects | None = None,
                estimated_mass_kg: float | None = None,
                delay_profile: DelayProfile | None = None, mass_estimator: Any = None,
                load_events: Sequence[LoadEvent] = (), load_case: str | None = None,
                coherence: str | None = None, allow_mass_outside_range: bool = False,
                allow_foreign_gains: bool = False,
                progress: Callable[[str], None] | None = None
                ) -> RandomResult | WholeCarRandomResult:
    """`validate random`: the controllers on `n_roads` seeded random roads, on both models;
    for a whole car (`vehicle` a half or full car) on two-track roads, RMS per corner and of
    the body, each corner against its quarter car, as `validate random --vehicle WHOLE_CAR`
    gives it. The scenario comes from the factory the command line uses
    (validate.scenarios.random.random_road_scenario, whole_car.whole_car_random_scenario).

    Parameters
    ----------
    controllers : list of controllers, one, or None
        A non-empty list of controllers in the forms of the module docstring, names distinct
        (default None: passive, state and output where the published gains may run, i.e. on
        the paper's vehicle or with `allow_foreign_gains`; passive alone otherwise).
    mass_kg : float or None
        The true sprung mass [kg] of a quarter car (required for one), finite and > 0, inside
        the vehicle's design range unless `allow_mass_outside_range`; refused for a whole car.
    delay_s : float or None
        The actuator delay [s], in [0, 1] and whole time steps (default None: the delay
        profile's largest delay, else 0).
    vehicle : str, os.PathLike, Vehicle, WholeCar or None
        A preset name, a vehicle file, a Vehicle or a WholeCar (default None: the paper's).
    road_class : str or None
        The ISO 8608 class "B", "C" or "D" (default None: the vehicle's).
    speed_kmh : float or None
        The vehicle speed [km/h], finite and > 0 (default None: the vehicle's).
    n_roads : int
        The number of random roads, an integer >= 1.
    seed : int
        The seed of the roads, an integer >= 0.
    timestep_s : float
        The simulation time step [s], in (0, 0.01].
    effects : Effects or None
        MuJoCo-only effects (default None: the vehicle's).
    estimated_mass_kg : float or None
        The mass [kg] K(alpha) is scheduled on, finite and > 0 (default None: the true mass;
        a quarter car only).
    delay_profile : DelayProfile or None
        A time-varying delay (validate.sim.delay) instead of the constant delay_s (a quarter
        car only).
    mass_estimator : str, a mass estimator object, or None
        "rls", or an estimator of validate.sim.estimation, scheduling K(alpha) online (a
        quarter car only).
    load_events : list of LoadEvent
        Changes of the sprung mass (times [s] from the start of the RMS window; a quarter
        car only).
    load_case : str or None
        A whole car's load case (default None: "empty", nothing added).
    coherence : str or None
        A whole car's left/right coherence of the two tracks: "isotropic" (the default) or
        "in_phase" (both tracks one road).
    allow_mass_outside_range : bool
        Run masses outside the design range (with a UserWarning); for a whole car, schedule a
        corner outside its axle's range at its own mass instead of clipping it.
    allow_foreign_gains : bool
        Run controllers designed for another vehicle, the published gains included (with a
        note on every result).
    progress : callable or None
        Called with one line of text as each run starts.

    Returns
    -------
    RandomResult, or WholeCarRandomResult for a whole car

    Raises
    ------
    InputError
        Naming the keyword and the value, before any simulation (ScenarioError, RoadError,
        GainsFileError ... for the checks of the scenario, the road and the controllers).
    """
    allow_foreign, progress = _common(allow_foreign_gains=allow_foreign_gains, progress=progress)
    speed_kmh = checks.optional_number("speed_kmh", speed_kmh, positive=True)
    speed = None if speed_kmh is None else kmh_to_m_per_s(speed_kmh)
    names = Names({"speed_m_per_s": Option("speed_kmh", 3.6)})
    whole = _whole_car(vehicle)
    if whole is not None:
        scenario = whole_car_random_scenario(
            whole, _whole_car_controllers(controllers, whole, allow_foreign),
            load_case=load_case, delay_s=delay_s, timestep_s=timestep_s, road_class=road_class,
            speed_m_per_s=speed, n_roads=n_roads, seed=seed, coherence=coherence,
            effects=effects, allow_mass_outside_range=allow_mass_outside_range, names=names,
            mass_kg=mass_kg, estimated_mass_kg=estimated_mass_kg, delay_profile=delay_profile,
            mass_estimator=mass_estimator, load_events=load_events)
        for line in scenario.warnings:
            _warn(line)
        return run_whole_car_random(scenario, progress=progress)
    v = _vehicle(vehicle)
    _refuse_whole_car_keywords(v, load_case=load_case, coherence=coherence)
    scenario = random_road_scenario(
        v, _controllers(controllers, v, allow_foreign), mass_kg=mass_kg, delay_s=delay_s,
        timestep_s=timestep_s, road_class=road_class, speed_m_per_s=speed, n_roads=n_roads,
        seed=seed, effects=effects, estimated_mass_kg=estimated_mass_kg,
        delay_profile=delay_profile, mass_estimator=mass_estimator, load_events=load_events,
        allow_mass_outside_range=allow_mass_outside_range, names=names, warn=_warn)
    return run_random(scenario, progress=progress, mass_references=True)


def road(path: str | os.PathLike | RoadProfile,
         controllers: Sequence[ControllerLike] | None = None, *,
         speed_kmh: float | None = None, mass_kg: float | None = None,
         delay_s: float | None = None, vehicle: VehicleLike = None,
         timestep_s: float = RANDOM_TIMESTEP_S, track_offset_m: float = 0.0,
         lead_in_s: float = DEFAULT_LEAD_IN_S, resample: bool = False,
         fill_nan: str | None = None, load_case: str | None = None,
         effects: Effects | None = None, allow_mass_outside_range: bool = False,
         allow_foreign_gains: bool = False,
         progress: Callable[[str], None] | None = None) -> RoadResult | WholeCarBumpResult:
    """`validate road`: the controllers over a measured road profile at one speed, on MuJoCo
    and on the linear model, with the road's IRI and ISO 8608 class; for a whole car each
    wheel on its own track, each corner against its quarter car, as `validate road --vehicle
    WHOLE_CAR` gives it. The scenario comes from the factory the command line uses
    (validate.scenarios.road.road_scenario).

    Parameters
    ----------
    path : str, os.PathLike or RoadProfile
        An OpenCRG file (.crg, read with pyopencrg and its modifiers), a CSV profile whose
        header gives every column's unit (validate.sim.profiles), or a RoadProfile.
    controllers : list of controllers, one, or None
        A non-empty list of controllers in the forms of the module docstring, names distinct
        (default None: passive, state and output where the published gains may run, i.e. on
        the paper's vehicle or with `allow_foreign_gains`; passive alone otherwise).
    speed_kmh : float
        The vehicle's speed [km/h], required, > 0: the samples' spacing over it must be a
        whole number of time steps (else `resample`).
    mass_kg : float or None
        The true sprung mass [kg] of a quarter car (required for one), finite and > 0, inside
        the vehicle's design range unless `allow_mass_outside_range`; refused for a whole car
        (its load case sets every corner's mass).
    delay_s : float or None
        The actuator delay [s], >= 0 and whole time steps (default None: 0).
    vehicle : str, os.PathLike, Vehicle, WholeCar or None
        A preset name, a vehicle file, a Vehicle or a WholeCar (default None: the paper's).
    timestep_s : float
        The simulation time step [s], in (0, 0.01].
    track_offset_m : float
        The lateral offset [m] of a quarter car's wheel on the profile, or of a whole car's
        centre line (its wheels at +/- half the front track about it); positive to the left.
    lead_in_s : float
        The time [s] at the start left out of every number (the car starts at rest as if
        from a flat road), >= 0 and whole time steps.
    resample : bool
        Evaluate the profile between its samples (linear interpolation) where their spacing
        over the speed is not whole time steps, instead of refusing the road.
    fill_nan : str or None
        Fill NaN cells of the profile: "linear" (along each track) or "crg" (OpenCRG's own
        fill); None refuses a profile with NaN cells on a wheel's track.
    load_case : str or None
        A whole car's load case (default None: "empty", nothing added).
    effects : Effects or None
        MuJoCo-only effects (default None: the vehicle's).
    allow_mass_outside_range : bool
        Run masses outside the design range (with a UserWarning); for a whole car, schedule a
        corner outside its axle's range at its own mass instead of clipping it.
    allow_foreign_gains : bool
        Run controllers designed for another vehicle, the published gains included (with a
        note on every result).
    progress : callable or None
        Called with one line of text as each run starts.

    Returns
    -------
    RoadResult, or WholeCarBumpResult for a whole car
        A quarter car's result is a BumpResult with the profile, its IRI and ISO 8608 class
        (validate.scenarios.road); a whole car's has every corner's comparison.

    Raises
    ------
    InputError
        Naming the keyword and the value, before any simulation (RoadError for a damaged,
        truncated or unusable profile file; ScenarioError, GainsFileError ... for the checks
        of the scenario and the controllers).
    """
    allow_foreign, progress = _common(allow_foreign_gains=allow_foreign_gains, progress=progress)
    speed_kmh = checks.optional_number("speed_kmh", speed_kmh, positive=True)
    speed = None if speed_kmh is None else kmh_to_m_per_s(speed_kmh)
    names = Names({"speed_m_per_s": Option("speed_kmh", 3.6)})
    keywords = dict(speed_m_per_s=speed, delay_s=delay_s, timestep_s=timestep_s,
                    track_offset_m=track_offset_m, lead_in_s=lead_in_s, resample=resample,
                    fill_nan=fill_nan, effects=effects,
                    allow_mass_outside_range=allow_mass_outside_range, names=names)
    whole = _whole_car(vehicle)
    if whole is not None:
        scenario = road_scenario(whole, _whole_car_controllers(controllers, whole, allow_foreign),
                                 path, mass_kg=mass_kg, load_case=load_case, **keywords)
        return run_whole_car_bump(scenario, progress=progress)
    v = _vehicle(vehicle)
    scenario = road_scenario(v, _controllers(controllers, v, allow_foreign), path,
                             mass_kg=mass_kg, load_case=load_case, warn=_warn, **keywords)
    return run_road(scenario, progress=progress)


def compare(controllers: Sequence[ControllerLike] = compare_scenario.BUILTIN_CONTROLLERS, *,
            vehicle: VehicleLike = None, masses_kg: Sequence[float] | None = None,
            delays_s: Sequence[float] | None = None, n_roads: int = compare_scenario.DEFAULT_N_ROADS,
            seed: int = 0, gamma2: float = DEFAULT_GAMMA2, effects: Effects | None = None,
            bump_timestep_s: float = BUMP_TIMESTEP_S, allow_mass_outside_range: bool = False,
            allow_foreign_gains: bool = False,
            progress: Callable[[str], None] | None = None) -> CompareResult:
    """`validate compare`: the controllers (passive added as the reference) at every mass and
    delay, on both models, with exact analysis and certificates.

    Parameters
    ----------
    controllers : list of controllers, or one
        A non-empty list of controllers in the forms of the module docstring (besides
        passive), names distinct (default: the built-ins).
    vehicle : str, os.PathLike, Vehicle or None
        A preset name, a vehicle file or a Vehicle (default None: the paper's).
    masses_kg : list of float or None
        Sprung masses [kg], each finite and > 0, inside the design range unless
        `allow_mass_outside_range` (default None: the range's ends and nominal).
    delays_s : list of float or None
        Actuator delays [s], each in [0, 1] and whole steps of both time steps, at least one
        within the vehicle's delay bound (default None: 0, half the bound, the bound).
    n_roads : int
        Random roads per (controller, mass, delay), an integer >= 1.
    seed : int
        The seed of the roads, an integer >= 0.
    gamma2 : float
        The GH2 bound gamma_2 of the certificates [-], in [1e-3, 1e6].
    effects : Effects or None
        MuJoCo-only effects (default None: the vehicle's).
    bump_timestep_s : float
        The bump runs' time step [s] (default 1e-4, the paper's bump; 1e-3 is a quick look),
        the random roads' 1 ms step a whole number of them.
    allow_mass_outside_range : bool
        Run masses outside the design range (with a UserWarning).
    allow_foreign_gains : bool
        Run controllers designed for another vehicle (with a note on every result).
    progress : callable or None
        Called with one line of text as each part starts.

    Returns
    -------
    CompareResult
        `result.standings` is the leaderboard.

    Raises
    ------
    InputError
        Naming the keyword and the value, before any simulation or design.
    """
    masses = None if masses_kg is None else checks.numbers_of("masses_kg", masses_kg, positive=True)
    bump_dt = compare_scenario.bump_timestep(Names({"timestep_s": "bump_timestep_s"}),
                                             bump_timestep_s)
    delays = None if delays_s is None else checks.numbers_of("delays_s", delays_s, nonnegative=True)
    for i, d in enumerate(delays or ()):
        for dt in (bump_dt, RANDOM_TIMESTEP_S):
            checks.prefixed(f"delays_s[{i}]", lambda d=d, dt=dt: delay_steps(d, dt))
    n_roads = checks.integer("n_roads", n_roads, minimum=1)
    seed = checks.integer("seed", seed, minimum=0)
    gamma2 = designer_api.gamma2_of(gamma2, error=InputError)
    effects = checks.instance("effects", effects, Effects, "an mjcf.quarter_car.Effects")
    allow_mass = checks.boolean("allow_mass_outside_range", allow_mass_outside_range)
    allow_foreign = checks.boolean("allow_foreign_gains", allow_foreign_gains)
    progress = checks.function("progress", progress)
    v = _vehicle(vehicle)
    for m in masses or ():
        _mass(v, "masses_kg", m, allow_mass)
    if delays is not None and not any(d <= v.delay_bound_s * (1 + 1e-9) for d in delays):
        # the rule of CompareConfig, here before the built-in controllers are designed
        raise InputError(f"delays_s {list(delays)}: none is within the delay bound "
                         f"{v.delay_bound_s:g} s of vehicle {v.name!r}, up to which the "
                         f"leaderboard ranks (delays beyond it are shown beside)")
    chosen = tuple(c for c in _controllers(controllers, v, allow_foreign) if not c.is_passive)
    if not chosen:
        raise InputError("controllers must name at least one controller besides passive")
    config = CompareConfig(controllers=chosen, vehicle=v, masses_kg=masses, delays_s=delays,
                           effects=effects or Effects.of_vehicle(v), n_roads=n_roads, seed=seed,
                           gamma2=gamma2, bump_timestep_s=bump_dt)
    config.check()
    return run_compare(config, progress=progress)


def frf(controllers: Sequence[ControllerLike] | None = None, *, vehicle: VehicleLike = None,
        mass_kg: float | None = None, delay_s: float | None = None, load_case: str | None = None,
        post: str | None = None, frequencies_hz: Sequence[float] | None = None,
        amplitude_m_per_s: float = frf_scenario.DEFAULT_AMPLITUDE_M_PER_S,
        timestep_s: float = frf_scenario.DEFAULT_TIMESTEP_S,
        allow_mass_outside_range: bool = False, allow_foreign_gains: bool = False
        ) -> frf_scenario.FrfResult:
    """`validate frf`: the steady-state gain from road velocity to each performance output per
    frequency, on MuJoCo and on the linear model beside the exact analysis, as
    `validate frf` gives it (validate.scenarios.frf): a quarter car with the sine at the exact
    H-inf peak replayed; a whole car on a four-post rig, every corner beside
    designer.whole_car_exact and beside its own quarter car.

    Parameters
    ----------
    controllers : list of controllers, one, or None
        Controllers in the forms of the module docstring, names distinct; passive is left
        out (default None: "state"). A whole car takes static gains.
    vehicle : str, os.PathLike, Vehicle, WholeCar or None
        A preset name, a vehicle file, a Vehicle or a WholeCar (default None: the paper's).
    mass_kg : float or None
        A quarter car's sprung mass [kg] (default None: the lightest of its table masses);
        refused for a whole car (its load case sets every corner's mass).
    delay_s : float or None
        The constant actuator delay [s], whole steps of timestep_s and of its half (default
        None: the vehicle's delay bound).
    load_case : str or None
        A whole car's load case (default None: "empty").
    post : str or None
        A whole car's four-post pattern, one of validate.scenarios.frf.POSTS (default None:
        "heave", every wheel in phase; "roll" and "warp" need a full car).
    frequencies_hz : list of float or None
        The frequencies [Hz], each > 0, distinct, at most 200, below an eighth of the Nyquist
        rate (default None: 16 log-spaced from 0.5 to 30 Hz); each is run at the nearest
        whole number of steps per period.
    amplitude_m_per_s : float
        The road-velocity amplitude [m/s] of every post, in [1e-6, 1].
    timestep_s : float
        The time step [s]; every frequency also runs at its half.
    allow_mass_outside_range : bool
        Run a quarter car's mass outside the design range (with a UserWarning).
    allow_foreign_gains : bool
        Run controllers designed for another vehicle, the published gains included.

    Returns
    -------
    FrfResult
        One ControllerFrf per controller (WholeCarControllerFrf for a whole car: (n_c, k)
        gains per output) and the quarter car's H-inf replays.

    Raises
    ------
    InputError
        Naming the keyword and the value, before any simulation (ScenarioError for the
        sweep's checks).
    """
    allow_foreign, _ = _common(allow_foreign_gains=allow_foreign_gains, progress=None)
    allow_mass = checks.boolean("allow_mass_outside_range", allow_mass_outside_range)
    freqs = (frf_scenario.default_frequencies_hz() if frequencies_hz is None else
             checks.numbers_of("frequencies_hz", frequencies_hz, positive=True))
    delay = checks.optional_number("delay_s", delay_s, nonnegative=True)
    keywords = dict(frequencies_hz=freqs, timestep_s=checks.number("timestep_s", timestep_s,
                                                                   positive=True),
                    amplitude_m_per_s=checks.number("amplitude_m_per_s", amplitude_m_per_s))
    items = ("state",) if controllers is None else controllers
    whole = _whole_car(vehicle)
    if whole is not None:
        if mass_kg is not None:
            raise InputError(f"mass_kg {checks.show(mass_kg)}: a whole car's load case sets "
                             f"every corner's mass")
        chosen = _whole_car_controllers(items, whole, allow_foreign)
        sweep = frf_scenario.WholeCarFrfSweep(
            tuple(c for c in chosen if not c.is_passive), whole,
            whole.load_case(None if load_case is None else checks.string("load_case", load_case)),
            whole.design.delay_bound_s if delay is None else delay,
            post=checks.string("post", post) if post is not None else "heave", **keywords)
        for line in filter(None, (s.warning() for s in sweep.schedule)):
            _warn(line)
        return frf_scenario.run_whole_car_frf(sweep)
    v = _vehicle(vehicle)
    _refuse_whole_car_keywords(v, load_case=load_case, post=post)
    mass = (min(v.table_masses_kg) if mass_kg is None
            else checks.number("mass_kg", mass_kg, positive=True))
    _mass(v, "mass_kg", mass, allow_mass)
    chosen = tuple(c for c in _controllers(items, v, allow_foreign) if not c.is_passive)
    sweep = frf_scenario.FrfSweep(chosen, v.car, mass, v.delay_bound_s if delay is None else delay,
                     **keywords)
    return frf_scenario.run_frf(sweep)
