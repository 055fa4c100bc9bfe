"""Rerun recordings of validation results: the only module that imports rerun.

Layout (entity paths; every time series on the timeline "time", the one a recording opens on):
  /scenario                                   text: parameters, gains, delay, versions
  /results                                    text: the numbers the command printed (random)
  /road/z_r                                   road profile [m]
  /{controller}/{quantity}/mujoco | linear    the four quantities of Tables 2/4, per model
  /{controller}/{quantity}/difference         MuJoCo minus linear
A series is drawn in the unit its panel names (deflections in mm, differences in the SI
prefix that puts them in [1, 1000)); a static `si_per_unit` beside it holds that unit's size,
which `read_scalar_series` multiplies back, so readers get SI values.
  /{controller}/events/mujoco | linear        lift-off, bump-stop contact, saturation (text log):
                                              an event both models show is logged once, under
                                              mujoco; one model's own under its name
  /{controller}/loop/applied_delay/{model}    beyond the paper's loop (a delay profile, an
                                              estimator, load events): the age of the command
                                              applied [ms]
  /{controller}/loop/mass/true | estimate_{model} | scheduling_{model}
                                              the true sprung mass, the estimate and the mass
                                              K(alpha) is scheduled on [kg]
The scenario text of a run outside the paper's certificate begins with
"outside the certificate: <reason>".
  /world/{controller}/chassis | wheel | road  the bodies in 3D (MuJoCo), side by side
  /world/{controller}/label                   the controller's name above its car
  /psd                                        PSD of sprung acceleration, log-log in Hz (image)
The viewer draws a panel's series in the order of their entity paths, so ".../linear" lies
under ".../mujoco": the linear model is a wide band and MuJoCo a thin line on top of it, both
opaque (a legend dot is the colour drawn); where they agree the thin line runs inside the band.
A tab puts every controller on the same axes (MuJoCo), one colour each. A recording is built
in memory and written atomically (`suite.files.write_bytes`): an interrupted or failed write
leaves no file under the final name.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from suite import files
from validate.analysis.paper_tables import QUANTITIES
from validate.present.formats import event_names, extension_descriptions, relative
from validate.present.text import REFERENCE_LABELS, estimation_text, frozen_time_text
from validate.scenarios.bump import BumpResult
from validate.scenarios.random import RandomResult
from validate.sim.controllers import Controller
from validate.sim.trajectory import Trajectory

_APPLICATION_ID = "suspension_validation"
# Panel titles: short, with units.
# Panel titles, short, with the unit each quantity is plotted in (deflections in mm: tick
# labels of a few digits read at a glance) and that unit's size in SI.
QUANTITY_TITLES = {
    "sprung_accel_m_per_s2": ("sprung accel", "m/s²", 1.0),
    "suspension_deflection_m": ("x1 suspension", "mm", 1e-3),
    "tyre_deflection_m": ("x2 tyre", "mm", 1e-3),
    "actuator_force_n": ("force u", "N", 1.0),
}
_SHORT_NAMES = {"sprung_accel_m_per_s2": "accel", "suspension_deflection_m": "x1",
                "tyre_deflection_m": "x2", "actuator_force_n": "u"}
_SI_UNIT = {"sprung_accel_m_per_s2": "m/s²", "suspension_deflection_m": "m",
            "tyre_deflection_m": "m", "actuator_force_n": "N"}
MODEL_STYLE = {"linear": ((80, 140, 215), 6.0, "linear (wide)"),
               "mujoco": ((250, 150, 50), 1.5, "MuJoCo (thin)")}
# The overview's controllers, in tab order (the passive suspension first: neutral grey); no
# red, the colour of the hard limits.
CONTROLLER_COLORS = ((200, 200, 200), (80, 190, 245), (120, 215, 100), (235, 195, 60),
                     (210, 120, 235), (245, 150, 200))
OVERVIEW_WIDTH = 2.0
_DIFFERENCE_COLOR = (200, 200, 200)
# Time series at 1 kHz, far above the 11 Hz wheel-hop mode: the plots lose nothing visible
# (every reported number comes from the full-rate arrays) and a file stays a few MB.
SERIES_RATE_HZ = 1000.0
# 3D bodies at 200 Hz: smooth playback without logging every 1e-4 s step.
BODY_FRAME_RATE_HZ = 200.0
# Drawn sizes [m], the spacing of the controllers' cars along x, colours that read on the
# viewer's dark background.
_CHASSIS_HALF_SIZE_M = (0.5, 0.35, 0.15)
_WHEEL_HALF_SIZE_M = (0.3, 0.1, 0.3)
_ROAD_HALF_SIZE_M = (0.4, 0.3, 0.02)
_CAR_SPACING_M = 1.5
# The controllers' names float above the cars (static), in rows _LABEL_ROW_M apart.
_LABEL_HEIGHT_M, _LABEL_ROW_M, _LABEL_ROWS = 1.35, 0.3, 3
_WHEEL_HEIGHT_M, _CHASSIS_HEIGHT_M = 0.3, 0.9
_BODY_COLORS = {"chassis": (70, 140, 230), "wheel": (175, 175, 175), "road": (170, 150, 110)}
# SI prefixes for the difference panels: the largest |MuJoCo - linear| is shown in [1, 1000).
_PREFIXES = {1e-15: "f", 1e-12: "p", 1e-9: "n", 1e-6: "µ", 1e-3: "m", 1.0: ""}


def _every(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Indices of t (uniform grid) at about rate_hz; the last sample always included."""
    step = max(1, int(round(1.0 / (rate_hz * (t[1] - t[0])))))
    return np.unique(np.append(np.arange(0, t.size, step), t.size - 1))


