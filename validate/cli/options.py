"""Options and checks shared by the `validate` commands, and how a command's outputs are
written and its table printed: a command's outputs are a list of `Writer`s (one per format:
--json, the recording, --csv), each checked before any work and written after it, before the
table is printed, so a new format is one more writer.

Every check raises `suite.errors.InputError` naming the option and its value; nothing here
prints an error. Heavy imports (mujoco, rerun, matplotlib) stay inside the functions that
need them, so `--help` is instant.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from designer.parameters import PAPER_MASS_RANGE
from designer.vehicles import vehicle_help
from suite import cli, files
from suite.errors import EXIT_OK, EXIT_VERDICT, InputError
from validate.sim.defaults import (  # noqa: F401 (the time steps re-exported)
    BUMP_TIMESTEP_S,
    ESTIMATOR_NAMES,
    RANDOM_TIMESTEP_S,
)

_RECORDINGS_DIR = Path("recordings")
_DELAY_PROFILE_SYNTAX = ("constant (--delay-ms); sinusoidal,min_ms=A,max_ms=B,rate_hz=F; "
                         "sawtooth,min_ms=A,max_ms=B,rate_hz=F; random,min_ms=A,max_ms=B"
                         "[,hold_probability=P][,seed=S][,period_ms=T]; "
                         "packet-loss,loss_probability=P[,seed=S][,period_ms=T] (delay --delay-ms)")
_LOAD_EVENT_SYNTAX = ("step,time_s=T,mass_kg=M or ramp,time_s=T,mass_kg=M,duration_s=D (M may be "
                      "negative; bump: T from the start of the run, random: from the start of the "
                      "RMS window)")
# SPEC kinds: (required keys, optional keys). Delays in ms and rates in Hz at the edge, as
# --delay-ms; converted to SI once, here.
_DELAY_PROFILE_KINDS = {
    "constant": ((), ()),
    "sinusoidal": (("min_ms", "max_ms", "rate_hz"), ()),
    "sawtooth": (("min_ms", "max_ms", "rate_hz"), ()),
    "random": (("min_ms", "max_ms"), ("hold_probability", "seed", "period_ms")),
    "packet-loss": (("loss_probability",), ("seed", "period_ms")),
}
_LOAD_EVENT_KINDS = {
    "step": (("time_s", "mass_kg"), ()),
    "ramp": (("time_s", "mass_kg", "duration_s"), ()),
}


def add_vehicle_arguments(p: argparse.ArgumentParser) -> None:
    """--vehicle and --allow-foreign-gains: every command."""
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help=vehicle_help() + " (default paper-table-1)")
    p.add_argument("--allow-foreign-gains", action="store_true",
                   help="run gains designed for another vehicle (every table then says so)")


def add_scenario_arguments(p: argparse.ArgumentParser, *, default_timestep_s: float) -> None:
    """Options of the commands that simulate one car (bump, random)."""
    lo, hi = PAPER_MASS_RANGE.min_kg, PAPER_MASS_RANGE.max_kg
    add_vehicle_arguments(p)
    p.add_argument("--mass", type=cli.number, default=None, metavar="KG",
                   help=f"sprung mass m_s [kg] of a quarter car, required for one; the design "
                        f"range is the vehicle's (paper: {lo:g}-{hi:g} kg). A whole car refuses "
                        f"it: its masses come from --load-case")
    p.add_argument("--allow-mass-outside-range", action="store_true",
                   help="run a mass outside the design range (the gains are extrapolated and "
                        "no guarantee holds there)")
    p.add_argument("--delay-ms", type=cli.number, default=None, metavar="MS",
                   help="actuator delay tau [ms], a whole number of time steps (default 0)")
    p.add_argument("--delay-profile", default=None, metavar="SPEC",
                   help="a time-varying delay instead of the constant --delay-ms (outside the "
                        "paper's certificate): " + _DELAY_PROFILE_SYNTAX)
    p.add_argument("--controller", choices=("passive", "state", "output", "all"), default=None,
                   help="which built-in controllers to run: the published gains serve state and "
                        "output (default all for the paper's vehicle or with "
                        "--allow-foreign-gains, passive for another; state, output or all on "
                        "another vehicle need --allow-foreign-gains or --controller-file FILE "
                        "for it)")
    add_controller_arguments(p)
    p.add_argument("--tyre-damping-n-s-per-m", type=cli.number, default=None, metavar="CT",
                   help="tyre damping c_t [N s/m] (default: the vehicle's; Table 1: 0)")
    effects = add_effects_arguments(p)
    effects.add_argument("--estimated-mass-kg", type=cli.number, default=None, metavar="KG",
                         help="the sprung mass the controller schedules K(alpha) on; both models "
                              "simulate --mass (default: the true mass)")
    beyond = p.add_argument_group(
        "beyond the paper's loop (both models; every output says 'outside the certificate')")
    beyond.add_argument("--mass-estimator", choices=ESTIMATOR_NAMES, default=None,
                        help="schedule K(alpha) on an online estimate of the sprung mass: rls, "
                             "recursive least squares with forgetting (default: none, the mass "
                             "is known)")
    beyond.add_argument("--load-event", action="append", default=[], metavar="SPEC",
                        help="the sprung mass changes during the run (repeatable): "
                             + _LOAD_EVENT_SYNTAX)
    p.add_argument("--timestep-s", type=cli.number, default=default_timestep_s, metavar="DT",
                   help=f"simulation time step in (0, 0.01] s (default {default_timestep_s:g}; "
                        f"RK4, the delay must be whole steps)")
    _add_output_arguments(p)


def show_mass_as_required(p: argparse.ArgumentParser) -> None:
    """The synopsis of a one-car command shows --mass KG as required: it is, for a quarter
    car (a whole car refuses it: its load case sets the masses), so argparse cannot require
    it itself. Call after every argument is added."""
    usage = p.format_usage().removeprefix("usage: ").rstrip("\n")
    p.usage = usage.replace("%", "%%").replace("[--mass KG]", "--mass KG", 1)


def add_effects_arguments(p: argparse.ArgumentParser) -> argparse._ArgumentGroup:
    """The MuJoCo-only physics: off unless an option or the vehicle's [effects] turn it on."""
    effects = p.add_argument_group(
        "physics the linear model cannot see (MuJoCo only; off unless the vehicle's [effects] "
        "turn them on)")
    effects.add_argument("--one-sided-tyre", action="store_true",
                         help="the tyre cannot pull: the wheel lifts off when the dynamic tyre "
                              "load exceeds the static load (needs c_t = 0)")
    effects.add_argument("--bump-stops", action="store_true",
                         help="stiff bump stops at x1 = +/- z_max")
    effects.add_argument("--actuator-force-limit-n", type=cli.number, default=None, metavar="F",
                         help="actuator saturation |u| <= F [N]")
    effects.add_argument("--actuator-lag-ms", type=cli.number, default=None, metavar="T",
                         help="first-order actuator lag time constant [ms], on top of the delay")
    return effects


