"""`validate frf`: the frequency response of the delayed loop, as a four-post rig measures it
(a road-velocity sine per frequency, steady state), on MuJoCo and on the linear model beside
designer.exact's analysis, and the sine at the exact H-inf peak replayed
(validate.scenarios.frf). Writes frf.png/.pdf and frf.json to --out.

A whole car (--vehicle paper-half-car, paper-full-car, a [whole_car] file) takes --load-case
(default empty) and --post (the four-post pattern, default heave: every wheel in phase)
instead of --mass: every corner's outputs beside designer.whole_car_exact and beside the
corner's own quarter car; no H-inf replay."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import validate.cli.options as options
from suite import cli, files
from suite.errors import EXIT_OK, InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `validate frf`."""
    from validate.scenarios.frf import (
        DEFAULT_AMPLITUDE_M_PER_S,
        DEFAULT_HIGH_HZ,
        DEFAULT_LOW_HZ,
        DEFAULT_N_FREQUENCIES,
        DEFAULT_TIMESTEP_S,
        POSTS,
    )

    p.add_argument("--out", type=Path, default=Path("report/frf"), metavar="DIR",
                   help="folder for the figure and JSON (default report/frf); built aside and "
                        "swapped in when complete")
    options.add_vehicle_arguments(p)
    p.add_argument("--controller", choices=("state", "output", "all"), default=None,
                   help="the published gains to measure (default state; all: state and "
                        "output); --controller-file adds files")
    options.add_controller_arguments(p)
    p.add_argument("--mass", type=cli.number, default=None, metavar="KG",
                   help="sprung mass (default the lightest of the vehicle's range, where the "
                        "H-inf norm is largest)")
    p.add_argument("--allow-mass-outside-range", action="store_true",
                   help="run a mass outside the design range (the gains are extrapolated and "
                        "no guarantee holds there)")
    p.add_argument("--delay-ms", type=cli.number, default=None, metavar="MS",
                   help="constant actuator delay (default the vehicle's delay bound)")
    p.add_argument("--frequencies", default=None, metavar="LO:HI:N|F1,F2,...",
                   help=f"N log-spaced frequencies from LO to HI Hz, or a list [Hz] (default "
                        f"{DEFAULT_LOW_HZ:g}:{DEFAULT_HIGH_HZ:g}:{DEFAULT_N_FREQUENCIES}); each "
                        f"is run at the nearest whole number of steps per period")
    p.add_argument("--amplitude-m-per-s", type=cli.number, default=DEFAULT_AMPLITUDE_M_PER_S,
                   metavar="W", help=f"road-velocity amplitude (default "
                                     f"{DEFAULT_AMPLITUDE_M_PER_S:g} m/s)")
    p.add_argument("--timestep-s", type=cli.number, default=DEFAULT_TIMESTEP_S, metavar="DT",
                   help=f"time step; every frequency also runs at DT/2 for the continuous-time "
                        f"limit (default {DEFAULT_TIMESTEP_S:g} s)")
    whole = p.add_argument_group("a whole car (--vehicle paper-half-car, paper-full-car, ...)")
    whole.add_argument("--load-case", default=None, metavar="NAME",
                       help="a load case of the vehicle (default empty: nothing added)")
    whole.add_argument("--post", choices=POSTS, default=None,
                       help="the four-post pattern of the road velocity: heave every wheel in "
                            "phase (default), pitch front against rear, roll left against "
                            "right, warp one diagonal against the other (roll, warp: full car)")


def _frequencies_from_text(text: str | None) -> tuple[float, ...]:
    """--frequencies as Hz: LO:HI:N log-spaced (N >= 2 whole, 0 < LO < HI) or a comma list of
    positive numbers, at most MAX_FREQUENCIES and distinct; InputError naming the value
    otherwise."""
    import numpy as np

    from validate.scenarios.frf import MAX_FREQUENCIES, check_frequencies, default_frequencies_hz

    if text is None:
        return default_frequencies_hz()
    bad = InputError(f"--frequencies must be LO:HI:N (0 < LO < HI, N >= 2 whole) or a comma "
                     f"list of frequencies > 0 Hz, got {text!r}")
    try:
        if ":" not in text:
            values = tuple(float(v) for v in text.split(","))
        else:
            lo, hi, n = text.split(":")
            lo_hz, hi_hz, count = float(lo), float(hi), int(n)
    except ValueError:
        raise bad from None
    if ":" not in text:
        if not all(math.isfinite(v) and v > 0 for v in values):
            raise bad
        return check_frequencies("--frequencies", values)
    if not (math.isfinite(lo_hz) and math.isfinite(hi_hz) and 0 < lo_hz < hi_hz and count >= 2):
        raise bad
    if count > MAX_FREQUENCIES:  # before numpy allocates them
        raise InputError(f"--frequencies {text!r}: {count} frequencies, more than the cap of "
                         f"{MAX_FREQUENCIES} per sweep")
    return tuple(float(f) for f in np.geomspace(lo_hz, hi_hz, count))