def _series(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray, *,
            si_per_unit: float = 1.0) -> None:
    """A time series in units of `si_per_unit` (recorded beside it as a static value)."""
    idx = _every(t, SERIES_RATE_HZ)
    if si_per_unit != 1.0:
        rec.log(path, rr.AnyValues(si_per_unit=si_per_unit), static=True)
    rr.send_columns(path, indexes=[rr.TimeColumn("time", duration=t[idx])],
                    columns=rr.Scalars.columns(scalars=values[idx] / si_per_unit), recording=rec)


def _difference_scale(max_abs: float) -> float:
    """The SI factor (1e-15 ... 1) that puts `max_abs` in [1, 1000); 1 for zero or large."""
    if not (math.isfinite(max_abs) and max_abs > 0):
        return 1.0
    exponent = 3 * math.floor(math.log10(max_abs) / 3)
    return 10.0 ** min(0, max(-15, exponent))


def _unit(unit: str, scale: float) -> str:
    prefix = _PREFIXES[min(_PREFIXES, key=lambda s: abs(math.log10(s / scale)))]
    return prefix + unit


# Symmetric y ranges +/- m 10^k. The viewer (egui_plot) labels a y grid line only where lines
# of its power of ten are more than 20 pt apart (fully at 30 pt): a range of +/- m 10^k shows
# labels at multiples of 10^k only if the plot is taller than 2 m LABEL_SPACING_PT, so the
# largest mantissa depends on the panel's height; an automatic range such as -6.5..7.5 mm in a
# small panel shows nothing but "0". Above that mantissa the range goes to 12 of the decade:
# its lines a decade apart are labelled (-10, 0, 10 inside the panel). Each mantissa is a
# third of a grid step past a whole one, so no label sits on the panel's edge (where the
# bottom one ran into the time axis's).
RANGE_MANTISSAS = (1.3, 1.6, 2.3, 2.6, 3.3, 4.3, 5.3, 6.3)
FALLBACK_MANTISSA = 12.0
LABEL_SPACING_PT = 22.0
# The tab area of the default 1600x1000 window (less the top bar, the tab bar and the time
# bar) and the part of a panel that is not plot (title bar, x-axis labels) [pt].
_TAB_HEIGHT_PT, _PANEL_CHROME_PT = 900.0, 45.0
# A panel never zooms below FLOOR_FRACTION of its quantity's physical scale (z_max, the static
# load, g, ...): a signal that is zero to round-off (5e-17 rad of roll on a symmetric bump)
# then draws as the flat line it is instead of filling the panel, while the logged values stay
# as computed.
FLOOR_FRACTION = 0.01
GRAVITY_M_PER_S2 = 9.81
_LIMIT_COLOR = (230, 70, 70)


def plot_height_pt(share: float, rows: int) -> float:
    """The plot height [pt] of a panel in one of `rows` rows filling `share` of the tab."""
    return _TAB_HEIGHT_PT * share / rows - _PANEL_CHROME_PT


def symmetric_range(max_abs: float, *, plot_height: float = 300.0,
                    floor: float = 0.0) -> tuple[float, float]:
    """(-R, R) with R = m 10^k, the smallest above 1.05 max(max_abs, floor) whose grid the
    viewer labels in a plot `plot_height` pt high (m in RANGE_MANTISSAS up to
    plot_height / (2 LABEL_SPACING_PT), else FALLBACK_MANTISSA); (-1.2, 1.2) for nothing."""
    value = max(max_abs, floor) if math.isfinite(max_abs) else floor
    if not value > 0:
        return (-1.2, 1.2)
    target = 1.05 * value
    decade = 10.0 ** math.floor(math.log10(target))
    largest = plot_height / (2 * LABEL_SPACING_PT)
    mantissas = [m for m in RANGE_MANTISSAS if m <= largest] + [FALLBACK_MANTISSA]
    bound = next(m * decade for m in mantissas if m * decade >= target * (1 - 1e-12))
    return (-bound, bound)


def _physical_scales(car) -> dict[str, float]:
    """Per quantity the physical scale its panel's floor is a fraction of [SI]: g, z_max, the
    static tyre compression m g / k_t and the static load m_s g."""
    return {"sprung_accel_m_per_s2": GRAVITY_M_PER_S2,
            "suspension_deflection_m": car.max_suspension_deflection_m,
            "tyre_deflection_m": car.static_tyre_load_n / car.tyre_stiffness_n_per_m,
            "actuator_force_n": car.sprung_mass_kg * GRAVITY_M_PER_S2}


def _difference_units(mujoco: Trajectory | None, linear: Trajectory | None
                      ) -> dict[str, tuple[float, str]]:
    """Per quantity, the SI factor and unit name the MuJoCo - linear panel is drawn in."""
    if mujoco is None or linear is None:
        return {}
    mj, lin = mujoco.quantities(), linear.quantities()
    out = {}
    for q in QUANTITIES:
        scale = _difference_scale(float(np.max(np.abs(mj[q] - lin[q]))))
        out[q] = (scale, _unit(_SI_UNIT[q], scale))
    return out


