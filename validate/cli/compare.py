"""`validate compare`: the paper's design beside the controllers people try first, on one
vehicle, across masses x delays, on both models: a leaderboard (markdown, JSON, figure)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import validate.cli.options as options
from designer.cli.certify import gamma2_from
from designer.parameters import DEFAULT_GAMMA2
from suite import cli, files
from suite.errors import EXIT_OK, EXIT_VERDICT, InputError
from suite.verdict import AGREEMENT_TOLERANCE

# Built-in names first; anything else in --controllers is a controller file.
_BUILTIN_HELP = "paper-state, paper-output, lqr, skyhook, hinf"
_MAX_TESTS = 200


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate compare`."""
    p.add_argument("--out", type=Path, default=Path("report/compare"), metavar="DIR",
                   help="folder for compare.md, compare.json and compare.png/.pdf (default "
                        "report/compare); built aside and swapped in when complete")
    options.add_vehicle_arguments(p)
    p.add_argument("--controllers", default=None, metavar="LIST",
                   help=f"comma-separated built-ins ({_BUILTIN_HELP}; default all of them) and "
                        f"controller files; the passive suspension is always the reference")
    options.add_controller_arguments(p)
    p.add_argument("--masses", default=None, metavar="KG,...",
                   help="sprung masses [kg] (default: the vehicle's range ends and nominal; "
                        "paper 256,320,384)")
    p.add_argument("--allow-mass-outside-range", action="store_true",
                   help="run masses outside the design range (no guarantee holds there)")
    p.add_argument("--delays-ms", default=None, metavar="MS,...",
                   help="actuator delays [ms], whole ms (default: 0, half the bound, the bound; "
                        "paper 0,25,50)")
    p.add_argument("--tests", type=cli.integer, default=None, metavar="N",
                   help="random roads per mass and delay (default 4; the paper's 50 for final "
                        "numbers)")
    p.add_argument("--seed", type=cli.integer, default=0, metavar="S",
                   help="seed of the random roads (default 0)")
    p.add_argument("--bump-timestep-s", type=cli.number, default=options.BUMP_TIMESTEP_S,
                   metavar="DT", help=f"time step of the bump runs (default "
                                      f"{options.BUMP_TIMESTEP_S:g} s, the paper's bump; 1e-3 s "
                                      f"is a quick look: a tenth of the steps, the peaks moved "
                                      f"by a few tenths of a percent)")
    p.add_argument("--gamma2", type=cli.number, default=DEFAULT_GAMMA2, metavar="G",
                   help=f"GH2 level of the certificates and of a paper design made for another "
                        f"vehicle (default {DEFAULT_GAMMA2:g}; a gains file's own wins)")
    options.add_effects_arguments(p)
    options.add_cluster_arguments(p)
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when a controller breaks a hard limit or is unstable at a mass "
                        "and delay up to the bound, is a static controller the LMIs do not "
                        "certify, or MuJoCo and the linear model differ by more than "
                        f"{AGREEMENT_TOLERANCE:g} (relative); without it these are in the verdict "
                        "line and the exit stays 0")


def _numbers(option: str, text: str | None) -> tuple[float, ...] | None:
    """A comma-separated list of finite numbers, none repeated (InputError naming the item)."""
    if text is None:
        return None
    items = [t.strip() for t in text.split(",")]
    values = []
    for item in items:
        try:
            values.append(cli.finite(option, float(item)))
        except ValueError:
            raise InputError(f"{option}: not a number: {item!r}") from None
    if len(set(values)) != len(values):
        raise InputError(f"{option}: {text!r} repeats a value")
    return tuple(values)


def _check_delays_within_bound(what: str, delays_s, vehicle) -> None:
    """InputError unless one delay is within the vehicle's delay bound: the leaderboard's
    verdict is taken up to the bound (delays beyond it are shown only), so delays all beyond
    it leave nothing to rank (validate.scenarios.compare)."""
    bound = vehicle.delay_bound_s
    if not any(d <= bound * (1 + 1e-9) for d in delays_s):
        raise InputError(f"{what}: no delay is within the delay bound {bound * 1e3:g} ms of "
                         f"vehicle {vehicle.name!r}; the leaderboard ranks up to the bound "
                         f"(delays beyond it are shown beside): give one of at most "
                         f"{bound * 1e3:g} ms")


