"""Rerun recordings of whole-car results (the rerun import lives in validate.present.recording*).

Layout (every time series on the timeline "time"):
  /scenario                                       text: car, load case, road, controllers
  /results                                        text: the table the command printed
  /world/{controller}/road_left | road_right      each track's profile as the front wheels met it
  /world/{controller}/body                        the sprung body: box, heave, pitch and roll
  /world/{controller}/wheel_{corner}              each wheel
  /{controller}/{corner}/{quantity}/mujoco | linear | quarter_car | limit_0 | limit_1
        the four quantities of Tables 2/4 per corner on both models, (bump) the corner's
        quarter car on the linear model, drawn in the unit its panel names, and the corner's
        hard limits (+/- z_max on x1, the lift-off compression on x2)
  /{controller}/body/{pitch_rad | roll_rad | heave_m | seat_accel_m_per_s2}/mujoco | linear
The cars drive along x at the road's speed, one lane per controller, left to right in the
order of the tabs; MuJoCo's motion is drawn at true scale. As in the quarter car's recording
the linear model is a wide band, MuJoCo a thin line on top, the quarter car a thin green line
above both; the first tab puts every controller's body on the same axes. A panel's range
covers everything it shows and never shrinks below a floor tied to the physical scale
(`_body_floors`, recording.FLOOR_FRACTION). `validate.present.recording.read_scalar_series`
reads the series back in SI units. A recording is built in memory and written atomically.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from validate.present.recording import (
    BODY_FRAME_RATE_HZ,
    CONTROLLER_COLORS,
    FLOOR_FRACTION,
    GRAVITY_M_PER_S2,
    MODEL_STYLE,
    OVERVIEW_TAB,
    OVERVIEW_WIDTH,
    QUANTITY_TITLES,
    SERIES_RATE_HZ,
    _log_limits,
    panel_extents,
    plot_height_pt,
    symmetric_range,
    write_recording,
)
from validate.present.whole_car import bump_table, random_table
from validate.scenarios.whole_car import WholeCarBumpResult, WholeCarRandomResult
from validate.sim.roads import RandomRoad
from validate.sim.trajectory import Trajectory
from validate.sim.whole_car import WholeCarTrajectory

_QUARTER_CAR_STYLE = ((120, 220, 120), 1.5, "quarter car (linear)")
_PLOTS = ("- plots: linear a wide band, MuJoCo a thin line on top, red lines the hard limits "
          "(+/- z_max, lift-off); tab 'all controllers': every controller's body (MuJoCo) on the "
          "same axes")
# Body panels: (title, unit, SI size of the unit).
# Panel titles in a grid of four corners must stay short: corners abbreviated, the quantity
# in its short name (the scenario text spells both out).
_CORNER_LABELS = {"front_left": "FL", "front_right": "FR", "rear_left": "RL", "rear_right": "RR",
                  "front": "front", "rear": "rear"}
_CORNER_QUANTITY_TITLES = {"sprung_accel_m_per_s2": "accel", "suspension_deflection_m": "x1 susp.",
                           "tyre_deflection_m": "x2 tyre", "actuator_force_n": "force u"}
_PANEL_KEY = ("- panels: FL/FR/RL/RR front left/right, rear left/right; x1 susp. the suspension "
              "deflection, x2 tyre the tyre deflection, u the actuator force")
_BODY_TITLES = {"pitch_rad": ("pitch", "mrad", 1e-3), "roll_rad": ("roll", "mrad", 1e-3),
                "heave_m": ("heave", "mm", 1e-3), "seat_accel_m_per_s2": ("seat accel", "m/s²", 1.0)}
# Drawn sizes [m] and the lateral spacing of the controllers' lanes; colours that read on the
# viewer's dark background.
_BODY_HALF_HEIGHT_M, _WHEEL_HALF_WIDTH_M, _LANE_GAP_M = 0.12, 0.1, 1.5
_COLORS = {"body": (70, 140, 230, 160), "wheel": (175, 175, 175), "road": (170, 150, 110)}
_ROAD_RADIUS_M = 0.01
# Road profiles drawn at this many points per shortest wavelength of eq. (45), L / N_f of
# the default random road (0.5 m), so the line follows every term of the spectrum.
_ROAD_DRAW_POINTS_PER_WAVELENGTH = 10
_ROAD = {f.name: f.default for f in dataclasses.fields(RandomRoad)}
_ROAD_DRAW_STEP_M = _ROAD["segment_length_m"] / _ROAD["n_terms"] / _ROAD_DRAW_POINTS_PER_WAVELENGTH


def _every(t: np.ndarray, rate_hz: float) -> np.ndarray:
    step = max(1, int(round(1.0 / (rate_hz * (t[1] - t[0])))))
    return np.unique(np.append(np.arange(0, t.size, step), t.size - 1))


def _series(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray,
            si_per_unit: float) -> None:
    idx = _every(t, SERIES_RATE_HZ)
    if si_per_unit != 1.0:
        rec.log(path, rr.AnyValues(si_per_unit=si_per_unit), static=True)
    rr.send_columns(path, indexes=[rr.TimeColumn("time", duration=t[idx])],
                    columns=rr.Scalars.columns(scalars=values[idx] / si_per_unit), recording=rec)


def _style(rec: rr.RecordingStream, path: str, style) -> None:
    color, width, name = style
    rec.log(path, rr.SeriesLines(colors=[color], widths=[width], names=[name]), static=True)


def body_quaternions_xyzw(pitch_rad: np.ndarray, roll_rad: np.ndarray) -> np.ndarray:
    """(n, 4) the body's orientation: pitch about -y, then roll about the pitched x axis (the
    MJCF hinge chain), as x, y, z, w quaternions."""
    cp, sp = np.cos(pitch_rad / 2), np.sin(pitch_rad / 2)
    cr, sr = np.cos(roll_rad / 2), np.sin(roll_rad / 2)
    # (0, -sp, 0, cp) * (sr, 0, 0, cr), Hamilton product, xyzw.
    return np.column_stack([cp * sr, -sp * cr, sp * sr, cp * cr])


def _car(rec: rr.RecordingStream, origin: str, traj: WholeCarTrajectory, loaded, *,
         speed_m_per_s: float, lane_y_m: float, label: str) -> None:
    """The body and wheels of one controller's car (MuJoCo), driving along x."""
    t = traj.time_s
    idx = _every(t, BODY_FRAME_RATE_HZ)
    x_cg = speed_m_per_s * t[idx] - float(loaded.corner_x_m[0])  # front axle at x = v t
    x, y = loaded.corner_x_m, loaded.corner_y_m
    half = [float(np.max(x) - np.min(x)) / 2 + 0.45,
            (float(np.max(y) - np.min(y)) / 2 if loaded.is_full else 0.7), _BODY_HALF_HEIGHT_M]
    rec.log(f"{origin}/body", rr.Boxes3D(half_sizes=[half], colors=[_COLORS["body"]],
                                         centers=[[float(np.max(x) + np.min(x)) / 2, 0.0, 0.0]],
                                         labels=[label]), static=True)
    translation = np.column_stack([x_cg, np.full(idx.size, lane_y_m),
                                   loaded.cg_height_m + traj.heave_m[idx]])
    rr.send_columns(f"{origin}/body", indexes=[rr.TimeColumn("time", duration=t[idx])],
                    columns=rr.Transform3D.columns(
                        translation=translation,
                        quaternion=body_quaternions_xyzw(traj.pitch_rad[idx], traj.roll_rad[idx])),
                    recording=rec)
    radius = loaded.car.wheel_radius_m
    for i, corner in enumerate(traj.corners):
        path = f"{origin}/wheel_{corner}"
        rec.log(path, rr.Boxes3D(half_sizes=[[radius, _WHEEL_HALF_WIDTH_M, radius]],
                                 colors=[_COLORS["wheel"]], fill_mode="solid"), static=True)
        z_u = traj.road_m[idx, i] + traj.corner_state[idx, i, 1]
        translation = np.column_stack([x_cg + float(x[i]), np.full(idx.size, lane_y_m + float(y[i])),
                                       radius + z_u])
        rr.send_columns(path, indexes=[rr.TimeColumn("time", duration=t[idx])],
                        columns=rr.Transform3D.columns(translation=translation), recording=rec)


