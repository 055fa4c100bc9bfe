"""The paper's Figs. 3-10 from computed results: the only module that imports matplotlib.

Headless by construction: figures are `matplotlib.figure.Figure` objects drawn by the Agg
canvas, never pyplot, so no display and no global backend are touched. Every figure puts
MuJoCo (wide translucent line) and the linear model (thin dashed, same colour, drawn on top)
on the same axes; where the two agree to 1e-6 the dashed line runs inside the wide
one. Each is written as PNG and PDF.

  Figs. 3, 4 (state feedback), 7, 8 (output feedback): bump responses, tau = 0 / the bound,
      passive against active, at the vehicle's masses               -> `bump_figure`
  Figs. 5 (state), 9 (output): RMS ratio of sprung acceleration against delay -> `rms_ratio_figure`
  Figs. 6 (state), 10 (output): PSD of sprung acceleration, tau = bound / 5 -> `psd_figure`

A controller in no paper role gets the same figures without a number. Masses are coloured by
their rank in the run (red, green, blue for three, as in the paper's figures), bounds are
labelled from the vehicle.
"""

from __future__ import annotations

import io
import os
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from validate.scenarios.bump import BumpResult
from validate.scenarios.random import RandomResult
from validate.sim.roads import RandomRoad

# A mass's colour by its rank among the run's masses (lightest first); more masses than
# colours here take evenly spaced colours of _MANY_MASSES_COLORMAP.
_MASS_PALETTE = ("tab:red", "tab:green", "tab:blue", "tab:orange", "tab:purple", "tab:brown")
_MANY_MASSES_COLORMAP = "viridis"
# Colours of controllers other than passive (gray), state (red) and output (blue).
OTHER_CONTROLLER_COLORS = ("tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink",
                           "tab:olive", "tab:cyan")
# Line styles of the controllers of one panel, by their place in the run.
_CONTROLLER_LINESTYLES = ("-", ":", "--", "-.")
# Characters per inch of figure width a suptitle at the default font takes (measured: DejaVu
# Sans 12 pt is ~11 characters per inch), so a long title is wrapped instead of cut.
_TITLE_CHARS_PER_INCH = 11
_MODEL_STYLE = {"mujoco": dict(linestyle="-", linewidth=2.5, alpha=0.5),
                "linear": dict(linewidth=0.9, dashes=(3, 2))}
_CONTROLLER_TITLES = {"state": "full state feedback", "output": "static output feedback"}
_BUMP_PANELS = (("sprung_accel_m_per_s2", "sprung mass acceleration [m/s$^2$]"),
                ("suspension_deflection_m", "suspension deflection $x_1$ [m]"),
                ("tyre_deflection_m", "tyre deflection $x_2$ [m]"),
                ("actuator_force_n", "active force $u$ [N]"))
_FORMATS = ("png", "pdf")
_DPI = 150
_MAX_PLOT_POINTS = 3000
# Markers of the linear model per line: enough to follow the curve, few enough to see it.
_LINEAR_MARKERS = 60


def mass_colors(masses_kg: Sequence[float]) -> dict[float, object]:
    """A distinct colour per mass, by its rank in the run (lightest first)."""
    masses = sorted({float(m) for m in masses_kg})
    if len(masses) <= len(_MASS_PALETTE):
        return dict(zip(masses, _MASS_PALETTE, strict=False))
    from matplotlib import colormaps

    cmap = colormaps[_MANY_MASSES_COLORMAP]
    return {m: cmap(i / (len(masses) - 1)) for i, m in enumerate(masses)}


def _numbered(figure_number: int | None, title: str) -> str:
    """'Fig. 3: title' for a paper figure, the title alone otherwise."""
    return title if figure_number is None else f"Fig. {figure_number}: {title}"


def _suptitle(fig: Figure, title: str) -> None:
    """A figure title wrapped to the figure's width (a long one was cut at both ends)."""
    width = max(20, int(fig.get_figwidth() * _TITLE_CHARS_PER_INCH))
    fig.suptitle("\n".join(textwrap.fill(line, width) for line in title.split("\n")))