_MAX_WORKERS = 1024


def add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    """--workers and --scheduler: where a sweep's tasks run (the numbers do not depend on it)."""
    p.add_argument("--workers", type=cli.integer, default=None, metavar="N",
                   help="run the sweep's tasks on N local worker processes (default: in this "
                        "process)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="run the sweep's tasks on a Dask cluster, e.g. tcp://HOST:8786 (needs "
                        "[dask]; every worker needs this package)")


def check_cluster_arguments(args: argparse.Namespace) -> None:
    """--workers and --scheduler checked before any work (the address's form only)."""
    from suite.cluster import check_scheduler_address

    if args.workers is not None:
        cli.count("--workers", args.workers, minimum=1, maximum=_MAX_WORKERS)
        if args.scheduler is not None:
            raise InputError("give --workers or --scheduler, not both")
    if args.scheduler is not None:
        check_scheduler_address(args.scheduler)


def runner_from_args(args: argparse.Namespace):
    """The TaskRunner of --workers / --scheduler (connected: an unreachable scheduler is
    exit 2 within seconds), or None to run in this process."""
    from suite.cluster import TaskRunner

    check_cluster_arguments(args)
    if args.scheduler is None and args.workers in (None, 1):
        return None
    runner = TaskRunner(scheduler=args.scheduler, n_workers=args.workers)
    progress(f"tasks run on {runner.description}")
    return runner


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """--controller-file FILE and --python-controller PATH.py:Class, repeatable: controllers
    as data files, and as code the user names (a data file never runs code). --gains is the
    older spelling of --controller-file, kept so that existing scripts run."""
    p.add_argument("--controller-file", "--gains", action="append", default=[], metavar="FILE",
                   dest="controller_files",
                   help="a controller file (static gains, lti, or an fmu mapping; repeatable; "
                        "--gains is the older spelling): static gains take the place of the "
                        "built-in of their feedback kind, others are added; each result is "
                        "named by the file")
    _add_python_controller_argument(p)
    p.add_argument("--fmu-controller", action="append", default=[], metavar="PATH.fmu",
                   help="allow the co-simulation FMU PATH.fmu to run as a controller, mapped "
                        "by a --controller-file of kind fmu that names it (repeatable). This runs "
                        "the FMU's binary: name only FMUs you trust")


