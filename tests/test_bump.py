"""Issue 2 acceptance: the paper's bump on both models, against Tables 2 and 4 and each other."""

from dataclasses import replace

import numpy as np
import pytest

from designer.gains import paper_gains
from designer.parameters import PAPER_CAR
from mjcf.quarter_car import build_model
from validate.analysis.paper_tables import QUANTITIES
from validate.scenarios.bump import BumpScenario, run_bump, run_bumps
from validate.sim.controllers import select_controllers
from validate.sim.roads import Bump, sample
from validate.sim.rollout import rollout_linear, rollout_mujoco
from validate.sim.timegrid import delay_steps

DT_S = 1e-4
# Issue 2: passive columns within 0.1 %; active entries within 1 % (or the printed rounding).
PASSIVE_TOLERANCE = 0.001
# MuJoCo vs linear peaks within 0.5 % (issue 2); measured ~1e-9 relative (RK4 at 1e-4 s).
MODEL_AGREEMENT = 0.005


PAPER_CASES = [(256, 0), (320, 0), (384, 0), (256, 50), (320, 50), (384, 50)]


def _scenario(car, delay_ms):
    return BumpScenario(car=car, delay_s=delay_ms * 1e-3, bump=Bump(), timestep_s=DT_S,
                        controllers=select_controllers("all"))


@pytest.fixture(scope="module")
def paper_results():
    """Every table case in one run_bumps: value for value what run_bump gives each alone
    (MuJoCo bit for bit, test_bumps_batched_...), in one batch instead of six."""
    scenarios = [_scenario(PAPER_CAR.with_sprung_mass(m), d) for m, d in PAPER_CASES]
    return dict(zip(PAPER_CASES, run_bumps(scenarios), strict=True))


@pytest.fixture(params=PAPER_CASES, ids=lambda p: f"{p[0]}kg-{p[1]}ms")
def paper_case(request, paper_results):
    return paper_results[request.param]


def test_passive_reproduces_table_2_within_0_1_percent(paper_case):
    passive = paper_case.outcomes[0].comparison
    assert passive.controller == "passive"
    for q in ("sprung_accel_m_per_s2", "suspension_deflection_m", "tyre_deflection_m"):
        printed = passive.paper[q]
        for m in (passive.linear, passive.mujoco):
            assert printed.agrees(m.peaks[q], relative_tolerance=PASSIVE_TOLERANCE), (q, m.peaks[q])


def test_published_gains_reproduce_tables_2_and_4(paper_case):
    for outcome in paper_case.outcomes[1:]:
        c = outcome.comparison
        assert c.paper is not None and set(c.paper) == set(QUANTITIES)
        for model in ("linear", "mujoco"):
            agreement = c.paper_agreement(model)
            assert len(agreement) == 4 and all(agreement.values()), (c.controller, model, agreement)


def test_published_gains_hold_the_hard_limits(paper_case):
    """Active suspensions keep |x1| < z_max and the tyre load below static (eqs. (5), (8));
    the passive one at 384 kg does not (0.0889 m > 0.08 m, Table 2)."""
    passive = paper_case.outcomes[0].comparison
    heavy = paper_case.scenario.car.sprung_mass_kg == 384
    assert passive.mujoco.suspension_limit_ratio > 1.0 if heavy else passive.mujoco.holds_hard_limits
    for outcome in paper_case.outcomes[1:]:
        assert outcome.comparison.linear.holds_hard_limits
        assert outcome.comparison.mujoco.holds_hard_limits


def test_sprung_acceleration_matches_table_2_to_four_digits(paper_case):
    """Beyond the 1 % acceptance: the accelerations reproduce to ~4 digits (FACTS.md)."""
    for outcome in paper_case.outcomes:
        c = outcome.comparison
        p = c.paper["sprung_accel_m_per_s2"]
        assert abs(c.mujoco.peaks["sprung_accel_m_per_s2"] - p.value) < 1.5e-3


def _off_table_car(mass, tyre_damping):
    return replace(PAPER_CAR.with_sprung_mass(mass), tyre_damping_n_s_per_m=tyre_damping)


# (300 kg, 20 ms, c_t = 0) checks what (270 kg, 35 ms, c_t = 0) checks in the default run: slow.
OFF_TABLE_CASES = [(270.0, 35.0, 0.0), (350.0, 10.0, 400.0), (320.0, 50.0, 1500.0)]


@pytest.fixture(scope="module")
def off_table_results():
    """The default off-table cases in one run_bumps (as paper_results)."""
    scenarios = [_scenario(_off_table_car(m, c_t), d) for m, d, c_t in OFF_TABLE_CASES]
    return dict(zip(OFF_TABLE_CASES, run_bumps(scenarios), strict=True))


@pytest.mark.parametrize(("mass", "delay_ms", "tyre_damping"), [
    pytest.param(300.0, 20.0, 0.0, marks=pytest.mark.slow), *OFF_TABLE_CASES])
