"""The figure of `validate frf` (validate.scenarios.frf): Bode magnitude on log axes, one row
per controller (a whole car: per controller and corner), one column per performance output;
the exact analysis as a line, the measured gains of the linear model and MuJoCo as markers.
Beside validate.present.figures (whose save_figure writes it), the one other module that
draws with matplotlib."""

from __future__ import annotations

from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from validate.present.figures import _suptitle
from validate.scenarios.frf import OUTPUT_UNITS, OUTPUTS, FrfResult

_OUTPUT_TITLES = {"sprung_accel_m_per_s2": "sprung acceleration z1",
                  "suspension_deflection_m": "suspension deflection x1",
                  "tyre_deflection_m": "tyre deflection x2"}


def _measured(ax, frequencies_hz, linear, mujoco, output: str, *, title: str) -> None:
    """The measured gains of both models as markers on one output's axes, and its labels."""
    ax.loglog(frequencies_hz, linear, "o", mfc="none", color="tab:blue", label="linear model")
    ax.loglog(frequencies_hz, mujoco, "x", color="tab:red", label="MuJoCo")
    ax.set_title(f"{title}: {_OUTPUT_TITLES[output]}", fontsize=9)
    ax.set_ylabel(f"gain [{OUTPUT_UNITS[output]}]", fontsize=8)
    ax.set_xlabel("frequency [Hz]", fontsize=8)
    # frequencies at 1, 2 and 5 per decade, written plainly: a sweep within one decade
    # otherwise labels its minor ticks as 2x10^0, 3x10^0 ... on top of one another
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda f_hz, _: f"{f_hz:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)


def frf_figure(result: FrfResult, *, vehicle_name: str) -> Figure:
    """|G(j 2 pi f)| from road velocity to each output against f [Hz], log-log."""
    rows = len(result.controllers)
    fig = Figure(figsize=(4.2 * len(OUTPUTS), 3.2 * rows + 0.8), layout="constrained")
    axes = fig.subplots(rows, len(OUTPUTS), squeeze=False)
    s = result.sweep
    for r, c in enumerate(result.controllers):
        for k, o in enumerate(OUTPUTS):
            ax = axes[r][k]
            if c.exact_dense is not None:
                ax.loglog(c.dense_hz, c.exact_dense[o], "-", color="black", linewidth=1.2,
                          label="exact (designer.exact)")
            _measured(ax, c.frequencies_hz, c.measured["linear"].gain[o],
                      c.measured["mujoco"].gain[o], o, title=c.controller)
    axes[0][0].legend(fontsize=7)
    _suptitle(fig, f"Frequency response on {vehicle_name}: road velocity sine "
                   f"{s.amplitude_m_per_s:g} m/s, {s.sprung_mass_kg:g} kg, delay "
                   f"{1e3 * s.delay_s:g} ms (steady state, continuous-time limit of dt "
                   f"{s.timestep_s:g} s and dt/2)")
    return fig


def whole_car_frf_figure(result: FrfResult) -> Figure:
    """A whole car's |G(j 2 pi f)| from the posts' road velocity to each corner's outputs,
    log-log: one row per controller and corner, one column per output; the whole car's exact
    analysis as a line, the corner's own quarter car's dashed over it, the measured gains of
    the linear model and MuJoCo as markers."""
    s = result.sweep
    rows = [(c, k, corner) for c in result.controllers for k, corner in enumerate(c.corners)]
    fig = Figure(figsize=(4.2 * len(OUTPUTS), 2.6 * len(rows) + 0.9), layout="constrained")
    axes = fig.subplots(len(rows), len(OUTPUTS), squeeze=False)
    for r, (c, k, corner) in enumerate(rows):
        for j, o in enumerate(OUTPUTS):
            ax = axes[r][j]
            ax.loglog(c.dense_hz, c.exact_dense[o][k], "-", color="black", linewidth=1.2,
                      label="whole car, exact")
            # dashed on top: where the two coincide (a decoupled car) the black shows through
            ax.loglog(c.dense_hz, c.quarter_dense[o][k], "--", color="tab:orange", linewidth=1.0,
                      label="its quarter car, exact")
            _measured(ax, c.frequencies_hz, c.measured["linear"].gain[o][k],
                      c.measured["mujoco"].gain[o][k], o, title=f"{c.controller}, {corner}")
    axes[0][0].legend(fontsize=7)
    _suptitle(fig, f"Frequency response on {s.car.name} ({s.load_case.name}): four-post "
                   f"{s.post}, road velocity sine {s.amplitude_m_per_s:g} m/s per post, delay "
                   f"{1e3 * s.delay_s:g} ms (steady state, continuous-time limit of dt "
                   f"{s.timestep_s:g} s and dt/2)")
    return fig