def _bodies(rec: rr.RecordingStream, origin: str, trajectory: Trajectory, *, x_m: float,
            label: str) -> None:
    """One controller's road, wheel and chassis at x_m, its name above them. The cars stand
    _CAR_SPACING_M apart and their names in _LABEL_ROWS rows in turn, so a name up to that many
    spacings wide does not run into its neighbours'."""
    row = round(x_m / _CAR_SPACING_M) % _LABEL_ROWS
    rec.log(f"{origin}/label", rr.Points3D(
        positions=[[x_m, 0.0, _LABEL_HEIGHT_M + _LABEL_ROW_M * row]], labels=[label],
        colors=[_BODY_COLORS["chassis"]], radii=[0.01]), static=True)
    t = trajectory.time_s
    idx = _every(t, BODY_FRAME_RATE_HZ)
    z_r = trajectory.road_m[idx]
    z_u = z_r + trajectory.tyre_deflection_m[idx]
    z_s = z_u + trajectory.suspension_deflection_m[idx]
    for name, z, base, half in (("road", z_r, 0.0, _ROAD_HALF_SIZE_M),
                                ("wheel", z_u, _WHEEL_HEIGHT_M, _WHEEL_HALF_SIZE_M),
                                ("chassis", z_s, _CHASSIS_HEIGHT_M, _CHASSIS_HALF_SIZE_M)):
        path = f"{origin}/{name}"
        rec.log(path, rr.Boxes3D(half_sizes=[half], colors=[_BODY_COLORS[name]],
                                 fill_mode="solid" if name != "chassis" else None),
                static=True)
        translation = np.column_stack([np.full(idx.size, x_m), np.zeros(idx.size), base + z])
        rr.send_columns(path, indexes=[rr.TimeColumn("time", duration=t[idx])],
                        columns=rr.Transform3D.columns(translation=translation), recording=rec)


_EVENT_KINDS = ("lift_off", "bump_stop", "saturation")
_MODEL_NAMES = {"mujoco": "MuJoCo", "linear": "linear"}


def _event_lines(c: str, events: dict[str, object], effects) -> list[tuple[str, float, str]]:
    """(model, start time, text) per event interval, the text "<event> <start>-<end> s: <c>,
    <models>": an interval both models show under the same name once (model "mujoco", models
    "MuJoCo and linear"), one model's own once; a controller without any event gets one line
    that says so."""
    names = {m: event_names(m, effects) for m in events}
    found = {m: {k: tuple(getattr(e, k)) for k in _EVENT_KINDS} for m, e in events.items()
             if e is not None}
    lines = []
    for model in found:
        other = next((m for m in found if m != model), None)
        for kind in _EVENT_KINDS:
            for start, end in found[model][kind]:
                shared = other is not None and names[other][kind] == names[model][kind] \
                    and (start, end) in found[other][kind]
                if shared and model != "mujoco":
                    continue  # logged with MuJoCo's
                who = "MuJoCo and linear" if shared else _MODEL_NAMES[model]
                lines.append((model, start, f"{names[model][kind]} {start:.3f}-{end:.3f} s: "
                                            f"{c}, {who}"))
    if not lines and found:
        lines.append((next(iter(found)), 0.0, f"no event: {c}, "
                      + " and ".join(_MODEL_NAMES[m] for m in found)))
    return lines


def _events(rec: rr.RecordingStream, c: str, events: dict[str, object], effects) -> None:
    """Each event interval as one log line at its start time (`_event_lines`)."""
    for model, start, text in _event_lines(c, events, effects):
        rec.set_time("time", duration=start)
        rec.log(f"/{c}/events/{model}", rr.TextLog(text, level=rr.TextLogLevel.WARN))
    rec.reset_time()


def _limit_lines(car) -> dict[str, tuple[str, tuple[float, ...]]]:
    """The hard limits drawn in the quantity panels [SI]: +/- z_max on x1 (eq. (5)) and the
    static tyre compression m g / k_t on x2, beyond which the tyre would pull (eq. (8))."""
    z_max = car.max_suspension_deflection_m
    return {"suspension_deflection_m": ("+/- z_max", (-z_max, z_max)),
            "tyre_deflection_m": ("lift-off", (car.static_tyre_load_n / car.tyre_stiffness_n_per_m,))}


def _log_limits(rec: rr.RecordingStream, c: str, car, t_end_s: float) -> None:
    for q, (name, values) in _limit_lines(car).items():
        for k, value in enumerate(values):
            path = f"/{c}/{q}/limit_{k}"
            rec.log(path, rr.SeriesLines(colors=[_LIMIT_COLOR], widths=[1.0], names=[name]),
                    static=True)
            _series(rec, path, np.array([0.0, t_end_s]), np.array([value, value]),
                    si_per_unit=QUANTITY_TITLES[q][2])


def _log_controller(rec: rr.RecordingStream, c: str, mujoco: Trajectory | None,
                    linear: Trajectory | None, events: dict[str, object], car, *,
                    effects=None) -> None:
    """One controller: both models' four quantities with their hard limits, their
    difference, its events (named after MuJoCo's `effects`, mjcf.quarter_car.Effects)."""
    first = mujoco if mujoco is not None else linear
    if first is not None:
        _log_limits(rec, c, car, float(first.time_s[-1]))
    for model, traj in (("mujoco", mujoco), ("linear", linear)):
        if traj is None:
            continue
        color, width, name = MODEL_STYLE[model]
        for q, values in traj.quantities().items():
            rec.log(f"/{c}/{q}/{model}", rr.SeriesLines(colors=[color], widths=[width],
                                                        names=[name]), static=True)
            _series(rec, f"/{c}/{q}/{model}", traj.time_s, values,
                    si_per_unit=QUANTITY_TITLES[q][2])
    if mujoco is not None and linear is not None:
        mj, lin = mujoco.quantities(), linear.quantities()
        for q, (scale, unit) in _difference_units(mujoco, linear).items():
            path = f"/{c}/{q}/difference"
            rec.log(path, rr.SeriesLines(colors=[_DIFFERENCE_COLOR], widths=[1.5],
                                         names=[f"MuJoCo - linear [{unit}]"]), static=True)
            _series(rec, path, mujoco.time_s, mj[q] - lin[q], si_per_unit=scale)
    _events(rec, c, events, effects)


