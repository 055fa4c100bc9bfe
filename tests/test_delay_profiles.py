"""Time-varying, jittered and lossy delays in the control history buffer (validate.sim.delay):
the constant profile is today's loop bit for bit, every profile keeps MuJoCo equal to the
linear model with one applied command sequence, the buffer is causal and in order, and what
cannot be represented is refused."""

import json

import numpy as np
import pytest

from designer.gains import paper_gains
from designer.parameters import PAPER_CAR
from mjcf.quarter_car import build_model
from suite.errors import InputError
from suite.files import json_text
from validate.errors import ScenarioError
from validate.scenarios.bump import BumpScenario, run_bump
from validate.scenarios.jitter import JitterSweep, run_jitter
from validate.scenarios.random import RandomScenario, run_random
from validate.sim.batch import rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import ControlLaw, Controller, select_controllers
from validate.sim.delay import DelayProfile, constant_index
from validate.sim.loop import LoopExtensions, LoopTrajectory
from validate.sim.roads import Bump, RandomRoad, sample
from validate.sim.rollout import rollout_linear, rollout_mujoco

DT_S = 1e-3
SERIES = ("state", "sprung_accel_m_per_s2", "actuator_force_n", "commanded_force_n")
# MuJoCo (RK4) against the exact ZOH model: the brief's bar on peaks is 0.5 %; measured
# ~1e-6 relative at 1e-3 s under every profile.
PEAK_AGREEMENT_REL = 5e-3
# The trajectories themselves: RK4's error at 1e-3 s on a bump of 0.1 m (measured ~4e-7 m).
STATE_AGREEMENT_ABS_M = 1e-5
# Batched against single rollouts: the same arithmetic, summation order aside.
BATCH_EQUALS_SINGLE_ABS = 1e-9
# The commands of both models [N]: u = F x with x agreeing to RK4's ~4e-7 m and |F| ~ 1e4.
COMMAND_AGREEMENT_ABS_N = 1e-2
# RMS ratios of MuJoCo and linear on a random road (measured ~3e-7 relative).
RMS_AGREEMENT_REL = 1e-4
PROFILES = (
    DelayProfile.sinusoidal(0.0, 0.08, rate_hz=3.0),
    DelayProfile.sawtooth(0.01, 0.09, rate_hz=4.0),
    DelayProfile.random(0.0, 0.06, hold_probability=0.8, seed=3),
    DelayProfile.random(0.0, 0.04, seed=np.random.default_rng(5), control_period_s=0.005),
    DelayProfile.packet_loss(0.02, loss_probability=0.4, seed=1),
    DelayProfile("sawtooth", min_delay_s=0.0, max_delay_s=0.05, rate_hz=2.0, loss_probability=0.2,
                 seed=7),
)


@pytest.fixture(scope="module")
def setup():
    car = PAPER_CAR.with_sprung_mass(320.0)
    return car, build_model(car, timestep_s=DT_S), sample(Bump(), duration_s=2.0, timestep_s=DT_S)


def _law(name="state", mass=320.0):
    return Controller(name, paper_gains(name)).law(mass, DT_S)


def _same(a, b):
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in SERIES)


@pytest.mark.parametrize("profile", [DelayProfile.constant(0.03),
                                     DelayProfile.packet_loss(0.03, loss_probability=0.0, seed=9)])
def test_constant_profile_is_todays_loop_bit_for_bit_single(setup, profile):
    car, qc, road = setup
    for rollout, plant in ((rollout_linear, car), (rollout_mujoco, qc)):
        today = rollout(plant, _law(), road, delay_steps=30)
        profiled = rollout(plant, _law(), road, delay_steps=30,
                           extensions=LoopExtensions(delay_profile=profile))
        assert type(today) is not LoopTrajectory and isinstance(profiled, LoopTrajectory)
        assert _same(today, profiled)
        assert np.array_equal(profiled.loop.applied_index,
                              constant_index(30, road.time_s.size - 1))