def _road(rec: rr.RecordingStream, origin: str, traj: WholeCarTrajectory, loaded, *,
          speed_m_per_s: float, lane_y_m: float) -> None:
    """Each track as the front wheels met it, from behind the rear wheels at t = 0 on."""
    t = traj.time_s
    distance = speed_m_per_s * t
    step = max(1, int(round(_ROAD_DRAW_STEP_M / max(speed_m_per_s * (t[1] - t[0]), 1e-12))))
    idx = np.arange(0, t.size, step)
    fronts = [i for i, c in enumerate(traj.corners) if c.startswith("front")]
    for i in fronts:
        side = "right" if traj.corners[i].endswith("right") else "left"
        y = lane_y_m + float(loaded.corner_y_m[i])
        back = -float(loaded.corner_x_m[0] - loaded.corner_x_m[-1]) - 1.0  # behind the rear axle
        points = np.column_stack([np.concatenate([[back], distance[idx]]),
                                  np.full(idx.size + 1, y),
                                  np.concatenate([[0.0], traj.road_m[idx, i]])])
        rec.log(f"{origin}/road_{side}", rr.LineStrips3D([points], colors=[_COLORS["road"]],
                                                          radii=[_ROAD_RADIUS_M]), static=True)


def _corner_series(rec: rr.RecordingStream, c: str, mujoco: WholeCarTrajectory | None,
                   linear: WholeCarTrajectory | None, quarter: dict[str, Trajectory],
                   loaded) -> None:
    first = mujoco if mujoco is not None else linear
    if first is not None:
        for corner in first.corners:
            _log_limits(rec, f"{c}/{corner}", loaded.corner_quarter_car(corner),
                        float(first.time_s[-1]))
    for model, traj in (("mujoco", mujoco), ("linear", linear)):
        if traj is None:
            continue
        for corner in traj.corners:
            for q, values in traj.corner(corner).quantities().items():
                path = f"/{c}/{corner}/{q}/{model}"
                _style(rec, path, MODEL_STYLE[model])
                _series(rec, path, traj.time_s, values, QUANTITY_TITLES[q][2])
        for q, values in _body_quantities(traj).items():
            path = f"/{c}/body/{q}/{model}"
            _style(rec, path, MODEL_STYLE[model])
            _series(rec, path, traj.time_s, values, _BODY_TITLES[q][2])
    for corner, traj in quarter.items():
        for q, values in traj.quantities().items():
            path = f"/{c}/{corner}/{q}/quarter_car"
            _style(rec, path, _QUARTER_CAR_STYLE)
            _series(rec, path, traj.time_s, values, QUANTITY_TITLES[q][2])


