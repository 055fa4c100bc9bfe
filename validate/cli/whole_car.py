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
from pathlib import Path

import validate.cli.options as options
from designer.vehicles import WholeCar, load, whole_car_of
from suite import cli


def whole_car_from_args(args: argparse.Namespace) -> WholeCar | None:
    """The --vehicle as a `WholeCar` when it is one (a whole-car preset, or a file with a
    [whole_car] table), else None (a quarter car: the quarter-car command goes on). A file is
    parsed once (designer.vehicles.load), and a quarter car read from it is kept on `args`
    for options.vehicle_from_args; InputError for a file that is wrong."""
    if not hasattr(args, "_whole_car"):
        name = getattr(args, "vehicle", None)
        if name is not None and Path(name).is_file():
            loaded = load(name)
            if not isinstance(loaded, WholeCar):
                args._vehicle = loaded
            args._whole_car = loaded if isinstance(loaded, WholeCar) else None
        else:
            args._whole_car = None if name is None else whole_car_of(name)
    return args._whole_car


def _effects(args: argparse.Namespace, car: WholeCar):
    """The MuJoCo-only effects of the options, and the vehicle's [effects] where they do not
    say (checked against the car by the scenario factory)."""
    from mjcf.quarter_car import Effects

    base = Effects.of_vehicle(car)
    lag_s, limit = base.actuator_lag_s, base.actuator_force_limit_n
    if getattr(args, "actuator_lag_ms", None) is not None:
        lag_s = cli.positive("--actuator-lag-ms", args.actuator_lag_ms) * 1e-3
    if getattr(args, "actuator_force_limit_n", None) is not None:
        limit = cli.positive("--actuator-force-limit-n", args.actuator_force_limit_n)
    return Effects(one_sided_tyre=bool(getattr(args, "one_sided_tyre", False)) or base.one_sided_tyre,
                   bump_stops=bool(getattr(args, "bump_stops", False)) or base.bump_stops,
                   actuator_force_limit_n=limit, actuator_lag_s=lag_s)


def controllers_from_args(args: argparse.Namespace, car: WholeCar):
    """The controllers of --controller and --controller-file for a whole car, each with the note its
    tables must carry. The published gains are designed for the paper's corner: they run
    without a note on a car whose every corner is that corner (designer.vehicles.WholeCar.
    corners_are_paper), with --allow-foreign-gains on any other (noted as foreign; the default
    selection is then all), and --controller state|output|all that needs them on another car
    without the flag is refused in one line (the default is then passive plus the files). A
    --controller-file is checked against each distinct corner's quarter-car vehicle as the
    quarter-car commands check it (design range spanned, designed for it or allowed)."""
    from validate.sim.controllers import (
        Controller,
        missing_published,
        published_refusal,
        select_controllers,
    )

    paper = car.corners_are_paper
    allow = bool(getattr(args, "allow_foreign_gains", False))
    notes: dict[int, list[str]] = {}
    specs: list = []
    for v in car.corner_vehicles:
        loaded = options.load_controller_files(getattr(args, "controller_files", []), v, allow_foreign=allow,
                                               python=options.python_controller_args(args),
                                               fmus=options.fmu_controller_args(args))
        if not specs:
            specs = [spec for spec, _ in loaded]
        for k, (_, note) in enumerate(loaded):
            if note and note not in notes.setdefault(k, []):
                notes[k].append(note)
    published = paper or allow
    selection = getattr(args, "controller", None) or ("all" if published else "passive")
    missing = missing_published(selection, specs)
    if missing and not published:
        raise published_refusal(f"--controller {selection}", missing, car.name)
    chosen = select_controllers(selection, specs, published=published,
                                published_note=lambda _: car.published_gains_note)
    index = {id(spec): k for k, spec in enumerate(specs)}
    out = []
    for c in chosen:
        if id(c.spec) in index:
            note = "; ".join(notes.get(index[id(c.spec)], [])) or None
            out.append(Controller(c.name, c.spec, note))
        else:
            out.append(c)
    return tuple(out)