def test_constant_profile_is_todays_loop_bit_for_bit_batched(setup):
    car, qc, road = setup
    roads = [road, sample(RandomRoad.iso_class("C", speed_m_per_s=20.0, seed=1), duration_s=2.0,
                          timestep_s=DT_S).starting_at_zero()]
    d = np.array([30, 10])
    profiles = [DelayProfile.constant(0.03), DelayProfile.packet_loss(0.01, loss_probability=0.0)]
    for batch, plants in ((rollout_linear_batch, [car, car]), (rollout_mujoco_batch, [qc, qc])):
        law = lambda: ControlLaw([Controller("state", paper_gains("state"))] * 2,  # noqa: E731
                                 [320.0, 320.0], timestep_s=DT_S)
        today = batch(plants, law(), roads, delay_steps=d)
        profiled = batch(plants, law(), roads, delay_steps=d,
                         extensions=[LoopExtensions(delay_profile=p) for p in profiles])
        assert today.loop is None and profiled.loop is not None
        for f in ("state", "sprung_accel_m_per_s2", "actuator_force_n", "commanded_force_n"):
            assert np.array_equal(getattr(today, f), getattr(profiled, f)), f


def test_constant_profile_in_the_scenarios_changes_no_number():
    controllers = select_controllers("all")
    # (2 ms steps: bit equality holds at any step; 20 ms is 10 of them)
    common = dict(controllers=controllers, sprung_masses_kg=(320.0,), delays_s=(0.02,), n_roads=1,
                  timestep_s=2e-3)
    plain = run_random(RandomScenario(**common))
    profiled = run_random(RandomScenario(**common,
                                         extensions=LoopExtensions(delay_profile=DelayProfile.constant(0.02))))
    assert profiled.outside_certificate is None
    for a, b in zip(plain.cases, profiled.cases, strict=True):
        for q in a.rms:
            assert np.array_equal(a.rms[q], b.rms[q]), (a.controller, q)
    scenario = BumpScenario(car=PAPER_CAR.with_sprung_mass(256.0), delay_s=0.05, bump=Bump(),
                            timestep_s=1e-4, controllers=controllers,
                            extensions=LoopExtensions(delay_profile=DelayProfile.constant(0.05)))
    assert scenario.is_paper_case and scenario.outside_certificate is None


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.describe())
def test_every_profile_keeps_mujoco_equal_to_linear_with_one_command_sequence(setup, profile):
    car, qc, road = setup
    lin = rollout_linear(car, _law(), road, delay_steps=0, extensions=LoopExtensions(delay_profile=profile))
    mj = rollout_mujoco(qc, _law(), road, delay_steps=0, extensions=LoopExtensions(delay_profile=profile))
    assert np.array_equal(lin.loop.applied_index, mj.loop.applied_index)
    assert np.max(np.abs(lin.state - mj.state)) < STATE_AGREEMENT_ABS_M
    for q, series in lin.quantities().items():
        peak_lin, peak_mj = np.max(np.abs(series)), np.max(np.abs(mj.quantities()[q]))
        assert abs(peak_mj / peak_lin - 1) < PEAK_AGREEMENT_REL, q
    # The applied sequence is the commanded one re-indexed by the buffer, on both models
    # (MuJoCo's own actuator_force shows what it applied).
    index = lin.loop.applied_index
    for tr in (lin, mj):
        expected = np.where(index >= 0, tr.commanded_force_n[np.maximum(index, 0)], 0.0)
        assert np.array_equal(tr.actuator_force_n, expected)
    assert np.max(np.abs(lin.commanded_force_n - mj.commanded_force_n)) < COMMAND_AGREEMENT_ABS_N
    assert not profile.is_constant and profile.outside_certificate


def test_batched_profiles_equal_single_rollouts(setup):
    car, qc, road = setup
    profiles = list(PROFILES[:4]) + [None]
    d = np.array([0, 0, 0, 0, 20])
    n = len(profiles)
    law = ControlLaw([Controller("output", paper_gains("output"))] * n, [320.0] * n, timestep_s=DT_S)
    for batch, single, plant in ((rollout_linear_batch, rollout_linear, car),
                                 (rollout_mujoco_batch, rollout_mujoco, qc)):
        bt = batch([plant] * n, law, [road] * n, delay_steps=d,
                   extensions=[LoopExtensions(delay_profile=p) for p in profiles])
        for i, p in enumerate(profiles):
            one = single(plant, _law("output"), road, delay_steps=int(d[i]),
                         extensions=LoopExtensions(delay_profile=p))
            for f in SERIES:
                assert np.max(np.abs(getattr(bt.trajectory(i), f) - getattr(one, f))) \
                    < BATCH_EQUALS_SINGLE_ABS, (i, f)


