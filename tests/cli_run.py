"""Running the real command lines in-process, as the hostile-input tests do: `run` returns
(exit code, stdout, stderr); `one_line_error` holds a refusal to what every command promises
(exit 2, one line on stderr naming the value, and no progress line: nothing ran)."""

import sys
from pathlib import Path

from designer.cli import main as designer_main
from suite.errors import EXIT_BAD_INPUT
from validate.cli import main as validate_main

BIN = Path(sys.executable).parent
MAINS = {"validate": validate_main, "designer": designer_main}


def run(prog, argv, capsys):
    code = MAINS[prog](argv)
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, err, *needles):
    assert code == EXIT_BAD_INPUT, (code, err[-2000:])
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, and no progress: nothing ran
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def refused(prog, argv, capsys, *needles):
    """Run the command; it must end in exit 2 with one line on stderr holding `needles`."""
    code, _, err = run(prog, argv, capsys)
    return one_line_error(code, err, *needles)
