"""`validate envelope`: where the hard limits break, linear vs MuJoCo with realistic effects,
against the gamma_2 guarantee; robustness to mass-estimate error and delay."""

from __future__ import annotations

import argparse
from pathlib import Path

import validate.cli.options as options
from designer.cli.certify import gamma2_from
from designer.parameters import DEFAULT_GAMMA2
from suite import cli, files
from suite.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate envelope`."""
    p.add_argument("--out", type=Path, default=Path("report/envelope"), metavar="DIR",
                   help="folder for the figures, JSON and markdown (default report/envelope); "
                        "built aside and swapped in when complete")
    options.add_vehicle_arguments(p)
    options.add_controller_arguments(p)
    p.add_argument("--gamma2", type=cli.number, default=DEFAULT_GAMMA2, metavar="G",
                   help=f"the GH2 level the gains are certified at (default {DEFAULT_GAMMA2:g}, "
                        f"the designer's)")
    p.add_argument("--delay-ms", type=cli.number, default=0.0, metavar="MS",
                   help="actuator delay [ms] for the envelope (default 0)")
    p.add_argument("--actuator-force-limit-n", type=cli.number, default=None, metavar="F",
                   help="actuator force limit of the realistic model [N] (default: the "
                        "vehicle's [actuator] force_limit_n; paper 1000)")
    p.add_argument("--reduced", action="store_true",
                   help="fewer speeds and error/delay points (for CI)")
    p.add_argument("--smoke", action="store_true",
                   help="a smoke-size run, smaller than --reduced, to check that the envelope "
                        "runs on a vehicle and its controllers: the range's end masses at the "
                        "vehicle's bump speed, one road, no LMI certificates, no figures; its "
                        "numbers are not for conclusions (envelope.md says so)")
    options.add_cluster_arguments(p)
    options.add_strict_argument(p, help="exit 1 when a controller's gamma2 guarantees a bump "
                                        "height above the one where a hard limit first breaks, "
                                        "or its gains are not certified; without it these are "
                                        "in the verdict line and the exit stays 0")


def run(args: argparse.Namespace) -> int:
    """Check the inputs and the output folder, compute the envelope, swap the folder in,
    print the summary."""
    from validate.scenarios import envelope as env

    gamma2 = gamma2_from("--gamma2", args.gamma2)
    vehicle = options.vehicle_from_args(args)
    if args.actuator_force_limit_n is not None:
        limit = options.scaled_option("--actuator-force-limit-n", "force_limit_n", cli.positive(
            "--actuator-force-limit-n", args.actuator_force_limit_n))
    elif vehicle.actuator.force_limit_n is not None:
        limit = vehicle.actuator.force_limit_n
    else:
        raise InputError(f"vehicle {vehicle.name!r} gives no [actuator] force_limit_n: pass "
                         f"--actuator-force-limit-n F")
    delay_s = options.delay_from_args(args.delay_ms, env.ENVELOPE_TIMESTEP_S)
    controllers = options.controllers_from_args(args, "all", name_by_role=True)
    options.note_passive_only(args, controllers, vehicle.name)
    files.check_output_folder("--out", args.out, command="validate envelope",
                              inputs=options.input_files(args))
    options.check_cluster_arguments(args)

    from validate.present import text
    from validate.present.folders import write_envelope

    runner = options.runner_from_args(args)
    try:
        result = env.run_envelope(controllers, gamma2=gamma2, delay_s=delay_s,
                                  force_limit_n=limit, reduced=args.reduced, smoke=args.smoke,
                                  vehicle=vehicle,
                                  runner=runner, progress=options.progress)
    finally:
        if runner is not None:
            runner.close()
    with files.staged_folder(args.out, command="validate envelope") as folder:
        written = write_envelope(result, folder)
    cli.echo(text.envelope_summary(result))
    what = "JSON; a smoke-size run draws no figures" if args.smoke else "figures, JSON"
    cli.echo(f"written {len(written)} files ({what}); the tables and findings:")
    cli.echo(f"  {options.shown_path(args.out / 'envelope.md')}")
    return options.print_verdict(result, strict=args.strict)


COMMAND = cli.Command(
    "envelope", "where the hard limits break, linear vs MuJoCo with realistic effects, against "
                "the gamma2 guarantee; robustness to mass-estimate error and delay",
    add_arguments, run,
    description="For each controller and mass, the bump height (and random-road roughness) at "
                "which the linear model first breaks a hard limit, checked by MuJoCo with a "
                "one-sided tyre, bump stops and a force limit 2 % below and above it, beside "
                "the gamma2 guarantee; and the robustness maps. Exit 0 done, 2 bad input, 3 the "
                "folder could not be written.")
