"""`validate bump` and `validate random` for a whole car: what runs when --vehicle names a
half or full car (a preset or a file with a [whole_car] table).

The options are those of the quarter car, read from the already parsed namespace, plus
`--load-case NAME` (default "empty": nothing added) and, for the bump, `--bump-side
left|right|both` (default both; a half car only has both); an optional `--coherence
isotropic|in_phase` is read for random roads when the parser has it. Options that do not
apply to a whole car are refused when given: `--mass` (the load case sets every corner's
mass), `--estimated-mass-kg` and `--mass-estimator` (each corner is scheduled on its own
mass), `--delay-profile` (the whole car's delay lines are constant) and `--load-event`.
`--allow-mass-outside-range` schedules a corner outside its axle's design range at its own
mass (K(alpha) extrapolated) instead of at the nearest end of the range; either way the
command warns. Outputs are checked before any work and written before the table is printed
(validate.cli.options), with the exit codes of suite.errors.
"""

from __future__ import annotations

import argparse
import tomllib
from dataclasses import replace
from pathlib import Path

import validate.cli.options as options
from designer.whole_car import (
    WholeCar,
    is_whole_car,
    load_whole_car,
    whole_car_from_toml,
    whole_car_preset_names,
)
from suite import cli, files
from suite.errors import InputError

BUMP_SIDES = ("left", "right", "both")


def whole_car_from_args(args: argparse.Namespace) -> WholeCar | None:
    """The --vehicle as a `WholeCar` when it is one (a whole-car preset, or a file with a
    [whole_car] table), else None (a quarter car: the quarter-car command goes on). Cached on
    `args`; InputError for a whole-car file that is wrong."""
    if getattr(args, "_whole_car", None) is not None:
        return args._whole_car
    name = getattr(args, "vehicle", None)
    if name is None:
        return None
    whole = None
    if name in whole_car_preset_names():
        whole = load_whole_car(name)
    else:
        path = Path(name)
        if path.suffix == ".toml" and path.is_file():
            text = files.read_text(path, what="vehicle file")
            try:
                data = tomllib.loads(text)
            except tomllib.TOMLDecodeError:
                return None  # the quarter-car reader reports it
            if is_whole_car(data):
                whole = whole_car_from_toml(text, source=f"vehicle file {str(path)!r}")
    args._whole_car = whole
    return whole


def _refuse_quarter_car_options(args: argparse.Namespace) -> None:
    for option, attr, why in (
            ("--mass", "mass", "the load case (--load-case) sets every corner's mass"),
            ("--estimated-mass-kg", "estimated_mass_kg", "each corner is scheduled on its own "
                                                         "mass"),
            ("--delay-profile", "delay_profile", "its four delay lines are constant (--delay-ms)"),
            ("--mass-estimator", "mass_estimator", "each corner is scheduled on its own known "
                                                   "mass"),
            ("--load-event", "load_event", "its load is the --load-case, constant over the run")):
        if getattr(args, attr, None) not in (None, []):
            raise InputError(f"{option} does not apply to a whole car: {why}")


def _car(args: argparse.Namespace, vehicle: WholeCar) -> WholeCar:
    """The vehicle with --tyre-damping-n-s-per-m at every tyre, if given."""
    ct = getattr(args, "tyre_damping_n_s_per_m", None)
    if ct is None:
        return vehicle
    ct = options.scaled_option("--tyre-damping-n-s-per-m", "tyre_damping_n_s_per_m",
                               cli.nonnegative("--tyre-damping-n-s-per-m", ct))
    return replace(vehicle, front=replace(vehicle.front, tyre_damping_n_s_per_m=ct),
                   rear=replace(vehicle.rear, tyre_damping_n_s_per_m=ct))


