"""What a person sees in a recording (issue 19 section 2), read back from real .rrd files:
the series colours and widths the legend shows, every controller on the same axes, each
event once and named for the physics that ran, y ranges that hold what they show and that the
viewer labels, a whole car's corner limits, legend and lanes, and a symmetric bump's roll
drawn as the zero it is. Runs at dt = 1 ms (a few seconds of CPU)."""

import math

import numpy as np
import pytest
from support_recording import read_blueprint, read_series_styles, read_text_logs

from designer.vehicles import load_whole_car
from suite.errors import EXIT_OK
from validate.cli import main
from validate.present.recording import (
    FALLBACK_MANTISSA,
    FLOOR_FRACTION,
    LABEL_SPACING_PT,
    MODEL_STYLE,
    OVERVIEW_TAB,
    RANGE_MANTISSAS,
    read_scalar_series,
    symmetric_range,
)

DT = ["--timestep-s", "0.001"]
# A 0.2 m bump takes the paper car's suspension past z_max = 0.08 m (0.1 m reaches 0.58 z_max).
HIGH_BUMP = ["--bump-height-m", "0.2"]
CONTROLLERS = ("passive", "state", "output")
WHOLE_CAR_BUMP_M = 0.1


def _record(tmp_path_factory, name, argv):
    path = tmp_path_factory.mktemp("rec") / f"{name}.rrd"
    assert main([*argv, *DT, "--recording", str(path)]) == EXIT_OK
    return path


@pytest.fixture(scope="module")
def quarter(tmp_path_factory):
    return _record(tmp_path_factory, "quarter", ["bump", "--mass", "256", *HIGH_BUMP])


@pytest.fixture(scope="module")
def with_stops(tmp_path_factory):
    return _record(tmp_path_factory, "stops", ["bump", "--mass", "256", *HIGH_BUMP,
                                               "--bump-stops", "--controller", "state"])


@pytest.fixture(scope="module")
def whole_left(tmp_path_factory):
    return _record(tmp_path_factory, "left", ["bump", "--vehicle", "paper-full-car",
                                              "--bump-side", "left"])


@pytest.fixture(scope="module")
def whole_both(tmp_path_factory):
    return _record(tmp_path_factory, "both", ["bump", "--vehicle", "paper-full-car",
                                              "--controller", "passive",
                                              "--bump-height-m", str(WHOLE_CAR_BUMP_M)])


def _views(blueprint):
    return {k: v for k, v in blueprint.items() if k.startswith("view/")}


def _tabs(blueprint):
    """The tab containers in order (the Tabs container: the one holding the overview)."""
    for item in blueprint.values():
        names = [blueprint.get(c, {}).get("name") for c in item.get("contents", [])]
        if OVERVIEW_TAB in names:
            return names
    raise AssertionError("no tab named " + OVERVIEW_TAB)


def _view(blueprint, origin):
    [view] = [v for v in _views(blueprint).values() if v.get("origin") == origin]
    return view


def test_models_are_drawn_as_their_legend_says_and_apart(quarter):
    styles = read_series_styles(quarter)
    for c in CONTROLLERS:
        lin = styles[f"/{c}/sprung_accel_m_per_s2/linear"]
        mj = styles[f"/{c}/sprung_accel_m_per_s2/mujoco"]
        assert (lin["color"], lin["width"], lin["name"]) == (
            (*MODEL_STYLE["linear"][0], 255), MODEL_STYLE["linear"][1], "linear (wide)")
        assert mj["name"] == "MuJoCo (thin)" and mj["color"][:3] != lin["color"][:3]
        # Opaque: the legend's dot is the colour drawn (a translucent wide line read as brown
        # in the legend and orange in the plot).
        assert lin["color"][3] == mj["color"][3] == 255
        # The viewer draws in path order, linear first: the wide band lies under MuJoCo's line.
        assert lin["width"] > mj["width"] and "linear" < "mujoco"


def test_every_controller_on_the_same_axes_first(quarter):
    blueprint = read_blueprint(quarter)
    assert _tabs(blueprint) == [OVERVIEW_TAB, *CONTROLLERS]
    overview = [v for v in _views(blueprint).values() if v.get("name", "").endswith(", MuJoCo")]
    assert len(overview) == 4
    for view in overview:
        q = view["contents"][0].split("/")[2]
        assert view["contents"][:3] == [f"/{c}/{q}/mujoco" for c in CONTROLLERS]
        assert [view["overrides"][f"/{c}/{q}/mujoco"]["name"] for c in CONTROLLERS] == \
            list(CONTROLLERS)
        assert len({o["color"] for o in view["overrides"].values()}) == 3


def test_each_event_once_and_no_bump_stop_without_bump_stops(quarter):
    logs = read_text_logs(quarter)
    lines = [text for entity, found in logs.items() for _, text in found]
    assert lines and not any("bump-stop" in t for t in lines)
    assert len(lines) == len(set(lines))
    # Both models pass z_max at the same samples: one line each, naming both.
    for c in CONTROLLERS:
        own = [t for _, t in logs[f"/{c}/events/mujoco"]]
        assert own and all(t.startswith("travel limit passed") and
                           t.endswith(f": {c}, MuJoCo and linear") for t in own)
        assert f"/{c}/events/linear" not in logs


