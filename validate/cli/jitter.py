"""`validate jitter`: how much delay jitter the paper's designs take, on both models: the RMS
ratio to passive and the bump's peaks against the jitter's amplitude and rate, up to where the
loop loses stability or a hard limit (validate.scenarios.jitter). Outside the paper's
certificate throughout (a time-varying delay)."""

from __future__ import annotations

import argparse
from pathlib import Path

import validate.cli.options as options
from suite import cli, files
from suite.errors import EXIT_OK, InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate jitter`."""
    p.add_argument("--out", type=Path, default=Path("report/jitter"), metavar="DIR",
                   help="folder for the figure, JSON and markdown (default report/jitter); "
                        "built aside and swapped in when complete")
    options.add_vehicle_arguments(p)
    p.add_argument("--reduced", action="store_true",
                   help="both designs at the ends of the mass range, a slow and a fast sinusoid "
                        "and random delay, 0-400 ms in 50 ms steps, one road (for CI; the full "
                        "sweep takes 5-8 minutes on 2 cores)")


def _note(args: argparse.Namespace, vehicle) -> str | None:
    """The note every output carries when the published gains run on another vehicle; refused
    without --allow-foreign-gains (InputError)."""
    if vehicle.is_paper:
        return None
    if not args.allow_foreign_gains:
        raise InputError(f"validate jitter sweeps the paper's published gains, designed for its "
                         f"Table 1 car, not for vehicle {vehicle.name!r}: pass "
                         f"--allow-foreign-gains to run them anyway (every output then says so)")
    return (f"FOREIGN GAINS: the paper's published gains are designed for its Table 1 car, not "
            f"for {vehicle.name!r}")


def run(args: argparse.Namespace) -> int:
    """Check the vehicle and the output folder, run the sweep, swap the folder in, print the
    findings."""
    from validate.scenarios.jitter import jitter_sweep, run_jitter

    vehicle = options.vehicle_from_args(args)
    note = _note(args, vehicle)
    sweep = jitter_sweep(vehicle, reduced=args.reduced)
    files.check_output_folder("--out", args.out, command="validate jitter",
                              inputs=options.input_files(args))

    from validate.present import text
    from validate.present.folders import write_jitter

    result = run_jitter(sweep, progress=options.progress)
    with files.staged_folder(args.out, command="validate jitter") as folder:
        written = write_jitter(result, folder, vehicle_name=vehicle.name, note=note)
    cli.echo(text.jitter_summary(result, vehicle_name=vehicle.name, note=note))
    cli.echo(f"written {len(written)} files (figure, JSON); the tables and findings:")
    cli.echo(f"  {args.out / 'jitter.md'}")
    return EXIT_OK


COMMAND = cli.Command(
    "jitter", "delay jitter on the paper's designs: RMS ratio to passive and bump peaks against "
              "the jitter's amplitude and rate, up to the first loss of stability or hard limit",
    add_arguments, run,
    description="Sweeps sinusoidal, sawtooth and random delays of growing amplitude (and the "
                "constant delay beside them) on the paper's state- and output-feedback gains at "
                "the range's masses, on MuJoCo and the linear model: the RMS ratio to passive on "
                "random roads and the bump's peaks, each series up to its first failure "
                "(divergence, a bump response that does not decay, a bump hard limit). Outside "
                "the paper's certificate. Exit 0 done, 2 bad input, 3 the folder could not be "
                "written.")
