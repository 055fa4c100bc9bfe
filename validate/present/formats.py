"""Number formats shared by the terminal tables and the markdown, so a value reads the same
everywhere: relative differences never as '-0.000 %', tiny ones in e-notation."""

from __future__ import annotations

import math
import textwrap

TERMINAL_WIDTH = 100
# Below this a relative difference rounds to 0.000 % (three decimals of a percent), and a
# '-0.000 %' would say nothing: such values are written in e-notation.
_RELATIVE_PERCENT_FLOOR = 5e-6


def event_names(model: str, effects) -> dict[str, str]:
    """What each event of validate.analysis.events is on `model`: a physical event on MuJoCo
    with its effect on, otherwise the moment the linear physics stops holding (no bump stop
    is touched on a run without --bump-stops)."""
    physical = model == "mujoco" and effects is not None
    return {"lift_off": "lift-off" if physical and effects.one_sided_tyre
            else "tyre would pull (x2 > m g / k_t)",
            "bump_stop": "bump-stop contact" if physical and effects.bump_stops
            else "travel limit passed (|x1| >= z_max)",
            "saturation": "saturation" if physical and effects.actuator_force_limit_n is not None
            else "command above the force limit"}


def relative(x: float | None) -> str:
    """A relative difference: '+1.369 %', '+2.1e-12' where three decimals of a percent would
    show 0.000 (below 5e-6), '0', '-' for none."""
    if x is None or not math.isfinite(x):
        return "-"
    if x == 0.0:
        return "0"
    if abs(x) < _RELATIVE_PERCENT_FLOOR:
        return f"{x:+.1e}"
    return f"{100 * x:+.3f} %"


def wrap(text: str, *, indent: str = "", width: int = TERMINAL_WIDTH) -> list[str]:
    """A sentence as lines of at most `width` columns (continuations indented twice)."""
    return textwrap.wrap(text, width=width, initial_indent=indent,
                         subsequent_indent=indent + "  ", break_on_hyphens=False) or [indent]


def extension_descriptions(extensions, *, delay_profile_note: str,
                           constant_profile: bool) -> list[str]:
    """What a run adds to the paper's loop (validate.sim.loop.LoopExtensions), one sentence per
    extension, for the terminal and the recording alike: the one place a new extension says
    what it does. `constant_profile`: describe a constant delay profile too (the terminal
    gives a constant delay as tau instead)."""
    out = []
    profile = extensions.delay_profile
    if profile is not None and (constant_profile or not profile.is_constant):
        out.append(f"delay profile: {profile.describe()} ({delay_profile_note})")
    if extensions.mass_estimator is not None:
        out.append(f"K(alpha) scheduled on an online estimate: "
                   f"{extensions.mass_estimator.describe()}")
    if extensions.load_events:
        out.append("load events: " + "; ".join(e.describe() for e in extensions.load_events))
    return out
