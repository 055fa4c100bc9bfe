"""The whole car against physics we can check exactly: the paper-derived cars decouple into
the paper's quarter cars, MuJoCo equals the linear twin where the angles are small and departs
from it as the geometry says, and roll appears exactly when the road is not symmetric."""

from dataclasses import replace

import numpy as np
import pytest

from designer.gains import paper_gains
from designer.vehicles import FULL_CAR_CORNERS, load_whole_car
from validate.analysis.metrics import PAPER_RELATIVE_TOLERANCE, metrics
from validate.analysis.paper_tables import paper_peaks
from validate.scenarios.whole_car import (
    BODY_PEAK_ROUND_OFF,
    MODELS,
    WholeCarBumpScenario,
    WholeCarRandomScenario,
    run_whole_car_bump,
    run_whole_car_random,
)
from validate.sim.controllers import Controller, select_controllers
from validate.sim.roads import Bump, sample
from validate.sim.rollout import rollout_linear
from validate.sim.two_track import SampledTwoTrack, TwoTrackBump, sample_corners
from validate.sim.whole_car import corner_law, linear_model
from validate.sim.whole_car import rollout_linear as rollout_whole_linear

DT_S = 1e-4
# The acceptance tolerance: peaks agree within 0.5 %.
PEAK_AGREEMENT = 0.005
# A decoupled corner IS its quarter car on the linear twin: only float rounding between two
# exact ZOH discretisations of different size (measured 3e-14).
LINEAR_DECOUPLING = 1e-9
# MuJoCo against the linear twin on the paper's bump at 10 % of its height: the geometry left
# out is second order in angles of ~6 mrad, ~1e-5 relative (measured 1.3e-5 corner, 2.1e-5
# body, on 0.1 ms and on 1 ms steps alike: RK4 adds ~1e-9).
SMALL_INPUT_AGREEMENT = 1e-4
# Round-off of a roll that symmetry makes zero (rad).
ROLL_ROUND_OFF_RAD = 1e-12
# A 0.05 m bump on one track of 1.5 m tilts the body by tens of mrad: 1 mrad is plainly roll.
ROLL_EXCITED_RAD = 1e-3
# The same arithmetic in a different order: two exact runs that must coincide [m, m/s].
SAME_ARITHMETIC = 1e-12
# log2 of the growth per doubling of the input: cube = 3 (measured 3.02-3.07 spatial, the next
# order entering at the largest input; 3.000 fixed).
CUBE_SLOPE_TOLERANCE = 0.15
STATE = Controller("state", paper_gains("state"))
PASSIVE = Controller("passive", None)


def _worst_quarter_car_ratio(result, model):
    worst = 0.0
    for o in result.outcomes:
        for cc in o.corners:
            for q, r in cc.peak_ratio[model].items():
                if o.controller.is_passive and q == "actuator_force_n":
                    continue
                worst = max(worst, abs(r - 1.0))
    return worst


@pytest.fixture(scope="module")
def decoupled():
    """The paper's bump across both tracks at 50 ms on the paper-derived half and full cars,
    passive and with the published state gains, every corner run beside its quarter car."""
    out = {}
    for name in ("paper-half-car", "paper-full-car"):
        car = load_whole_car(name)
        out[name] = run_whole_car_bump(WholeCarBumpScenario(
            car=car, road=TwoTrackBump(), delay_s=0.05, timestep_s=DT_S,
            controllers=(PASSIVE, STATE)))
    return out


@pytest.mark.parametrize("name", ["paper-half-car", "paper-full-car"])
def test_dynamic_index_one_decouples_into_the_paper_quarter_cars(decoupled, name):
    """Each corner's peaks equal those of its quarter car (m_s b/(a+b) front, m_s a/(a+b)
    rear; per side on the full car) on the same road, with validate.sim.rollout, on both
    models."""
    result = decoupled[name]
    for o in result.outcomes:
        for cc in o.corners:
            assert cc.quarter_car_params.sprung_mass_kg == 320.0
    assert _worst_quarter_car_ratio(result, "linear") < LINEAR_DECOUPLING
    assert _worst_quarter_car_ratio(result, "mujoco") < PEAK_AGREEMENT
    # ... and MuJoCo's peaks are the linear twin's within the acceptance tolerance.
    for o in result.outcomes:
        for cc in o.corners:
            assert max(abs(v) for v in cc.peak_relative_difference.values()) < PEAK_AGREEMENT