def _effects(args: argparse.Namespace, car: WholeCar):
    """The MuJoCo-only effects of the options, and the vehicle's [effects] where they do not
    say (validate.cli.options.effects_from_args for a whole car)."""
    from mjcf.quarter_car import Effects

    lag_ms = getattr(args, "actuator_lag_ms", None)
    if lag_ms is not None:
        cli.positive("--actuator-lag-ms", lag_ms)
    elif car.actuator_lag:
        lag_ms = car.actuator.lag_s * 1e3
    limit = getattr(args, "actuator_force_limit_n", None)
    if limit is not None:
        cli.positive("--actuator-force-limit-n", limit)
    elif car.actuator_force_limit:
        limit = car.actuator.force_limit_n
    effects = Effects(one_sided_tyre=bool(getattr(args, "one_sided_tyre", False)) or car.one_sided_tyre,
                      bump_stops=bool(getattr(args, "bump_stops", False)) or car.bump_stops,
                      actuator_force_limit_n=limit,
                      actuator_lag_s=None if lag_ms is None else lag_ms * 1e-3)
    damped = [a.tyre_damping_n_s_per_m for a in (car.front, car.rear) if a.tyre_damping_n_s_per_m]
    if effects.one_sided_tyre and damped:
        raise InputError(f"--one-sided-tyre needs c_t = 0 (MuJoCo's tendon damping also acts off "
                         f"the ground), got c_t = {damped[0]:g} N s/m")
    return effects


def controllers_from_args(args: argparse.Namespace, car: WholeCar):
    """The controllers of --controller and --gains for a whole car, each with the note its
    tables must carry. The published gains are designed for the paper's corner: they run
    without a note on a car whose every corner is that corner (designer.whole_car.WholeCar.
    corners_are_paper), with --allow-foreign-gains on any other (noted), and the default
    selection is then "passive". A --gains file is checked against each distinct corner's
    quarter-car vehicle as the quarter-car commands check it (design range spanned, designed
    for it or allowed)."""
    from validate.sim.controllers import Controller, select_controllers

    paper = car.corners_are_paper
    allow = bool(getattr(args, "allow_foreign_gains", False))
    vehicles = {}
    for corner in car.corners:
        v = car.corner_vehicle(corner)
        vehicles.setdefault(v.digest, v)
    notes: dict[int, list[str]] = {}
    specs: list = []
    for v in vehicles.values():
        loaded = options.load_controller_files(getattr(args, "gains", []), v, allow_foreign=allow,
                                               python=options.python_controller_args(args))
        if not specs:
            specs = [spec for spec, _ in loaded]
        for k, (_, note) in enumerate(loaded):
            if note and note not in notes.setdefault(k, []):
                notes[k].append(note)
    selection = getattr(args, "controller", None) or ("all" if paper else "passive")
    chosen = select_controllers(selection, specs, published=paper or allow)
    foreign = (None if paper else
               f"FOREIGN GAINS: the paper's published gains are designed for its Table 1 quarter "
               f"car, not for the corners of {car.name!r}")
    index = {id(spec): k for k, spec in enumerate(specs)}
    out = []
    for c in chosen:
        if c.spec is None:
            out.append(c)
        elif id(c.spec) in index:
            note = "; ".join(notes.get(index[id(c.spec)], [])) or None
            out.append(Controller(c.name, c.spec, note))
        else:
            out.append(Controller(c.name, c.spec, foreign))
    return tuple(out)


def _common(args: argparse.Namespace, vehicle: WholeCar):
    _refuse_quarter_car_options(args)
    car = _car(args, vehicle)
    timestep_s = options.timestep_from_args(args)
    delay_s = options.delay_from_args(args.delay_ms, timestep_s)
    name = getattr(args, "load_case", None)
    try:
        load_case = car.load_case(name)
    except InputError as exc:
        raise InputError(f"--load-case: {exc}") from None
    return car, timestep_s, delay_s, load_case


def _warn(scenario) -> None:
    for line in scenario.warnings:
        cli.warn(f"validate: warning: {line}")


