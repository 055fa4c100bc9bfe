"""`designer certify`: the LMI certificate of a gains set beside exact delay-system analysis."""

from __future__ import annotations

import argparse
import os

from designer.parameters import DEFAULT_GAMMA2, DELAY_BOUND_S
from designer.vehicles import preset_names
from suite import cli, files
from suite.errors import EXIT_OK, EXIT_VERDICT, InputError

# gamma_2 of (39)-(40), the GH2 level: below 1e-3 no gains are feasible (the published ones
# need ~10-15), above 1e6 the condition is long inactive (gamma_1 is the same at 15 and
# 1000); beyond these 1/gamma_2^2 under- or overflows the scaled LMIs (1e-300 and 1e300 did).
GAMMA2_BOUNDS = (1e-3, 1e6)


def gamma2_from(option: str, value: float) -> float:
    """A --gamma2 value within GAMMA2_BOUNDS, or InputError naming the option."""
    cli.positive(option, value)
    lo, hi = GAMMA2_BOUNDS
    if not lo <= value <= hi:
        raise InputError(f"{option} must be in [{lo:g}, {hi:g}], got {value!r}")
    return value


def delay_bound_from(option: str, delay_bound_ms: float | None, vehicle) -> float:
    """The delay bound [s] of a --delay-bound-ms option (None: the vehicle's), within the
    vehicle's cap (designer.vehicles.check_delay_bound), or InputError naming the option."""
    from designer.vehicles import check_delay_bound

    if delay_bound_ms is None:
        return vehicle.delay_bound_s
    cli.positive(option, delay_bound_ms, reason=" (eq. (31) divides by tau_bar)")
    return check_delay_bound(option, 1e-3 * delay_bound_ms, vehicle.car, vehicle.mass_range,
                             shown=f"{delay_bound_ms:g} ms")