def run(args: argparse.Namespace) -> int:
    """Check every input and the folder, measure, swap the folder in, print the findings."""
    from validate.cli.whole_car import whole_car_from_args
    from validate.scenarios import inputs
    from validate.scenarios.frf import FrfSweep, run_frf

    whole = whole_car_from_args(args)
    if whole is not None:
        return _run_whole_car(args, whole)
    for option, value in (("--load-case", args.load_case), ("--post", args.post)):
        if value is not None and not (option == "--post" and value == "heave"):
            raise InputError(f"{option} {value} needs a whole car (--vehicle paper-half-car, "
                             f"paper-full-car, ...); a quarter car has one wheel")
    vehicle = options.vehicle_from_args(args)
    frequencies = _frequencies_from_text(args.frequencies)
    chosen = options.controllers_from_args(args, args.controller or "state")

    def sweep_of(swept, delay_s: float) -> FrfSweep:
        mass = (min(vehicle.table_masses_kg) if args.mass is None else
                inputs.sprung_mass(vehicle, options.names(), "mass_kg", args.mass,
                                   allow=args.allow_mass_outside_range, warn=options.warn))
        return FrfSweep(swept, vehicle.car, float(mass), delay_s, frequencies_hz=frequencies,
                        amplitude_m_per_s=args.amplitude_m_per_s, timestep_s=args.timestep_s)

    sweep = _checked_sweep(args, chosen, vehicle.name, vehicle.delay_bound_s, sweep_of)

    from validate.present.figures_frf import frf_figure

    result = run_frf(sweep)
    return _write_and_print(args, result, frf_figure(result, vehicle_name=vehicle.name),
                            vehicle.name, _summary(result, vehicle_name=vehicle.name))


def _run_whole_car(args: argparse.Namespace, car) -> int:
    """`validate frf` on a whole car: check every input and the folder, measure every corner
    on both models, swap the folder in, print the findings."""
    import validate.cli.whole_car as whole_car
    from validate.scenarios.frf import WholeCarFrfSweep, run_whole_car_frf

    if args.mass is not None:
        raise InputError(f"--mass {args.mass:g}: a whole car's load case sets every corner's "
                         f"mass (give --load-case)")
    load_case = car.load_case(args.load_case)
    frequencies = _frequencies_from_text(args.frequencies)
    args.controller = args.controller or "state"  # frf's default, not the bump's "all"
    chosen = whole_car.controllers_from_args(args, car)

    def sweep_of(swept, delay_s: float) -> WholeCarFrfSweep:
        return WholeCarFrfSweep(swept, car, load_case, delay_s, post=args.post or "heave",
                                frequencies_hz=frequencies,
                                amplitude_m_per_s=args.amplitude_m_per_s,
                                timestep_s=args.timestep_s)

    sweep = _checked_sweep(args, chosen, car.name, car.design.delay_bound_s, sweep_of)
    for line in filter(None, (s.warning() for s in sweep.schedule)):
        options.warn(line)

    from validate.present.figures_frf import whole_car_frf_figure

    result = run_whole_car_frf(sweep)
    return _write_and_print(args, result, whole_car_frf_figure(result), car.name,
                            _whole_car_summary(result))


def _checked_sweep(args: argparse.Namespace, chosen, vehicle_name: str, delay_bound_s: float,
                   sweep_of):
    """What a quarter and a whole car check before any work, in this order: an active
    controller among `chosen`, --delay-ms (default the vehicle's bound), the amplitude, the
    sweep `sweep_of(active controllers, delay [s])` (its refusals as one-line InputErrors)
    and the output folder."""
    from validate.errors import ScenarioError
    from validate.scenarios.frf import check_amplitude

    swept = tuple(c for c in chosen if not c.is_passive)
    if not swept:
        raise InputError(f"validate frf has no controller on vehicle {vehicle_name!r}: give "
                         f"--controller-file FILE, or --allow-foreign-gains for the paper's gains")
    delay_s = delay_bound_s if args.delay_ms is None else args.delay_ms * 1e-3
    if not (math.isfinite(delay_s) and delay_s >= 0):
        raise InputError(f"--delay-ms must be finite and >= 0, got {args.delay_ms!r}")
    check_amplitude("--amplitude-m-per-s", args.amplitude_m_per_s)
    try:
        sweep = sweep_of(swept, float(delay_s))
    except (ScenarioError, ValueError) as exc:
        raise InputError(str(exc).splitlines()[0]) from None
    files.check_output_folder("--out", args.out, command="validate frf",
                              inputs=options.input_files(args))
    return sweep


