"""The whole-car entry points of `validate bump` and `validate random` (validate/cli/whole_car.py),
driven through an argparse namespace as the dispatch in validate/cli/bump.py and random.py will
pass it: outputs checked first, files written before the table, the JSON results per corner
and model, the recording, and the inputs refused with one line."""

import json

import numpy as np
import pytest
from support_recording import read_text_documents

import validate.scenarios.whole_car as scenarios
from suite import cli
from suite.errors import EXIT_OK, EXIT_VERDICT, InputError
from validate.cli import bump, random
from validate.cli import whole_car as wc
from validate.present.recording import read_scalar_series
from validate.present.whole_car import bump_table, random_table
from validate.sim.whole_car import BODY_QUANTITIES

PEAK_KEYS = {"sprung_accel_m_per_s2", "suspension_deflection_m", "tyre_deflection_m",
             "actuator_force_n"}
TERMINAL_COLUMNS = 100
# Recorded series end on the last 1 kHz sample of the run.
RECORDING_SAMPLE_S = 1e-3
# A bump on one track rolls the body by tens of mrad (0.05 m over 1.5 m): 1 mrad is roll.
ROLL_EXCITED_RAD = 1e-3
# A driver and one passenger on one side move the paper car's corners by up to 20 % (320 ->
# 365-387 kg) and couple them: RMS within 30 % of the quarter car's, not equal to it.
LOADED_COUPLING = 0.3
# Two products of half-angle sines and cosines: float rounding.
QUATERNION_ROUND_OFF = 1e-15


def _table_width(stdout: str) -> int:
    """The widest line of the table (the lines naming the written files hold the paths)."""
    return max(len(line) for line in stdout.splitlines()
               if not line.startswith(("results written to", "recording written to")))


def _args(command, argv):
    """The namespace of the command's own parser."""
    p = cli.Parser(prog="validate")
    command.add_arguments(p)
    args = p.parse_args(argv)
    args.argv = argv
    return args


def _bump(tmp_path, *extra):
    argv = ["--vehicle", "paper-full-car", "--timestep-s", "1e-3", "--controller", "state",
            "--load-case", "full", "--bump-side", "left", "--delay-ms", "50",
            "--bump-height-m", "0.05", "--json", str(tmp_path / "b.json"),
            "--recording", str(tmp_path / "b.rrd"), *extra]
    return _args(bump, argv)


def test_dispatch_finds_whole_cars_only(tmp_path):
    assert wc.whole_car_from_args(_args(bump, ["--vehicle", "paper-table-1"])) is None
    assert wc.whole_car_from_args(_args(bump, [])) is None
    car = wc.whole_car_from_args(_args(bump, ["--vehicle", "paper-half-car"]))
    assert car.name == "paper-half-car"
    text = (tmp_path / "x.toml")
    from importlib import resources

    text.write_text(resources.files("designer.data.vehicles").joinpath("paper-full-car.toml")
                    .read_text())
    assert wc.whole_car_from_args(_args(bump, ["--vehicle", str(text)])).kind == "full"


def test_bump_writes_json_and_recording_then_prints(tmp_path, capsys):
    args = _bump(tmp_path)
    assert wc.run_bump(args, wc.whole_car_from_args(args)) == EXIT_OK
    out = capsys.readouterr()
    assert "WARNING corner rear_left" in out.out and "warning: corner rear_left" in out.err
    assert _table_width(out.out) <= TERMINAL_COLUMNS
    doc = json.loads((tmp_path / "b.json").read_text())
    assert doc["vehicle"] == "paper-full-car" and doc["load_case"]["name"] == "full"
    assert doc["road"]["side"] == "left" and doc["road"]["rear_delay_s"] == pytest.approx(0.2)
    entries = doc["results"]
    assert {(e["model"], e["corner"]) for e in entries} == {
        (m, c) for m in ("linear", "mujoco") for c in ("front_left", "front_right", "rear_left",
                                                       "rear_right")}
    for e in entries:
        assert e["controller"] == "state" and set(e["peaks"]) == PEAK_KEYS
        assert set(e["body"]["peaks"]) == set(BODY_QUANTITIES)
        assert e["quarter_car"]["peak_ratio"].keys() == PEAK_KEYS
    assert [s["clipped"] for s in doc["scheduling"]] == [False, False, True, True]
    series = read_scalar_series(tmp_path / "b.rrd")
    for corner in ("front_left", "rear_right"):
        for model in ("mujoco", "linear"):
            t, v = series[f"/state/{corner}/suspension_deflection_m/{model}"]
            assert t[-1] == pytest.approx(doc["duration_s"], abs=RECORDING_SAMPLE_S)
    t, roll = series["/state/body/roll_rad/mujoco"]
    assert np.max(np.abs(roll)) > ROLL_EXCITED_RAD
    assert "Whole-car bump" in read_text_documents(tmp_path / "b.rrd")["/scenario"]


def test_outputs_are_checked_before_any_work(tmp_path, monkeypatch):
    def fail(*a, **k):
        raise AssertionError("simulated before checking the outputs")

    monkeypatch.setattr(scenarios, "run_whole_car_bump", fail)
    args = _bump(tmp_path, "--json", str(tmp_path / "missing" / "b.json"))
    with pytest.raises(InputError, match="--json"):
        wc.run_bump(args, wc.whole_car_from_args(args))


