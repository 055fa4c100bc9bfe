"""`.plot()` of the results of `validate.bump`, `validate.random_road` and `validate.compare`:
matplotlib Figures, as python-control's response data give (`TimeResponseData.plot()`).
Importing this module registers the drawing functions with validate.scenarios.results; the
figures are matplotlib's object-oriented Figure (no pyplot state: show it with
`fig.savefig(...)`, or in a notebook as the cell's value). matplotlib itself is imported by
validate.present.figures only.
"""

from __future__ import annotations

from collections.abc import Sequence

from validate.present import figures
from validate.scenarios import results

# What bump_plot draws by default: the four quantities of Tables 2 and 4, with their units.
_BUMP_QUANTITIES = {
    "sprung_accel_m_per_s2": "sprung accel [m/s$^2$]",
    "suspension_deflection_m": "x1 suspension [m]",
    "tyre_deflection_m": "x2 tyre [m]",
    "actuator_force_n": "actuator force [N]",
}
_LINE_STYLE = {"linear": "-", "mujoco": "--"}


def bump_plot(result, *, quantities: Sequence[str] | None = None,
              controllers: Sequence[str] | None = None):
    """One panel per quantity (default _BUMP_QUANTITIES) against time [s]: every controller (or
    those named) in its own colour, the linear model solid and MuJoCo dashed, +/- z_max on x1;
    a Figure whose axes carry the units."""
    quantities = list(quantities or _BUMP_QUANTITIES)
    unknown = [q for q in quantities if q not in _BUMP_QUANTITIES]
    if unknown:
        raise ValueError(f"quantities: unknown {unknown}; choose from {list(_BUMP_QUANTITIES)}")
    chosen = [result[name] for name in controllers] if controllers else list(result.outcomes)
    fig = figures.Figure(figsize=(8, 2.1 * len(quantities) + 0.6), layout="constrained")
    axes = fig.subplots(len(quantities), 1, sharex=True, squeeze=False)[:, 0]
    colors = figures.OTHER_CONTROLLER_COLORS
    for k, outcome in enumerate(chosen):
        for model in results.MODELS:
            if getattr(outcome, model) is None:
                continue
            series = outcome.series(model)
            for ax, q in zip(axes, quantities, strict=True):
                ax.plot(series["time_s"], series[q], _LINE_STYLE[model],
                        color=colors[k % len(colors)],
                        label=f"{outcome.name} ({'MuJoCo' if model == 'mujoco' else 'linear'})")
    s = result.scenario
    for ax, q in zip(axes, quantities, strict=True):
        ax.set_ylabel(_BUMP_QUANTITIES[q], fontsize=8)
        ax.grid(True, alpha=0.3)
        if q == "suspension_deflection_m":
            z_max = s.car.max_suspension_deflection_m
            for sign in (1, -1):
                ax.axhline(sign * z_max, color="k", lw=0.8, ls=":",
                           label="+/- z_max" if sign > 0 else None)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(f"bump {s.bump.height_m:g} m, {s.bump.speed_m_per_s * 3.6:g} km/h, "
                 f"m_s = {s.car.sprung_mass_kg:g} kg, tau = {s.delay_s * 1e3:g} ms "
                 f"({s.vehicle_name})", fontsize=9)
    return fig


def random_plot(result):
    """The PSD of sprung acceleration of every controller at the run's mass and delay, both
    models (validate.present.figures.random_psd_figure)."""
    return figures.random_psd_figure(result)


def _compare_plot(result):
    """The leaderboard's figure (validate.present.figures.compare_figure)."""
    return figures.compare_figure(result)


results.register_plot("bump", bump_plot)
results.register_plot("random", random_plot)
results.register_plot("compare", _compare_plot)
