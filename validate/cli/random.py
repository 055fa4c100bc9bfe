"""`validate random`: seeded random roads of eqs. (44)-(45) on both models at one mass and
delay: RMS, ratio to passive, PSD (Figs. 5, 6, 9, 10 at one point)."""

from __future__ import annotations

import argparse

import validate.cli.options as options
from designer.vehicles import ScenarioDefaults as PAPER
from suite import cli
from validate.sim.defaults import RANDOM_N_ROADS


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate random`."""
    options.add_scenario_arguments(p, default_timestep_s=options.RANDOM_TIMESTEP_S)
    p.add_argument("--road", default=None, metavar="CLASS",
                   help=f"road class of paper Table 3: B, C or D (default: the vehicle's; paper "
                        f"{PAPER.random_road_class})")
    p.add_argument("--speed-kmh", type=cli.number, default=None, metavar="V",
                   help=f"vehicle speed v0 [km/h] (default: the vehicle's; paper "
                        f"{PAPER.random_speed_kmh:g})")
    p.add_argument("--tests", type=cli.integer, default=RANDOM_N_ROADS, metavar="N",
                   help=f"number of seeded random roads (default {RANDOM_N_ROADS}, as in the "
                        f"paper)")
    p.add_argument("--seed", type=cli.integer, default=0, metavar="S",
                   help="seed of the roads' phases (default 0)")
    whole = p.add_argument_group("a whole car (--vehicle paper-half-car, paper-full-car, ...)")
    whole.add_argument("--load-case", default=None, metavar="NAME",
                       help="a load case of the vehicle (default empty: nothing added)")
    whole.add_argument("--coherence", choices=("isotropic", "in_phase"), default=None,
                       help="left/right coherence of the two tracks (default isotropic, the "
                            "road of eq. (44) as a surface; in_phase: both tracks one road)")
    options.show_mass_as_required(p)


def scenario_from_args(args: argparse.Namespace):
    """The `RandomScenario` of the options, from the factory `validate.random_road` uses
    (validate.scenarios.random.random_road_scenario), every input checked."""
    from validate.scenarios.random import random_road_scenario
    from validate.sim.roads import kmh_to_m_per_s

    vehicle = options.vehicle_from_args(args)
    timestep_s = options.timestep_from_args(args)
    speed = None if args.speed_kmh is None else kmh_to_m_per_s(args.speed_kmh)
    return random_road_scenario(
        vehicle, options.controllers_from_args(args), mass_kg=args.mass,
        timestep_s=timestep_s, road_class=args.road, speed_m_per_s=speed,
        n_roads=args.tests, seed=args.seed, tyre_damping_n_s_per_m=args.tyre_damping_n_s_per_m,
        effects=options.effects_options(args, vehicle),
        **options.loop_from_args(args, timestep_s),
        allow_mass_outside_range=args.allow_mass_outside_range, names=options.names(args),
        warn=options.warn)


def run(args: argparse.Namespace) -> int:
    """Check every input and output, run the roads, write the files, print the table (a
    whole car's own way, validate.cli.whole_car, when --vehicle is one)."""
    import validate.cli.whole_car as whole_car

    vehicle = whole_car.whole_car_from_args(args)
    if vehicle is not None:
        return whole_car.run_random(args, vehicle)
    from validate.present import figures, json_doc, text, timeseries
    from validate.present.names import random_recording_name
    from validate.present.recording import write_random_recording
    from validate.scenarios.random import run_random

    def write_recording(result, path, *, versions):
        psd = figures.png_bytes(figures.random_psd_figure(result))
        return write_random_recording(result, path, versions=versions, psd_png=psd)

    def compute(scenario, *, progress):
        # with an estimator, the same roads with the mass known run beside it (the reference
        # of its RMS; active controllers only)
        return run_random(scenario, progress=progress, mass_references=True)

    scenario = scenario_from_args(args)
    options.note_passive_only(args, scenario.controllers, scenario.vehicle_name)
    return options.simulate(args, scenario, compute=compute, table=text.random_table, writers=[
        options.json_writer(args, json_doc.random_json),
        options.recording_writer(args, random_recording_name(scenario), write_recording),
        options.csv_writer(args, timeseries.random_csv)])


COMMAND = cli.Command(
    "random", "seeded random roads (eqs. (44)-(45)): RMS, ratio to passive, PSD; Figs. 5, 6, "
              "9, 10 at one mass and delay", add_arguments, run,
    description="Runs N seeded random roads on MuJoCo and on the linear model (batched) and "
                "prints the RMS of sprung acceleration, x1, x2 and tyre load, their ratio to "
                "passive and the MuJoCo-linear difference. The last line is the verdict per "
                "controller (hard limits, stability, MuJoCo against linear). Exit 0 done, 1 a rollout "
                "diverged (or, with --strict, a controller under test broke a hard limit, "
                "stability or the models' agreement), 2 bad input, 3 an output could not be "
                "written.")
