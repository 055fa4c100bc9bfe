"""`validate road FILE`: the controllers over a measured road profile (CSV or OpenCRG) on both
models, quarter car or whole car: peaks, RMS, hard limits, events, ISO 2631-1 comfort."""

from __future__ import annotations

import argparse
from pathlib import Path

import validate.cli.options as options
from suite import cli, files
from suite.errors import InputError
from validate.sim.defaults import RANDOM_TIMESTEP_S

# The quarter car's loop extensions of add_scenario_arguments that a measured road does not
# take (its loop is the paper's: one constant delay, the mass known).
_NOT_HERE = {"delay_profile": "--delay-profile", "estimated_mass_kg": "--estimated-mass-kg",
             "mass_estimator": "--mass-estimator", "load_event": "--load-event"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate road`."""
    from validate.sim.profiles import DEFAULT_LEAD_IN_S, FILLS

    p.add_argument("file", type=Path, metavar="FILE",
                   help="the road profile: an OpenCRG file (.crg; needs the roads extra) or a "
                        "CSV with the header 'distance [m],z [mm]' or 'distance [m],z@0.75m "
                        "[m],z@-0.75m [m]' (units in brackets; docs/roads.md)")
    p.add_argument("--speed-kmh", type=cli.number, required=True, metavar="V",
                   help="vehicle speed [km/h]: the samples' spacing over it must be whole time "
                        "steps, or give --resample")
    options.add_scenario_arguments(p, default_timestep_s=RANDOM_TIMESTEP_S)
    road = p.add_argument_group("the road")
    road.add_argument("--track-offset-m", type=cli.number, default=0.0, metavar="Y",
                      help="lateral offset [m] of the wheel path (positive left; a full car "
                           "runs its wheels at Y +/- track/2; default 0)")
    road.add_argument("--lead-in-s", type=cli.number, default=DEFAULT_LEAD_IN_S, metavar="T",
                      help=f"the first T s are left out of every number: the car starts at "
                           f"rest as if from a flat road (default {DEFAULT_LEAD_IN_S:g})")
    road.add_argument("--resample", action="store_true",
                      help="evaluate the profile at the wheel's positions on the time grid when "
                           "its samples are not whole steps apart (never done unasked)")
    road.add_argument("--fill-nan", choices=FILLS, default=None,
                      help="fill missing samples: linear (along the track) or crg (OpenCRG's "
                           "own modifier, .crg only); without it a NaN on a wheel's track is "
                           "refused")
    whole = p.add_argument_group("a whole car (--vehicle paper-half-car, paper-full-car, ...)")
    whole.add_argument("--load-case", default=None, metavar="NAME",
                       help="a load case of the vehicle (default empty: nothing added)")


def _refuse_extensions(args: argparse.Namespace) -> None:
    for key, option in _NOT_HERE.items():
        if getattr(args, key, None) not in (None, [], ()):
            raise InputError(f"{option} does not apply to validate road: its loop has one "
                             f"constant delay (--delay-ms) and the mass known")


def _scenario_from_args(args: argparse.Namespace):
    """The scenario of the options, from the factory `road()` uses
    (validate.scenarios.road.road_scenario), every input checked."""
    import validate.cli.whole_car as whole_car
    from validate.scenarios.road import road_scenario
    from validate.sim.roads import kmh_to_m_per_s

    _refuse_extensions(args)
    names = options.names(track_offset_m="--track-offset-m", lead_in_s="--lead-in-s",
                          resample="--resample", fill_nan="--fill-nan", path="FILE")
    road = dict(speed_m_per_s=kmh_to_m_per_s(args.speed_kmh), track_offset_m=args.track_offset_m,
                lead_in_s=args.lead_in_s, resample=args.resample, fill_nan=args.fill_nan,
                names=names)
    car = whole_car.whole_car_from_args(args)
    if car is not None:
        ms = args.delay_ms
        return road_scenario(car, whole_car.controllers_from_args(args, car), args.file,
                             mass_kg=args.mass, delay_s=None if ms is None else ms * 1e-3,
                             timestep_s=args.timestep_s, load_case=args.load_case,
                             tyre_damping_n_s_per_m=args.tyre_damping_n_s_per_m,
                             effects=whole_car._effects(args, car),
                             allow_mass_outside_range=args.allow_mass_outside_range, **road)
    vehicle = options.vehicle_from_args(args)
    timestep_s = options.timestep_from_args(args)
    return road_scenario(
        vehicle, options.controllers_from_args(args), args.file, mass_kg=args.mass,
        delay_s=options.delay_from_args(args.delay_ms, timestep_s), timestep_s=timestep_s,
        load_case=args.load_case, tyre_damping_n_s_per_m=args.tyre_damping_n_s_per_m,
        effects=options.effects_options(args, vehicle),
        allow_mass_outside_range=args.allow_mass_outside_range, warn=options.warn, **road)


def run(args: argparse.Namespace) -> int:
    """Check every input and output, run the profile on both models, write the files, print
    the table."""
    from validate.present.recording_road import write_road_recording
    from validate.present.road import recording_name, road_csv, road_json, road_table
    from validate.scenarios.road import RoadScenario, run_road
    from validate.scenarios.whole_car import run_whole_car_bump

    scenario = _scenario_from_args(args)
    for line in getattr(scenario, "warnings", ()):
        cli.warn(f"validate: warning: {line}")
    name = getattr(scenario, "vehicle_name", None) or scenario.car.name
    options.note_passive_only(args, scenario.controllers, name)
    writers = [options.json_writer(args, road_json),
               options.recording_writer(args, recording_name(scenario), write_road_recording),
               options.csv_writer(args, road_csv)]
    files.check_distinct({w.option: w.path for w in writers if w is not None},
                         {"FILE": [args.file]})
    compute = run_road if isinstance(scenario, RoadScenario) else run_whole_car_bump
    return options.simulate(args, scenario, compute=lambda s, progress: compute(s, progress=progress),
                            table=road_table, writers=writers)


COMMAND = cli.Command(
    "road", "a measured road profile (CSV or OpenCRG): peaks, RMS, hard limits, events, "
            "ISO 2631-1 comfort on both models", add_arguments, run,
    description="Runs the controllers over a measured road profile at one speed on MuJoCo "
                "and on the linear model, a quarter car on one wheel path or a half or full "
                "car on two, and prints what validate bump and validate random print over the "
                "profile after a lead-in. Exit 0 done, 1 a rollout diverged, 2 bad input (a "
                "damaged file, NaN on a wheel's track, samples off the time grid, a profile "
                "too short), 3 an output could not be written.")