def _body_quantities(traj: WholeCarTrajectory) -> dict[str, np.ndarray]:
    return {"pitch_rad": traj.pitch_rad, "roll_rad": traj.roll_rad, "heave_m": traj.heave_m,
            "seat_accel_m_per_s2": traj.seat_accel_m_per_s2}


def _max_abs(arrays) -> float:
    return max((float(np.max(np.abs(a))) for a in arrays if a is not None), default=0.0)


def _body_floors(loaded, trajs) -> dict[str, float]:
    """The floor of each body panel [SI] (recording.FLOOR_FRACTION of its physical scale): the
    road's amplitude a under the wheels for heave, a over the wheelbase for pitch and over the
    track for roll (the angles a one-sided input of that height would give), g for the seat.
    On a symmetric bump the linear model's roll is round-off (5e-17 rad): it draws as the flat
    line at zero it is, in a panel as tall as a real roll would need."""
    a = _max_abs(t.road_m for t in trajs if t is not None) or 1.0
    x, y = loaded.corner_x_m, loaded.corner_y_m
    wheelbase = float(np.ptp(x)) or 1.0
    track = float(np.ptp(y)) or wheelbase
    scales = {"pitch_rad": a / wheelbase, "roll_rad": a / track, "heave_m": a,
              "seat_accel_m_per_s2": GRAVITY_M_PER_S2}
    return {q: FLOOR_FRACTION * v for q, v in scales.items()}