def _add_python_controller_argument(p: argparse.ArgumentParser) -> None:
    """--python-controller PATH.py:Class, repeatable."""
    p.add_argument("--python-controller", action="append", default=[], metavar="PATH.py:Class",
                   help="run the class Class defined in the Python file PATH.py as a controller "
                        "(reset(), step(t_s, y) -> u [N]; repeatable). This runs that file's "
                        "code: name only files you trust")


def add_strict_argument(p: argparse.ArgumentParser, help: str | None = None) -> None:
    """--strict: a broken hard limit, an instability or a MuJoCo-linear disagreement of a
    controller under test exits 1 (suite.verdict), so CI can gate on a controller; `help`
    for a command whose verdict judges more (a certificate, a guarantee)."""
    from suite.verdict import STRICT_HELP

    p.add_argument("--strict", action="store_true", help=help or STRICT_HELP)


def _add_output_arguments(p: argparse.ArgumentParser) -> None:
    """--json, --recording, --no-recording, --csv and --strict."""
    add_strict_argument(p)
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="write results as JSON")
    p.add_argument("--recording", type=Path, default=None, metavar="FILE",
                   help="Rerun recording path (default: a descriptive name under recordings/)")
    p.add_argument("--no-recording", action="store_true", help="do not write a Rerun recording")
    p.add_argument("--csv", type=Path, default=None, metavar="FILE",
                   help="write every time series of the run as CSV, one row per time step, "
                        "the unit in each column's name (time_s, "
                        "passive.mujoco.sprung_accel_m_per_s2, ...; a whole car per corner "
                        "and body). Random roads: the first road only (the one the recording "
                        "shows), each run from its start (validate.present.timeseries)")


# -- checked values ----------------------------------------------------------------------------


def vehicle_from_args(args: argparse.Namespace):
    """The --vehicle (a preset or a file, checked), cached on `args`."""
    if getattr(args, "_vehicle", None) is None:
        from designer.vehicles import load_vehicle

        args._vehicle = load_vehicle(args.vehicle)
    return args._vehicle


def warn(message: str) -> None:
    """A warning of the checks (a mass outside the design range, allowed), on stderr."""
    cli.warn(f"validate: warning: {message}")


# How the command line spells the keywords of the scenario factories in their messages
# (validate.scenarios.inputs): the option, in the option's unit.
_OPTION_OF_KEYWORD = {
    "mass_kg": "--mass", "estimated_mass_kg": "--estimated-mass-kg",
    "allow_mass_outside_range": "--allow-mass-outside-range",
    "allow_foreign_gains": "--allow-foreign-gains",
    "delay_s": ("--delay-ms", 1e3, " ms"), "delay_profile": "--delay-profile",
    "timestep_s": "--timestep-s",
    "tyre_damping_n_s_per_m": ("--tyre-damping-n-s-per-m", 1.0, " N s/m"),
    "bump_height_m": ("--bump-height-m", 1.0, " m"),
    "bump_length_m": ("--bump-length-m", 1.0, " m"),
    "speed_m_per_s": ("--speed-kmh", 3.6, " km/h"),
    "road_class": "--road", "n_roads": "--tests", "seed": "--seed",
    "effects": "the effects options", "one_sided_tyre": "--one-sided-tyre",
    "actuator_force_limit_n": ("--actuator-force-limit-n", 1.0, " N"),
    "actuator_lag_s": ("--actuator-lag-ms", 1e3, " ms"),
    "mass_estimator": "--mass-estimator", "load_events": "--load-event",
    "load_case": "--load-case", "bump_side": "--bump-side", "coherence": "--coherence",
}


