"""`validate jitter`: how much delay jitter a delayed controller takes (the user's --controller-file and
--python-controller, or the paper's designs), on both models: the RMS ratio to passive and the
bump's peaks against the jitter's amplitude and rate, up to where the loop loses stability or
a hard limit (validate.scenarios.jitter). Each point says whether it is inside the
time-varying certificate (its largest age of an applied command within the design's certified
fast-varying bound at that mass) or outside, with the bound."""

from __future__ import annotations

import argparse
from pathlib import Path

import validate.cli.options as options
from suite import cli, files
from suite.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate jitter`."""
    p.add_argument("--out", type=Path, default=Path("report/jitter"), metavar="DIR",
                   help="folder for the figure, JSON and markdown (default report/jitter); "
                        "built aside and swapped in when complete")
    options.add_vehicle_arguments(p)
    options.add_controller_arguments(p)
    p.add_argument("--reduced", action="store_true",
                   help="every controller at the ends of the mass range, a slow and a fast "
                        "sinusoid and random delay, amplitudes 0-8 delay bounds in steps of "
                        "the bound (paper: 0-400 ms in 50 ms), one road (for CI; the full "
                        "sweep of the paper's two designs takes 5-8 minutes on 2 cores)")
    p.add_argument("--smoke", action="store_true",
                   help="a smoke-size run, smaller than --reduced, to check that the sweep "
                        "runs on a vehicle and its controllers: the range's end masses, the "
                        "slow random delay and the constant one, amplitudes 0-8 bounds in "
                        "steps of two bounds, one road, no figure; its numbers are not for "
                        "conclusions (jitter.md says so)")
    options.add_strict_argument(p, help="exit 1 when a design breaks a hard limit or stability "
                                        "at a point inside its time-varying certificate; "
                                        "without it these are in the verdict line and the exit "
                                        "stays 0")


def _controllers_from_args(args: argparse.Namespace, vehicle):
    """(the active controllers to sweep, the note every output carries or None): those of
    every command's "all" (options.controllers_from_args: the published designs, named state
    and output, on the paper's vehicle or on another with --allow-foreign-gains, and every
    --controller-file and --python-controller, each named by its file); none is InputError naming what
    to give."""
    swept = tuple(c for c in options.controllers_from_args(args, "all") if not c.is_passive)
    if not swept:
        raise InputError(f"validate jitter has no controller to sweep on vehicle "
                         f"{vehicle.name!r}: give --controller-file FILE or --python-controller "
                         f"PATH.py:Class, or pass --allow-foreign-gains to sweep the paper's "
                         f"published gains (designed for its Table 1 car; every output then "
                         f"says so)")
    return swept, "; ".join(f"{c.name}: {c.note}" for c in swept if c.note) or None


def run(args: argparse.Namespace) -> int:
    """Check the vehicle and the output folder, run the sweep, swap the folder in, print the
    findings."""
    from validate.scenarios.jitter import jitter_sweep, run_jitter

    vehicle = options.vehicle_from_args(args)
    controllers, note = _controllers_from_args(args, vehicle)
    sweep = jitter_sweep(vehicle, controllers=controllers, reduced=args.reduced,
                         smoke=args.smoke)
    files.check_output_folder("--out", args.out, command="validate jitter",
                              inputs=options.input_files(args))

    from validate.present import text
    from validate.present.folders import write_jitter

    result = run_jitter(sweep, progress=options.progress)
    with files.staged_folder(args.out, command="validate jitter") as folder:
        written = write_jitter(result, folder, vehicle_name=vehicle.name, note=note)
    cli.echo(text.jitter_summary(result, vehicle_name=vehicle.name, note=note))
    what = "JSON; a smoke-size run draws no figure" if args.smoke else "figure, JSON"
    cli.echo(f"written {len(written)} files ({what}); the tables and findings:")
    cli.echo(f"  {options.shown_path(args.out / 'jitter.md')}")
    return options.print_verdict(result, strict=args.strict)


COMMAND = cli.Command(
    "jitter", "delay jitter on delayed controllers: RMS ratio to passive and bump peaks against "
              "the jitter's amplitude and rate, up to the first loss of stability or hard limit",
    add_arguments, run,
    description="Sweeps sinusoidal, sawtooth and random delays of growing amplitude (and the "
                "constant delay beside them) on the given controllers (default: the paper's "
                "state- and output-feedback gains) at the range's masses, on MuJoCo and the "
                "linear model: the RMS ratio to passive on "
                "random roads and the bump's peaks, each series up to its first failure "
                "(divergence, a bump response that does not decay, a bump hard limit). Each point "
                "is inside the time-varying certificate (largest age of an applied command "
                "within the certified fast-varying bound of the design at that mass) or "
                "outside it. Exit 0 done, 2 bad input, 3 the folder could not be written.")