def _corner_extents(loaded, trajs, quarter: dict[str, Trajectory]) -> dict[tuple[str, str], float]:
    """(corner, quantity) -> the largest |value| its panel shows [SI]: both models, the
    corner's quarter car, its hard limits and the panel's floor (recording.panel_extents)."""
    out = {}
    for corner in loaded.corners:
        qc = loaded.corner_quarter_car(corner)
        runs = [t.corner(corner) for t in trajs if t is not None] + \
            ([quarter[corner]] if corner in quarter else [])
        extents = [panel_extents(run, None, {}, qc) for run in runs or [None]]
        for q, (_, _, si) in QUANTITY_TITLES.items():
            out[corner, q] = max(e[q] for e in extents) * si
    return out


def _quiet_corner(corners: tuple[str, ...], trajs) -> str:
    """The corner whose wheel meets the least road (the last of equals): its x1 panel carries
    the tab's one legend, where it hides the least (a legend in each small panel would cover
    the bumped corners' peaks)."""
    shown = next((t for t in trajs if t is not None), None)
    if shown is None:
        return corners[-1]
    peaks = np.max(np.abs(shown.road_m), axis=0)
    return corners[max(range(len(corners)), key=lambda i: (-peaks[i], i))]


def _controller_tab(c: str, corners: tuple[str, ...], extents: dict[tuple[str, str], float],
                    body_extents: dict[str, float], legend_corner: str) -> rrb.Vertical:
    """A controller's corners (a row per quantity, a column per corner: both models, the
    corner's quarter car, the hard limits; one legend, in legend_corner's x1 panel) and a row
    of its body, all rows as tall (a fifth column would truncate the titles and time labels)."""
    rows = len(QUANTITY_TITLES) + 1
    height = plot_height_pt(1.0, rows)
    views = []
    for q, (_, unit, si) in QUANTITY_TITLES.items():
        for corner in corners:
            parts = ["linear", "mujoco", "quarter_car", "limit_0", "limit_1"]
            views.append(rrb.TimeSeriesView(
                origin=f"/{c}/{corner}/{q}", contents=[f"/{c}/{corner}/{q}/{p}" for p in parts],
                name=f"{_CORNER_LABELS[corner]} {_CORNER_QUANTITY_TITLES[q]} [{unit}]",
                axis_y=rrb.ScalarAxis(range=symmetric_range(extents[corner, q] / si,
                                                            plot_height=height),
                                      zoom_lock=False),
                plot_legend=rrb.PlotLegend(corner="RightTop", visible=(
                    corner, q) == (legend_corner, "suspension_deflection_m"))))
    body = [rrb.TimeSeriesView(
        origin=f"/{c}/body/{q}", name=f"{title} [{unit}]",
        axis_y=rrb.ScalarAxis(range=symmetric_range(body_extents[q] / si, plot_height=height),
                              zoom_lock=False),
        plot_legend=rrb.PlotLegend(visible=False))
        for q, (title, unit, si) in _BODY_TITLES.items()]
    return rrb.Vertical(rrb.Grid(*views, grid_columns=len(corners)), rrb.Horizontal(*body),
                        row_shares=[rows - 1, 1], name=c)