def _lay_out_once(fig: Figure) -> None:
    """Lay the figure out once, at the saved resolution, and keep that layout for every file:
    with a layout engine on, each savefig lays it out again in a dry draw before the real one
    (a quarter of a report figure's time went to laying out the PDF as the PNG had been)."""
    if fig.get_layout_engine() is None:
        return
    fig.set_dpi(_DPI)
    fig.draw_without_rendering()
    fig.set_layout_engine(None)


def png_bytes(fig: Figure) -> bytes:
    """The figure as PNG bytes (for a recording)."""
    _lay_out_once(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=_DPI)
    return buffer.getvalue()


def save_figure(fig: Figure, out_dir: str | os.PathLike, name: str) -> list[Path]:
    """Write `name`.png and `name`.pdf under out_dir; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _lay_out_once(fig)
    paths = []
    for ext in _FORMATS:
        path = out_dir / f"{name}.{ext}"
        fig.savefig(path, dpi=_DPI)
        paths.append(path)
    return paths


def _stride(t: np.ndarray) -> int:
    """Every how many samples to plot: at most _MAX_PLOT_POINTS per line (no visible loss)."""
    return max(1, t.size // _MAX_PLOT_POINTS)


def bump_figure(results_by_mass: Mapping[float, BumpResult], *, controller: str,
                figure_number: int | None = None) -> Figure:
    """Figs. 3/4/7/8: the four bump responses per mass (colour), active solid and passive
    dashed; MuJoCo as the line, the linear model as markers on it (the two agree to ~1e-11,
    so markers are the only way to see both); +/- z_max drawn on x1. The legend is grouped:
    mass, controller, model."""
    from matplotlib.lines import Line2D

    fig = Figure(figsize=(11, 8.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True).ravel()
    delay_ms, z_max = None, None
    color = mass_colors(list(results_by_mass))
    for mass, result in sorted(results_by_mass.items()):
        delay_ms = result.scenario.delay_s * 1e3
        z_max = result.scenario.car.max_suspension_deflection_m
        for o in result.outcomes:
            if o.controller.name not in ("passive", controller) or o.diverged:
                continue
            active = o.controller.name != "passive"
            for model, traj in (("mujoco", o.mujoco), ("linear", o.linear)):
                q = traj.quantities()
                k = _stride(traj.time_s)
                for ax, (key, _) in zip(axes, _BUMP_PANELS, strict=True):
                    if key == "actuator_force_n" and not active:
                        continue
                    if model == "mujoco":
                        ax.plot(traj.time_s[::k], q[key][::k], color=color[mass],
                                linestyle="-" if active else "--",
                                linewidth=1.8 if active else 1.2, alpha=1.0 if active else 0.7)
                    else:
                        m = max(1, traj.time_s.size // _LINEAR_MARKERS)
                        ax.plot(traj.time_s[::m], q[key][::m], linestyle="none", marker="+",
                                markersize=5, color=color[mass], alpha=0.9 if active else 0.6)
    if z_max is not None:
        for sign in (1, -1):
            axes[1].axhline(sign * z_max, color="black", linewidth=1.0, linestyle=":")
        axes[1].annotate("±z_max", xy=(1.0, z_max), xycoords=("axes fraction", "data"),
                         xytext=(-4, -10), textcoords="offset points", ha="right", fontsize=8)
    for ax, (_, ylabel) in zip(axes, _BUMP_PANELS, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("time [s]")
    handles = ([Line2D([], [], color=color[m], linewidth=2, label=f"{m:g} kg")
                for m in sorted(results_by_mass)]
               + [Line2D([], [], color="gray", linestyle="-", label="active"),
                  Line2D([], [], color="gray", linestyle="--", label="passive"),
                  Line2D([], [], color="gray", label="MuJoCo (line)"),
                  Line2D([], [], color="gray", linestyle="none", marker="+",
                         label="linear model (markers)")])
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    fig.suptitle(_numbered(figure_number, f"bump response, "
                           f"{_CONTROLLER_TITLES.get(controller, controller)}, tau = {delay_ms:g} ms"))
    return fig


def rms_ratio_figure(result: RandomResult, *, controller: str,
                     figure_number: int | None = None) -> Figure:
    """Figs. 5/9: mean-RMS ratio active/passive of sprung acceleration against delay."""
    s = result.scenario
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    delays_ms = np.array(s.delays_s) * 1e3
    color = mass_colors(s.sprung_masses_kg)
    for mass in s.sprung_masses_kg:
        for model in ("mujoco", "linear"):
            ratio = [result.ratio_to_passive(controller, sprung_mass_kg=mass, delay_s=d, model=model)
                     for d in s.delays_s]
            if model == "mujoco":
                ax.plot(delays_ms, ratio, "o-", color=color[mass], label=f"{mass:g} kg (MuJoCo)")
            else:
                ax.plot(delays_ms, ratio, "x", color="black", markersize=7,
                        label="linear model" if mass == s.sprung_masses_kg[0] else None)
    ax.axhline(1.0, color="gray", linewidth=0.8)
    ax.set_xlabel("actuator time delay tau [ms]")
    ax.set_ylabel("rms ratio active / passive, sprung acceleration")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(_numbered(figure_number, f"{_CONTROLLER_TITLES.get(controller, controller)}, road "
                           f"{s.road_class}, {s.speed_m_per_s * 3.6:g} km/h, {s.n_roads} roads"),
                 fontsize=9)
    return fig


def psd_figure(result: RandomResult, *, controller: str, delay_s: float,
               figure_number: int | None = None) -> Figure:
    """Figs. 6/10: PSD of sprung acceleration, passive against active, one panel per mass."""
    s = result.scenario
    masses: Sequence[float] = s.sprung_masses_kg
    fig = Figure(figsize=(5 * len(masses), 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(masses), sharey=True))
    road = RandomRoad.iso_class(s.road_class, speed_m_per_s=s.speed_m_per_s)
    road_max_hz = road.temporal_freqs_rad_per_s[-1] / (2 * np.pi)  # N_f v0 / L: no road above
    colors = mass_colors(masses)
    for ax, mass in zip(axes, masses, strict=True):
        for name, d, color in (("passive", 0.0, "tab:gray"), (controller, delay_s, colors[mass])):
            for model in ("mujoco", "linear"):
                c = result.case(name, sprung_mass_kg=mass, delay_s=d, model=model)
                if c.psd_freq_hz is None:
                    continue
                band = (c.psd_freq_hz > 0) & (c.psd_freq_hz <= road_max_hz * (1 + 1e-9))
                f, p = c.psd_freq_hz[band], c.psd_accel_m2_per_s4_per_hz[band]
                style = dict(_MODEL_STYLE[model], color=color)
                label = f"{'passive' if name == 'passive' else 'active'} ({model})"
                ax.loglog(f, p, label=label, **style)
        ax.set_xlim(road.fundamental_rad_per_s / (2 * np.pi), road_max_hz)
        ax.set_xlabel("frequency [Hz]")
        ax.set_title(f"m_s = {mass:g} kg")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("PSD of sprung acceleration [(m/s$^2$)$^2$/Hz]")
    axes[0].legend(fontsize=8)
    _suptitle(fig, _numbered(figure_number, f"{_CONTROLLER_TITLES.get(controller, controller)}, "
                             f"road {s.road_class}, {s.speed_m_per_s * 3.6:g} km/h, tau = "
                             f"{delay_s * 1e3:g} ms, mean of {s.n_roads} one-period "
                             f"periodograms (lines at v0/L)"))
    return fig


# The three boundaries a MuJoCo marker can hit first, and how each is drawn.
_ENVELOPE_BOUNDARIES = (("linear_suspension_height_m", "-", "|x1| = z_max"),
                        ("linear_tyre_height_m", "--", "lift-off"),
                        ("linear_saturation_height_m", ":", "force limit"))


def envelope_figure(points: Sequence, *, length_m: float) -> Figure:
    """Per controller, bump height against speed: every boundary the linear model predicts
    (|x1| = z_max solid, lift-off dashed, actuator saturation dotted; colour per mass), where
    MuJoCo with the realistic effects first shows an event (markers, on the lowest of the
    three), and the gamma2 guarantee (black), for bumps of length length_m [m]. Legend
    grouped: mass, boundary, markers."""
    from matplotlib.lines import Line2D

    controllers = list(dict.fromkeys(p.controller for p in points))
    # Wide enough for the legend and title even with one controller (4.4 in was cut).
    fig = Figure(figsize=(max(4.4 * len(controllers), 9.0), 4.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(controllers), sharey=True))
    masses = sorted({p.sprung_mass_kg for p in points})
    color = mass_colors(masses)
    for ax, controller in zip(axes, controllers, strict=True):
        rows = [p for p in points if p.controller == controller]
        for mass in masses:
            ps = sorted((p for p in rows if p.sprung_mass_kg == mass), key=lambda p: p.speed_m_per_s)
            v = [3.6 * p.speed_m_per_s for p in ps]
            for attr, style, _ in _ENVELOPE_BOUNDARIES:
                heights = [getattr(p, attr) for p in ps]
                if any(np.isfinite(h) for h in heights):
                    ax.plot(v, heights, linestyle=style, color=color[mass], linewidth=1.3)
            ax.plot(v, [p.first_event_height_m for p in ps], "o", color=color[mass], mfc="none",
                    markersize=6)
        guarantee = sorted((p for p in rows if p.guaranteed_height_m is not None),
                           key=lambda p: p.speed_m_per_s)
        if guarantee:
            ax.plot([3.6 * p.speed_m_per_s for p in guarantee],
                    [p.guaranteed_height_m for p in guarantee], "k-", linewidth=2.2)
        ax.set_yscale("log")
        ax.set_xlabel("speed $v_0$ [km/h]")
        ax.set_title(_CONTROLLER_TITLES.get(controller, controller))
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(f"bump height $a$ [m] (l = {length_m:g} m)")
    handles = ([Line2D([], [], color=color[m], linewidth=2, label=f"{m:g} kg") for m in masses]
               + [Line2D([], [], color="gray", linestyle=st, label=f"linear: {name}")
                  for _, st, name in _ENVELOPE_BOUNDARIES]
               + [Line2D([], [], color="gray", linestyle="none", marker="o", mfc="none",
                         label="MuJoCo: first event"),
                  Line2D([], [], color="black", linewidth=2.2,
                         label=r"guarantee $\gamma_2\|w\|_2 = 1$")])
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8)
    _suptitle(fig, "Hard-limit envelope: linear boundaries, MuJoCo (one-sided tyre, bump stops, "
                   "force limit) and the design guarantee")
    return fig


def robustness_figure(mass_rows: Sequence, delay_rows: Sequence, margins: Mapping, *,
                      delay_bound_s: float, bump) -> Figure:
    """Peak sprung acceleration and |x1|/z_max against the mass-estimate error and
    against the delay up to the exact delay margin, on the vehicle's `bump`; MuJoCo solid,
    linear x; the vehicle's delay bound and the margins as vertical lines. Colour per mass
    (by rank), line style per controller."""
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(2, 2)
    controllers = list(dict.fromkeys(r.controller for r in (*mass_rows, *delay_rows)))
    styles = {c: _CONTROLLER_LINESTYLES[i % len(_CONTROLLER_LINESTYLES)]
              for i, c in enumerate(controllers)}
    color = mass_colors([r.sprung_mass_kg for r in (*mass_rows, *delay_rows)])
    for col, (rows, xkey, xlabel) in enumerate((
            (mass_rows, lambda r: 100 * (r.estimated_mass_kg / r.sprung_mass_kg - 1),
             "mass-estimate error [%]"),
            (delay_rows, lambda r: 1e3 * r.delay_s, "actuator delay [ms]"))):
        for controller in dict.fromkeys(r.controller for r in rows):
            for mass in sorted({r.sprung_mass_kg for r in rows if r.controller == controller}):
                rs = [r for r in rows if r.controller == controller and r.sprung_mass_kg == mass
                      and not r.diverged]
                x = [xkey(r) for r in rs]
                label = f"{controller}, {mass:g} kg"
                axes[0, col].plot(x, [r.peak_accel_mujoco for r in rs], styles[controller],
                                  color=color[mass], label=label)
                axes[0, col].plot(x, [r.peak_accel_linear for r in rs], "x", color=color[mass],
                                  markersize=3)
                axes[1, col].plot(x, [r.suspension_ratio_mujoco for r in rs],
                                  styles[controller], color=color[mass], label=label)
        axes[0, col].set_ylabel("peak sprung acceleration [m/s$^2$]")
        axes[1, col].set_ylabel("$|x_1|_{max} / z_{max}$ (MuJoCo)")
        axes[1, col].axhline(1.0, color="k", linewidth=0.8)
        axes[1, col].set_xlabel(xlabel)
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    for (controller, mass), margin in margins.items():
        if np.isfinite(margin) and controller in styles:
            axes[0, 1].axvline(1e3 * margin, color=color.get(mass, "tab:gray"),
                               linestyle=styles[controller], linewidth=0.7)
    bound_ms = 1e3 * delay_bound_s
    axes[0, 1].axvline(bound_ms, color="k", linewidth=1.2, label=f"design bound {bound_ms:g} ms")
    if controllers:
        axes[0, 0].legend(fontsize=7)
    axes[0, 1].legend(handles=axes[0, 1].get_lines()[-1:], fontsize=7)
    _suptitle(fig, f"Robustness on the bump a = {bump.height_m:g} m, l = {bump.length_m:g} m, "
                   f"{3.6 * bump.speed_m_per_s:g} km/h (lines MuJoCo, x linear; vertical lines: "
                   f"{bound_ms:g} ms design bound, exact delay margins)")
    return fig


def random_envelope_figure(points: Sequence) -> Figure:
    """Per controller, the roughness S_g(Omega_0) at which the hard limits first break
    on random roads, against speed, per mass, with Table 3's class bands."""
    controllers = list(dict.fromkeys(p.controller for p in points))
    fig = Figure(figsize=(max(4.2 * len(controllers), 9.0), 4.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(controllers), sharey=True))
    color = mass_colors([p.sprung_mass_kg for p in points])
    for ax, controller in zip(axes, controllers, strict=True):
        for lo, hi, name in ((8e-6, 32e-6, "B"), (32e-6, 128e-6, "C"), (128e-6, 512e-6, "D")):
            ax.axhspan(lo, hi, alpha=0.08 if name != "C" else 0.16, color="gray")
            ax.text(0.02, np.sqrt(lo * hi), f"class {name}", transform=ax.get_yaxis_transform(),
                    fontsize=7, va="center")
        rows = [p for p in points if p.controller == controller]
        for mass in sorted({p.sprung_mass_kg for p in rows}):
            ps = sorted((p for p in rows if p.sprung_mass_kg == mass), key=lambda p: p.speed_m_per_s)
            ax.plot([3.6 * p.speed_m_per_s for p in ps], [p.limit_roughness_m3 for p in ps], "o-",
                    color=color[mass], label=f"{mass:g} kg")
        ax.set_yscale("log")
        ax.set_xlabel("speed $v_0$ [km/h]")
        ax.set_title(_CONTROLLER_TITLES.get(controller, controller))
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(r"roughness $S_g(\Omega_0)$ at the first hard-limit break [m$^3$]")
    axes[-1].legend(fontsize=7)
    _suptitle(fig, "Random roads: roughness where |x1| reaches z_max or the wheel lifts off "
                   "(linear model; MuJoCo checked 2 % below and above)")
    return fig


