"""The pattern of both command lines (`designer`, `validate`).

A command line is a tuple of `Command`s, one module each (`designer/cli/certify.py`, ...),
run by `run`: parse, call `command.run(args)`, and turn the outcome into its exit code
(`suite.errors`): an `InputError` is one line and exit 2, a `WriteError` one line and exit 3,
a `ControllerError` (a Python controller that misbehaved) one line and exit 4,
an interrupt exit 130: SIGTERM and SIGHUP interrupt a command as Ctrl-C (SIGINT) does
(`suite.signals`). Commands raise; they do not print errors. Heavy imports (mujoco, cvxpy,
rerun, matplotlib) belong inside `Command.run`, so `--help` is instant.

`echo` prints to stdout and survives a closed or broken pipe (`validate bump ... | head -1`):
the files are written before the table is printed, and the rest of the table goes nowhere.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NoReturn

from suite import signals
from suite.errors import (
    EXIT_BAD_INPUT,
    EXIT_CONTROLLER_FAILED,
    EXIT_INTERRUPTED,
    EXIT_WRITE_FAILED,
    ControllerError,
    InputError,
    WriteError,
)


@dataclass(frozen=True)
class Command:
    """One subcommand: its name, one-line help, the function that adds its arguments to its
    parser, and the function that runs it and returns the exit code."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str = ""


class Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors and exit code 2 (`EXIT_BAD_INPUT`)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _build_parser(prog: str, description: str, commands: Sequence[Command]) -> Parser:
    """The argparse parser of a command line: one subparser per Command."""
    parser = Parser(prog=prog, description=description)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=Parser)
    for command in commands:
        p = sub.add_parser(command.name, help=command.help,
                           description=command.description or command.help)
        command.add_arguments(p)
        p.set_defaults(run=command.run)
    return parser


def run(prog: str, description: str, commands: Sequence[Command],
        argv: Sequence[str] | None = None, *, console: bool = False) -> int:
    """Parse `argv` (default sys.argv[1:]) and run the chosen command; returns its exit code.

    SIGINT, SIGTERM and SIGHUP raise KeyboardInterrupt while the command runs
    (`suite.signals.interrupts_raise`). `console` (the console scripts): once the command has
    ended, they are ignored, so that a signal arriving while the process exits cannot turn a
    kept result (say, gains written after an interrupted search, exit 130) into a death by
    signal."""
    parser = _build_parser(prog, description, commands)
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    args.argv = argv
    PROGRESS.restart()
    try:
        with signals.interrupts_raise(then_ignore=console):
            return int(args.run(args))
    except InputError as exc:
        warn(f"{prog} {args.command}: error: {exc}")
        return EXIT_BAD_INPUT
    except WriteError as exc:
        warn(f"{prog} {args.command}: error: the work was done but {exc}")
        return EXIT_WRITE_FAILED
    except ControllerError as exc:
        warn(f"{prog} {args.command}: error: {exc}")
        return EXIT_CONTROLLER_FAILED
    except KeyboardInterrupt:
        by = signals.last_interrupt()
        warn(f"{prog} {args.command}: interrupted{f' by {by}' if by else ''}")
        return EXIT_INTERRUPTED
    finally:
        files = sys.modules.get("suite.files")
        if files is not None:  # output folders claimed by a command that ended before its swap
            files.release_output_folders()


def entry_points(prog: str, description: str, commands: Sequence[Command]):
    """(main, console) of a command line: `main(argv) -> int` for tests and scripts, and
    `console()` for the console script (exits; Ctrl-C ignored once the command has ended)."""
    def main(argv: Sequence[str] | None = None) -> int:
        return run(prog, description, commands, argv)

    def console() -> None:
        code = run(prog, description, commands, console=True)
        if code == EXIT_INTERRUPTED:
            _end_interrupted(code)
        sys.exit(code)

    main.__doc__ = f"Run `{prog}` with `argv` (default sys.argv[1:]); returns the exit code."
    return main, console


def _end_interrupted(code: int) -> None:
    """An interrupted command has written what it keeps and said so; it ends now even if a
    thread of a process pool it killed never returns (a worker killed while writing a result
    leaves the pool's manager thread blocked on the half-written message, and the interpreter
    would wait for that thread at exit forever)."""
    import threading

    if any(t.is_alive() and not t.daemon for t in threading.enumerate()
           if t is not threading.main_thread()):
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)