_LOOP_SERIES_COLOR = {"true": (235, 235, 235), "estimate": (120, 220, 120),
                      "scheduling": (230, 90, 200)}


def _loop_reports_of(mujoco_report, linear_report) -> dict[str, object]:
    """{model: LoopReport} of the reports present (the extended loop's), for `_log_loop`."""
    return {m: r for m, r in (("mujoco", mujoco_report), ("linear", linear_report))
            if r is not None}


def _finite_series(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray, *,
                   si_per_unit: float = 1.0) -> None:
    """`_series` over the finite samples (the applied delay is nan before the first command)."""
    ok = np.isfinite(values)
    if np.count_nonzero(ok) >= 2:
        _series(rec, path, t[ok], values[ok], si_per_unit=si_per_unit)


def _log_loop(rec: rr.RecordingStream, c: str, reports: dict[str, object],
              time_s: np.ndarray) -> None:
    """The extended loop of one controller as time series: the delay each model applied [ms],
    the true sprung mass, and where an estimator runs its estimate and the mass K(alpha) was
    scheduled on [kg], per model."""
    for model, report in reports.items():
        record = report.record
        color, width, name = MODEL_STYLE[model]
        path = f"/{c}/loop/applied_delay/{model}"
        rec.log(path, rr.SeriesLines(colors=[color], widths=[width], names=[name]), static=True)
        _finite_series(rec, path, time_s, record.applied_delay_s, si_per_unit=1e-3)
        if record.estimate_kg is not None:
            for what, values in (("estimate", record.estimate_kg),
                                 ("scheduling", record.scheduling_mass_kg)):
                path = f"/{c}/loop/mass/{what}_{model}"
                label = "estimate" if what == "estimate" else "K(alpha) scheduled on"
                rec.log(path, rr.SeriesLines(colors=[_LOOP_SERIES_COLOR[what]],
                                             widths=[width * 0.6 if what == "estimate" else 1.5],
                                             names=[f"{label}, {_MODEL_NAMES[model]}"]), static=True)
                _finite_series(rec, path, time_s, np.asarray(values, dtype=float))
    first = next(iter(reports.values()))
    path = f"/{c}/loop/mass/true"
    rec.log(path, rr.SeriesLines(colors=[_LOOP_SERIES_COLOR["true"]], widths=[1.0],
                                 names=["true sprung mass"]), static=True)
    _series(rec, path, time_s, np.asarray(first.record.sprung_mass_kg, dtype=float))


def _loop_views(c: str, reports: dict[str, object]) -> list[rrb.TimeSeriesView]:
    """The panels of `_log_loop`: applied delay [ms] and masses [kg]. The mass panel shows
    MuJoCo's estimate and scheduling mass beside the true mass (the linear model's agree to
    round-off, as the difference panels show): five lines of legend would cover the panel."""
    model = "mujoco" if "mujoco" in reports else next(iter(reports))
    views = [rrb.TimeSeriesView(origin=f"/{c}/loop/applied_delay", name="applied delay [ms]",
                                plot_legend=rrb.PlotLegend(corner="RightTop"))]
    views.append(rrb.TimeSeriesView(origin=f"/{c}/loop/mass", name="sprung mass [kg]",
                                    contents=[f"/{c}/loop/mass/true",
                                              f"/{c}/loop/mass/estimate_{model}",
                                              f"/{c}/loop/mass/scheduling_{model}"],
                                    axis_y=rrb.ScalarAxis(range=_mass_range(reports),
                                                          zoom_lock=False),
                                    plot_legend=rrb.PlotLegend(corner="RightTop")))
    return views


def _mass_range(reports: dict[str, object]) -> tuple[float, float]:
    """A mass axis in tens of kg from 20 % below every mass the run visits to 20 % above it,
    and as much again above for the legend: an automatic range would blow an estimate's
    round-off (1e-9 kg) up to the panel's height, and a legend in the panel's top corner would
    lie on the masses."""
    values = np.concatenate([np.atleast_1d(np.asarray(v, dtype=float)) for r in reports.values()
                             for k in ("sprung_mass_kg", "estimate_kg", "scheduling_mass_kg")
                             if (v := getattr(r.record, k)) is not None])
    values = values[np.isfinite(values)]
    lo, hi = (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)
    step = 10.0 ** math.floor(math.log10(max(hi, 1e-9))) / 10
    low, high = math.floor(0.8 * lo / step) * step, math.ceil(1.2 * hi / step) * step
    return (low, high + (high - low))


def _axis(max_abs: float, plot_height: float) -> rrb.ScalarAxis:
    return rrb.ScalarAxis(range=symmetric_range(max_abs, plot_height=plot_height),
                          zoom_lock=False)


def _quantity_view(origin: str, contents: list[str], name: str, max_abs: float,
                   plot_height: float, *, legend: bool = True,
                   overrides: dict | None = None) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin=origin, contents=contents, name=name,
                              axis_y=_axis(max_abs, plot_height),
                              plot_legend=rrb.PlotLegend(corner="RightTop", visible=legend),
                              overrides=overrides)