def _shared(args: argparse.Namespace, vehicle: WholeCar) -> dict:
    """The keywords both whole-car factories take from the options (the quarter car's own
    options among them, which the factories refuse when given)."""
    ms = getattr(args, "delay_ms", None)
    return dict(load_case=getattr(args, "load_case", None),
                delay_s=None if ms is None else ms * 1e-3, timestep_s=args.timestep_s,
                tyre_damping_n_s_per_m=getattr(args, "tyre_damping_n_s_per_m", None),
                effects=_effects(args, vehicle),
                allow_mass_outside_range=bool(getattr(args, "allow_mass_outside_range", False)),
                names=options.names(), mass_kg=getattr(args, "mass", None),
                estimated_mass_kg=getattr(args, "estimated_mass_kg", None),
                delay_profile=getattr(args, "delay_profile", None),
                mass_estimator=getattr(args, "mass_estimator", None),
                load_events=getattr(args, "load_event", None))


def _speed(args: argparse.Namespace) -> float | None:
    from validate.sim.roads import kmh_to_m_per_s

    kmh = getattr(args, "speed_kmh", None)
    return None if kmh is None else kmh_to_m_per_s(kmh)


def _warn(args: argparse.Namespace, scenario) -> None:
    for line in scenario.warnings:
        cli.warn(f"validate: warning: {line}")
    options.note_passive_only(args, scenario.controllers, scenario.car.name)


def _bump_scenario_from_args(args: argparse.Namespace, vehicle: WholeCar):
    """The `WholeCarBumpScenario` of the options, from the factory `validate.bump` uses
    (validate.scenarios.whole_car.whole_car_bump_scenario), every input checked."""
    from validate.scenarios.whole_car import whole_car_bump_scenario

    shared = _shared(args, vehicle)
    return whole_car_bump_scenario(
        vehicle, controllers_from_args(args, vehicle), bump_side=getattr(args, "bump_side", None),
        bump_height_m=getattr(args, "bump_height_m", None),
        bump_length_m=getattr(args, "bump_length_m", None), speed_m_per_s=_speed(args),
        **shared)


def _random_scenario_from_args(args: argparse.Namespace, vehicle: WholeCar):
    """The `WholeCarRandomScenario` of the options, from the factory `validate.random_road`
    uses (validate.scenarios.whole_car.whole_car_random_scenario), every input checked."""
    from validate.scenarios.whole_car import whole_car_random_scenario

    shared = _shared(args, vehicle)
    return whole_car_random_scenario(
        vehicle, controllers_from_args(args, vehicle), road_class=getattr(args, "road", None),
        speed_m_per_s=_speed(args), n_roads=args.tests, seed=args.seed,
        coherence=getattr(args, "coherence", None), **shared)


def run_bump(args: argparse.Namespace, vehicle: WholeCar) -> int:
    """`validate bump` for a whole car: check every input and output, run the two-track bump
    on both models (each corner against its quarter car), write the files, print the table."""
    from validate.present.recording_whole_car import write_whole_car_bump_recording
    from validate.present.timeseries import whole_car_bump_csv
    from validate.present.whole_car import bump_json, bump_recording_name, bump_table
    from validate.scenarios.whole_car import run_whole_car_bump

    scenario = _bump_scenario_from_args(args, vehicle)
    _warn(args, scenario)
    return options.simulate(args, scenario, compute=run_whole_car_bump, table=bump_table, writers=[
        options.json_writer(args, bump_json),
        options.recording_writer(args, bump_recording_name(scenario), write_whole_car_bump_recording),
        options.csv_writer(args, whole_car_bump_csv)])


def run_random(args: argparse.Namespace, vehicle: WholeCar) -> int:
    """`validate random` for a whole car: seeded two-track roads on both models, RMS per
    corner and of the body, each corner against its quarter car."""
    from validate.present.recording_whole_car import write_whole_car_random_recording
    from validate.present.timeseries import whole_car_random_csv
    from validate.present.whole_car import random_json, random_recording_name, random_table
    from validate.scenarios.whole_car import run_whole_car_random

    scenario = _random_scenario_from_args(args, vehicle)
    _warn(args, scenario)
    return options.simulate(args, scenario, compute=run_whole_car_random, table=random_table,
                            writers=[options.json_writer(args, random_json),
                                     options.recording_writer(args, random_recording_name(scenario),
                                                              write_whole_car_random_recording),
                                     options.csv_writer(args, whole_car_random_csv)])