def add_vehicle_arguments(p: argparse.ArgumentParser, *, foreign: bool = True) -> None:
    """--vehicle (and --allow-foreign-gains) of the designer commands."""
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="a preset (" + ", ".join(preset_names()) + ") or a vehicle TOML file "
                        "(default paper-table-1): the car, its design range and delay bound")
    if foreign:
        p.add_argument("--allow-foreign-gains", action="store_true",
                       help="accept gains designed for another vehicle (the output says so)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `designer certify`."""
    add_vehicle_arguments(p)
    source = p.add_mutually_exclusive_group()
    source.add_argument("--controller-file", "--gains", metavar="FILE", action="append",
                        dest="controller_file",
                        help="controller file: static gains (designer/gains.py) are certified; "
                             "for a linear dynamic controller only the exact analysis runs "
                             "(one file per run; --gains is the older spelling)")
    source.add_argument("--paper", choices=("state", "output"),
                        help="published gains of Section 4.1 (state) or 4.2 (output); "
                             "the default is --paper state")
    p.add_argument("--gamma2", type=cli.number, default=DEFAULT_GAMMA2, metavar="G",
                   help=f"GH2 level of (39)-(40) in [{GAMMA2_BOUNDS[0]:g}, "
                        f"{GAMMA2_BOUNDS[1]:g}] (default {DEFAULT_GAMMA2:g}: both published "
                        f"gain sets certify and the GH2 condition is inactive)")
    p.add_argument("--delay-bound-ms", type=cli.number, default=None, metavar="MS",
                   help=f"delay bound tau_bar [ms] (default: the vehicle's; paper "
                        f"{DELAY_BOUND_S * 1e3:g}, Section 4), from 0.1 ms to the vehicle's "
                        f"cap (28 rad of its fastest passive mode, at most 1 s; paper 381)")
    p.add_argument("--delay-variation", default="constant", metavar="constant|fast|rate:MU",
                   help="delay class certified: constant (default: the paper's LMIs (31)-(40)), "
                        "fast (tau(t) in [0, tau_bar] varying with no rate bound) or rate:MU "
                        "(|tau_dot| <= MU, 0 <= MU < 1): Fridman's descriptor LMIs "
                        "(designer/varying_delay.py)")
    p.add_argument("--json", metavar="FILE", help="write the certificate and the exact grid")


def run(args: argparse.Namespace) -> int:
    """Certify the gains and print the report; exit 0 certified, 1 not (or not a static
    controller: the certificate does not apply), 2 bad input, 3 not written."""
    from designer.varying_delay import CONSTANT, delay_variation_of
    from designer.vehicles import load_vehicle

    files_given = args.controller_file or []
    if len(files_given) > 1:  # the last one would silently win
        raise InputError(f"designer certify takes one --controller-file FILE, got "
                         f"{len(files_given)} ({', '.join(map(repr, files_given))}): certify "
                         f"each in its own run")
    args.controller_file = files_given[0] if files_given else None
    variation = delay_variation_of(args.delay_variation, name="--delay-variation",
                                   error=InputError)
    if args.vehicle is not None:
        from designer.vehicles import WholeCar, load

        whole = load(args.vehicle)
        if isinstance(whole, WholeCar):  # designer/cli/whole_car_certify.py
            import designer.cli.whole_car_certify as whole_car_certify

            return whole_car_certify.run(
                args, whole, gamma2=gamma2_from("--gamma2", args.gamma2),
                delay_bound_s=delay_bound_from("--delay-bound-ms", args.delay_bound_ms,
                                               whole.corner_vehicles[0]))
    vehicle = load_vehicle(args.vehicle)
    gamma2 = gamma2_from("--gamma2", args.gamma2)
    delay_bound_s = delay_bound_from("--delay-bound-ms", args.delay_bound_ms, vehicle)
    inputs = {option: [path] for option, path in (("--controller-file", args.controller_file),
                                                        ("--vehicle", args.vehicle))
              if path and os.path.exists(path)}
    if args.json is not None:
        files.check_output_file("--json", args.json)
        files.check_distinct({"--json": args.json}, inputs)

    from designer.controllers import as_run_on, controller_note, exact_grid_of, load_controller
    from designer.gains import Gains, paper_gains

    if args.controller_file:
        spec = load_controller(args.controller_file)
    elif vehicle.is_paper or args.allow_foreign_gains:
        spec = paper_gains(args.paper or "state")
    else:
        raise InputError(f"there are no published gains for vehicle {vehicle.name!r}: give "
                         f"--controller-file FILE designed for it, or --allow-foreign-gains to certify "
                         f"the paper's on it")
    source = f"controller file {args.controller_file!r}" if args.controller_file else f"gains {spec.name!r}"
    note = controller_note(spec, vehicle, allow_foreign=args.allow_foreign_gains, source=source)
    if isinstance(spec, Gains) and (run := as_run_on(spec, vehicle)) is not spec:
        spec = run  # certify what runs on this vehicle, over its range
        note += (f"; certified as run on {vehicle.name!r}: K(alpha) at its range's ends "
                 f"{'/'.join(f'{m:g}' for m in spec.vertex_sprung_mass_kg)} kg")
    if not isinstance(spec, Gains):
        grid = exact_grid_of(spec, vehicle.car, vehicle.mass_range, delay_bound_s)
        cli.echo(f"{spec.name!r} is a {spec.kind} controller: the LMI certificate of (31)-(40) "
                 f"is for static gains K(alpha) only" + ("" if grid is not None else
                 "; exact continuous-time analysis needs a continuous controller"))
        if note:
            cli.echo(f"note: {note}")
        if grid is not None:
            if args.json is not None:
                files.write_json(args.json, {"certified": False, "status": "not_applicable",
                                             "kind": spec.kind, "delay_bound_s": delay_bound_s,
                                             "vehicle": vehicle.record(), "note": note,
                                             "exact": grid})
            cli.echo(format_exact(grid))
        cli.echo(certify_verdict(spec.name, None, grid, delay_bound_s=delay_bound_s))
        return EXIT_VERDICT

    from designer.lmi import certify

    # certify() also runs the exact grid and raises CertificateError if the certified gamma1
    # is below an exact H-inf value or the physical floor: a bug, never a result.
    if variation.kind == CONSTANT:
        cert = certify(spec, gamma2=gamma2, delay_bound_s=delay_bound_s, car=vehicle.car)
        extra: dict = {}
    else:
        from designer.varying_delay import certify as varying_certify

        cert = varying_certify(spec, variation=variation, gamma2=gamma2,
                               delay_bound_s=delay_bound_s, car=vehicle.car)
        # (31)-(40) hold for any tau(t) in [0, tau_bar] too (proof: designer/varying_delay.py).
        paper = certify(spec, gamma2=gamma2, delay_bound_s=delay_bound_s, car=vehicle.car,
                        exact_check=False)
        extra = {"delay_variation": variation.label, "method": cert.detail["method"],
                 "paper_lmis_gamma1": paper.gamma1 if paper.is_feasible else "inf"}
    grid = cert.detail["exact_grid"]
    if args.json is not None:
        files.write_json(args.json, {**cert.to_json_dict(), **extra, "delay_bound_s": delay_bound_s,
                                     "vehicle": vehicle.record(), "note": note,
                                     "gains": spec.to_json_dict(), "exact": grid.to_json_dict(cert.gamma1)})
    if note:
        cli.echo(f"note: {note}")
    if variation.kind == CONSTANT:
        cli.echo(format_certificate(spec, cert, grid, delay_bound_s=delay_bound_s))
    else:
        cli.echo(format_varying(spec, cert, grid, variation, paper, delay_bound_s=delay_bound_s))
    if args.json is not None:
        cli.echo(f"wrote {args.json}")
    cli.echo(certify_verdict(spec.name, cert, grid, delay_bound_s=delay_bound_s))
    return EXIT_OK if cert.is_feasible else EXIT_VERDICT


def certify_verdict(name: str, cert, grid, *, delay_bound_s: float) -> str:
    """The last line: certified or not (None: no certificate applies) and the exact
    stability over the grid up to the bound (suite.verdict)."""
    from suite.verdict import Verdict, verdict_line

    stable = None if grid is None else bool(grid.is_stable)
    verdict = Verdict(name, stable=stable,
                      instability=f"unstable somewhere up to {delay_bound_s * 1e3:g} ms",
                      certified=False if cert is None else bool(cert.is_feasible),
                      certificate=f"gamma1 = {cert.gamma1:.6g}" if cert is not None else "")
    line = verdict_line([verdict])
    return line + (" (the LMIs are for static gains)" if cert is None else "")


def format_exact(grid) -> str:
    """The exact analysis of a grid (any controller): H-inf table, margins, intervals."""
    return "\n".join(_exact_lines(grid))


def format_certificate(gains, cert, grid, *, delay_bound_s: float) -> str:
    """The human-readable report of `designer certify` (pure: no I/O)."""

    masses = "/".join(f"{m:g}" for m in gains.vertex_sprung_mass_kg)
    lines = [f"gains {gains.name!r}: {gains.feedback} feedback, C {gains.C.shape[0]}x4, "
             f"vertices {masses} kg; tau_bar = {delay_bound_s * 1e3:g} ms, "
             f"gamma2 = {cert.gamma2:g}"]
    if cert.is_feasible:
        lines.append(f"LMIs (35),(36),(39),(40): CERTIFIED gamma1 = {cert.gamma1:.6g} "
                     f"[(m/s^2)/(m/s)] (status {cert.status}, {cert.iterations} iterations, "
                     f"{cert.solve_time_s * 1e3:.0f} ms)")
        lines.append(f"  numpy re-check: every block definite by >= {cert.numpy_margin:.3g} "
                     f"(scaled units; beta = {cert.beta:.3g})")
    else:
        lines.append(f"LMIs (35),(36),(39),(40): NOT certified (status {cert.status}; "
                     f"beta = {cert.beta:.4g})")
        lines.append(f"  solver: {cert.solver_status or '-'}")
    lines += _exact_lines(grid, gamma1=cert.gamma1 if cert.is_feasible else None)
    return "\n".join(lines)


def format_varying(gains, cert, grid, variation, paper, *, delay_bound_s: float) -> str:
    """The report of `designer certify --delay-variation fast|rate:MU` (pure: no I/O)."""
    masses = "/".join(f"{m:g}" for m in gains.vertex_sprung_mass_kg)
    lines = [f"gains {gains.name!r}: {gains.feedback} feedback, C {gains.C.shape[0]}x4, "
             f"vertices {masses} kg; {variation.description}, tau_bar = "
             f"{delay_bound_s * 1e3:g} ms, gamma2 = {cert.gamma2:g}",
             f"method: {cert.detail['method']} (designer/varying_delay.py)"]
    if cert.is_feasible:
        lines.append(f"time-varying delay LMIs: CERTIFIED gamma1 = {cert.gamma1:.6g} "
                     f"[(m/s^2)/(m/s)], L2 gain road velocity -> sprung-mass acceleration "
                     f"(status {cert.status}, {cert.iterations} iterations, "
                     f"{cert.solve_time_s * 1e3:.0f} ms)")
        lines.append(f"  numpy re-check: every block definite by >= {cert.numpy_margin:.3g} "
                     f"(scaled units)")
    else:
        lines.append(f"time-varying delay LMIs: NOT certified (status {cert.status}; "
                     f"beta = {cert.beta:.4g})")
        lines.append(f"  solver: {cert.solver_status or '-'}")
    paper_text = (f"gamma1 = {paper.gamma1:.6g}" if paper.is_feasible
                  else f"not certified ({paper.status})")
    lines.append(f"LMIs (31)-(40) hold for this time-varying delay too (no rate enters them): "
                 f"{paper_text}")
    lines += _exact_lines(grid, gamma1=cert.gamma1 if cert.is_feasible else None)
    return "\n".join(lines)


def _exact_lines(grid, *, gamma1: float | None = None) -> list[str]:
    import numpy as np

    lines = [f"  physical floor sqrt(k_t m_u)/m_s,min = {grid.floor_gamma1:.6g}"]
    header = "  m_s [kg] \\ tau [ms]" + "".join(f"{d * 1e3:>9.0f}" for d in grid.delay_s)

    def table(values, fmt):
        rows = [header]
        for m, row in zip(grid.sprung_mass_kg, values, strict=True):
            rows.append(f"  {m:>19.1f}" + "".join(
                f"{v:>9{fmt}}" if np.isfinite(v) else f"{'unstab':>9}" for v in row))
        return rows

    lines.append("exact H-inf norm of loop (14), w -> z1 [(m/s^2)/(m/s)]:")
    lines += table(grid.hinf, ".4f")
    lines.append(f"  max {grid.max_hinf:.6g}; loop {'stable' if grid.is_stable else 'UNSTABLE'} "
                 f"at every grid point")
    if gamma1 is not None:
        ratios = grid.ratios(gamma1)
        lines.append(f"ratio gamma1 / H-inf (min {ratios.min():.4f}, max {ratios.max():.4f}):")
        lines += table(ratios, ".4f")
        lines.append("exact check: gamma1 >= H-inf at every grid point and >= the floor: OK")
    margins = [f"{m:g} kg {d * 1e3:.1f}" if np.isfinite(d) else f"{m:g} kg inf"
               for m, d in zip(grid.sprung_mass_kg, grid.delay_margin_s, strict=True)]
    lines.append("delay margin of each mass [ms]:")
    lines += ["  " + ", ".join(margins[i:i + 5]) for i in range(0, len(margins), 5)]
    if grid.stability_intervals:
        lines.append(f"stable delay intervals up to {grid.interval_bound_s * 1e3:g} ms [ms]:")
        for m, intervals in zip(grid.sprung_mass_kg, grid.stability_intervals, strict=True):
            text = ", ".join(f"[{a * 1e3:.1f}, {b * 1e3:.1f}]" for a, b in intervals) or "none"
            lines.append(f"  {m:g} kg: {text}")
    return lines


COMMAND = cli.Command(
    "certify", "certify gains: LMIs (35),(36),(39),(40) checked against the exact delay-system "
               "H-inf norm", add_arguments, run,
    description="Smallest gamma1 for which the paper's LMIs hold for the gains, re-checked in "
                "numpy, beside the exact H-inf norm of the delayed loop (14) on a grid of sprung "
                "masses and delays, and each mass's delay margin; the last line is the verdict. "
                "Always strict: exit 0 if certified, 1 if not (or the LMIs do not apply), 2 on "
                "bad input, 3 if the JSON could not be written.")