def _silence(stream_fd: int) -> None:
    """Point a broken stream's file descriptor at /dev/null, so that neither later writes nor
    the interpreter's flush at exit raise on it again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, stream_fd)
    finally:
        os.close(devnull)


# What a terminal acts on (colour, cursor moves, a window title, a carriage return that
# overwrites the line, a bidirectional override that reorders it) must not come from a name
# in a file someone sent: every such character is printed as its escape (\x1b, \u202e).
_TERMINAL_CONTROLS = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u200e\u200f\u202a-\u202e"
                                "\u2066-\u2069]")


def printable(text: str) -> str:
    """`text` with every terminal control character but newline and tab escaped."""
    return _TERMINAL_CONTROLS.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"),
                                  text)


def echo(text: str = "") -> None:
    """Print a line to stdout (terminal controls escaped: `printable`); on a closed or broken
    pipe, drop it and everything after it."""
    if sys.stdout is None:
        return
    try:
        print(printable(text), flush=True)
    except BrokenPipeError:
        _silence(sys.stdout.fileno())
    except (OSError, ValueError):  # stdout closed under us
        pass


def warn(text: str) -> None:
    """A line to stderr (errors, warnings, progress; terminal controls escaped), dropped if
    stderr is gone."""
    if sys.stderr is None:
        return
    try:
        print(printable(text), file=sys.stderr, flush=True)
    except BrokenPipeError:
        _silence(sys.stderr.fileno())
    except (OSError, ValueError):
        pass


class Progress:
    """Progress lines of long work on stderr, as the work says them ("exact analysis: 1 of 2
    done"). On a terminal each line also says the time since the command started and, for a
    "K of N done" line, the time left at the pace of that series so far; in a log (stderr not a
    terminal, or CI set) the lines stay as said, so logs compare across runs."""

    _COUNT = re.compile(r"\b(\d+) of (\d+) done\b")

    def __init__(self, clock: Callable[[], float] | None = None):
        import time

        self.clock = clock or time.monotonic
        self.restart()

    def restart(self) -> None:
        """A new command: the clock starts now."""
        self.start = self.last = self.clock()
        self.series: dict[str, tuple[float, int]] = {}

    def decorated(self, message: str) -> str:
        """The message with the elapsed time and, for a "K of N done" line, the time left."""
        now = self.clock()
        text = f"[{_clock(now - self.start)}] {message}"
        count = self._COUNT.search(message)
        if count:
            done, total = int(count.group(1)), int(count.group(2))
            what = re.sub(r"\d+", "#", message[:count.start()])
            began, _ = self.series.get(what, (self.last, 0))
            self.series[what] = (began, done)
            if 0 < done < total:
                text += f", ~{_clock((now - began) / done * (total - done))} left"
        self.last = now
        return text

    def __call__(self, message: str) -> None:
        stream = sys.stderr
        tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)()
                   and not os.environ.get("CI"))
        warn(f"  {self.decorated(message) if tty else message}")


def _clock(seconds: float) -> str:
    """m:ss (h:mm:ss from an hour)."""
    s = int(round(max(seconds, 0.0)))
    h, m = divmod(s // 60, 60)
    return f"{h}:{m:02d}:{s % 60:02d}" if h else f"{m}:{s % 60:02d}"


PROGRESS = Progress()


# -- option values ---------------------------------------------------------------------------


def number(text: str) -> float:
    """argparse type: a float (nan and inf are parsed here and refused by the checks below)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def integer(text: str) -> int:
    """argparse type: an integer written as one (not 1e3, not 2.0)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def finite(option: str, value: float) -> float:
    """The value, or InputError if it is not finite."""
    if not math.isfinite(value):
        raise InputError(f"{option} must be finite, got {value!r}")
    return value


def positive(option: str, value: float, *, reason: str = "") -> float:
    """The value, or InputError if it is not finite and > 0."""
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be finite and > 0{reason}, got {value!r}")
    return value


def count(option: str, value: int, *, minimum: int = 1, maximum: int | None = None) -> int:
    """The integer, or InputError if it is outside [minimum, maximum]."""
    if value < minimum or (maximum is not None and value > maximum):
        bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise InputError(f"{option} must be {bound}, got {value}")
    return value
