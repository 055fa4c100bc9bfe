"""`validate report`: every table and figure of Section 4 on both models."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import validate.cli.options as options
from suite import cli, files
from suite.errors import EXIT_OK, EXIT_VERDICT

_STRICT_REPORT = ("exit 1 when a controller breaks a hard limit on a bump or road of the report, is "
                  "unstable, its gains are not certified, or MuJoCo and the linear model differ "
                  "by more than 1e-3 (relative); without it these are in the verdict line and "
                  "the exit stays 0")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate report`."""
    p.add_argument("--out", type=Path, default=Path("report"), metavar="DIR",
                   help="folder for figures, report.md and report.json (default report/); "
                        "built aside and swapped in when complete")
    options.add_vehicle_arguments(p)
    options.add_controller_arguments(p)
    p.add_argument("--reduced", action="store_true",
                   help="a short run for CI: 4 roads, delays 0, a fifth of the bound and the "
                        "bound (paper: 0/10/50 ms)")
    p.add_argument("--smoke", action="store_true",
                   help="a smoke-size run, smaller than --reduced, to check that the report "
                        "runs on a vehicle and its controllers: the range's end masses, one "
                        "road, the bumps on a 1 ms step, no LMI certificates, no figures; its "
                        "numbers are not for conclusions (report.md says so)")
    p.add_argument("--seed", type=cli.integer, default=0, metavar="S",
                   help="seed of the random roads (default 0)")
    p.add_argument("--random-timestep-s", type=cli.number, default=options.RANDOM_TIMESTEP_S,
                   metavar="DT", help=f"time step of the random-road runs (default "
                                      f"{options.RANDOM_TIMESTEP_S:g} s; 2.5e-3 s is 2.5x faster "
                                      f"and moves the RMS ratios by <= 4e-3); the delays are "
                                      f"chosen on its grid")
    options.add_cluster_arguments(p)
    options.add_strict_argument(p, help=_STRICT_REPORT)


def _config_from_args(args: argparse.Namespace):
    """The `ReportConfig` of the options, every input checked (InputError otherwise): the
    controllers of every command's "all" (options.controllers_from_args), laid out by role.
    The report chooses its delays on the time grid of --random-timestep-s (any bound works)."""
    from validate.scenarios.report import ReportConfig

    vehicle = options.vehicle_from_args(args)
    controllers = options.controllers_from_args(args, "all", name_by_role=True)
    options.note_passive_only(args, controllers, vehicle.name)
    cli.count("--seed", args.seed, minimum=0)
    dt = options.timestep_from_args(args, "--random-timestep-s")
    return ReportConfig(chosen=controllers, reduced=args.reduced, smoke=args.smoke,
                        vehicle=vehicle, seed=args.seed, random_timestep_s=dt)


def run(args: argparse.Namespace) -> int:
    """Check the inputs, every scenario and the output folder, compute the report, swap
    the folder in, print the summary."""
    config = _config_from_args(args)
    config.check()  # every scenario of the report within the work caps, before any work
    files.check_output_folder("--out", args.out, command="validate report",
                              inputs=options.input_files(args))
    options.check_cluster_arguments(args)

    from validate.present import text
    from validate.present.folders import write_report
    from validate.scenarios.report import build_report

    start = time.perf_counter()
    runner = options.runner_from_args(args)
    try:
        result = build_report(config, runner=runner, progress=options.progress)
    finally:
        if runner is not None:
            runner.close()
    command = " ".join(["validate report", f"--out {args.out}",
                        *([f"--vehicle {args.vehicle}"] if args.vehicle else []),
                        *(["--allow-foreign-gains"] if args.allow_foreign_gains else []),
                        *(f"--controller-file {g}" for g in args.controller_files),
                        *(f"--python-controller {p}" for p in options.python_controller_args(args)),
                        *(f"--fmu-controller {f}" for f in options.fmu_controller_args(args)),
                        *(["--reduced"] if args.reduced else []),
                        *(["--smoke"] if args.smoke else []), f"--seed {args.seed}",
                        f"--random-timestep-s {args.random_timestep_s:g}"])
    with files.staged_folder(args.out, command="validate report") as folder:
        written = write_report(result, folder, versions=options.versions(), command=command,
                               wall_time_s=time.perf_counter() - start)
    cli.echo(text.summary_lines(result))
    smoke = " (a smoke-size run: no figures, numbers not for conclusions)" if args.smoke else ""
    cli.echo(f"written {len(written)} files in {time.perf_counter() - start:.1f} s{smoke}; "
             f"the report:")
    cli.echo(f"  {options.shown_path(args.out / 'report.md')}")
    return options.print_verdict(result, strict=args.strict,
                                 code=EXIT_VERDICT if result.any_diverged else EXIT_OK)


COMMAND = cli.Command(
    "report", "every table and figure of Section 4 on both models, as PNG/PDF figures and a "
              "markdown report", add_arguments, run,
    description="Reproduces Tables 2 and 4 and Figs. 3-10 on MuJoCo and on the linear model, "
                "with the LMI certificate of each gain set and the robustness maps. Exit 0 "
                "done, 1 a rollout diverged, 2 bad input, 3 the folder could not be written.")