def random_psd_figure(result: RandomResult) -> Figure:
    """`validate random`: the PSD of sprung acceleration of every controller at the
    scenario's mass and delay, MuJoCo and linear, log-log against frequency in Hz."""
    s = result.scenario
    mass, delay = s.sprung_masses_kg[0], s.delays_s[0]
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.subplots()
    road = RandomRoad.iso_class(s.road_class, speed_m_per_s=s.speed_m_per_s)
    road_max_hz = road.temporal_freqs_rad_per_s[-1] / (2 * np.pi)
    colors = {"passive": "tab:gray", "state": "tab:red", "output": "tab:blue"}
    others = [c.name for c in s.controllers if c.name not in colors]
    colors |= {n: OTHER_CONTROLLER_COLORS[i % len(OTHER_CONTROLLER_COLORS)]
               for i, n in enumerate(others)}
    for c in s.controllers:
        for model in ("mujoco", "linear"):
            case = result.case(c.name, sprung_mass_kg=mass, delay_s=0.0 if c.is_passive
                               else delay, model=model)
            if case.psd_freq_hz is None or case.psd_accel_m2_per_s4_per_hz is None:
                continue
            band = (case.psd_freq_hz > 0) & (case.psd_freq_hz <= road_max_hz * (1 + 1e-9))
            ax.loglog(case.psd_freq_hz[band], case.psd_accel_m2_per_s4_per_hz[band],
                      color=colors[c.name], **_MODEL_STYLE[model],
                      label=f"{c.name} ({'MuJoCo' if model == 'mujoco' else 'linear'})")
    ax.set_xlim(road.fundamental_rad_per_s / (2 * np.pi), road_max_hz)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD of sprung acceleration [(m/s$^2$)$^2$/Hz]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    ax.set_title(f"road {s.road_class}, {s.speed_m_per_s * 3.6:g} km/h, m_s = {mass:g} kg, "
                 f"tau = {delay * 1e3:g} ms, mean of {s.n_roads} one-period periodograms",
                 fontsize=9)
    return fig