def names(args: argparse.Namespace | None = None, **overrides):
    """The Names of the command line (_OPTION_OF_KEYWORD; each load event named by its
    --load-event SPEC of `args`; `overrides` for a command whose option for a keyword
    differs, e.g. timestep_s="--random-timestep-s")."""
    from validate.scenarios.inputs import Names, Option

    events = {} if args is None else _load_event_names(args)
    table = {**_OPTION_OF_KEYWORD, **events, **overrides}
    return Names({k: Option(*v) if isinstance(v, tuple) else Option(v) for k, v in table.items()})


def scaled_option(option: str, key: str, value: float, *, ms: bool = False) -> float:
    """An option's value within designer.vehicles.KEY_BOUNDS[key] (the vehicle file's key it
    overrides; `ms`: the option is in ms, the key in s), or InputError naming the option;
    returns the value as given."""
    from designer.vehicles import check_bounds, unit_of

    check_bounds(option, key, value * 1e-3 if ms else value,
                 shown=f"{value:g} ms" if ms else f"{value:g}{unit_of(key)}")
    return value


def check_in_range(option: str, mass_kg: float, *, allow: bool, vehicle) -> None:
    """Refuse a mass outside the vehicle's design range unless --allow-mass-outside-range;
    with it, warn."""
    from designer.errors import ParameterError

    try:
        warning = vehicle.check_mass(option, mass_kg, allow=allow)
    except ParameterError as exc:
        raise InputError(str(exc)) from None
    if warning:
        cli.warn(f"validate: warning: {warning}")


def effects_options(args: argparse.Namespace, vehicle):
    """The Effects of the options, the vehicle's [effects] where the options do not say
    (unchecked against the car: the scenario factories check it)."""
    from mjcf.quarter_car import Effects

    base = Effects.of_vehicle(vehicle)
    lag_s, limit = base.actuator_lag_s, base.actuator_force_limit_n
    if args.actuator_lag_ms is not None:
        lag_s = cli.positive("--actuator-lag-ms", args.actuator_lag_ms) * 1e-3
    if args.actuator_force_limit_n is not None:
        limit = cli.positive("--actuator-force-limit-n", args.actuator_force_limit_n)
    return Effects(one_sided_tyre=args.one_sided_tyre or base.one_sided_tyre,
                   bump_stops=args.bump_stops or base.bump_stops,
                   actuator_force_limit_n=limit, actuator_lag_s=lag_s)


def effects_from_args(args: argparse.Namespace, car):
    """(Effects, estimated mass or None), checked against the car: the options, and the
    vehicle's [effects] where the options do not say."""
    from validate.scenarios import inputs

    vehicle = vehicle_from_args(args)
    effects = inputs.effects_of(vehicle, names(), effects_options(args, vehicle),
                                tyre_damping_n_s_per_m=car.tyre_damping_n_s_per_m)
    estimate = getattr(args, "estimated_mass_kg", None)
    if estimate is not None:
        inputs.sprung_mass(vehicle, names(), "estimated_mass_kg", estimate,
                           allow=args.allow_mass_outside_range, warn=warn)
    return effects, estimate


def load_controller_files(paths: Sequence[str | Path], vehicle, *, allow_foreign: bool,
                          python: Sequence[str], fmus: Sequence[str]
                          ) -> list[tuple[object, str | None]]:
    """Every --controller-file (static, lti, or fmu mapping one of the FMUs of --fmu-controller
    `fmus`), read and checked: scheduled vertices spanning the vehicle's design range,
    designed for this vehicle (or allowed, or recording none); then every
    --python-controller, loaded and checked whole; each with the note its tables must carry.
    An --fmu-controller no fmu file maps is refused. `python` and `fmus` have no default: a
    command that forgot them would ignore its own options silently."""
    from designer.controllers import (
        check_fmus_mapped,
        controller_note,
        load_controller,
        python_controller_from_arg,
    )

    loaded = []
    for path in paths:
        spec = load_controller(path, fmus=fmus)
        loaded.append((spec, controller_note(spec, vehicle, allow_foreign=allow_foreign,
                                             source=f"controller file {str(path)!r}")))
    check_fmus_mapped([spec for spec, _ in loaded], fmus)
    for text in python:
        spec = python_controller_from_arg(text)
        loaded.append((spec, controller_note(spec, vehicle, allow_foreign=allow_foreign,
                                             source=f"--python-controller {text!r}")))
    return loaded


