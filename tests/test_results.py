"""The results of validate.bump, validate.random_road and validate.compare as a Python user
works with them: by name as well as by index, time series as numpy arrays named with their
units, .plot() returning matplotlib Figures, to_dataframe() with pandas (optional: without it
an ImportError naming pandas). Real runs at small sizes (a bump at 1 ms, one road, one mass)."""

import math
import sys

import numpy as np
import pytest

import validate
from validate.sim.trajectory import Trajectory

try:
    import pandas
except ImportError:
    pandas = None


@pytest.fixture(scope="module")
def bump():
    return validate.bump(mass_kg=320, timestep_s=1e-3)


@pytest.fixture(scope="module")
def road():
    return validate.random_road(mass_kg=320, n_roads=1)


@pytest.fixture(scope="module")
def leaderboard():
    return validate.compare(["skyhook"], masses_kg=[320], delays_s=[0.0], n_roads=1,
                            bump_timestep_s=1e-3)


def test_bump_by_name_and_by_index(bump):
    assert bump.controllers == ("passive", "state", "output")
    assert bump["state"] is bump[1] is bump.outcomes[1]
    mujoco = bump["state", "mujoco"]
    assert isinstance(mujoco, Trajectory) and mujoco is bump["state"]["MuJoCo"] is bump["state", 1]
    assert bump["state", "linear"] is bump.outcomes[1].linear  # the old attributes still work
    with pytest.raises(KeyError, match="'passive', 'state', 'output'"):
        bump["nope"]
    with pytest.raises(KeyError, match="no model 'rk4'"):
        bump["state", "rk4"]


def test_bump_series_are_arrays_in_the_units_of_their_names(bump):
    series = bump["output"].series("mujoco")
    assert set(series) == {"time_s", "sprung_accel_m_per_s2", "suspension_deflection_m",
                           "tyre_deflection_m", "actuator_force_n", "commanded_force_n", "road_m"}
    assert all(isinstance(v, np.ndarray) and v.shape == series["time_s"].shape
               for v in series.values())
    peaks = bump["output"].comparison.mujoco.peaks
    assert np.max(np.abs(series["suspension_deflection_m"])) == peaks["suspension_deflection_m"]
    assert math.isclose(series["time_s"][1] - series["time_s"][0], 1e-3)
    assert np.max(series["road_m"]) == pytest.approx(0.1)  # the bump's height [m]


def test_bump_plot_is_a_figure_with_units(bump):
    fig = bump.plot()
    assert type(fig).__name__ == "Figure" and len(fig.axes) == 4
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "[m/s$^2$]" in labels[0] and "[m]" in labels[1] and "[N]" in labels[3]
    assert fig.axes[-1].get_xlabel() == "time [s]"
    # every controller on both models, and the travel limit on x1
    assert len(fig.axes[0].get_lines()) == 6
    assert {line.get_label() for line in fig.axes[1].get_lines()} >= {"+/- z_max", "state (MuJoCo)"}
    one = bump.plot(quantities=["sprung_accel_m_per_s2"], controllers=["state"])
    assert len(one.axes) == 1 and len(one.axes[0].get_lines()) == 2
    with pytest.raises(ValueError, match="unknown"):
        bump.plot(quantities=["speed"])


def test_random_road_by_name_and_its_kept_road(road):
    assert road.controllers == ("passive", "state", "output")
    assert road[0] is road.cases[0]
    assert {c.model for c in road["state"]} == {"mujoco", "linear"}
    case = road["state", "mujoco"]
    assert case is road.case("state", sprung_mass_kg=320, delay_s=0.0, model="mujoco")
    assert isinstance(case.rms["sprung_accel_m_per_s2"], np.ndarray)
    assert case.peak_suspension_limit_ratio.shape == (1,) and case.peak_tyre_load_ratio[0] < 1
    kept = road.trajectory("state", "mujoco")
    assert isinstance(kept, Trajectory) and kept.time_s.size == kept.sprung_accel_m_per_s2.size
    with pytest.raises(KeyError, match="no controller 'lqr'"):
        road["lqr"]
    fig = road.plot()
    assert type(fig).__name__ == "Figure" and "Hz" in fig.axes[0].get_xlabel()


def test_compare_by_rank_and_by_name(leaderboard):
    assert leaderboard.controllers == ("skyhook",)
    assert leaderboard[0] is leaderboard["skyhook"] is leaderboard.standing("skyhook")
    with pytest.raises(KeyError):
        leaderboard["paper-state"]
    assert type(leaderboard.plot()).__name__ == "Figure"


@pytest.mark.skipif(pandas is None, reason="pandas is optional and not installed")
def test_to_dataframe_with_pandas(bump, road, leaderboard):
    frame = bump.to_pandas()  # python-control's name, the same table
    assert frame["time_s"].size == bump["state", "mujoco"].time_s.size
    assert np.array_equal(frame["state.mujoco.sprung_accel_m_per_s2"],
                          bump["state", "mujoco"].sprung_accel_m_per_s2)
    rows = road.to_dataframe()
    assert len(rows) == len(road.cases) and "rms_sprung_accel_m_per_s2" in rows
    cells = leaderboard.to_dataframe()
    assert set(cells["model"]) == {"linear", "mujoco"} and (cells["controller"] == "skyhook").all()


def test_to_dataframe_without_pandas_names_it(bump, road, leaderboard, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    for result in (bump, road, leaderboard):
        with pytest.raises(ImportError, match="needs pandas, which is optional"):
            result.to_dataframe()
