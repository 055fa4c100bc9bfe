"""The verdict every command ends with: per controller, what held and what broke, as one line,
and the exit code `--strict` gives it (suite.errors: 1, a verdict against what was given).

A `Verdict` holds what a run found for one controller: the worst ratio of each hard limit
(1 is the limit), the stability found (exact analysis, a frozen-time check, or only a finite
simulation), the worst relative MuJoCo-linear difference, and, for a design, its certificate.
Both worlds build them (validate.present.verdict from simulation results, designer's commands
from certificates); this module only judges and words them, so every line reads alike:

    verdict: state held (limits, stable, MuJoCo=linear 3e-6); output broke suspension travel
      1.07 of limit (held stable, MuJoCo=linear 3e-6)

Without --strict a broken limit is reported and the exit code stays what the work gave (0);
with it, a broken hard limit, an instability, a MuJoCo-linear disagreement above
AGREEMENT_TOLERANCE or an uncertified design of a gated controller exits 1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from suite.errors import EXIT_OK, EXIT_VERDICT

# The relative MuJoCo-linear difference above which the two models disagree. Without the
# MuJoCo-only effects the MuJoCo quarter car is an exact replica of the linear model: they
# agree to ~1e-11 at the bump's 1e-4 s step and to ~3e-6 with RK4 at the random roads' 1e-3 s
# (validate random prints 2e-7 for the paper's gains, a bump at 1e-3 s 1e-8). 1e-3 is 300 times
# the integration error and ten times below the 1 % to which both reproduce the paper: above
# it one model is wrong (a parameter, a contact, a joint), not the step.
AGREEMENT_TOLERANCE = 1e-3
# A half or full car in MuJoCo has the geometry its linear twin leaves out (second order in
# body angles of a few mrad: ~1e-5 relative on a small bump, 4e-4 to 1e-3 on the paper's), so
# there the two agree to the whole car's acceptance tolerance, 0.5 % of a peak
# (tests/test_whole_car_models.py).
WHOLE_CAR_AGREEMENT_TOLERANCE = 5e-3

STRICT_HELP = ("exit 1 when a controller under test breaks a hard limit (|x1| >= z_max, tyre "
               "load >= static), is unstable, or MuJoCo and the linear model differ by more "
               f"than {AGREEMENT_TOLERANCE:g} relative ({WHOLE_CAR_AGREEMENT_TOLERANCE:g} for a "
               "whole car); without it these are reported in the verdict line and the exit "
               "stays 0")


def short(x: float) -> str:
    """A small positive number in one significant digit, as people write it: 3e-6, 0.02."""
    if x == 0:
        return "0"
    if x >= 1e-2:
        return f"{x:.2g}"
    mantissa, exponent = f"{x:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


@dataclass(frozen=True)
class Verdict:
    """One controller's findings. limits: limit name -> the worst ratio to it over both models
    (and every mass, delay, road, corner the run has); stable: True (exact or frozen-time
    analysis), False (unstable: `instability` says where), None (not analysed: only the
    simulations' staying finite is known); agreement: the worst |MuJoCo / linear - 1| (None:
    not compared, the MuJoCo-only effects are on); diverged: why a rollout blew up;
    certified: a design's certificate (None: none applies); gated: counts for --strict (the
    controllers under test; a passive suspension run beside them is their reference);
    tolerance: the agreement asked of the two models; certificate: what it certified
    ("gamma1 = 11.86"); simulated: False for a verdict of analysis alone (no "finite")."""

    controller: str
    limits: dict[str, float] = field(default_factory=dict)
    stable: bool | None = None
    instability: str = "unstable"
    agreement: float | None = None
    diverged: str | None = None
    certified: bool | None = None
    gated: bool = True
    tolerance: float = AGREEMENT_TOLERANCE
    certificate: str = ""
    simulated: bool = True

    @property
    def broken_limits(self) -> dict[str, float]:
        return {name: r for name, r in self.limits.items() if not r < 1.0}

    @property
    def disagrees(self) -> bool:
        return self.agreement is not None and not self.agreement <= self.tolerance

    @property
    def broke(self) -> list[str]:
        """What broke, in words (empty: everything held)."""
        if self.diverged:
            return ["diverged"]
        out = [f"{name} {ratio:.2f} of limit" for name, ratio in self.broken_limits.items()]
        if self.stable is False:
            out.append(self.instability)
        if self.disagrees:
            out.append(f"MuJoCo!=linear {short(self.agreement)} > {self.tolerance:g}")
        if self.certified is False:
            out.append("not certified")
        return out

    @property
    def held(self) -> list[str]:
        """What held, in words."""
        out = []
        if self.limits and not self.broken_limits:
            out.append("limits")
        if self.stable:
            out.append("stable")
        elif self.stable is None and self.simulated and not self.diverged:
            out.append("finite")
        if self.agreement is not None and not self.disagrees:
            out.append(f"MuJoCo=linear {short(self.agreement)}")
        if self.certified:
            out.append(f"certified {self.certificate}".rstrip())
        return out

    @property
    def fails(self) -> bool:
        """What --strict fails on: anything broken."""
        return bool(self.broke)

    def text(self) -> str:
        broke = self.broke
        if not broke:
            return f"{self.controller} held ({', '.join(self.held)})"
        held = [h for h in self.held if h != "finite"]
        return (f"{self.controller} broke {', '.join(broke)}"
                + (f" (held {', '.join(held)})" if held else ""))


# The terminal width of the suite's tables (validate.present.formats.TERMINAL_WIDTH).
_WIDTH = 100


def verdict_line(verdicts: Sequence[Verdict], *, width: int = _WIDTH) -> str:
    """The verdict a command ends with: one sentence starting "verdict: ", wrapped to `width`
    as every sentence of the tables is (continuations indented two spaces)."""
    import textwrap

    text = "verdict: " + ("; ".join(v.text() for v in verdicts) or "nothing ran")
    return "\n".join(textwrap.wrap(text, width=width, subsequent_indent="  ",
                                   break_on_hyphens=False))


def exit_code(verdicts: Sequence[Verdict], *, strict: bool, code: int = EXIT_OK) -> int:
    """The command's exit code: `code` (what the work gave: 1 when a rollout diverged), or 1
    with `strict` when a gated controller broke something."""
    if code != EXIT_OK:
        return code
    if strict and any(v.fails for v in verdicts if v.gated):
        return EXIT_VERDICT
    return EXIT_OK