def _overview_tab(controllers: list[str], body_extents: dict[str, dict[str, float]]) -> rrb.Grid:
    """Every controller's body (MuJoCo) on the same axes, one colour each."""
    height = plot_height_pt(1.0, 2)
    views = []
    for q, (title, unit, si) in _BODY_TITLES.items():
        overrides = {f"/{c}/body/{q}/mujoco": rr.SeriesLines(
            colors=[CONTROLLER_COLORS[i % len(CONTROLLER_COLORS)]], widths=[OVERVIEW_WIDTH],
            names=[c]) for i, c in enumerate(controllers)}
        extent = max((body_extents[c][q] for c in controllers), default=0.0) / si
        views.append(rrb.TimeSeriesView(
            origin="/", contents=list(overrides), name=f"{title} [{unit}], MuJoCo",
            axis_y=rrb.ScalarAxis(range=symmetric_range(extent, plot_height=height),
                                  zoom_lock=False),
            plot_legend=rrb.PlotLegend(corner="RightTop"), overrides=overrides))
    return rrb.Grid(*views, grid_columns=2, name=OVERVIEW_TAB)


def _blueprint(controllers: list[str], loaded, trajs: dict[str, list],
               quarters: dict[str, dict[str, Trajectory]], lanes: dict[str, float]
               ) -> rrb.Blueprint:
    n = len(controllers)
    # The eye follows the middle lane's car from behind and above: the lanes side by side in
    # the order of the tabs, every car in view and its label clear.
    middle_lane_m = float(np.mean(list(lanes.values()))) if lanes else 0.0
    eye = rrb.EyeControls3D(position=[-5.5, middle_lane_m, 3.0],
                            look_target=[1.5, middle_lane_m, 0.0],
                            eye_up=[0.0, 0.0, 1.0],
                            tracking_entity=f"/world/{controllers[n // 2]}/body" if controllers
                            else None)
    side = rrb.Vertical(rrb.Spatial3DView(origin="/world", name="whole car (MuJoCo) on the road",
                                          eye_controls=eye),
                        rrb.TextDocumentView(origin="/results", name="results"),
                        rrb.TextDocumentView(origin="/scenario", name="scenario"),
                        row_shares=[3, 2, 2])
    body_extents = {}
    for c in controllers:
        floors = _body_floors(loaded, trajs[c])
        body_extents[c] = {q: max(floors[q], _max_abs(_body_quantities(t)[q] for t in trajs[c]
                                                      if t is not None))
                           for q in _BODY_TITLES}
    tabs = [_overview_tab(controllers, body_extents),
            *(_controller_tab(c, loaded.corners,
                              _corner_extents(loaded, trajs[c], quarters.get(c, {})),
                              body_extents[c], _quiet_corner(loaded.corners, trajs[c]))
              for c in controllers)]
    return rrb.Blueprint(rrb.Horizontal(side, rrb.Tabs(*tabs), column_shares=[2, 3]),
                         collapse_panels=True)


def _scenario_markdown(title: str, lines: list[str], versions: dict[str, str]) -> str:
    return "\n".join([f"# {title}", "", *lines, "", "## Versions", "",
                      ", ".join(f"{k} {v}" for k, v in versions.items())])


def _markdown_block(text: str) -> str:
    return "```\n" + text + "\n```"


def _scenario_lines(s, loaded, road_lines: list[str], plots: str) -> list[str]:
    """The scenario text of a whole-car bump or random-road recording: the car and its load,
    the road, the loop, how to read the plots, the warnings."""
    return [f"- {s.car.name} ({s.car.kind} car), load case {s.load_case.name} "
            f"(+{s.load_case.added_mass_kg:g} kg), m_s = {loaded.sprung_mass_kg:.1f} kg",
            *road_lines,
            f"- tau = {s.delay_s * 1e3:g} ms, dt = {s.timestep_s:g} s, struts {s.suspension}, "
            f"effects: {s.effects.describe()}",
            plots, _PANEL_KEY, *[f"- WARNING {w}" for w in s.warnings]]


def _log_texts(rec: rr.RecordingStream, markdown: str, table: str) -> None:
    rec.log("/scenario", rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)
    rec.log("/results", rr.TextDocument(_markdown_block(table), media_type=rr.MediaType.MARKDOWN),
            static=True)