def test_rear_corners_of_the_decoupled_car_run_the_front_response_a_wheelbase_later(decoupled):
    o = decoupled["paper-half-car"].outcomes[1]
    front, rear = o.linear.corner("front"), o.linear.corner("rear")
    d = int(round(2.5 / TwoTrackBump().speed_m_per_s / DT_S))
    np.testing.assert_allclose(rear.state[d:], front.state[:-d], rtol=0, atol=SAME_ARITHMETIC)


def test_the_paper_bump_on_the_decoupled_car_reproduces_table_2():
    """The front corner of the paper half car is the paper's 320 kg car: every printed peak of
    Table 2 (passive; state feedback at 0 and 50 ms), as the quarter car reproduces them."""
    car = load_whole_car("paper-half-car")
    twin = linear_model(car.loaded())
    road = sample_corners(TwoTrackBump(), car.corners, wheelbase_m=car.wheelbase_m,
                          duration_s=3.0, timestep_s=DT_S)
    for controller, delay_s in ((PASSIVE, 0.0), (STATE, 0.0), (STATE, 0.05)):
        t = rollout_whole_linear(twin, corner_law(controller, car.schedule(), timestep_s=DT_S),
                                 road, delay_steps=int(round(delay_s / DT_S)))
        printed = paper_peaks(controller.name, delay_s=delay_s, sprung_mass_kg=320.0,
                              spec_name=controller.spec_name)
        peaks = metrics(t.corner("front"), car.corner_quarter_car("front")).peaks
        for q, value in printed.items():
            if value is not None:
                assert value.agrees(peaks[q], relative_tolerance=PAPER_RELATIVE_TOLERANCE), (q, peaks[q])


@pytest.mark.parametrize("name", ["paper-half-car", "paper-full-car"])
@pytest.mark.parametrize("delay_s", [0.0, 0.05])
def test_mujoco_equals_the_linear_twin_on_a_small_bump(name, delay_s):
    """The paper's bump at 10 % of its height, passive and the published state gains: every
    peak of every corner and of the body within 1e-4 (measured ~1e-5), on 1 ms steps (a tenth
    of the cost of 0.1 ms, the same differences)."""
    car = load_whole_car(name)
    result = run_whole_car_bump(WholeCarBumpScenario(
        car=car, road=TwoTrackBump(height_m=0.01), delay_s=delay_s, timestep_s=1e-3,
        controllers=(PASSIVE, STATE), compare_quarter_car=False))
    for o in result.outcomes:
        assert o.diverged is None
        for cc in o.corners:
            for q, rel in cc.peak_relative_difference.items():
                assert abs(rel) < SMALL_INPUT_AGREEMENT, (o.controller.name, cc.corner, q, rel)
        for q in o.body_linear.peaks:
            lin, mj = o.body_linear.peaks[q], o.body_mujoco.peaks[q]
            assert abs(mj - lin) <= SMALL_INPUT_AGREEMENT * max(lin, BODY_PEAK_ROUND_OFF), (q, lin, mj)


@pytest.mark.parametrize("suspension", ["spatial", "fixed"])
def test_mujoco_departs_from_the_linear_twin_as_the_cube_of_the_input(suspension):
    """Spatial struts follow the geometry (second order in the angles) and the strut tops are
    measured where they are (x sin(theta)): the difference grows as amplitude^3; it is
    reported, never hidden."""
    car = load_whole_car("paper-half-car")
    differences, relative = [], []
    for height in (0.025, 0.05, 0.1):
        result = run_whole_car_bump(WholeCarBumpScenario(
            car=car, road=TwoTrackBump(height_m=height), delay_s=0.0, timestep_s=1e-3,
            controllers=(PASSIVE,), suspension=suspension, compare_quarter_car=False))
        o = result.outcomes[0]
        differences.append(np.max(np.abs(o.mujoco.corner_state[..., 0] - o.linear.corner_state[..., 0])))
        relative.append(max(abs(v) for cc in o.corners for v in cc.peak_relative_difference.values()))
    slopes = np.diff(np.log2(differences))
    np.testing.assert_allclose(slopes, 3.0, atol=CUBE_SLOPE_TOLERANCE)
    assert relative[0] < relative[1] < relative[2] < PEAK_AGREEMENT


