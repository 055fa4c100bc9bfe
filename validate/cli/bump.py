"""`validate bump`: the bump of eq. (43) on MuJoCo and on the linear model (Tables 2 and 4,
Figs. 3, 4, 7, 8)."""

from __future__ import annotations

import argparse

import validate.cli.options as options
from designer.vehicles import ScenarioDefaults as PAPER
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
    options.show_mass_as_required(p)


def scenario_from_args(args: argparse.Namespace):
    """The `BumpScenario` of the options, from the factory `validate.bump` uses
    (validate.scenarios.bump.bump_scenario), every input checked (InputError otherwise)."""
    from validate.scenarios.bump import bump_scenario
    from validate.sim.roads import kmh_to_m_per_s

    vehicle = options.vehicle_from_args(args)
    timestep_s = options.timestep_from_args(args)
    speed = None if args.speed_kmh is None else kmh_to_m_per_s(args.speed_kmh)
    return bump_scenario(
        vehicle, options.controllers_from_args(args), mass_kg=args.mass,
        timestep_s=timestep_s, bump_height_m=args.bump_height_m,
        bump_length_m=args.bump_length_m, speed_m_per_s=speed,
        tyre_damping_n_s_per_m=args.tyre_damping_n_s_per_m,
        effects=options.effects_options(args, vehicle),
        **options.loop_from_args(args, timestep_s),
        allow_mass_outside_range=args.allow_mass_outside_range, names=options.names(args),
        warn=options.warn)


def run(args: argparse.Namespace) -> int:
    """Check every input and output, run the bump, write the files, print the table (a
    whole car's own way, validate.cli.whole_car, when --vehicle is one)."""
    import validate.cli.whole_car as whole_car

    vehicle = whole_car.whole_car_from_args(args)
    if vehicle is not None:
        return whole_car.run_bump(args, vehicle)
    from validate.present import json_doc, text, timeseries
    from validate.present.names import bump_recording_name
    from validate.present.recording import write_bump_recording
    from validate.scenarios.bump import run_bump

    def compute(scenario, *, progress):
        # with an estimator, the same bump with the mass known runs beside it (the reference
        # of its peaks and RMS; active controllers only)
        return run_bump(scenario, progress=progress, mass_references=True)

    scenario = scenario_from_args(args)
    options.note_passive_only(args, scenario.controllers, scenario.vehicle_name)
    return options.simulate(args, scenario, compute=compute, table=text.bump_table, writers=[
        options.json_writer(args, json_doc.bump_json),
        options.recording_writer(args, bump_recording_name(scenario), write_bump_recording),
        options.csv_writer(args, timeseries.bump_csv)])


COMMAND = cli.Command(
    "bump", "the bump of eq. (43): Tables 2 and 4, Figs. 3, 4, 7, 8", add_arguments, run,
    description="Runs the bump of eq. (43) on the linear model and on MuJoCo for the passive "
                "suspension and the paper's gains (or --controller-file FILE), and prints the peaks of "
                "both models beside the paper's Tables 2/4. The last line is the verdict per "
                "controller (hard limits, stability, MuJoCo against linear). Exit 0 done, 1 a rollout "
                "diverged (or, with --strict, a controller under test broke a hard limit, "
                "stability or the models' agreement), 2 bad input, 3 an output could not be "
                "written.")
