"""The `validate` console script: interrupts handled from the first instant (suite/console.py),
then the command line."""

from __future__ import annotations

from suite.console import guard_imports


def main() -> None:
    """Run `validate` as the console script does (exits)."""
    guard_imports("validate")
    from validate.cli import console

    console()
