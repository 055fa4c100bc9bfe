"""`designer export-fmu`: a controller file as an FMI 2.0 (or 3.0) co-simulation FMU (designer/fmu.py),
for a HIL or ECU team: the static K(alpha) scheduled on the sprung mass, or an lti controller,
as C source (and, with --binary, a shared library built by gcc for this platform), checked by
fmpy's validator before anything is written."""

from __future__ import annotations

import argparse

from suite import cli, files
from suite.errors import EXIT_OK, InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `designer export-fmu`."""
    p.add_argument("--controller-file", "--gains", required=True, metavar="FILE",
                   dest="controller_file",
                   help="the controller file to export: static gains (K(alpha), scheduled on "
                        "the FMU's parameter sprung_mass_kg) or an lti controller (--gains is "
                        "the older spelling)")
    p.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    p.add_argument("--mapping", default=None, metavar="FILE.json",
                   help="also write the controller file of kind fmu that maps the FMU to the "
                        "loop (C_y, inputs, output; run it with validate ... --controller-file FILE.json "
                        "--fmu-controller FILE.fmu)")
    p.add_argument("--binary", action="store_true",
                   help="add a binary for this platform, compiled by gcc (default: C source "
                        "only, which the importing tool compiles)")
    p.add_argument("--control-period-s", type=cli.number, default=None, metavar="S",
                   help="the control period a continuous lti controller is discretised at "
                        "(zero-order hold; default its control_period_s)")
    p.add_argument("--mass-kg", type=cli.number, default=None, metavar="KG",
                   help="the sprung mass a scheduled continuous lti controller is "
                        "discretised at (its discretisation depends on the mass)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="the FMI version of the FMU (default 2: FMI 2.0; 3: FMI 3.0)")
    p.add_argument("--model-identifier", default=None, metavar="ID",
                   help="the FMU's modelIdentifier, a C identifier (default: from the "
                        "controller's name)")


def run(args: argparse.Namespace) -> int:
    """Export; exit 0, 2 on bad input (nothing written), 3 if a file could not be written."""
    if not str(args.out).endswith(".fmu"):
        raise InputError(f"--out {args.out!r}: an FMU's file name ends in .fmu")
    outputs = {"--out": args.out, "--mapping": args.mapping}
    for option, path in outputs.items():
        if path is not None:
            files.check_output_file(option, path)
    files.check_distinct(outputs, {"--controller-file": [args.controller_file]})
    for option in ("--control-period-s", "--mass-kg"):
        value = getattr(args, option[2:].replace("-", "_"))
        if value is not None:
            cli.positive(option, value)
    from designer.controllers import MAX_CONTROL_PERIOD_S, load_controller

    if args.control_period_s is not None and args.control_period_s > MAX_CONTROL_PERIOD_S:
        raise InputError(f"--control-period-s must be at most {MAX_CONTROL_PERIOD_S:g} s (the "
                         f"cap of a controller file's control period), got "
                         f"{args.control_period_s!r}")
    from designer.fmu import export_fmu

    spec = load_controller(args.controller_file)
    exported = export_fmu(spec, args.out, control_period_s=args.control_period_s,
                          mass_kg=args.mass_kg, binary=args.binary,
                          identifier=args.model_identifier, mapping_path=args.mapping,
                          fmi_version=args.fmi_version)
    law = exported.law
    what = ("static K(alpha), scheduled on sprung_mass_kg" if law.period_s is None
            else f"lti controller of order {law.order}, period {law.period_s:g} s")
    cli.echo(f"{exported.path}: FMI {exported.fmi_version}.0 co-simulation FMU {exported.model_identifier!r} "
             f"({what}; {law.inputs} inputs y1..y{law.inputs}, output u [N]; C source"
             f"{' and a binary for this platform' if exported.has_binary else ' only'}); "
             f"fmpy.validation.validate_fmu: no problems")
    if exported.mapping_path is not None:
        cli.echo(f"{exported.mapping_path}: its mapping (run it with --controller-file "
                 f"{exported.mapping_path} --fmu-controller {exported.path})")
    return EXIT_OK


COMMAND = cli.Command(
    "export-fmu", "write a controller as an FMI 2.0/3.0 co-simulation FMU (C source)",
    add_arguments, run,
    description="Write static gains K(alpha) (scheduled on the FMU's parameter sprung_mass_kg, "
                "as the suite schedules them) or an lti controller as an FMI 2.0 (or 3.0) "
                "co-simulation FMU: modelDescription.xml and C source, optionally a binary for "
                "this platform (--binary, gcc), and with --mapping the controller file that "
                "runs it in validate. The FMU is checked by fmpy's validator before anything "
                "is written; only the files named are written, each atomically.")