def _controller_tab(c: str, units: dict[str, tuple[float, str]],
                    extent: dict[str, float], loop: dict | None = None) -> rrb.Vertical:
    """extent[q] and extent["d:" + q]: the largest |value| of each panel, in its unit (or the
    panel's floor); loop: the controller's LoopReports by model (the extended loop's panels),
    if any."""
    # The quantity plots get most of the height: the viewer labels its y grid only where the
    # lines are ~20 pt apart (symmetric_range), and a range such as +/-70 mm has 14 lines of 10 mm.
    shares = [3] + [1] * (bool(units) + bool(loop))
    height = plot_height_pt(shares[0] / sum(shares), 2)
    views = [_quantity_view(f"/{c}/{q}", [f"/{c}/{q}/{part}" for part in _QUANTITY_PARTS],
                            f"{title} [{unit}]", extent.get(q, 0.0), height)
             for q, (title, unit, _) in QUANTITY_TITLES.items()]
    rows = [rrb.Grid(*views, grid_columns=2)]
    diff_height = plot_height_pt(1 / sum(shares), 1)
    if units:
        rows.append(rrb.Horizontal(*(
            _quantity_view(f"/{c}/{q}/difference", [f"/{c}/{q}/difference"],
                           f"Δ {_SHORT_NAMES[q]} [{unit}]", extent.get("d:" + q, 0.0),
                           diff_height, legend=False)
            for q, (_, unit) in units.items())))
    if loop:
        rows.append(rrb.Horizontal(*_loop_views(c, loop)))
    return rrb.Vertical(*rows, row_shares=shares, name=c)


# A quantity panel's series: the linear band, MuJoCo's line and the hard limits.
_QUANTITY_PARTS = ("linear", "mujoco", "limit_0", "limit_1")


def _overview_tab(controllers: list[str], extents: dict[str, dict[str, float]]) -> rrb.Grid:
    """Every controller's MuJoCo run on the same axes per quantity, one colour each (the first
    controller's hard limits beside them): how the controllers compare, at a glance."""
    height = plot_height_pt(1.0, 2)
    first = controllers[0] if controllers else ""
    views = []
    for q, (title, unit, _) in QUANTITY_TITLES.items():
        overrides = {f"/{c}/{q}/mujoco": rr.SeriesLines(
            colors=[CONTROLLER_COLORS[i % len(CONTROLLER_COLORS)]], widths=[OVERVIEW_WIDTH],
            names=[c]) for i, c in enumerate(controllers)}
        extent = max((extents.get(c, {}).get(q, 0.0) for c in controllers), default=0.0)
        views.append(_quantity_view(
            "/", [*overrides, f"/{first}/{q}/limit_0", f"/{first}/{q}/limit_1"],
            f"{title} [{unit}], MuJoCo", extent, height, overrides=overrides))
    return rrb.Grid(*views, grid_columns=2, name=OVERVIEW_TAB)


OVERVIEW_TAB = "all controllers"


def _events_view(controllers) -> rrb.TextLogView:
    """Every controller's lift-off, bump-stop and saturation events in one log, one line each,
    its text alone (controller, event, interval, models): the viewer's time, entity and level
    columns would squeeze it."""
    columns = rrb.TextLogColumns(
        timeline_columns=[rrb.encodings.TimelineColumn("time", visible=False)],
        text_log_columns=[rrb.encodings.TextLogColumn("EntityPath", visible=False),
                          rrb.encodings.TextLogColumn("LogLevel", visible=False),
                          rrb.encodings.TextLogColumn("Body")])
    return rrb.TextLogView(origin="/", contents=[f"/{c}/events/**" for c in controllers],
                           name="events (lift-off, travel limit, saturation)", columns=columns)


def _world_view(n_cars: int) -> rrb.Spatial3DView:
    """The cars side by side, seen from the front-left, as close as keeps every one in frame
    (the panel is wide and low): the cars large and their labels apart."""
    centre = _CAR_SPACING_M * (n_cars - 1) / 2
    eye = rrb.EyeControls3D(position=[centre - 0.5, -1.0 - 0.6 * n_cars, 1.4],
                            look_target=[centre, 0.0, 0.6], eye_up=[0.0, 0.0, 1.0])
    return rrb.Spatial3DView(origin="/world", name="quarter cars (MuJoCo)", eye_controls=eye)


def panel_extents(mujoco: Trajectory | None, linear: Trajectory | None,
                  units: dict[str, tuple[float, str]], car) -> dict[str, float]:
    """The largest |value| each panel of a controller shows, in the panel's unit, and at
    least FLOOR_FRACTION of the quantity's physical scale (`_physical_scales`)."""
    out: dict[str, float] = {q: FLOOR_FRACTION * scale / QUANTITY_TITLES[q][2]
                             for q, scale in _physical_scales(car).items()}
    for q, (_, values) in _limit_lines(car).items():
        out[q] = max(out[q], max(abs(v) for v in values) / QUANTITY_TITLES[q][2])
    for traj in (mujoco, linear):
        if traj is None:
            continue
        for q, v in traj.quantities().items():
            out[q] = max(out.get(q, 0.0), float(np.max(np.abs(v))) / QUANTITY_TITLES[q][2])
    if mujoco is not None and linear is not None:
        mj, lin = mujoco.quantities(), linear.quantities()
        for q, (scale, _) in units.items():
            out["d:" + q] = float(np.max(np.abs(mj[q] - lin[q]))) / scale
    return out