def bump_scenario_from_args(args: argparse.Namespace, vehicle: WholeCar):
    """The `WholeCarBumpScenario` of the options, every input checked (InputError otherwise)."""
    from validate.scenarios.whole_car import WholeCarBumpScenario
    from validate.sim.roads import kmh_to_m_per_s
    from validate.sim.two_track import TwoTrackBump

    car, timestep_s, delay_s, load_case = _common(args, vehicle)
    side = getattr(args, "bump_side", None) or "both"
    if side not in BUMP_SIDES:
        raise InputError(f"--bump-side must be one of {', '.join(BUMP_SIDES)}, got {side!r}")
    if not car.is_full and side != "both":
        raise InputError(f"--bump-side {side}: a half car has one track (no roll); use both")
    defaults = car.scenario

    def given(option: str, attr: str, default: float) -> float:
        value = getattr(args, attr, None)
        key = "bump_speed_kmh" if attr == "speed_kmh" else attr
        return default if value is None else options.scaled_option(
            option, key, cli.positive(option, value))

    road = TwoTrackBump(height_m=given("--bump-height-m", "bump_height_m", defaults.bump_height_m),
                        length_m=given("--bump-length-m", "bump_length_m", defaults.bump_length_m),
                        speed_m_per_s=kmh_to_m_per_s(given("--speed-kmh", "speed_kmh",
                                                           defaults.bump_speed_kmh)),
                        side=side)
    return WholeCarBumpScenario(car=car, road=road, delay_s=delay_s, timestep_s=timestep_s,
                                controllers=controllers_from_args(args, car), load_case=load_case,
                                effects=_effects(args, car),
                                extrapolate=bool(getattr(args, "allow_mass_outside_range", False)))


def random_scenario_from_args(args: argparse.Namespace, vehicle: WholeCar):
    """The `WholeCarRandomScenario` of the options, every input checked."""
    from validate.scenarios.whole_car import WholeCarRandomScenario
    from validate.sim.roads import kmh_to_m_per_s
    from validate.sim.two_track import COHERENCES

    car, timestep_s, delay_s, load_case = _common(args, vehicle)
    defaults = car.scenario
    speed_kmh = getattr(args, "speed_kmh", None)
    speed = kmh_to_m_per_s(defaults.random_speed_kmh if speed_kmh is None
                           else options.scaled_option("--speed-kmh", "random_speed_kmh",
                                                      cli.positive("--speed-kmh", speed_kmh)))
    road = getattr(args, "road", None) or defaults.random_road_class
    if road.strip().upper() not in ("B", "C", "D"):
        raise InputError(f"--road: unknown road class {road!r}; valid classes: B, C, D")
    tests = cli.count("--tests", args.tests, minimum=1, maximum=options.MAX_RANDOM_TESTS)
    seed = cli.count("--seed", args.seed, minimum=0)
    coherence = getattr(args, "coherence", None) or "isotropic"
    if coherence not in COHERENCES:
        raise InputError(f"--coherence must be one of {', '.join(COHERENCES)}, got {coherence!r}")
    return WholeCarRandomScenario(car=car, controllers=controllers_from_args(args, car),
                                  delay_s=delay_s, load_case=load_case,
                                  road_class=road.strip().upper(), speed_m_per_s=speed,
                                  n_roads=tests, seed=seed, timestep_s=timestep_s,
                                  coherence=coherence, effects=_effects(args, car),
                                  extrapolate=bool(getattr(args, "allow_mass_outside_range",
                                                           False)))


def run_bump(args: argparse.Namespace, vehicle: WholeCar) -> int:
    """`validate bump` for a whole car: check every input and output, run the two-track bump
    on both models (each corner against its quarter car), write the files, print the table."""
    from validate.present.recording_whole_car import write_whole_car_bump_recording
    from validate.present.whole_car import bump_json, bump_recording_name, bump_table
    from validate.scenarios.whole_car import run_whole_car_bump

    scenario = bump_scenario_from_args(args, vehicle)
    _warn(scenario)
    return options.simulate(args, scenario, recording_name=bump_recording_name(scenario),
                            compute=run_whole_car_bump, json_doc=bump_json,
                            write_recording=write_whole_car_bump_recording, table=bump_table)


def run_random(args: argparse.Namespace, vehicle: WholeCar) -> int:
    """`validate random` for a whole car: seeded two-track roads on both models, RMS per
    corner and of the body, each corner against its quarter car."""
    from validate.present.recording_whole_car import write_whole_car_random_recording
    from validate.present.whole_car import random_json, random_recording_name, random_table
    from validate.scenarios.whole_car import run_whole_car_random

    scenario = random_scenario_from_args(args, vehicle)
    _warn(scenario)
    return options.simulate(args, scenario, recording_name=random_recording_name(scenario),
                            compute=run_whole_car_random, json_doc=random_json,
                            write_recording=write_whole_car_random_recording, table=random_table)
