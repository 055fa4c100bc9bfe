"""An interrupt while a console script is still importing its command line (suite/console.py):
one line and exit 130, as for an interrupt of the command, never a KeyboardInterrupt
traceback or a death by signal; a signal the script was started with ignored stays ignored."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from suite import console
from suite.errors import EXIT_INTERRUPTED

SCRIPTS = Path(sys.executable).parent


def test_the_console_exit_code_is_the_suites():
    assert console.EXIT_INTERRUPTED == EXIT_INTERRUPTED


def _start(script: str, argv: list[str], **kwargs) -> subprocess.Popen:
    return subprocess.Popen([str(SCRIPTS / script), *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def _catches_sigterm(pid: int) -> bool:
    """Whether the process has a handler for SIGTERM (its SigCgt mask): Python has none of its
    own, so the console's guard is in place, and --help never installs the command's."""
    try:
        with open(f"/proc/{pid}/status") as status:
            mask = next(line for line in status if line.startswith("SigCgt:")).split()[1]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return bool(int(mask, 16) >> (signal.SIGTERM - 1) & 1)


def _when_guarded(p: subprocess.Popen) -> None:
    deadline = time.monotonic() + 30
    while not _catches_sigterm(p.pid):
        assert p.poll() is None and time.monotonic() < deadline, "the guard never came"
        time.sleep(0.0005)


@pytest.mark.parametrize("script", ["validate", "designer"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=lambda s: s.name)
def test_an_interrupt_during_the_imports_is_one_line_and_exit_130(script, sig, tmp_path):
    # `import validate.cli` takes a few tenths of a second after the guard is in place
    p = _start(script, ["--help"], cwd=tmp_path)
    _when_guarded(p)
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    if p.returncode == 0:  # the machine was quick enough to finish --help first: nothing to see
        pytest.skip("--help ended before the signal")
    assert p.returncode == EXIT_INTERRUPTED, (p.returncode, err)
    assert err == f"{script}: interrupted by {sig.name}\n", err
    assert os.listdir(tmp_path) == []


def test_a_signal_started_ignored_stays_ignored_during_the_imports(tmp_path):
    p = _start("validate", ["--help"], cwd=tmp_path,
               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    _when_guarded(p)  # SIGTERM's guard is in place: SIGINT's would be too, were it not ignored
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0 and out.startswith("usage: validate"), (p.returncode, err)