def _blueprint(units: dict[str, dict[str, tuple[float, str]]],
               extents: dict[str, dict[str, float]], *, side: list,
               first_tabs: tuple = (), loops: dict | None = None) -> rrb.Blueprint:
    """Left: `side` views; right: `first_tabs`, every controller on the same axes
    (`_overview_tab`), then a tab per controller (its four quantities and the MuJoCo - linear
    differences in the units of `units[controller]`, and the extended loop's panels where
    `loops[controller]` has reports)."""
    loops = loops or {}
    tabs = [*first_tabs, _overview_tab(list(units), extents),
            *(_controller_tab(c, u, extents.get(c, {}), loops.get(c)) for c, u in units.items())]
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*side), rrb.Tabs(*tabs), column_shares=[2, 3]),
        collapse_panels=True)


def _controller_markdown(c: Controller, sprung_mass_kg: float) -> list[str]:
    """A controller as numbers: its gains table (static), its order and period (others)."""
    note = [f"_{c.note}_", ""] if c.note else []
    if c.is_passive:
        return [f"**{c.name}**: u = 0", ""]
    if c.gains is None:
        spec = c.spec
        if c.kind == "lti":
            timing = (f"discrete, dt {spec.dt_s:g} s" if spec.is_discrete else "continuous")
            return [f"**{c.name}** (linear dynamic controller of order {spec.order}, {timing}; "
                    f"y = C_y x with C_y {spec.C_y.shape[0]} x 4)", "", *note]
        what = "FMU" if c.kind == "fmu" else "Python"
        return [f"**{c.name}** ({what} controller {spec.factory.describe()})", "", *note]
    g = c.gains
    n = g.C.shape[0]
    lines = [f"**{c.name}** ({g.name}, {g.feedback} feedback; y = C x with C {n} x 4)", "",
             "| vertex m_s [kg] | " + " | ".join(f"K[{j + 1}]" for j in range(n)) + " |",
             "|---|" + "---|" * n]
    for m, row in zip(g.vertex_sprung_mass_kg, g.K, strict=True):
        lines.append(f"| {m:g} | " + " | ".join(f"{k:.1f}" for k in row) + " |")
    F = c.state_gain_at(sprung_mass_kg)
    lines += ["", f"K(alpha) C at {sprung_mass_kg:g} kg: " + ", ".join(f"{v:.1f}" for v in F)
              + " (on x1, x2, x3, x4)", "", *note]
    return lines


_PLOTS_MARKDOWN = ("- plots: linear a wide band, MuJoCo a thin line on top; red lines the hard "
                   "limits; difference panels in the unit they name; tab 'all controllers': "
                   "every controller's MuJoCo run on the same axes")


def _versions_markdown(versions: dict[str, str]) -> list[str]:
    return ["## Versions", "", ", ".join(f"{k} {v}" for k, v in versions.items())]


def _bump_scenario_markdown(result: BumpResult, versions: dict[str, str]) -> str:
    s = result.scenario
    car = s.car
    profile = s.extensions.delay_profile
    lines = [
        "# Bump validation scenario", "",
        f"- sprung mass m_s = {car.sprung_mass_kg:g} kg, unsprung m_u = {car.unsprung_mass_kg:g} kg",
        f"- k_s = {car.suspension_stiffness_n_per_m:g} N/m, "
        f"c_s = {car.suspension_damping_n_s_per_m:g} N s/m, "
        f"k_t = {car.tyre_stiffness_n_per_m:g} N/m, c_t = {car.tyre_damping_n_s_per_m:g} N s/m, "
        f"z_max = {car.max_suspension_deflection_m:g} m",
        f"- MuJoCo effects: {s.effects.describe()}; controllers schedule on "
        f"m_s = {s.scheduling_mass_kg:g} kg",
        f"- actuator delay tau = {s.delay_s * 1e3:g} ms"
        f"{'' if profile is None or profile.is_constant else ' (the largest of the profile)'}"
        f", time step {s.timestep_s:g} s, duration {s.duration_s:g} s",
        f"- bump (eq. (43)): a = {s.bump.height_m:g} m, l = {s.bump.length_m:g} m, "
        f"v0 = {s.bump.speed_m_per_s * 3.6:g} km/h",
        _PLOTS_MARKDOWN,
        *_extension_markdown(s), "", "## Controllers", ""]
    for o in result.outcomes:
        lines += _controller_markdown(o.controller, s.scheduling_mass_kg)
        if o.diverged:
            lines += [f"DIVERGED: {o.diverged}", ""]
        elif o.loop_mujoco is not None:
            lines += _loop_markdown(o.loop_mujoco, o.loop_linear, o.frozen_time, s)
            for label, change in result.relative_to_references(o.controller.name, "mujoco"):
                if not o.controller.is_passive:
                    lines += [f"- MuJoCo against the {label}: " + ", ".join(
                        f"{REFERENCE_LABELS[q]} {relative(v)}" for q, v in change.items()), ""]
    return "\n".join(lines[:2] + _label_markdown(s) + lines[2:] + _versions_markdown(versions))


def _label_markdown(s) -> list[str]:
    """The label a run outside the paper's certificate carries first in its scenario text."""
    if not s.outside_certificate:
        return []
    return [f"**outside the certificate: {s.outside_certificate}**", ""]


def _extension_markdown(s) -> list[str]:
    """The scenario's delay profile, estimator and load events (validate.sim.loop), if any."""
    note = "panel 'applied delay': the age of the command the actuator applies"
    return ["- " + d for d in extension_descriptions(s.extensions, delay_profile_note=note,
                                                      constant_profile=True)]


