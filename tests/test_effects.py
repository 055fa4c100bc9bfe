"""Issue 6: physics the linear model cannot see, switched on one by one in MuJoCo."""

from dataclasses import replace

import numpy as np
import pytest
from support_recording import read_text_logs

from designer.parameters import PAPER_CAR
from mjcf.errors import ModelError
from mjcf.quarter_car import Effects, build_model
from suite.errors import EXIT_BAD_INPUT
from validate.analysis.events import intervals
from validate.cli import main
from validate.scenarios.bump import BumpScenario, run_bump
from validate.sim.controllers import select_controllers
from validate.sim.roads import Bump, kmh_to_m_per_s

DT_S = 1e-4
# Where what is checked does not depend on the step (bit equality, agreement within 0.5 %, a
# force clipped or lagging), a 1 ms step: a tenth of the cost.
COARSE_DT_S = 1e-3
# Issue 6: with the effects on but not reached, MuJoCo matches the linear model within 0.5 %.
MODEL_AGREEMENT = 0.005
REALISTIC = Effects(one_sided_tyre=True, bump_stops=True)


def _run(mass, *, effects=Effects(), bump=Bump(), delay_s=0.0, estimated=None, controllers="all",
         timestep_s=DT_S):
    return run_bump(BumpScenario(car=PAPER_CAR.with_sprung_mass(mass), delay_s=delay_s, bump=bump,
                                 timestep_s=timestep_s, controllers=select_controllers(controllers),
                                 effects=effects, estimated_mass_kg=estimated))


def test_every_effect_off_equals_the_plain_model():
    plain = _run(320.0, delay_s=0.02, timestep_s=COARSE_DT_S)
    explicit = _run(320.0, delay_s=0.02, effects=Effects(), estimated=320.0,
                    timestep_s=COARSE_DT_S)
    for a, b in zip(plain.outcomes, explicit.outcomes, strict=True):
        np.testing.assert_array_equal(a.mujoco.state, b.mujoco.state)
        np.testing.assert_array_equal(a.linear.state, b.linear.state)
        assert a.events_mujoco.none


@pytest.mark.parametrize("mass", [256.0, 320.0, 384.0])
@pytest.mark.parametrize("delay_s", [0.0, 0.05])
def test_paper_bump_with_one_sided_tyre_and_bump_stops_matches_linear(mass, delay_s):
    """The published gains keep the tyre load below static and |x1| < z_max, so neither
    effect is reached and MuJoCo with them is still the linear model."""
    result = _run(mass, effects=REALISTIC, delay_s=delay_s, controllers="all",
                  timestep_s=COARSE_DT_S)
    for outcome in result.outcomes[1:]:  # the active controllers
        c = outcome.comparison
        assert outcome.events_mujoco.none and outcome.events_linear.none
        for q, rel in c.peak_relative_difference.items():
            assert abs(rel) < MODEL_AGREEMENT, (outcome.controller.name, q, rel)


def test_passive_at_384_kg_hits_the_bump_stop_in_mujoco():
    """Table 2: the passive x1 peak at 384 kg is 0.0889 m > z_max = 0.08 m."""
    outcome = _run(384.0, effects=REALISTIC, controllers="passive").outcomes[0]
    assert outcome.events_linear.bump_stop and outcome.events_mujoco.bump_stop
    assert outcome.comparison.linear.peaks["suspension_deflection_m"] > 0.088
    # The stop holds x1 near z_max (soft constraint: a fraction of a mm past it).
    assert outcome.comparison.mujoco.peaks["suspension_deflection_m"] < 0.081


def test_a_short_fast_bump_lifts_the_wheel_off_and_the_output_says_so(tmp_path, capsys):
    bump = Bump(height_m=0.1, length_m=2.0, speed_m_per_s=kmh_to_m_per_s(72.0))
    outcome = _run(320.0, effects=REALISTIC, bump=bump, controllers="state").outcomes[0]
    assert outcome.comparison.linear.tyre_load_ratio > 1.0  # the linear tyre would pull
    assert outcome.events_mujoco.lift_off
    # Off the road the one-sided tyre exerts nothing, so MuJoCo departs from the linear model.
    assert outcome.comparison.max_abs_difference["tyre_deflection_m"] > 1e-3
    rec = tmp_path / "lift.rrd"
    code = main(["bump", "--mass", "320", "--bump-length-m", "2", "--speed-kmh", "72",
                 "--one-sided-tyre", "--bump-stops", "--controller", "state", "--recording", str(rec)])
    assert code == 0
    out = capsys.readouterr().out
    assert "events, MuJoCo: lift-off: " in out and "lift-off: none" not in out.split("events, MuJoCo")[1]
    # ... and the recording marks it at its start time.
    lines = read_text_logs(rec)["/state/events/mujoco"]
    first_lift = outcome.events_mujoco.lift_off[0]
    assert any(text.startswith("lift-off") and abs(t - first_lift[0]) < 1e-6 for t, text in lines)