@pytest.mark.parametrize("seed", range(5))
def test_the_buffer_is_causal_in_order_and_serves_the_newest_arrival(seed):
    rng = np.random.default_rng(seed)
    lo = int(rng.integers(0, 20))
    profiles = [DelayProfile.random(lo * DT_S, (lo + 30) * DT_S, hold_probability=0.5, seed=seed),
                DelayProfile.sawtooth(lo * DT_S, (lo + 40) * DT_S, rate_hz=7.0),
                DelayProfile.sinusoidal(lo * DT_S, (lo + 25) * DT_S, rate_hz=11.0),
                DelayProfile.packet_loss(lo * DT_S, loss_probability=0.5, seed=seed)]
    n = 600
    for p in profiles:
        index = p.applied_index(n, DT_S)
        k = np.arange(n + 1)
        assert np.all(index <= k) and np.all(np.diff(index) >= 0)
        # newest arrival: brute force over the commands in flight
        d, lost = p.transport_steps(n, DT_S), p.lost(n, DT_S)
        for step in range(0, n + 1, 37):
            arrived = [j for j in range(step + 1) if j + d[j] <= step and not lost[j]]
            assert index[step] == (max(arrived) if arrived else -1)
        assert np.all(d >= lo) and np.all(d <= lo + 40)


def test_a_sawtooth_drop_lets_newer_commands_overtake():
    # 0 -> 10 steps over 100 ms, then back to 0: the commands sent just after the drop arrive
    # at once and overtake those still in flight, which are never applied.
    p = DelayProfile.sawtooth(0.0, 0.01, rate_hz=10.0)
    index = p.applied_index(150, DT_S)
    assert index[100] == 100  # sent at the drop with delay 0: applied at once
    skipped = set(range(101)) - set(index[:101].tolist())
    assert skipped and max(skipped) < 100
    age = np.arange(151) - index
    assert age.max() <= 10 and age[100] == 0


def test_lost_commands_hold_the_last_applied_value(setup):
    car, _, road = setup
    p = DelayProfile.packet_loss(0.005, loss_probability=0.5, seed=2)
    tr = rollout_linear(car, _law(), road, delay_steps=0, extensions=LoopExtensions(delay_profile=p))
    index = tr.loop.applied_index
    held = np.flatnonzero(np.diff(index) == 0) + 1
    assert held.size > 100
    assert np.array_equal(tr.actuator_force_n[held], tr.actuator_force_n[held - 1])
    assert tr.loop.max_applied_delay_s > 0.005


def test_continuous_delays_round_to_the_nearest_step_halves_up():
    # tau(t) = 0.5 ms + 0.5 ms sin(2 pi 10 t) at 1 ms steps: tau/dt = 0.5 +- 0.5 -> 1 at the crest,
    # 0 in the trough, and exactly 0.5 (rounded up to 1) at t = 0.
    p = DelayProfile.sinusoidal(0.0, 0.001, rate_hz=10.0)
    d = p.transport_steps(100, DT_S)
    assert d[0] == 1 and d[25] == 1 and d[75] == 0 and set(d.tolist()) == {0, 1}


@pytest.mark.parametrize("make, message", [
    (lambda: DelayProfile.sawtooth(0.0, 0.0105, rate_hz=1.0).check(DT_S), "0.0105"),
    (lambda: DelayProfile.constant(0.0025).check(DT_S), "0.0025"),
    (lambda: DelayProfile.sinusoidal(0.0, 0.01, rate_hz=600.0).check(DT_S), "600"),
    (lambda: DelayProfile.random(0.0, 0.01, control_period_s=0.0015).check(DT_S), "0.0015"),
    (lambda: DelayProfile.sinusoidal(0.02, 0.01, rate_hz=1.0), "0.02"),
    (lambda: DelayProfile.sinusoidal(0.0, 0.01, rate_hz=-2.0), "-2.0"),
    (lambda: DelayProfile.sawtooth(0.0, float("nan"), rate_hz=1.0), "nan"),
    (lambda: DelayProfile.constant(-0.01), "-0.01"),
    (lambda: DelayProfile.packet_loss(0.01, loss_probability=1.0), "1.0"),
    (lambda: DelayProfile.random(0.0, 0.01, hold_probability=1.5), "1.5"),
    (lambda: DelayProfile.random(0.0, 0.01, seed=-3), "-3"),
    (lambda: DelayProfile("jitter"), "'jitter'"),
    (lambda: BumpScenario(car=PAPER_CAR, delay_s=0.05, bump=Bump(), timestep_s=1e-3,
                          controllers=(),
                          extensions=LoopExtensions(delay_profile=DelayProfile.constant(0.03))), "0.05"),
])
def test_what_cannot_be_represented_is_refused_naming_the_value(make, message):
    with pytest.raises(ScenarioError) as info:
        make()
    assert message in str(info.value)
    assert isinstance(info.value, InputError)