def _loop_markdown(mujoco, linear, frozen_time, s) -> list[str]:
    """One controller's extended loop as text: estimate, mass-aware hard limits, frozen time."""
    lines = []
    estimate = estimation_text({"MuJoCo": mujoco, "linear": linear})
    if estimate:
        lines.append(f"- {estimate}")
    lines.append(f"- hard limits {'hold' if mujoco.holds_hard_limits else 'BROKEN'} with the "
                 f"mass of every step (MuJoCo): |x1|/z_max {mujoco.suspension_limit_ratio:.3f}, "
                 f"tyre load/static {mujoco.tyre_load_ratio:.3f}; max applied delay "
                 f"{mujoco.max_applied_delay_s * 1e3:.1f} ms")
    frozen = frozen_time_text(frozen_time)
    if frozen:
        lines.append(f"- {frozen}")
    return lines + [""]


def write_recording(path: str | os.PathLike, blueprint: rrb.Blueprint, log) -> Path:
    """Build a recording in memory with `log(rec)`, then write it atomically to `path`."""
    rec = rr.RecordingStream(_APPLICATION_ID, send_properties=False)
    stream = rec.binary_stream()
    rec.send_blueprint(blueprint, make_active=True, make_default=True)
    log(rec)
    data = stream.read(flush=True)
    rec.disconnect()
    return files.write_bytes(path, data)


def write_bump_recording(result: BumpResult, path: str | os.PathLike, *,
                         versions: dict[str, str], scenario_markdown: str | None = None) -> Path:
    """Write the whole result to `path` (.rrd) atomically; returns the path. A bump-like
    result (a measured road) gives its own `scenario_markdown` for the scenario panel."""
    units = {o.controller.name: _difference_units(o.mujoco, o.linear) for o in result.outcomes}
    extents = {o.controller.name: panel_extents(o.mujoco, o.linear, units[o.controller.name],
                                                result.scenario.car) for o in result.outcomes}
    side = [_world_view(len(units)),
            rrb.TimeSeriesView(origin="/road", name="road z_r [m]"),
            _events_view(units),
            rrb.TextDocumentView(origin="/scenario", name="scenario")]
    loops = {o.controller.name: _loop_reports_of(o.loop_mujoco, o.loop_linear)
             for o in result.outcomes if not o.diverged}
    blueprint = _blueprint(units, extents, side=side, loops=loops)

    def log(rec: rr.RecordingStream) -> None:
        markdown = scenario_markdown or _bump_scenario_markdown(result, versions)
        rec.log("/scenario", rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN),
                static=True)
        for i, o in enumerate(result.outcomes):
            _log_controller(rec, o.controller.name, o.mujoco, o.linear,
                            {"mujoco": o.events_mujoco, "linear": o.events_linear},
                            result.scenario.car, effects=result.scenario.effects)
            if loops.get(o.controller.name):
                _log_loop(rec, o.controller.name, loops[o.controller.name], o.mujoco.time_s)
            if o.mujoco is not None:
                _bodies(rec, f"/world/{o.controller.name}", o.mujoco, x_m=_CAR_SPACING_M * i,
                        label=o.controller.name)
        first = next((t for o in result.outcomes for t in (o.mujoco, o.linear) if t is not None),
                     None)
        if first is not None:
            _series(rec, "/road/z_r", first.time_s, first.road_m)

    return write_recording(path, blueprint, log)


def _random_scenario_markdown(result: RandomResult, versions: dict[str, str]) -> str:
    s = result.scenario
    lines = [
        "# Random-road validation scenario", "",
        f"- road class {s.road_class} (eqs. (44)-(45)), v0 = {s.speed_m_per_s * 3.6:g} km/h, "
        f"{s.n_roads} roads from seed {s.seed}",
        "- sprung mass " + ", ".join(f"{m:g}" for m in s.sprung_masses_kg) + " kg; delay "
        + ", ".join(f"{d * 1e3:g}" for d in s.delays_s) + f" ms; time step {s.timestep_s:g} s",
        f"- RMS over one road period {s.window_s:g} s after a lead-in "
        f"({s.lead_in_s(s.controllers[0]):g} s passive, {s.lead_in_s(s.controllers[-1]):g} s "
        f"active)",
        f"- MuJoCo effects: {s.effects.describe()}",
        f"- time series and 3D: road {s.keep_road} of {s.n_roads}",
        _PLOTS_MARKDOWN,
        *_extension_markdown(s), "", "## Controllers", ""]
    for c in s.controllers:
        lines += _controller_markdown(c, s.estimated_mass_kg or s.sprung_masses_kg[0])
        if not s.extensions.is_paper_loop:
            for case in result.cases:
                if (case.controller, case.model) == (c.name, "mujoco") and case.loop:
                    other = result.case(c.name, sprung_mass_kg=case.sprung_mass_kg,
                                        delay_s=case.delay_s, model="linear")
                    mj, lin = case.loop[s.keep_road or 0], other.loop[s.keep_road or 0]
                    if mj is not None and lin is not None:
                        lines += [f"Road {s.keep_road or 0} of the recording:", ""]
                        lines += _loop_markdown(mj, lin, case.frozen_time, s)
    for c in result.cases:
        if c.any_diverged:
            lines.append(f"DIVERGED: {c.controller} {c.model} {c.sprung_mass_kg:g} kg "
                         f"{c.delay_s * 1e3:g} ms: {next(d for d in c.diverged if d)}")
    return "\n".join(lines[:2] + _label_markdown(s) + lines[2:] + [""]
                     + _versions_markdown(versions))