def python_controller_args(args: argparse.Namespace) -> list[str]:
    """The --python-controller values of a command (none where it has no such option)."""
    return list(getattr(args, "python_controller", None) or [])


def fmu_controller_args(args: argparse.Namespace) -> list[str]:
    """The --fmu-controller values of a command (none where it has no such option)."""
    return list(getattr(args, "fmu_controller", None) or [])


def controllers_from_args(args: argparse.Namespace, selection: str | None = None, *,
                          name_by_role: bool = False):
    """The controllers of --controller (or `selection`) and of every --controller-file, each with
    its vehicle note. The published gains run on the paper's vehicle, and with
    --allow-foreign-gains on any other (noted as foreign in every table); the default is then
    all, else passive plus the files. --controller state|output|all that needs the published
    gains on another vehicle without the flag is refused in one line; a `selection` a sweep
    passes ("all") takes what there is."""
    from designer.controllers import controller_note
    from validate.sim.controllers import (
        Controller,
        missing_published,
        published_refusal,
        select_controllers,
    )

    vehicle = vehicle_from_args(args)
    allow = args.allow_foreign_gains
    files_ = load_controller_files(args.controller_files, vehicle, allow_foreign=allow,
                                   python=python_controller_args(args),
                                   fmus=fmu_controller_args(args))
    notes = {id(spec): note for spec, note in files_}
    specs = [spec for spec, _ in files_]
    published = vehicle.is_paper or allow
    if selection is None:
        selection = args.controller or ("all" if published else "passive")
        missing = missing_published(selection, specs)
        if missing and not published:
            raise published_refusal(f"--controller {selection}", missing, vehicle.name)

    def published_note(gains):
        return controller_note(gains, vehicle, allow_foreign=allow,
                               source=f"the published {gains.feedback}-feedback gains")

    chosen = select_controllers(selection, specs, published=published,
                                published_note=published_note, name_by_role=name_by_role)
    return tuple(c if c.note else Controller(c.name, c.spec, notes.get(id(c.spec)))
                 for c in chosen)


def note_passive_only(args: argparse.Namespace, controllers, vehicle_name: str) -> None:
    """Say once on stderr when the default selection on another vehicle runs no active
    controller (quiet when the user chose: --controller, --controller-file or --python-controller)."""
    if getattr(args, "controller", None) is None and all(c.is_passive for c in controllers):
        cli.warn(f"validate: note: vehicle {vehicle_name!r} has no published gains: running the "
                 f"passive suspension only (give --controller-file FILE designed for it, or "
                 f"--allow-foreign-gains to run the paper's)")


def timestep_from_args(args: argparse.Namespace, option: str = "--timestep-s") -> float:
    """The time step of `option`, checked (InputError naming the option)."""
    from validate.scenarios import inputs

    value = getattr(args, option.lstrip("-").replace("-", "_"))
    return inputs.time_step(names(timestep_s=option), value)


def delay_from_args(delay_ms: float | None, timestep_s: float, option: str = "--delay-ms"
                    ) -> float:
    """--delay-ms (or the `option` it came from, e.g. --delays-ms) as seconds (None, not
    given: 0), checked: finite, >= 0, within the cap and a whole number of time steps
    (validate.scenarios.inputs.delay)."""
    from validate.scenarios import inputs

    if delay_ms is None:
        return 0.0
    return inputs.delay(names(delay_s=(option, 1e3, " ms")), delay_ms * 1e-3, timestep_s,
                        None)[0]


def _parse_spec(option: str, text: str, kinds: dict[str, tuple[tuple[str, ...], tuple[str, ...]]]
                ) -> tuple[str, dict[str, str]]:
    """A SPEC of the form `kind,key=value,...` as (kind, {key: value text}), every key known to
    its kind and every required one given (InputError naming the option, the SPEC and the key)."""
    where = f"{option} {text!r}"
    parts = [part.strip() for part in text.split(",")]
    kind = parts[0]
    if kind not in kinds:
        raise InputError(f"{where}: unknown kind {kind!r} (one of {', '.join(kinds)})")
    required, optional = kinds[kind]
    known = (*required, *optional)
    values: dict[str, str] = {}
    for part in parts[1:]:
        key, eq, value = (s.strip() for s in part.partition("="))
        if not eq or not key or not value:
            raise InputError(f"{where}: {part!r} is not key=value")
        if key not in known:
            accepted = f"keys: {', '.join(known)}" if known else "no keys"
            raise InputError(f"{where}: unknown key {key!r} for {kind} ({accepted})")
        if key in values:
            raise InputError(f"{where}: key {key!r} given twice")
        values[key] = value
    missing = [k for k in required if k not in values]
    if missing:
        raise InputError(f"{where}: missing key {missing[0]} ({kind} takes "
                         f"{', '.join(f'{k}=' for k in required)}"
                         f"{''.join(f'[,{k}=]' for k in optional)})")
    return kind, values