def test_bump_stops_name_mujocos_contact_and_the_linear_models_own(with_stops):
    logs = read_text_logs(with_stops)
    assert all(t.startswith("bump-stop contact") and t.endswith("MuJoCo")
               for _, t in logs["/state/events/mujoco"])
    assert all(t.startswith("travel limit passed") and t.endswith(": state, linear")
               for _, t in logs["/state/events/linear"])


def _labelled(bound: float) -> bool:
    """A range the viewer labels beyond 0 in a panel: its mantissa is one of ours."""
    mantissa = bound / 10.0 ** math.floor(math.log10(bound))
    return any(math.isclose(mantissa, m) for m in (*RANGE_MANTISSAS, FALLBACK_MANTISSA / 10))


def test_ranges_hold_what_they_show_and_are_labelled(quarter, whole_left):
    for path in (quarter, whole_left):
        series = read_scalar_series(path)
        styles = read_series_styles(path)
        for view in _views(read_blueprint(path)).values():
            if view.get("kind") != "TimeSeries" or "range" not in view:
                continue
            low, high = view["range"]
            assert low == -high and _labelled(high), view["name"]
            for entity in view["contents"]:
                if entity in series and entity in styles:
                    unit = _unit_size(view["name"])
                    peak = np.max(np.abs(series[entity][1])) / unit
                    assert peak <= high, (view["name"], entity, peak, high)


def _unit_size(name: str) -> float:
    unit = name.split("[")[1].split("]")[0]
    return {"mm": 1e-3, "mrad": 1e-3}.get(unit, 1.0)


def test_symmetric_range_respects_the_viewers_label_spacing():
    assert symmetric_range(0.0) == (-1.2, 1.2)
    assert symmetric_range(5e-17, floor=0.5) == (-0.53, 0.53)  # the floor, not the round-off
    # A tall panel affords +/-6.3 (12.6 grid steps); a small one falls back to +/-12.
    assert symmetric_range(6.0, plot_height=12.6 * LABEL_SPACING_PT + 1) == (-6.3, 6.3)
    assert symmetric_range(6.0, plot_height=100.0) == (-12.0, 12.0)


def test_whole_car_corners_show_limits_quarter_car_and_one_legend(whole_left):
    blueprint = read_blueprint(whole_left)
    series = read_scalar_series(whole_left)
    for c in CONTROLLERS:
        legends = [v["origin"] for v in _views(blueprint).values()
                   if v.get("origin", "").startswith(f"/{c}/") and v.get("legend")]
        # One legend per tab, on the x1 panel of a corner on the flat right track.
        assert len(legends) == 1 and legends[0].endswith("right/suspension_deflection_m")
        for corner in ("front_left", "rear_right"):
            view = _view(blueprint, f"/{c}/{corner}/suspension_deflection_m")
            assert f"/{c}/{corner}/suspension_deflection_m/limit_0" in view["contents"]
            t, z_max = series[f"/{c}/{corner}/suspension_deflection_m/limit_1"]
            assert z_max[0] == pytest.approx(0.08)
    # The green quarter car of the bumped corner is inside its panel (it was clipped).
    view = _view(blueprint, "/passive/front_left/sprung_accel_m_per_s2")
    quarter_peak = np.max(np.abs(series["/passive/front_left/sprung_accel_m_per_s2/quarter_car"][1]))
    assert quarter_peak <= view["range"][1]
    assert _tabs(blueprint) == [OVERVIEW_TAB, *CONTROLLERS]


def test_whole_car_lanes_stand_in_tab_order(whole_left):
    """The camera behind the cars sees -y to its right: the lanes go towards -y in tab order."""
    import rerun as rr

    lanes = {}
    for chunk in rr.chunk.RrdReader(str(whole_left)).store().stream():
        batch = chunk.to_record_batch()
        if chunk.entity_path.endswith("/body") and "Transform3D:translation" in batch.schema.names:
            lanes[chunk.entity_path.split("/")[2]] = batch.column(
                "Transform3D:translation").to_pylist()[0][0][1]
    assert [lanes[c] for c in CONTROLLERS] == sorted(lanes.values(), reverse=True)


def test_a_symmetric_bumps_roll_draws_as_zero(whole_both):
    blueprint = read_blueprint(whole_both)
    roll = _view(blueprint, "/passive/body/roll_rad")
    _, linear = read_scalar_series(whole_both)["/passive/body/roll_rad/linear"]
    assert np.max(np.abs(linear)) < 1e-12  # round-off, as logged
    # The panel's floor: 1 % of the roll a one-sided bump of this height would give (its
    # height over the track), not the round-off blown up to the panel's height.
    loaded = load_whole_car("paper-full-car").loaded()
    floor_rad = FLOOR_FRACTION * WHOLE_CAR_BUMP_M / np.ptp(loaded.corner_y_m)
    assert roll["range"][1] * 1e-3 >= floor_rad


def test_quarter_car_names_stand_in_rows_above_the_cars(quarter):
    """Long controller names collided in 3D: each name floats above its car, neighbours in
    different rows."""
    import rerun as rr

    heights = {}
    for chunk in rr.chunk.RrdReader(str(quarter)).store().stream():
        batch = chunk.to_record_batch()
        if chunk.entity_path.endswith("/label") and "Points3D:labels" in batch.schema.names:
            name = batch.column("Points3D:labels").to_pylist()[0][0]
            heights[name] = batch.column("Points3D:positions").to_pylist()[0][0][2]
    assert set(heights) == set(CONTROLLERS)
    assert len({heights[c] for c in CONTROLLERS}) == 3
