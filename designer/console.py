"""The `designer` console script: interrupts handled from the first instant (suite/console.py),
then the command line."""

from __future__ import annotations

from suite.console import guard_imports


def main() -> None:
    """Run `designer` as the console script does (exits)."""
    guard_imports("designer")
    from designer.cli import console

    console()