def compare_figure(result) -> Figure:
    """`validate compare` at a glance, one colour per controller: (a) random-road RMS ratio
    to passive against the delay at each mass, (b) the worse hard-limit ratio on the bump
    against the delay (worst over the masses), (c) the exact delay margin across the mass
    range. MuJoCo lines, linear x; the delay bound and the limits as black lines."""
    cfg = result.config
    bound_ms = 1e3 * cfg.vehicle.delay_bound_s
    fig = Figure(figsize=(14, 4.8), layout="constrained")
    ax_rms, ax_limit, ax_margin = fig.subplots(1, 3)
    colors = {s.name: f"C{i}" for i, s in enumerate(sorted(result.standings, key=lambda s: s.name))}
    mass_styles = dict(zip(cfg.masses_kg, ("-", "--", ":", "-."), strict=False))
    for s in result.standings:
        color = colors[s.name]
        for m in cfg.masses_kg:
            cells = [c for c in s.cells if c.sprung_mass_kg == m]
            d_ms = [1e3 * c.delay_s for c in cells]
            ax_rms.plot(d_ms, [c.rms_ratio["mujoco"] for c in cells], mass_styles.get(m, "-"),
                        color=color, label=s.name if m == cfg.masses_kg[0] else None)
            ax_rms.plot(d_ms, [c.rms_ratio["linear"] for c in cells], "x", color=color)
        d_ms = sorted({1e3 * c.delay_s for c in s.cells})
        for model, style in (("mujoco", "-"), ("linear", "x")):
            worst = [max(c.worst_limit_ratio(model) for c in s.cells
                         if abs(1e3 * c.delay_s - d) < 1e-9) for d in d_ms]
            ax_limit.plot(d_ms, worst, style, color=color,
                          label=s.name if model == "mujoco" else None)
        if s.exact is not None:
            margins_ms = np.minimum(1e3 * s.exact.delay_margin_s, 10 * bound_ms)
            ax_margin.plot(s.exact.sprung_mass_kg, margins_ms, "o-", color=color, label=s.name)
    ax_rms.axhline(1.0, color="k", linewidth=0.8)
    ax_rms.set(xlabel="actuator delay [ms]", ylabel="RMS sprung acceleration / passive",
               title="(a) random roads (line style: mass " + ", ".join(
                   f"{m:g}" for m in cfg.masses_kg) + " kg)")
    ax_limit.axhline(1.0, color="k", linewidth=0.8)
    ax_limit.set(xlabel="actuator delay [ms]",
                 ylabel="max(|x$_1$|/z$_{max}$, tyre load / static)",
                 title="(b) bump: the worse hard limit, worst mass")
    ax_margin.axhline(bound_ms, color="k", linewidth=1.2, label=f"bound {bound_ms:g} ms")
    ax_margin.set(xlabel="sprung mass [kg]", ylabel="exact delay margin [ms]",
                  title="(c) delay margin (stable below)")
    ax_margin.set_ylim(bottom=0.0)
    for ax in (ax_rms, ax_limit):
        ax.axvline(bound_ms, color="k", linewidth=1.2, alpha=0.5)
    for ax in (ax_rms, ax_limit, ax_margin):
        ax.grid(True, alpha=0.3)
    ax_limit.legend(fontsize=8)
    ax_margin.legend(fontsize=8)
    fig.suptitle(f"validate compare on {cfg.vehicle.name}: MuJoCo lines, linear x; vertical "
                 f"line: delay bound")
    return fig