@pytest.mark.parametrize("argv, message", [
    (["--vehicle", "paper-half-car", "--bump-side", "left"], "a half car has one track"),
    (["--vehicle", "paper-full-car", "--mass", "320"], "--mass does not apply to a whole car"),
    (["--vehicle", "paper-full-car", "--estimated-mass-kg", "320"], "--estimated-mass-kg"),
    (["--vehicle", "paper-full-car", "--load-case", "elephant"], "--load-case: load case 'elephant'"),
    (["--vehicle", "paper-full-car", "--delay-ms", "0.05"], "--delay-ms"),
    (["--vehicle", "commonroad-bmw-320i", "--controller", "state"], "no published state"),
    (["--vehicle", "commonroad-bmw-320i", "--one-sided-tyre", "--tyre-damping-n-s-per-m", "10"],
     "--one-sided-tyre needs c_t = 0"),
])
def test_bad_input_is_one_line_before_any_work(argv, message):
    args = _args(bump, [*argv, "--no-recording"])
    with pytest.raises(InputError, match=message):
        wc.run_bump(args, wc.whole_car_from_args(args))


def test_published_gains_on_another_car_need_allow_foreign_gains():
    args = _args(bump, ["--vehicle", "commonroad-bmw-320i", "--controller", "state",
                        "--allow-foreign-gains"])
    (controller,) = wc.controllers_from_args(args, wc.whole_car_from_args(args))
    assert controller.note.startswith("FOREIGN GAINS")
    args = _args(bump, ["--vehicle", "paper-full-car"])
    chosen = wc.controllers_from_args(args, wc.whole_car_from_args(args))
    assert [c.name for c in chosen] == ["passive", "state", "output"]
    assert all(c.note is None for c in chosen)


def test_random_roads_per_corner_and_body(tmp_path, capsys):
    args = _args(random, ["--vehicle", "paper-full-car", "--tests", "1", "--timestep-s", "2e-3",
                          "--controller", "passive", "--load-case", "one_side",
                          "--json", str(tmp_path / "r.json"),
                          "--recording", str(tmp_path / "r.rrd")])
    assert wc.run_random(args, wc.whole_car_from_args(args)) == EXIT_OK
    assert _table_width(capsys.readouterr().out) <= TERMINAL_COLUMNS
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["coherence"] == "isotropic" and doc["n_roads"] == 1
    assert {e["corner"] for e in doc["results"]} == {"front_left", "front_right", "rear_left",
                                                     "rear_right"}
    for e in doc["results"]:
        assert set(e["peaks"]) == PEAK_KEYS and set(e["body"]["rms"]) == set(BODY_QUANTITIES)
        # The decoupled paper car with a load is no longer its quarter cars, but close.
        ratio = e["quarter_car"]["rms_ratio"]["sprung_accel_m_per_s2"]
        assert abs(ratio - 1) < LOADED_COUPLING and ratio != 1.0
    assert doc["timings_s"]["whole_car_steps"] > 0
    assert "/passive/rear_left/sprung_accel_m_per_s2/mujoco" in read_scalar_series(tmp_path / "r.rrd")


def test_tables_fit_the_terminal_for_every_preset():
    from designer.vehicles import load_whole_car
    from validate.sim.controllers import select_controllers
    from validate.sim.two_track import TwoTrackBump

    for name in ("paper-half-car", "commonroad-bmw-320i"):
        car = load_whole_car(name)
        result = scenarios.run_whole_car_bump(scenarios.WholeCarBumpScenario(
            car=car, road=TwoTrackBump(height_m=0.02), delay_s=0.0, timestep_s=2e-3,
            controllers=select_controllers("passive"), load_case=car.heaviest_load_case))
        assert max(len(line) for line in bump_table(result).splitlines()) <= TERMINAL_COLUMNS
    random_result = scenarios.run_whole_car_random(scenarios.WholeCarRandomScenario(
        car=load_whole_car("paper-half-car"), controllers=select_controllers("passive"),
        delay_s=0.0, timestep_s=2e-3, compare_quarter_car=False))
    assert max(len(line) for line in random_table(random_result).splitlines()) <= TERMINAL_COLUMNS


def test_a_diverged_rollout_is_a_verdict_not_numbers(tmp_path, unstable_state_gains_path, capsys):
    args = _args(bump, ["--vehicle", "paper-half-car", "--timestep-s", "1e-3", "--controller",
                        "passive", "--gains", str(unstable_state_gains_path), "--no-recording",
                        "--json", str(tmp_path / "d.json")])
    assert wc.run_bump(args, wc.whole_car_from_args(args)) == EXIT_VERDICT
    doc = json.loads((tmp_path / "d.json").read_text())
    assert doc["diverged"] is True
    bad = [e for e in doc["results"] if e["controller"] == "unstable"]
    assert bad and all("diverged" in e and "peaks" not in e for e in bad)
    assert "DIVERGED" in capsys.readouterr().out


def test_the_drawn_body_turns_as_mujocos_chassis():
    import mujoco

    from designer.vehicles import load_whole_car
    from mjcf.whole_car import build_model
    from validate.present.recording_whole_car import body_quaternions_xyzw

    wcm = build_model(load_whole_car("paper-full-car"), timestep_s=1e-3)
    data = mujoco.MjData(wcm.model)
    data.qpos[wcm.pitch_qpos], data.qpos[wcm.roll_qpos] = 0.2, -0.3
    mujoco.mj_kinematics(wcm.model, data)
    w, x, y, z = data.xquat[wcm.model.body("chassis").id]
    np.testing.assert_allclose(body_quaternions_xyzw(np.array([0.2]), np.array([-0.3]))[0],
                               [x, y, z, w], atol=QUATERNION_ROUND_OFF)
