"""`validate bump`: the bump of eq. (43) on MuJoCo and on the linear model (Tables 2 and 4,
Figs. 3, 4, 7, 8)."""

from __future__ import annotations

import argparse

import validate.cli.options as options
from designer.vehicle import ScenarioDefaults as PAPER
from suite import cli


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate bump`."""
    options.add_scenario_arguments(p, default_timestep_s=options.BUMP_TIMESTEP_S)
    p.add_argument("--bump-height-m", type=cli.number, default=None, metavar="H",
                   help=f"bump height a [m] (default: the vehicle's; paper {PAPER.bump_height_m:g})")
    p.add_argument("--bump-length-m", type=cli.number, default=None, metavar="L",
                   help=f"bump length l [m] (default: the vehicle's; paper {PAPER.bump_length_m:g})")
    p.add_argument("--speed-kmh", type=cli.number, default=None, metavar="V",
                   help=f"vehicle speed v0 [km/h] (default: the vehicle's; paper "
                        f"{PAPER.bump_speed_kmh:g})")
    whole = p.add_argument_group("a whole car (--vehicle paper-half-car, paper-full-car, ...)")
    whole.add_argument("--load-case", default=None, metavar="NAME",
                       help="a load case of the vehicle (default empty: nothing added)")
    whole.add_argument("--bump-side", choices=("left", "right", "both"), default=None,
                       help="the track(s) the bump is on (default both; a half car has both)")


def scenario_from_args(args: argparse.Namespace):
    """The `BumpScenario` of the options, every input checked (InputError otherwise)."""
    from validate.scenarios.bump import SETTLE_AFTER_BUMP_S, BumpScenario
    from validate.sim.roads import Bump, kmh_to_m_per_s

    car = options.car_from_args(args)
    defaults = options.vehicle_from_args(args).scenario
    timestep_s = options.timestep_from_args(args)
    delay_s, delay_profile = options.delay_profile_from_args(args, timestep_s)

    def given(option: str, value: float | None, default: float, key: str) -> float:
        return default if value is None else options.scaled_option(
            option, key, cli.positive(option, value))

    bump = Bump(height_m=given("--bump-height-m", args.bump_height_m, defaults.bump_height_m,
                               "bump_height_m"),
                length_m=given("--bump-length-m", args.bump_length_m, defaults.bump_length_m,
                               "bump_length_m"),
                speed_m_per_s=kmh_to_m_per_s(given("--speed-kmh", args.speed_kmh,
                                                   defaults.bump_speed_kmh, "bump_speed_kmh")))
    effects, estimated_mass_kg = options.effects_from_args(args, car)
    mass_estimator = options.mass_estimator_from_args(args)
    load_events = options.load_events_from_args(
        args, initial_mass_kg=car.sprung_mass_kg, duration_s=bump.duration_s + SETTLE_AFTER_BUMP_S,
        timestep_s=timestep_s, counted_from="the start of the run")
    return BumpScenario(car=car, delay_s=delay_s, bump=bump, timestep_s=timestep_s,
                        controllers=options.controllers_from_args(args), effects=effects,
                        estimated_mass_kg=estimated_mass_kg,
                        vehicle_name=options.vehicle_from_args(args).name,
                        delay_profile=delay_profile, mass_estimator=mass_estimator,
                        load_events=load_events)


def run(args: argparse.Namespace) -> int:
    """Check every input and output, run the bump, write the files, print the table (a
    whole car's own way, validate.cli.whole_car, when --vehicle is one)."""
    import validate.cli.whole_car as whole_car

    vehicle = whole_car.whole_car_from_args(args)
    if vehicle is not None:
        return whole_car.run_bump(args, vehicle)
    from validate.present import json_doc, text
    from validate.present.names import bump_recording_name
    from validate.present.recording import write_bump_recording
    from validate.scenarios.bump import run_bump

    def compute(scenario, *, progress):
        # with an estimator, the same bump with the mass known runs beside it (the reference
        # of its peaks and RMS; active controllers only)
        return run_bump(scenario, progress=progress, mass_references=True)

    scenario = scenario_from_args(args)
    return options.simulate(args, scenario, recording_name=bump_recording_name(scenario),
                            compute=compute, json_doc=json_doc.bump_json,
                            write_recording=write_bump_recording, table=text.bump_table)


COMMAND = cli.Command(
    "bump", "the bump of eq. (43): Tables 2 and 4, Figs. 3, 4, 7, 8", add_arguments, run,
    description="Runs the bump of eq. (43) on the linear model and on MuJoCo for the passive "
                "suspension and the paper's gains (or --gains files), and prints the peaks of "
                "both models beside the paper's Tables 2/4. Exit 0 done, 1 a rollout diverged, "
                "2 bad input, 3 an output could not be written.")