# Jitter series colours: one family per kind, darker for faster rates; the constant delay black.
_JITTER_COLORS = {"sinusoidal": ("#9ecae1", "#4292c6", "#08519c", "#08306b"),
                  "sawtooth": ("#a1d99b", "#41ab5d", "#006d2c", "#00441b"),
                  "random": ("#fdae6b", "#f16913", "#a63603", "#7f2704")}


# Room above the largest value a jitter series held, where the first failures are drawn.
_JITTER_HEADROOM = 1.15
# A jitter point inside the time-varying certificate: a dot on its series' MuJoCo line.
_INSIDE_STYLE = dict(marker="o", markersize=5, markeredgecolor="black", markeredgewidth=0.6,
                     linestyle="none", zorder=4)


def _jitter_color(kind: str, rate_hz: float | None, rates: Sequence[float]) -> str:
    if kind == "constant":
        return "black"
    shades = _JITTER_COLORS.get(kind, ("tab:gray",))
    i = sorted(rates).index(rate_hz) if rate_hz in rates else 0
    return shades[min(i, len(shades) - 1)]


def jitter_figure(result) -> Figure:
    """`validate jitter`: per design (rows, two each) and mass (columns), the RMS ratio to
    passive on the random road and the bump's peak sprung acceleration against the jitter
    amplitude A, one line per (kind, rate); MuJoCo wide, linear thin dashed on top; a dot on
    the MuJoCo line at each point inside the time-varying certificate (its largest age of an
    applied command within the design's certified fast-varying bound at that mass; the
    points' `certificate`); each series' first failure as a red cross (the point that failed;
    at the top edge when its value is beyond what the series held, or none: diverged), the
    exact constant-delay margin as a dotted vertical line."""
    from matplotlib.lines import Line2D

    from validate.present.markdown import jitter_series_label

    s = result.sweep
    masses = list(s.sprung_masses_kg)
    rows = [(d, q) for d in s.designs for q in ("rms_ratio", "bump_peak_accel_m_per_s2")]
    fig = Figure(figsize=(4.6 * len(masses) + 1.0, 3.0 * len(rows) + 1.2), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(rows), len(masses), sharex=True, squeeze=False))
    series_keys = list(dict.fromkeys((k, r) for _, k, r, _ in s.series_keys()))
    for i, (design, quantity) in enumerate(rows):
        for j, mass in enumerate(masses):
            ax = axes[i, j]
            held = [getattr(p.models[m], quantity) for k, r in series_keys
                    for p in result.series(design, mass, k, r) if not p.failure
                    for m in ("mujoco", "linear")]
            held = [v for v in held if np.isfinite(v)]
            # The axis spans what the series held: a failed point's response (an unstable
            # loop's bump peak reaches hundreds of m/s^2) would flatten everything else, so
            # it is drawn at the top edge when beyond it.
            top = _JITTER_HEADROOM * max([*held, 1.0 if quantity == "rms_ratio" else 0.0])
            crosses = []
            for kind, rate in series_keys:
                points = result.series(design, mass, kind, rate)
                if not points:
                    continue
                a_ms = np.array([1e3 * p.amplitude_s for p in points])
                color = _jitter_color(kind, rate, s.rates_hz)
                for model in ("mujoco", "linear"):
                    y = np.array([getattr(p.models[model], quantity) for p in points])
                    shown = np.where(np.isfinite(y), np.minimum(y, top), top)
                    ax.plot(a_ms, shown, color=color, **_MODEL_STYLE[model])
                    inside = np.array([p.certificate is not None and p.certificate.inside
                                       for p in points])
                    if model == "mujoco" and inside.any():
                        ax.plot(a_ms[inside], shown[inside], color=color, **_INSIDE_STYLE)
                if points[-1].failure:
                    y = getattr(points[-1].models["mujoco"], quantity)
                    crosses.append((1e3 * points[-1].amplitude_s,
                                    min(y, top) if np.isfinite(y) else top))
            for x, y in crosses:
                ax.plot(x, y, marker="X", markersize=9, color="tab:red", markeredgecolor="black",
                        linestyle="none", zorder=5, clip_on=False)
            if held:
                ax.set_ylim(top=top)
            margin = result.constant_delay_margin_s[(design, mass)]
            if np.isfinite(margin):
                ax.axvline(1e3 * (margin - s.base_delay_s), color="gray", linestyle=":",
                           linewidth=1.2)
            if quantity == "rms_ratio":
                ax.axhline(1.0, color="black", linewidth=0.8)
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.set_title(f"{mass:g} kg")
            if i == len(rows) - 1:
                ax.set_xlabel("jitter amplitude A [ms]")
            if j == 0:
                ax.set_ylabel(f"{_CONTROLLER_TITLES.get(design, design)}\n"
                              + ("RMS accel / passive" if quantity == "rms_ratio"
                                 else "bump peak accel [m/s$^2$]"))
    handles = [Line2D([], [], color=_jitter_color(k, r, s.rates_hz), linewidth=2.5,
                      label=jitter_series_label(k, r)) for k, r in series_keys]
    handles += [Line2D([], [], color="gray", **_MODEL_STYLE["mujoco"], label="MuJoCo"),
                Line2D([], [], color="gray", **_MODEL_STYLE["linear"], label="linear"),
                Line2D([], [], color="tab:red", marker="X", markeredgecolor="black",
                       linestyle="none", markersize=9, label="first failure"),
                Line2D([], [], color="gray", linestyle=":", label="constant-delay margin")]
    certified = bool(result.inside_points)
    if certified:
        handles.append(Line2D([], [], color="gray", **_INSIDE_STYLE,
                              label="inside the time-varying certificate"))
    # Two legend entries per mass column fit the figure's width (a wider row was cut).
    fig.legend(handles=handles, loc="outside lower center",
               ncol=min(len(handles), 2 * len(masses) + 1), fontsize=9)
    _suptitle(fig, f"Delay jitter over [{1e3 * s.base_delay_s:g}, {1e3 * s.base_delay_s:g} + A] ms: "
                 f"random road (class {s.road_class}, {3.6 * s.speed_m_per_s:g} km/h) and bump; "
                 + ("a dot: inside the time-varying certificate (fast-varying delay, frozen "
                    "mass)" if certified else "no point inside a time-varying certificate")
                 + "\n(a red cross at the top edge: the failed point's value is beyond the axis)")
    return fig