def _spec_number(where: str, key: str, text: str, *, minimum: float | None = None,
                 positive: bool = False, below: float | None = None,
                 nonzero: bool = False) -> float:
    """One number of a SPEC, finite, and >= minimum, > 0, < below or != 0 where asked."""
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{where}: {key}={text} is not a number") from None
    bounds = [("finite", math.isfinite(value))]
    if minimum is not None:
        bounds.append((f">= {minimum:g}", value >= minimum))
    if positive:
        bounds.append(("> 0", value > 0))
    if below is not None:
        bounds.append((f"< {below:g}", value < below))
    if nonzero:
        bounds.append(("not 0", value != 0))
    if not all(ok for _, ok in bounds):
        raise InputError(f"{where}: {key}={text} must be {' and '.join(b for b, _ in bounds)}")
    return value


def _spec_seed(where: str, text: str) -> int:
    try:
        seed = int(text)
    except ValueError:
        seed = -1
    if seed < 0:
        raise InputError(f"{where}: seed={text} must be an integer >= 0")
    return seed


def _spec_whole_steps(where: str, key: str, text: str, value_s: float, timestep_s: float) -> None:
    """A duration of a SPEC [s] that must be a whole number of time steps (>= 0)."""
    from validate.sim.timegrid import is_whole_steps

    if not is_whole_steps(value_s, timestep_s):
        raise InputError(f"{where}: {key}={text} is not a whole number of time steps of "
                         f"{timestep_s!r} s")


def _delay_profile_from_args(args: argparse.Namespace, timestep_s: float):
    """(delay_s, DelayProfile or None) of --delay-ms and --delay-profile, checked against the
    time step (InputError naming the option, the key and its value). Without --delay-profile
    the constant --delay-ms of the paper's loop (profile None). A sinusoidal, sawtooth or
    random profile sets its own bounds, so --delay-ms is refused beside it; the run is then
    named by its largest delay. constant and packet-loss take their delay from --delay-ms."""
    from validate.sim.delay import DelayProfile

    delay_s = delay_from_args(args.delay_ms, timestep_s)
    text = args.delay_profile
    if text is None:
        return delay_s, None
    kind, v = _parse_spec("--delay-profile", text, _DELAY_PROFILE_KINDS)
    where = f"--delay-profile {text!r}"
    if kind == "constant":
        return delay_s, DelayProfile.constant(delay_s)
    seed = _spec_seed(where, v["seed"]) if "seed" in v else 0
    period_s = None
    if "period_ms" in v:
        period_s = _spec_number(where, "period_ms", v["period_ms"], positive=True) * 1e-3
        _spec_whole_steps(where, "period_ms", v["period_ms"], period_s, timestep_s)
    if kind == "packet-loss":
        loss = _spec_number(where, "loss_probability", v["loss_probability"], minimum=0.0,
                            below=1.0)
        return delay_s, DelayProfile.packet_loss(delay_s, loss_probability=loss, seed=seed,
                                                 control_period_s=period_s)
    if args.delay_ms is not None:
        raise InputError(f"--delay-ms {args.delay_ms:g} does not apply with {where}: its min_ms "
                         f"and max_ms set the delay (give one or the other)")
    lo_ms = _spec_number(where, "min_ms", v["min_ms"], minimum=0.0)
    hi_ms = _spec_number(where, "max_ms", v["max_ms"], minimum=0.0)
    if hi_ms < lo_ms:
        raise InputError(f"{where}: max_ms={v['max_ms']} is below min_ms={v['min_ms']}")
    for key, value_ms in (("min_ms", lo_ms), ("max_ms", hi_ms)):
        _spec_whole_steps(where, key, v[key], value_ms * 1e-3, timestep_s)
    lo_s, hi_s = lo_ms * 1e-3, hi_ms * 1e-3
    if kind == "random":
        hold = (_spec_number(where, "hold_probability", v["hold_probability"], minimum=0.0,
                             below=1.0) if "hold_probability" in v else 0.0)
        profile = DelayProfile.random(lo_s, hi_s, hold_probability=hold, seed=seed,
                                      control_period_s=period_s)
    else:
        rate = _spec_number(where, "rate_hz", v["rate_hz"], positive=True)
        if rate > 0.5 / timestep_s:
            raise InputError(f"{where}: rate_hz={v['rate_hz']} is above the Nyquist rate "
                             f"{0.5 / timestep_s:g} Hz of time steps of {timestep_s!r} s")
        make = DelayProfile.sinusoidal if kind == "sinusoidal" else DelayProfile.sawtooth
        profile = make(lo_s, hi_s, rate_hz=rate)
    try:
        profile.check(timestep_s)
    except InputError as exc:
        raise InputError(f"{where}: {str(exc).removeprefix('delay profile: ')}") from None
    return profile.upper_delay_s, profile


