"""What the console scripts `validate` and `designer` run before their command line is imported.

Importing a command line (numpy, the vehicle presets, argparse) takes a few tenths of a second,
and Python's own handlers would turn a Ctrl-C in that time into a KeyboardInterrupt traceback
and a SIGTERM or SIGHUP into a death by signal. Until `suite.cli.run` installs the command's
handlers, any of the three ends the process here the way an interrupt of the command does: one
line, exit 130, nothing written (no command has started). This module imports only the
standard library, so the window before it holds is the interpreter's start-up."""

from __future__ import annotations

import os
import signal

EXIT_INTERRUPTED = 130  # suite.errors.EXIT_INTERRUPTED (a test holds them equal), not imported:
# every import before the handlers are in place widens the window they close
_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def guard_imports(prog: str) -> None:
    """End the process on SIGINT, SIGTERM or SIGHUP as an interrupted command does, until the
    command line installs its own handlers (`suite.cli.run`)."""
    def interrupted(signum: int, _frame) -> None:
        os.write(2, f"{prog}: interrupted by {signal.Signals(signum).name}\n".encode())
        os._exit(EXIT_INTERRUPTED)

    for s in _SIGNALS:
        if signal.getsignal(s) is not signal.SIG_IGN:  # started ignored (nohup): stays ignored
            signal.signal(s, interrupted)