def test_mujoco_matches_linear_beyond_the_tables(mass, delay_ms, tyre_damping, request):
    case = (mass, delay_ms, tyre_damping)
    result = (request.getfixturevalue("off_table_results")[case] if case in OFF_TABLE_CASES
              else run_bump(_scenario(_off_table_car(mass, tyre_damping), delay_ms)))
    for outcome in result.outcomes:
        c = outcome.comparison
        assert c.paper is None  # not a table case
        for q in QUANTITIES:
            assert abs(c.peak_relative_difference[q]) < MODEL_AGREEMENT, (c.controller, q)
        # The trajectories themselves agree to what RK4 at 1e-4 s explains (~1e-11 m).
        assert c.max_abs_difference["suspension_deflection_m"] < 1e-8
        assert c.max_abs_difference["tyre_deflection_m"] < 1e-8


def test_tyre_damper_sees_the_road_velocity():
    """With c_t > 0 the road velocity enters through B1 = [0 -1 0 c_t/m_u]^T: MuJoCo must agree
    with the linear model, and differ from the c_t = 0 response."""
    road = sample(Bump(), duration_s=1.5, timestep_s=DT_S)
    damped = replace(PAPER_CAR, tyre_damping_n_s_per_m=2000.0)
    F = paper_gains("state").state_gain_at(320.0)
    lin = rollout_linear(damped, F, road, delay_steps=0)
    mj = rollout_mujoco(build_model(damped, timestep_s=DT_S), F, road, delay_steps=0)
    undamped = rollout_linear(PAPER_CAR, F, road, delay_steps=0)
    np.testing.assert_allclose(mj.state, lin.state, atol=1e-9)
    assert np.max(np.abs(undamped.tyre_deflection_m - lin.tyre_deflection_m)) > 1e-4


def test_delay_is_exact_in_what_mujoco_applies():
    """A step in the command reaches MuJoCo's actuator force exactly tau later."""
    delay_s = 0.0237
    steps = delay_steps(delay_s, DT_S)
    assert steps == 237
    road = sample(Bump(), duration_s=0.2, timestep_s=DT_S)
    F = paper_gains("state").state_gain_at(320.0)
    mj = rollout_mujoco(build_model(PAPER_CAR, timestep_s=DT_S), F, road, delay_steps=steps)
    first_command = int(np.flatnonzero(mj.commanded_force_n)[0])
    first_force = int(np.flatnonzero(mj.actuator_force_n)[0])
    assert first_force - first_command == steps
    np.testing.assert_array_equal(mj.actuator_force_n[steps:], mj.commanded_force_n[:-steps])
    np.testing.assert_array_equal(mj.actuator_force_n[:steps], 0.0)


def test_delay_must_be_a_whole_number_of_steps():
    with pytest.raises(ValueError, match="not a whole number"):
        delay_steps(0.00015, 1e-4)
    with pytest.raises(ValueError, match=">= 0"):
        delay_steps(-0.01, 1e-4)


def test_rollouts_are_deterministic():
    road = sample(Bump(), duration_s=0.3, timestep_s=DT_S)
    F = paper_gains("output").state_gain_at(300.0)
    qc = build_model(PAPER_CAR.with_sprung_mass(300.0), timestep_s=DT_S)
    a = rollout_mujoco(qc, F, road, delay_steps=100)
    b = rollout_mujoco(qc, F, road, delay_steps=100)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.sprung_accel_m_per_s2, b.sprung_accel_m_per_s2)


def test_bumps_batched_across_masses_and_delays_equal_their_single_runs():
    """run_bumps puts every scenario's rollouts in one batch per model: each simulation's
    numbers are those of its own scenario run alone, MuJoCo's bit for bit those of the
    single rollout, the linear model's to round-off."""
    dt, controllers = 1e-3, select_controllers("all")
    scenarios = [BumpScenario(car=PAPER_CAR.with_sprung_mass(m), delay_s=d, bump=Bump(),
                              timestep_s=dt, controllers=controllers)
                 for m in (256.0, 384.0) for d in (0.0, 0.02)]
    together = run_bumps(scenarios)
    for scenario, result in zip(scenarios, together, strict=True):
        alone = run_bump(scenario)
        assert result.scenario == scenario
        for a, b in zip(result.outcomes, alone.outcomes, strict=True):
            assert a.controller.name == b.controller.name and a.diverged is None
            for model in ("linear", "mujoco"):
                np.testing.assert_array_equal(getattr(a, model).state, getattr(b, model).state)
    scenario, outcome = scenarios[3], together[3].outcomes[1]  # state feedback, 384 kg, 20 ms
    road = sample(scenario.bump, duration_s=scenario.duration_s, timestep_s=dt)
    F = outcome.controller.law(384.0, dt)
    single = rollout_mujoco(build_model(scenario.car, timestep_s=dt), F, road, delay_steps=20)
    np.testing.assert_array_equal(outcome.mujoco.state, single.state)
    np.testing.assert_array_equal(outcome.mujoco.sprung_accel_m_per_s2,
                                  single.sprung_accel_m_per_s2)
    linear = rollout_linear(scenario.car, F, road, delay_steps=20)
    np.testing.assert_allclose(outcome.linear.state, linear.state, rtol=0, atol=1e-15)