def loop_from_args(args: argparse.Namespace, timestep_s: float) -> dict[str, Any]:
    """The keywords of the quarter car's scenario factories (bump, random) for its delay and
    the loop beyond the paper's (validate.sim.loop): one place, so that an extension's option
    reaches every command that has it."""
    delay_s, delay_profile = _delay_profile_from_args(args, timestep_s)
    return dict(delay_s=delay_s, delay_profile=delay_profile,
                estimated_mass_kg=args.estimated_mass_kg, mass_estimator=args.mass_estimator,
                load_events=_load_events_from_args(args))


def _load_events_from_args(args: argparse.Namespace):
    """The LoadEvents of every --load-event SPEC (the syntax and each number checked here,
    naming the SPEC; their place in the run by the scenario factory, `_load_event_names`)."""
    from validate.sim.load import LoadEvent

    events = []
    for text in getattr(args, "load_event", []) or []:
        kind, v = _parse_spec("--load-event", text, _LOAD_EVENT_KINDS)
        where = f"--load-event {text!r}"
        time_s = _spec_number(where, "time_s", v["time_s"], minimum=0.0)
        mass_kg = _spec_number(where, "mass_kg", v["mass_kg"], nonzero=True)
        if kind == "step":
            events.append(LoadEvent.step(time_s, mass_kg))
        else:
            duration = _spec_number(where, "duration_s", v["duration_s"], positive=True)
            events.append(LoadEvent.ramp(time_s, mass_kg, duration_s=duration))
    return tuple(events)


def _load_event_names(args: argparse.Namespace) -> dict[str, str]:
    """Names overrides that name each load event by its --load-event SPEC."""
    return {f"load_events[{i}]": f"--load-event {text!r}"
            for i, text in enumerate(getattr(args, "load_event", []) or [])}


def versions() -> dict[str, str]:
    """Versions of what produced the numbers, recorded beside them."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for package in ("mujoco", "numpy", "scipy", "cvxpy", "clarabel", "control", "rerun-sdk"):
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            out[package] = "not installed"
    return out


# -- outputs -----------------------------------------------------------------------------------


def recording_path(args: argparse.Namespace, default_name: str) -> Path | None:
    """Where the recording goes: --recording, or recordings/NAME (the folder created if
    missing; NAME made safe by `suite.files.safe_file_name`); None with --no-recording."""
    if args.no_recording:
        return None
    if args.recording is not None:
        return args.recording
    if _RECORDINGS_DIR.exists() and not _RECORDINGS_DIR.is_dir():
        raise InputError(f"the default recordings folder {str(_RECORDINGS_DIR)!r} is not a folder "
                         f"(give --recording FILE or --no-recording)")
    try:
        _RECORDINGS_DIR.mkdir(exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the default recordings folder {str(_RECORDINGS_DIR)!r}: "
                         f"{exc.strerror or exc} (give --recording FILE or --no-recording)") from None
    # the name holds names from files (controllers, vehicle, load case): made safe here
    return files.path_in(_RECORDINGS_DIR, default_name.removesuffix(".rrd"), ".rrd")


@dataclass(frozen=True)
class Writer:
    """One output file of a command: the option that names it, where it goes, how it is
    written from the result (atomically, suite.files) and what stdout says once it is."""

    option: str
    path: Path
    write: Callable[[Any, Path], object]
    written: str


def json_writer(args: argparse.Namespace, document: Callable[[Any], dict]) -> Writer | None:
    """--json FILE: the result's JSON `document`."""
    if args.json is None:
        return None
    return Writer("--json", args.json, lambda result, path: files.write_json(path, document(result)),
                  f"results written to {args.json}")