def test_a_jittered_bump_is_labelled_and_reports_the_applied_delay():
    profile = DelayProfile.sawtooth(0.0, 0.05, rate_hz=2.0)
    scenario = BumpScenario(car=PAPER_CAR.with_sprung_mass(320.0), delay_s=0.05, bump=Bump(),
                            timestep_s=DT_S, controllers=select_controllers("all"),
                            extensions=LoopExtensions(delay_profile=profile))
    assert not scenario.is_paper_case and "sawtooth" in scenario.outside_certificate
    result = run_bump(scenario)
    assert result.outside_certificate == scenario.outside_certificate
    for o in result.outcomes:
        assert o.diverged is None
        for report in (o.loop_linear, o.loop_mujoco):
            delay = report.record.applied_delay_s
            assert 0.0 < report.max_applied_delay_s <= 0.05 and delay[0] == 0.0  # sent at tau_min = 0
            assert report.holds_hard_limits == (report.suspension_limit_ratio < 1
                                                and report.tyre_load_ratio < 1)
        if o.controller.is_passive:
            assert o.frozen_time == ()
        else:  # the published gains at 320 kg: delay margins ~150 ms, well above 50 ms
            assert o.frozen_time_stable and o.frozen_time[0].delay_margin_s > 0.1
    assert scenario.extensions.to_json_dict()["delay_profile"]["kind"] == "sawtooth"


def test_the_jitter_sweep_stops_each_series_at_its_first_failure():
    sweep = JitterSweep(controllers=select_controllers("state"), sprung_masses_kg=(256.0,),
                        kinds=("sawtooth",),
                        rates_hz=(2.0,), amplitudes_s=(0.0, 0.1, 0.16, 0.3), n_roads=1)
    result = run_jitter(sweep)
    margin = result.constant_delay_margin_s[("state", 256.0)]
    assert 0.139 < margin < 0.141  # the published state gains at 256 kg (README: 140 ms)
    constant = result.series("state", 256.0, "constant", None)
    assert [p.amplitude_s for p in constant] == [0.0, 0.1, 0.16]  # stops after 160 ms > margin
    failed = result.first_failure("state", 256.0, "constant", None)
    assert failed.amplitude_s == 0.16 and failed.failure in ("unstable", "diverged")
    ok = constant[1].models
    assert ok["mujoco"].failure is None and ok["mujoco"].bump_decay_ratio < 1e-3  # decays 1000x
    assert ok["mujoco"].rms_ratio == pytest.approx(ok["linear"].rms_ratio, rel=RMS_AGREEMENT_REL)
    assert constant[0].models["mujoco"].rms_ratio < 1.0  # the design beats passive at 0 ms
    saw = result.series("state", 256.0, "sawtooth", 2.0)
    assert saw[0].profile.is_constant and not saw[1].profile.is_constant
    assert all(p.models["mujoco"].max_applied_delay_s <= p.profile.upper_delay_s for p in saw)
    doc = json.loads(json_text(result))
    assert doc["outside_certificate"] and len(doc["points"]) == len(result.points)
    assert {f["kind"] for f in doc["first_failures"]} == {"sawtooth", "constant"}


def test_a_jitter_sweep_refuses_what_it_cannot_run():
    with pytest.raises(ScenarioError, match="0.0005"):
        JitterSweep(amplitudes_s=(0.0, 0.0005))  # not whole steps of 1 ms
    with pytest.raises(ScenarioError, match="increasing"):
        JitterSweep(amplitudes_s=(0.02, 0.01))
    with pytest.raises(ScenarioError, match="'wobble'"):
        JitterSweep(kinds=("wobble",))
    with pytest.raises(ScenarioError, match="active controllers"):
        JitterSweep(controllers=select_controllers("passive"))