def _selection(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """(built-in names, controller files) of --controllers and --controller-file."""
    from validate.scenarios.compare import BUILTIN_CONTROLLERS

    if args.controllers is None:
        items = list(BUILTIN_CONTROLLERS)
    else:
        items = [t.strip() for t in args.controllers.split(",")]
        if not all(items):
            raise InputError(f"--controllers: an empty item in {args.controllers!r}")
    names = [i for i in items if i in BUILTIN_CONTROLLERS]
    paths = [i for i in items if i not in BUILTIN_CONTROLLERS] + list(args.controller_files)
    for path in paths:
        if not Path(path).exists():
            raise InputError(f"--controllers: {path!r} is neither a built-in ({_BUILTIN_HELP}) "
                             f"nor an existing controller file")
    if len(set(items)) != len(items):
        raise InputError(f"--controllers: {args.controllers!r} names one twice")
    return names, paths


def _config_from_args(args: argparse.Namespace, *, progress=None):
    """The `CompareConfig` of the options, every input checked (InputError otherwise); the
    paper's designs for another vehicle are designed here (with progress)."""
    from validate.scenarios.compare import (
        DEFAULT_N_ROADS,
        CompareConfig,
        bump_timestep,
        controllers_of,
    )
    from validate.sim.defaults import RANDOM_TIMESTEP_S

    vehicle = options.vehicle_from_args(args)
    bump_dt = bump_timestep(options.names(timestep_s="--bump-timestep-s"), args.bump_timestep_s)
    names, paths = _selection(args)
    loaded = options.load_controller_files(paths, vehicle, allow_foreign=args.allow_foreign_gains,
                                           python=options.python_controller_args(args),
                                           fmus=options.fmu_controller_args(args))
    masses = _numbers("--masses", args.masses)
    for m in masses or ():
        cli.positive("--masses", m)
        options.check_in_range("--masses", m, allow=args.allow_mass_outside_range,
                               vehicle=vehicle)
    delays_ms = _numbers("--delays-ms", args.delays_ms)
    delays = None
    if delays_ms is not None:
        from validate.sim.budget import MAX_DELAY_S

        for d in delays_ms:
            if d * 1e-3 > MAX_DELAY_S:
                raise InputError(f"--delays-ms {d:g} is over the cap of {MAX_DELAY_S * 1e3:g} ms "
                                 f"(the largest delay the suite simulates)")
        delays = tuple(options.delay_from_args(d, RANDOM_TIMESTEP_S, "--delays-ms")
                       for d in delays_ms)
        _check_delays_within_bound(f"--delays-ms {args.delays_ms!r}", delays, vehicle)
    n_roads = DEFAULT_N_ROADS if args.tests is None else cli.count("--tests", args.tests,
                                                                    maximum=_MAX_TESTS)
    cli.count("--seed", args.seed, minimum=0)
    gamma2 = gamma2_from("--gamma2", args.gamma2)
    effects, _ = options.effects_from_args(args, vehicle.car)
    options.check_cluster_arguments(args)
    if not names and not loaded:
        raise InputError("--controllers: nothing to compare")
    controllers = controllers_of(names, vehicle, loaded, gamma2=gamma2, progress=progress)
    config = CompareConfig(controllers=controllers, vehicle=vehicle, masses_kg=masses,
                           delays_s=delays, effects=effects, n_roads=n_roads, seed=args.seed,
                           gamma2=gamma2, bump_timestep_s=bump_dt)
    config.check()
    return config


def run(args: argparse.Namespace) -> int:
    """Check the inputs and the output folder, compute the comparison, swap the folder in,
    print the leaderboard."""
    files.check_output_folder("--out", args.out, command="validate compare",
                              inputs={**options.input_files(args),
                                      "--controllers": _selection(args)[1]})
    start = time.perf_counter()
    config = _config_from_args(args, progress=options.progress)

    from validate.present import text
    from validate.present.folders import write_compare
    from validate.scenarios.compare import run_compare

    runner = options.runner_from_args(args)
    try:
        result = run_compare(config, runner=runner, progress=options.progress)
    finally:
        if runner is not None:
            runner.close()
    command = options.command_line(args)
    with files.staged_folder(args.out, command="validate compare") as folder:
        written = write_compare(result, folder, versions=options.versions(), command=command,
                                wall_time_s=time.perf_counter() - start)
    cli.echo(text.compare_table(result))
    cli.echo(f"written {len(written)} files in {time.perf_counter() - start:.1f} s; the "
             f"leaderboard, every cell and the figure:")
    cli.echo(f"  {options.shown_path(args.out / 'compare.md')}")
    return options.print_verdict(result, strict=args.strict,
                                 code=EXIT_VERDICT if result.any_diverged else EXIT_OK)


COMMAND = cli.Command(
    "compare", "the paper's design beside skyhook, LQR, H-inf and your controllers: one "
               "leaderboard across masses x delays on both models", add_arguments, run,
    description="Runs every controller on the vehicle's bump and random roads at each mass and "
                "delay on MuJoCo and on the linear model, adds the exact delay margin, H-inf "
                "norm and LMI certificate, and ranks them: those that keep stability and both "
                "hard limits up to the delay bound first; the last line is the verdict per "
                "controller. Exit 0 done, 1 a rollout diverged (or, with --strict, a "
                "controller broke a limit, stability, its certificate or the models' "
                "agreement), 2 bad input, 3 the folder could not be written.")