def _write_and_print(args: argparse.Namespace, result, figure, vehicle_name: str,
                     summary_text: str) -> int:
    """frf.png/.pdf and frf.json swapped in as --out, then the findings and the files."""
    from validate.present import figures as F

    with files.staged_folder(args.out, command="validate frf") as folder:
        written = F.save_figure(figure, folder, "frf")
        written.append(files.write_json(folder / "frf.json",
                                        {"vehicle": vehicle_name, **result.to_json_dict()}))
    cli.echo(summary_text)
    cli.echo(f"written {len(written)} files: {', '.join(str(args.out / p.name) for p in written)}")
    return EXIT_OK


def _whole_car_summary(result) -> str:
    """What `validate frf` prints for a whole car: per controller the worst differences of
    both models against the exact analysis, and the whole car against its corners' quarter
    cars."""
    s = result.sweep
    lines = [f"Frequency response on {s.car.name} ({s.load_case.name}), four-post {s.post} "
             f"({', '.join(f'{c} {w:+g}' for c, w in zip(s.corners, s.weights, strict=True))}), "
             f"delay {1e3 * s.delay_s:g} ms: {len(s.frequencies_hz)} frequencies "
             f"{min(s.frequencies_hz):g}-{max(s.frequencies_hz):g} Hz, road velocity "
             f"{s.amplitude_m_per_s:g} m/s (continuous-time limit of dt {s.timestep_s:g} s and "
             f"dt/2)"]
    for c in result.controllers:
        ratio = c.whole_to_quarter()
        lines.append(f"  {c.controller}: worst |measured/exact - 1| over corners, outputs and "
                     f"frequencies: linear {c.worst_relative_difference('linear'):.2e}, MuJoCo "
                     f"{c.worst_relative_difference('mujoco'):.2e} (at dt alone: linear "
                     f"{c.worst_relative_difference('linear', raw=True):.2e}); transient "
                     f"discarded {c.settle_s:.2f} s")
        lines.append(f"  {c.controller}: whole car / each corner's quarter car (exact): "
                     f"{ratio.min():.4f}-{ratio.max():.4f} (worst |ratio - 1| "
                     f"{abs(ratio - 1).max():.2e})")
    return "\n".join(lines)


def _summary(result, *, vehicle_name: str) -> str:
    """What `validate frf` prints: per controller the worst differences against the exact
    analysis, and the H-inf replay."""
    s = result.sweep
    lines = [f"Frequency response on {vehicle_name} at {s.sprung_mass_kg:g} kg, delay "
             f"{1e3 * s.delay_s:g} ms: {len(s.frequencies_hz)} frequencies "
             f"{min(s.frequencies_hz):g}-{max(s.frequencies_hz):g} Hz, road velocity "
             f"{s.amplitude_m_per_s:g} m/s (continuous-time limit of dt {s.timestep_s:g} s and "
             f"dt/2)"]
    for c in result.controllers:
        if c.exact is None:
            lines.append(f"  {c.controller}: no exact analysis (no continuous-time loop)")
            continue
        lines.append(f"  {c.controller}: worst |measured/exact - 1| over outputs and "
                     f"frequencies: linear {c.worst_relative_difference('linear'):.2e}, MuJoCo "
                     f"{c.worst_relative_difference('mujoco'):.2e} (at dt alone: linear "
                     f"{c.worst_relative_difference('linear', raw=True):.2e}); transient "
                     f"discarded {c.settle_s:.2f} s")
    for r in result.replays:
        lines.append(f"  {r.controller}: exact H-inf {r.hinf:.5f} at {r.peak_hz:.4f} Hz; the sine "
                     f"at {r.run_hz:.4f} Hz replayed: MuJoCo {r.measured['mujoco']:.5f}, linear "
                     f"{r.measured['linear']:.5f}")
    return "\n".join(lines)


COMMAND = cli.Command(
    "frf", "frequency response (four-post sine sweep in road velocity) on MuJoCo and the linear "
           "model beside the exact analysis, and the H-inf peak replayed",
    add_arguments, run,
    description="Drives the quarter car with a road-velocity sine per frequency and measures "
                "the steady-state gain to sprung acceleration, suspension deflection and tyre "
                "deflection on MuJoCo and the linear model, beside designer.exact's frequency "
                "response of the delayed loop; the transient is discarded from the loop's "
                "spectral abscissa, the gain taken over whole periods, and each frequency run "
                "at DT and DT/2 for the continuous-time limit. The sine at the exact H-inf "
                "peak is replayed on both models. A whole car (--vehicle paper-half-car, "
                "paper-full-car, ...) runs on a four-post rig under --load-case with the posts "
                "in the --post pattern, every corner beside the whole car's exact analysis and "
                "its own quarter car. Exit 0 done, 2 bad input, 3 the folder could not be "
                "written.")