def test_force_limit_saturates_the_actuator_and_lag_filters_it():
    bump = Bump(height_m=0.1, length_m=5.0)
    limited = _run(320.0, effects=Effects(actuator_force_limit_n=300.0), bump=bump,
                   controllers="state", timestep_s=COARSE_DT_S).outcomes[0]
    assert np.max(np.abs(limited.mujoco.actuator_force_n)) == pytest.approx(300.0)
    assert limited.events_mujoco.saturation
    lagged = _run(320.0, effects=Effects(actuator_lag_s=0.01), bump=bump,
                  controllers="state", timestep_s=COARSE_DT_S).outcomes[0]
    # A first-order lag: the force trails the command, never overshooting its peak.
    assert np.max(np.abs(lagged.mujoco.actuator_force_n)) < np.max(np.abs(lagged.mujoco.commanded_force_n))
    assert not np.allclose(lagged.mujoco.state, lagged.linear.state, atol=1e-6)


def test_mass_estimate_error_schedules_the_gain_on_the_estimate():
    true_320 = _run(320.0, controllers="state").outcomes[0]
    est_256 = _run(320.0, estimated=256.0, controllers="state").outcomes[0]
    gain_256 = select_controllers("state")[0].state_gain_at(256.0)
    first = int(np.flatnonzero(est_256.mujoco.commanded_force_n)[0])
    x = est_256.mujoco.state[first]
    assert est_256.mujoco.commanded_force_n[first] == pytest.approx(gain_256 @ x)
    assert est_256.comparison.mujoco.peaks != true_320.comparison.mujoco.peaks
    # Both models still see the same (mismatched) loop.
    assert np.max(np.abs(est_256.mujoco.state - est_256.linear.state)) < 1e-8


def test_intervals():
    t = np.arange(8) * 0.1
    found = intervals(np.array([0, 1, 1, 0, 0, 1, 0, 1]), t)
    np.testing.assert_allclose(found, [(0.1, 0.2), (0.5, 0.5), (0.7, 0.7)])
    assert intervals(np.zeros(8), t) == ()


def test_bad_effect_options_exit_2(capsys):
    assert main(["bump", "--mass", "320", "--actuator-force-limit-n", "-1"]) == EXIT_BAD_INPUT
    assert "--actuator-force-limit-n must be finite and > 0, got -1.0" in capsys.readouterr().err
    assert main(["bump", "--mass", "320", "--actuator-lag-ms", "0"]) == EXIT_BAD_INPUT
    assert main(["bump", "--mass", "320", "--one-sided-tyre", "--tyre-damping-n-s-per-m", "100"]) \
        == EXIT_BAD_INPUT
    assert "needs c_t = 0" in capsys.readouterr().err
    assert main(["bump", "--mass", "320", "--estimated-mass-kg", "1000"]) == EXIT_BAD_INPUT


def test_builder_refuses_a_damped_one_sided_tyre():
    with pytest.raises(ModelError, match="c_t = 0"):
        build_model(replace(PAPER_CAR, tyre_damping_n_s_per_m=50.0), timestep_s=DT_S,
                    effects=Effects(one_sided_tyre=True))


def test_validate_random_with_effects_reports_lift_off_per_road(tmp_path, capsys):
    """Class D at 108 km/h lifts a 256 kg car's wheel (validate envelope: the limit is within
    class C); with the one-sided tyre MuJoCo shows it, in the output, JSON and recording."""
    import json

    out, rec = tmp_path / "r.json", tmp_path / "r.rrd"
    code = main(["random", "--mass", "256", "--road", "D", "--speed-kmh", "108", "--tests", "2",
                 "--controller", "state", "--one-sided-tyre", "--bump-stops",
                 "--json", str(out), "--recording", str(rec)])
    assert code == 0
    assert "events, state, mujoco: lift-off on 2" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["effects"]["one_sided_tyre"] is True
    state_mj = next(r for r in doc["results"] if r["controller"] == "state" and r["model"] == "mujoco")
    assert state_mj["events"]["roads_with"]["lift_off"] == 2
    first = state_mj["events"]["per_road"][0]["lift_off"][0]
    lines = read_text_logs(rec)["/state/events/mujoco"]
    assert any(text.startswith("lift-off") and abs(t - first[0]) < 1e-6 for t, text in lines)


def test_validate_random_effects_off_change_nothing(tmp_path):
    import json

    plain, flagged = tmp_path / "a.json", tmp_path / "b.json"
    common = ["random", "--mass", "320", "--tests", "1", "--controller", "state", "--no-recording"]
    assert main([*common, "--json", str(plain)]) == 0
    assert main([*common, "--estimated-mass-kg", "320", "--json", str(flagged)]) == 0
    a, b = json.loads(plain.read_text()), json.loads(flagged.read_text())
    assert [r["rms"] for r in a["results"]] == [r["rms"] for r in b["results"]]
    assert all(r["events"]["roads_with"] == {"lift_off": 0, "bump_stop": 0, "saturation": 0}
               for r in a["results"])
