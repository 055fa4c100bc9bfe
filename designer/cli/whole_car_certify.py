"""`designer certify --vehicle WHOLE_CAR`: the whole-car certificate of every load case
(designer.whole_car_lmi) beside the exact analysis of the same loops (designer.whole_car_exact)."""

from __future__ import annotations

import argparse
import math
import os

from suite import cli, files
from suite.errors import EXIT_OK, EXIT_VERDICT, InputError


def run(args: argparse.Namespace, car, *, gamma2: float, delay_bound_s: float) -> int:
    """Certify the corner gains on whole car `car` at each load case at `gamma2` and the
    delay bound [s] (designer.cli.certify checked both); exit 0 certified, 1 not, 2 bad
    input, 3 not written."""
    from designer.controllers import controller_note, load_controller
    from designer.gains import Gains, paper_gains
    from designer.whole_car_exact import certify_whole_car

    if args.delay_variation != "constant":
        raise InputError(f"--delay-variation {args.delay_variation}: the whole-car certificate "
                         f"is for a constant delay only")
    gains_path = args.controller_file  # one FILE or None (designer.cli.certify checked)
    if args.json is not None:
        files.check_output_file("--json", args.json)
        inputs = {o: [p] for o, p in (("--controller-file", gains_path), ("--vehicle", args.vehicle))
                  if p and os.path.exists(p)}
        files.check_distinct({"--json": args.json}, inputs)
    spec = load_controller(gains_path) if gains_path else paper_gains(args.paper or "state")
    if not isinstance(spec, Gains):
        raise InputError(f"{spec.name!r} is a {spec.kind} controller: the whole-car certificate "
                         f"is for static corner gains K(alpha) only")
    if gains_path:
        notes = {controller_note(spec, v, allow_foreign=args.allow_foreign_gains,
                                 source=f"controller file {gains_path!r}")
                 for v in car.corner_vehicles} - {None, ""}
    else:
        note = car.published_gains_note
        if note and not args.allow_foreign_gains:
            raise InputError(f"{note}: pass --allow-foreign-gains to certify them there anyway")
        notes = {note} - {None}
    for note in sorted(notes):
        cli.echo(f"note: {note}")
    result = certify_whole_car(car, spec, delay_bound_s=delay_bound_s, gamma2=gamma2)
    cli.echo(format_result(car, spec, result, delay_bound_s=delay_bound_s))
    if args.json is not None:
        files.write_json(args.json, {**result.to_json_dict(), "delay_bound_s": delay_bound_s,
                                     "gains": spec.to_json_dict(), "notes": sorted(notes)})
        cli.echo(f"wrote {args.json}")
    cli.echo(verdict(spec.name, result, delay_bound_s=delay_bound_s))
    return EXIT_OK if result.is_feasible else EXIT_VERDICT


def format_result(car, gains, result, *, delay_bound_s: float) -> str:
    """The report: per load case the scheduled corner masses, the certificate, the exact
    H-inf over the delays and the delay margin (pure: no I/O)."""
    ex = result.exact
    c0 = result.certificates[0]
    lines = [f"whole car {car.name!r} ({car.kind}, corners {', '.join(car.corners)}), gains "
             f"{gains.name!r} at every corner scheduled on its static mass; tau_bar = "
             f"{delay_bound_s * 1e3:g} ms, constant delay; {c0.n_states} states, LMI blocks "
             f"{c0.lmi_size} x {c0.lmi_size}, {c0.n_variables} variables",
             f"{'load case':<12}{'certified gamma1':>18}{'exact H-inf max':>17}"
             f"{'delay margin [ms]':>19}{'solve [s]':>11}  corner masses [kg]"]
    clipped = False
    for a, c in enumerate(result.certificates):
        schedule = car.schedule(car.load_case(c.labels[0]))
        masses = "/".join(f"{s.corner_mass_kg:.0f}" + ("*" if s.clipped else "")
                          for s in schedule)
        clipped = clipped or any(s.clipped for s in schedule)
        g = f"{c.gamma1:.6g}" if c.is_feasible else f"NO ({c.status})"
        h = f"{ex.hinf[a].max():.6g}" if math.isfinite(ex.hinf[a].max()) else "unstable"
        d = ex.delay_margin_s[a]
        lines.append(f"{c.labels[0]:<12}{g:>18}{h:>17}"
                     f"{(f'{d * 1e3:.1f}' if math.isfinite(d) else 'inf'):>19}"
                     f"{c.solve_time_s:>11.1f}  {masses}")
    if clipped:
        lines.append("* outside its axle's design range: K(alpha) scheduled at the range's end "
                     "(as the suite simulates it)")
    lines.append(f"L2 gain: road velocity at every wheel -> vertical acceleration at every strut "
                 f"top [(m/s^2)/(m/s)]; exact H-inf at delays "
                 f"{', '.join(f'{t * 1e3:g}' for t in ex.delay_s)} ms")
    return "\n".join(lines)


def verdict(name: str, result, *, delay_bound_s: float) -> str:
    """The last line (suite.verdict)."""
    from suite.verdict import Verdict, verdict_line

    return verdict_line([Verdict(
        name, stable=bool(result.exact.is_stable),
        instability=f"unstable somewhere up to {delay_bound_s * 1e3:g} ms",
        certified=bool(result.is_feasible),
        certificate=f"whole-car gamma1 = {result.gamma1:.6g}")])