def test_a_one_sided_bump_rolls_the_car_and_a_symmetric_one_does_not():
    car = load_whole_car("paper-full-car")
    for side, rolls in (("left", True), ("both", False)):
        result = run_whole_car_bump(WholeCarBumpScenario(
            car=car, road=TwoTrackBump(height_m=0.05, side=side), delay_s=0.0, timestep_s=1e-3,
            controllers=(PASSIVE,), compare_quarter_car=False))
        o = result.outcomes[0]
        for t in (o.linear, o.mujoco):
            roll = np.max(np.abs(t.roll_rad))
            assert (roll > ROLL_EXCITED_RAD) if rolls else (roll < ROLL_ROUND_OFF_RAD), (side, roll)
            assert (o.body_of(t.model).peaks["roll_accel_rad_per_s2"] > ROLL_EXCITED_RAD) == rolls


def test_roll_inertia_m_s_t2_over_4_decouples_a_pure_roll_input():
    """A four-post input, left up and right down at both axles at once (no warp): with
    I_x = m_s (t/2)^2 every corner is its quarter car; 20 % more roll inertia couples them."""
    car = load_whole_car("paper-full-car")
    bump = sample(Bump(height_m=0.01), duration_s=2.0, timestep_s=DT_S)
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    z = sign[:, None] * bump.displacement_m[None, :]
    road = SampledTwoTrack(FULL_CAR_CORNERS, bump.time_s, z, np.diff(z, axis=1) / DT_S,
                           np.zeros_like(z), DT_S)
    quarter = rollout_linear(car.corner_quarter_car("front_left"), np.zeros(4), bump,
                             delay_steps=0)
    for roll_inertia, decouples in ((720.0, True), (864.0, False)):
        twin = linear_model(replace(car, roll_inertia_kg_m2=roll_inertia).loaded())
        t = rollout_whole_linear(twin, corner_law(PASSIVE, car.schedule(), timestep_s=DT_S), road,
                                 delay_steps=0)
        error = np.max(np.abs(t.corner_state[:, 0] - quarter.state))
        assert (error < SAME_ARITHMETIC) == decouples, (roll_inertia, error)


def test_controllers_are_scheduled_per_corner_and_warned_when_clipped():
    car = load_whole_car("paper-full-car")
    scenario = WholeCarBumpScenario(car=car, road=TwoTrackBump(height_m=0.01), delay_s=0.0,
                                    timestep_s=1e-3, controllers=select_controllers("state"),
                                    load_case=car.load_case("full"), compare_quarter_car=False)
    masses = [s.scheduled_mass_kg for s in scenario.schedule]
    assert masses == [374.0, 374.0, 384.0, 384.0]
    assert len(scenario.warnings) == 2 and all("rear" in w for w in scenario.warnings)
    result = run_whole_car_bump(scenario)
    # The law at each corner is K(alpha) at that corner's scheduled mass.
    o = result.outcomes[0]
    x = o.linear.corner_state
    for i, m in enumerate(masses):
        np.testing.assert_allclose(o.linear.commanded_force_n[:, i],
                                   x[:, i] @ paper_gains("state").state_gain_at(m), rtol=0,
                                   atol=SAME_ARITHMETIC)
    assert {cc.corner: cc.schedule.clipped for cc in o.corners} == {
        "front_left": False, "front_right": False, "rear_left": True, "rear_right": True}
    for model in MODELS:
        assert o.body_of(model).peaks["seat_accel_m_per_s2"] > 0


def test_random_roads_run_twice_give_identical_arrays():
    scenario = WholeCarRandomScenario(car=load_whole_car("paper-full-car"), controllers=(STATE,),
                                      delay_s=0.01, n_roads=2, seed=7, timestep_s=2e-3,
                                      load_case=load_whole_car("paper-full-car").load_case("driver"),
                                      compare_quarter_car=False)
    a, b = run_whole_car_random(scenario), run_whole_car_random(scenario)
    for ca, cb in zip(a.cases, b.cases, strict=True):
        for xa, xb in zip(ca.corners, cb.corners, strict=True):
            for q in xa.rms:
                np.testing.assert_array_equal(xa.rms[q], xb.rms[q])
    for key, t in a.trajectories.items():
        np.testing.assert_array_equal(t.corner_state, b.trajectories[key].corner_state)