def _random_results_markdown(result: RandomResult) -> str:
    """The mean RMS over the roads, as the command prints them."""
    s = result.scenario
    lines = ["# Mean RMS over the roads", "", *_label_markdown(s),
             "| controller | model | accel [m/s²] | x1 [mm] | x2 [mm] | tyre load / static "
             "| ratio to passive (accel) |", "|---|---|---|---|---|---|---|"]
    for case in result.cases:
        m = case.mean_rms
        ratio = ("-" if case.controller == "passive" else
                 f"{result.ratio_to_passive(case.controller, sprung_mass_kg=case.sprung_mass_kg, delay_s=case.delay_s, model=case.model):.4f}")  # noqa: E501
        if case.any_diverged:
            lines.append(f"| {case.controller} | {case.model} | diverged | | | | |")
            continue
        lines.append(f"| {case.controller} | {case.model} | {m['sprung_accel_m_per_s2']:.4f} | "
                     f"{1e3 * m['suspension_deflection_m']:.3f} | "
                     f"{1e3 * m['tyre_deflection_m']:.3f} | {m['tyre_load_ratio']:.4f} | {ratio} |")
    lines += ["", f"{s.n_roads} roads; the road-to-road spread is the residual start transient."]
    return "\n".join(lines)


def write_random_recording(result: RandomResult, path: str | os.PathLike, *,
                           versions: dict[str, str], psd_png: bytes | None = None) -> Path:
    """Write a `RandomResult` to `path` (.rrd) atomically: the kept road's time series and 3D
    bodies, the RMS table and (given as PNG bytes) the PSD figure on log axes in Hz."""
    s = result.scenario
    order = {c.name: i for i, c in enumerate(s.controllers)}
    kept = sorted({key[:3] for key in result.trajectories}, key=lambda k: (order[k[0]], k[1:]))
    units = {c.name: {} for c in s.controllers}
    extents = {}
    for c, mass, delay in kept:
        pair = (result.trajectories.get((c, mass, delay, "mujoco")),
                result.trajectories.get((c, mass, delay, "linear")))
        units[c] = _difference_units(*pair)
        extents[c] = panel_extents(*pair, units[c], s.car.with_sprung_mass(mass))
    side = [_world_view(len(units)),
            rrb.TimeSeriesView(origin="/road", name=f"road {s.keep_road}: z_r [m]"),
            _events_view(units),
            rrb.TextDocumentView(origin="/scenario", name="scenario")]
    summary = [rrb.TextDocumentView(origin="/results", name="mean RMS over the roads")]
    if psd_png is not None:
        summary.append(rrb.Spatial2DView(origin="/psd", name="PSD of sprung accel (log-log, Hz)"))
    loops = {}
    if not s.extensions.is_paper_loop:
        for c, mass, delay in kept:
            case = {m: result.case(c, sprung_mass_kg=mass, delay_s=delay, model=m)
                    for m in ("mujoco", "linear")}
            loops[c] = _loop_reports_of(*(case[m].loop[s.keep_road] if case[m].loop else None
                                          for m in ("mujoco", "linear")))
    blueprint = _blueprint(units, extents, side=side, first_tabs=(
        rrb.Vertical(*summary, row_shares=[2, 3][:len(summary)], name="RMS and PSD"),),
        loops=loops)

    def log(rec: rr.RecordingStream) -> None:
        rec.log("/scenario", rr.TextDocument(_random_scenario_markdown(result, versions),
                                             media_type=rr.MediaType.MARKDOWN), static=True)
        rec.log("/results", rr.TextDocument(_random_results_markdown(result),
                                            media_type=rr.MediaType.MARKDOWN), static=True)
        if psd_png is not None:
            rec.log("/psd", rr.EncodedImage(contents=psd_png, media_type="image/png"),
                    static=True)
        for i, (c, mass, delay) in enumerate(kept):
            mujoco = result.trajectories.get((c, mass, delay, "mujoco"))
            linear = result.trajectories.get((c, mass, delay, "linear"))
            events = {model: result.case(c, sprung_mass_kg=mass, delay_s=delay,
                                         model=model).events[s.keep_road]
                      for model in ("mujoco", "linear")}
            _log_controller(rec, c, mujoco, linear, events, s.car.with_sprung_mass(mass),
                            effects=s.effects)
            if loops.get(c):
                _log_loop(rec, c, loops[c], (mujoco or linear).time_s)
            if mujoco is not None:
                _bodies(rec, f"/world/{c}", mujoco, x_m=_CAR_SPACING_M * i, label=c)
        if result.trajectories:
            first = next(iter(result.trajectories.values()))
            _series(rec, "/road/z_r", first.time_s, first.road_m)

    return write_recording(path, blueprint, log)


# -- reading a recording back (tests, and users who post-process without the viewer) ------------


def read_scalar_series(path: str | os.PathLike) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every scalar series in a recording: entity path -> (time [s], values in SI units),
    sorted by time (difference series are scaled back by their `si_per_unit`)."""
    series: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    scale: dict[str, float] = {}
    for chunk in rr.chunk.RrdReader(str(path)).store().stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "si_per_unit" in names:
            scale[chunk.entity_path] = float(batch.column("si_per_unit").to_pylist()[0][0])
        if "Scalars:scalars" not in names or "time" not in names:
            continue
        index = batch.column("time").cast("int64").to_numpy() * 1e-9  # stored in nanoseconds
        values = np.array([v[0] for v in batch.column("Scalars:scalars").to_pylist()])
        series.setdefault(chunk.entity_path, []).append((index, values))
    out = {}
    for entity, parts in series.items():
        i = np.concatenate([p[0] for p in parts])
        v = np.concatenate([p[1] for p in parts]) * scale.get(entity, 1.0)
        order = np.argsort(i, kind="stable")
        out[entity] = (i[order], v[order])
    return out
