"""Interrupts (SIGINT, SIGTERM, SIGHUP) around work whose result must be kept, and the
signals of worker processes.

The three signals mean the same thing to every command: stop, keep what the command promises
to keep, exit 130 (`suite.errors`). Python raises KeyboardInterrupt for SIGINT only; the
policies here treat SIGTERM and SIGHUP the same way:

- `interrupts_raise`: each of them raises KeyboardInterrupt (`suite.cli.run` holds this
  around every command, so an output folder being built aside is cleaned up by its
  `finally`, as on Ctrl-C);
- `interrupt_once`: the first one raises KeyboardInterrupt (the search stops and keeps its
  best so far); every later one is only counted, so the clean-up and the final write are
  never cut short;
- `deferred_sigint`: every one is only counted (a rename pair, a final write).

All restore the previous handlers on exit; nested, the inner one governs inside its block. A
signal the process was started with ignored (`nohup` ignores SIGHUP) stays ignored. Outside
the main thread (where Python delivers no signals) they do nothing.

`detach_worker` is for worker processes (suite.cluster.process_pool): a worker ignores the
three signals (a Ctrl-C in a terminal, or a SIGTERM sent to the whole process group, reaches
the parent, which keeps its result and ends its workers) and exits on its own as soon as its
parent is gone, however the parent ended (SIGKILL included).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType

#: The signals that interrupt a command (SIGHUP where the platform has it).
INTERRUPTS: tuple[signal.Signals, ...] = tuple(
    s for s in (signal.SIGINT, getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
    if s is not None)

#: A worker checks this often whether its parent is still there [s].
_PARENT_CHECK_INTERVAL_S = 0.2

_last: signal.Signals | None = None


def last_interrupt() -> str | None:
    """The name of the latest interrupt signal a policy of this module received ("SIGTERM"),
    or None."""
    return None if _last is None else _last.name


class InterruptCount:
    """How many interrupts arrived in the block; `raise_first` makes the first one raise."""

    def __init__(self, *, raise_first: bool):
        self.count = 0
        self.raise_first = raise_first

    def hold(self) -> None:
        """From now on only count (no KeyboardInterrupt)."""
        self.raise_first = False

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        global _last
        _last = signal.Signals(signum)
        self.count += 1
        if self.raise_first and self.count == 1:
            raise KeyboardInterrupt


class _RaiseEveryTime(InterruptCount):
    def _handle(self, signum: int, frame: FrameType | None) -> None:
        super()._handle(signum, frame)
        raise KeyboardInterrupt


@contextlib.contextmanager
def _policy(state: InterruptCount, *, then_ignore: bool = False) -> Iterator[InterruptCount]:
    if threading.current_thread() is not threading.main_thread():
        yield state
        return
    previous = {}
    try:
        for s in INTERRUPTS:
            if signal.getsignal(s) != signal.SIG_IGN:
                previous[s] = signal.signal(s, state._handle)
        yield state
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_IGN if then_ignore else
                          handler if handler is not None else signal.SIG_DFL)


def interrupts_raise(*, then_ignore: bool = False
                     ) -> contextlib.AbstractContextManager[InterruptCount]:
    """SIGINT, SIGTERM and SIGHUP each raise KeyboardInterrupt (Python's SIGINT default).
    `then_ignore`: once the block has ended they are ignored instead of restored (a command
    that has ended: a late signal must not turn a kept result into a death by signal)."""
    global _last
    _last = None
    return _policy(_RaiseEveryTime(raise_first=True), then_ignore=then_ignore)


def interrupt_once() -> contextlib.AbstractContextManager[InterruptCount]:
    """The first interrupt raises KeyboardInterrupt; later ones are only counted."""
    return _policy(InterruptCount(raise_first=True))


def deferred_sigint() -> contextlib.AbstractContextManager[InterruptCount]:
    """Every interrupt (SIGINT, SIGTERM, SIGHUP) is only counted (no KeyboardInterrupt) until
    the block ends."""
    return _policy(InterruptCount(raise_first=False))


def _ignore_interrupts() -> None:
    """Ignore SIGINT, SIGTERM and SIGHUP from now on (in this process's main thread)."""
    if threading.current_thread() is threading.main_thread():
        for s in INTERRUPTS:
            signal.signal(s, signal.SIG_IGN)


def _exists(pid: int) -> bool:
    """The process runs (a zombie, dead but not yet reaped by its parent, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process of that pid: it exists
        pass
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except (OSError, IndexError):  # no /proc (not Linux): the signal test alone
        return True


def detach_worker(parent_pid: int) -> None:
    """In a worker process: leave the interrupts to the parent (ignore them) and exit as soon
    as the process `parent_pid` that made the pool is gone (or a zombie), or the worker's own
    parent (the same process, or a fork server) changes: a daemon thread checks every
    `_PARENT_CHECK_INTERVAL_S`; a pool worker would otherwise wait for work forever. A worker
    that starts after its parent died (spawned workers start slowly) exits at once."""
    _ignore_interrupts()
    first = os.getppid()

    def orphaned() -> bool:
        return os.getppid() != first or not _exists(parent_pid)

    if orphaned():
        os._exit(0)

    def watch() -> None:
        while not orphaned():
            time.sleep(_PARENT_CHECK_INTERVAL_S)
        os._exit(0)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()