def recording_writer(args: argparse.Namespace, default_name: str,
                     write_recording: Callable[..., Path]) -> Writer | None:
    """The Rerun recording (`recording_path`: --recording, a default name, or none)."""
    path = recording_path(args, default_name)
    if path is None:
        return None
    return Writer("--recording", path,
                  lambda result, path: write_recording(result, path, versions=versions()),
                  f"recording written to {shown_path(path)} (view: rerun FILE)")


def shown_path(path: Path) -> str:
    """A path as a person reads it: relative to the working folder when inside it."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except (ValueError, OSError):
        return str(path)


def csv_writer(args: argparse.Namespace, data: Callable[[Any], bytes]) -> Writer | None:
    """--csv FILE: the result's time series (validate.present.timeseries)."""
    if args.csv is None:
        return None
    return Writer("--csv", args.csv, lambda result, path: files.write_bytes(path, data(result)),
                  f"time series written to {args.csv}")


def _check_outputs(args: argparse.Namespace, writers: Sequence[Writer]) -> None:
    """Every output of a simulating command checked before any work: each writable, distinct
    from every other and from every input file."""
    for w in writers:
        files.check_output_file(w.option, w.path)
    files.check_distinct({w.option: w.path for w in writers}, input_files(args))


def input_files(args: argparse.Namespace) -> dict[str, list]:
    """The files a command reads, by option (outputs must differ from all of them)."""
    inputs = {"--controller-file": list(getattr(args, "controller_files", [])),
              "--python-controller": [t.rpartition(":")[0] for t in python_controller_args(args)],
              "--fmu-controller": fmu_controller_args(args)}
    if getattr(args, "vehicle", None) and Path(args.vehicle).exists():
        inputs["--vehicle"] = [args.vehicle]
    return inputs


def simulate(args: argparse.Namespace, scenario: Any, *, compute: Callable[..., Any],
             table: Callable[[Any], str], writers: Sequence[Writer | None]) -> int:
    """The pattern of the simulating commands: check every output before any work (a None
    writer: an output not asked for), compute the scenario (with progress), then write the
    files and print the table."""
    chosen = [w for w in writers if w is not None]
    _check_outputs(args, chosen)
    result = compute(scenario, progress=progress)
    return _write_then_print(result, chosen, table=table, diverged=result.any_diverged,
                             strict=getattr(args, "strict", False))


def _write_then_print(result: Any, writers: Sequence[Writer], *, table: Callable[[Any], str],
                      diverged: bool, strict: bool = False) -> int:
    """Write every output first, then print the table, where each went (a broken stdout
    loses no file) and the verdict line; exit 1 if any rollout diverged (reported as such in
    all of them) or, with `strict`, a controller under test broke something, else 0."""
    for w in writers:
        w.write(result, w.path)
    cli.echo(table(result))
    for w in writers:
        cli.echo(w.written)
    return print_verdict(result, strict=strict,
                         code=EXIT_VERDICT if diverged else EXIT_OK)


def print_verdict(result: Any, *, strict: bool, code: int = EXIT_OK) -> int:
    """Print the verdict line of a result (validate.present.verdict) and return the exit
    code: `code`, or 1 with `strict` when a controller under test broke something."""
    from suite.verdict import exit_code, verdict_line
    from validate.present.verdict import verdicts

    found = verdicts(result)
    cli.echo(verdict_line(found))
    return exit_code(found, strict=strict, code=code)


def progress(message: str) -> None:
    """Progress of long work, on stderr (suite.cli.Progress: on a terminal with the time
    since the start and the time left)."""
    cli.PROGRESS(message)


def command_line(args: argparse.Namespace) -> str:
    """The command as the user typed it, for provenance."""
    return " ".join(["validate", *getattr(args, "argv", sys.argv[1:])])