def _draw_lane(rec: rr.RecordingStream, c: str, mujoco, linear, loaded, *,
               speed_m_per_s: float, lane_y_m: float) -> None:
    """Controller c's road and car in 3D in its lane (MuJoCo's run, the linear one if MuJoCo's
    diverged; nothing if both did)."""
    shown = mujoco if mujoco is not None else linear
    if shown is not None:
        _road(rec, f"/world/{c}", shown, loaded, speed_m_per_s=speed_m_per_s, lane_y_m=lane_y_m)
        _car(rec, f"/world/{c}", shown, loaded, speed_m_per_s=speed_m_per_s, lane_y_m=lane_y_m,
             label=c)


def _lanes(controllers: list[str], loaded) -> dict[str, float]:
    """Each controller's lane [m along y]: towards -y, which the camera behind the cars sees
    to the right, so the cars stand left to right in the order of the tabs."""
    width = float(np.max(loaded.corner_y_m) - np.min(loaded.corner_y_m)) if loaded.is_full else 1.4
    return {c: -i * (width + _LANE_GAP_M) for i, c in enumerate(controllers)}


def write_whole_car_bump_recording(result: WholeCarBumpResult, path: str | os.PathLike, *,
                                   versions: dict[str, str]) -> Path:
    """Write a whole-car bump result to `path` (.rrd) atomically; returns the path."""
    s = result.scenario
    loaded = s.car.loaded(s.load_case)
    controllers = [o.controller.name for o in result.outcomes]
    trajs = {o.controller.name: [o.mujoco, o.linear] for o in result.outcomes}
    lanes = _lanes(controllers, loaded)
    quarters = {o.controller.name: {corner: t for (corner, model), t
                                    in o.quarter_trajectories.items() if model == "linear"}
                for o in result.outcomes}
    blueprint = _blueprint(controllers, loaded, trajs, quarters, lanes)
    road = s.road
    markdown = _scenario_markdown("Whole-car bump", _scenario_lines(s, loaded, [
        f"- road: {road.name}, length {road.length_m:g} m, v0 = {road.speed_m_per_s * 3.6:g} "
        f"km/h; rear wheels {s.car.wheelbase_m / road.speed_m_per_s:.3f} s later"],
        _PLOTS + ", the corner's quarter car (linear) a thin green line"),
        versions)

    def log(rec: rr.RecordingStream) -> None:
        _log_texts(rec, markdown, bump_table(result))
        for o in result.outcomes:
            c = o.controller.name
            _corner_series(rec, c, o.mujoco, o.linear, quarters[c], loaded)
            _draw_lane(rec, c, o.mujoco, o.linear, loaded, speed_m_per_s=road.speed_m_per_s,
                       lane_y_m=lanes[c])

    return write_recording(path, blueprint, log)


def write_whole_car_random_recording(result: WholeCarRandomResult, path: str | os.PathLike, *,
                                     versions: dict[str, str]) -> Path:
    """Write a whole-car random-road result (the kept road's trajectories) to `path` (.rrd)
    atomically; returns the path."""
    s = result.scenario
    loaded = s.car.loaded(s.load_case)
    controllers = [c.name for c in s.controllers]
    trajs = {c: [result.trajectories.get((c, "mujoco")), result.trajectories.get((c, "linear"))]
             for c in controllers}
    lanes = _lanes(controllers, loaded)
    blueprint = _blueprint(controllers, loaded, trajs, {}, lanes)
    markdown = _scenario_markdown("Whole-car random roads", _scenario_lines(s, loaded, [
        f"- road class {s.road_class}, v0 = {s.speed_m_per_s * 3.6:g} km/h, coherence "
        f"{s.coherence}, {s.n_roads} roads from seed {s.seed}; drawn: road {s.keep_road}"],
        _PLOTS), versions)

    def log(rec: rr.RecordingStream) -> None:
        _log_texts(rec, markdown, random_table(result))
        for c in controllers:
            mujoco, linear = trajs[c]
            _corner_series(rec, c, mujoco, linear, {}, loaded)
            _draw_lane(rec, c, mujoco, linear, loaded, speed_m_per_s=s.speed_m_per_s,
                       lane_y_m=lanes[c])

    return write_recording(path, blueprint, log)
