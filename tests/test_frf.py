"""`validate frf` (validate.scenarios.frf): the steady-state gain from road velocity to each
performance output, measured on the linear model and MuJoCo, equals designer.exact's
frequency response (linear to 1e-4, MuJoCo to 1e-3), and the sine at the exact H-inf peak
replayed on MuJoCo gives the exact H-inf norm to 1e-3, below the certified gamma1. The
default test runs three frequencies at dt = 2e-4 s (and 1e-4 s); the full sweep is slow.

The whole car on a four-post rig: every corner's gains on both models equal
designer.whole_car_exact's (same tolerances), and on paper-full-car, whose corners decouple,
each corner's quarter car's (the decoupling test); two frequencies at dt = 4e-4 s by
default, the default sweep and the BMW slow."""

import json
import math

import control
import numpy as np
import pytest

import validate.api
from designer.gains import paper_gains
from designer.lmi import certify
from designer.parameters import PAPER_CAR
from designer.vehicles import whole_car_of
from suite.errors import InputError
from suite.files import MANIFEST
from tests.cli_run import refused, run
from validate.errors import ScenarioError
from validate.scenarios.frf import (
    OUTPUTS,
    FrfSweep,
    WholeCarFrfSweep,
    default_frequencies_hz,
    post_weights,
    quarter_car_exact_gains,
    run_frf,
    run_whole_car_frf,
    whole_car_exact_gains,
)
from validate.sim.controllers import select_controllers

MASS_KG, DELAY_S = 256.0, 0.05


def _state():
    return next(c for c in select_controllers("all") if c.name == "state")


@pytest.fixture(scope="module")
def small():
    sweep = FrfSweep((_state(),), PAPER_CAR, MASS_KG, DELAY_S, frequencies_hz=(0.5, 4.0, 25.0),
                     timestep_s=2e-4)
    return run_frf(sweep)


def _check(result):
    (c,) = result.controllers
    for o in OUTPUTS:
        for model, tol in (("linear", 1e-4), ("mujoco", 1e-3)):
            g, e = c.measured[model].gain[o], c.exact[o]
            assert max(abs(g / e - 1)) < tol, (model, o, (g / e - 1).tolist())
    # At dt alone the sampled-data loop departs by O(dt): the extrapolation is what closes it.
    assert c.worst_relative_difference("linear", raw=True) > 10 * c.worst_relative_difference(
        "linear")
    (r,) = result.replays
    assert r.hinf == pytest.approx(11.07, abs=0.01)  # the published state gains, 256 kg, 50 ms
    assert abs(r.measured["mujoco"] / r.hinf - 1) < 1e-3
    assert abs(r.measured["linear"] / r.hinf - 1) < 1e-3
    gamma1 = certify(paper_gains("state")).gamma1
    assert r.measured["mujoco"] < gamma1


def test_small_sweep_ties_the_models_to_the_exact_analysis(small):
    _check(small)
    (c,) = small.controllers
    # Periods are whole steps: 25 Hz at 2e-4 s is 200 steps exactly; settle from the abscissa.
    assert c.frequencies_hz[2] == pytest.approx(25.0)
    assert 1.0 < c.settle_s < 2.0


@pytest.mark.slow
def test_full_sweep_ties_the_models_to_the_exact_analysis():
    sweep = FrfSweep((_state(),), PAPER_CAR, MASS_KG, DELAY_S,
                     frequencies_hz=default_frequencies_hz())
    _check(run_frf(sweep))


def test_cli_writes_figure_and_json(capsys, tmp_path):
    out = tmp_path / "frf"
    code, text, _ = run("validate", ["frf", "--frequencies", "2,9", "--timestep-s", "2e-4",
                                     "--out", str(out)], capsys)
    assert code == 0 and "exact H-inf 11.0699" in text
    doc = json.loads((out / "frf.json").read_text())
    assert doc["vehicle"] == "paper-table-1" and (out / "frf.png").stat().st_size > 0
    listed = text.split("written ")[1].splitlines()[0]  # every file written, each once
    results = [f for f in out.iterdir() if f.name != MANIFEST]
    assert listed.startswith(f"{len(results)} files: ")
    assert all(f.name in listed for f in results), listed
    worst = doc["controllers"][0]["worst_relative_difference"]
    assert worst["linear"]["gain"] < 1e-4 and worst["mujoco"]["gain"] < 1e-3
    assert not math.isnan(doc["hinf_replays"][0]["measured"]["mujoco"])


@pytest.mark.parametrize("args, bad", [(["--frequencies", "0:3:2"], "0:3:2"),
                                       (["--frequencies", "2,x"], "2,x"),
                                       (["--frequencies", "2000"], "2000"),
                                       (["--amplitude-m-per-s", "-1"], "-1"),
                                       (["--delay-ms", "0.05"], "0.05"),
                                       # bounded work and a finite figure, before any run
                                       (["--frequencies", "1:10:1000000000"], "cap of 200"),
                                       (["--frequencies", "1,1"], "repeated"),
                                       (["--amplitude-m-per-s", "1e-300"], "1e-300"),
                                       (["--amplitude-m-per-s", "1e300"], "--amplitude-m-per-s")])
def test_cli_refuses_bad_input(capsys, tmp_path, args, bad):
    refused("validate", ["frf", "--out", str(tmp_path / "x"), *args], capsys, bad)


# -- the whole car: a four-post rig (validate.scenarios.frf.WholeCarFrfSweep) ------------------

FULL_CAR = whole_car_of("paper-full-car")
BMW = whole_car_of("commonroad-bmw-320i")


@pytest.fixture(scope="module")
def full_car():
    """paper-full-car (corners that decouple), empty, heave: two frequencies at dt 4e-4 s,
    through the Python API."""
    return validate.api.frf(["state"], vehicle="paper-full-car", frequencies_hz=[2.0, 11.0],
                            timestep_s=4e-4)


def _check_whole_car(result):
    (c,) = result.controllers
    n_c = len(result.sweep.corners)
    for o in OUTPUTS:
        for model, tol in (("linear", 1e-4), ("mujoco", 1e-3)):
            g, e = c.measured[model].gain[o], c.exact[o]
            assert g.shape == e.shape == (n_c, len(c.frequencies_hz))
            assert np.max(abs(g / e - 1)) < tol, (model, o, (g / e - 1).tolist())
    assert c.worst_relative_difference("linear", raw=True) > 10 * c.worst_relative_difference(
        "linear")
    return c


def test_whole_car_sweep_ties_both_models_to_the_whole_car_exact_analysis(full_car):
    c = _check_whole_car(full_car)
    assert c.corners == FULL_CAR.corners and not full_car.replays
    assert 1.0 < c.settle_s < 3.0
    s = full_car.sweep
    assert s.post == "heave" and s.load_case.name == "empty" and s.delay_s == DELAY_S


def test_decoupled_full_car_has_its_quarter_cars_frequency_response(full_car):
    # paper-full-car decouples exactly into four quarter cars of 320 kg (FACTS): each corner's
    # whole-car gain is its quarter car's (designer.exact of the quarter-car loop), exact and
    # measured on both models.
    (c,) = full_car.controllers
    assert all(s.corner_mass_kg == pytest.approx(320.0) for s in full_car.sweep.schedule)
    assert np.max(abs(c.whole_to_quarter() - 1)) < 1e-9
    assert np.max(abs(c.whole_to_quarter("linear") - 1)) < 1e-4
    assert np.max(abs(c.whole_to_quarter("mujoco") - 1)) < 1e-3


def test_a_coupled_car_departs_from_its_quarter_cars():
    # The BMW (anti-roll bars, pitch inertia not m_s a b): the same comparison finds its
    # corners apart from their quarter cars, so the decoupling test above can fail.
    sweep = WholeCarFrfSweep((_state(),), BMW, BMW.load_case(None), DELAY_S, post="roll",
                             frequencies_hz=(1.5, 11.0), timestep_s=2e-4)
    (c,) = sweep.controllers
    whole = whole_car_exact_gains(sweep.vertex(c), sweep.weights, DELAY_S, (1.5, 11.0))
    quarter = quarter_car_exact_gains(sweep.quarter_loops(c), DELAY_S, (1.5, 11.0))
    assert max(np.max(abs(whole[o] / quarter[o] - 1)) for o in OUTPUTS) > 0.05


def test_post_patterns():
    assert post_weights(FULL_CAR.corners, "heave").tolist() == [1, 1, 1, 1]
    assert post_weights(FULL_CAR.corners, "pitch").tolist() == [1, 1, -1, -1]
    assert post_weights(FULL_CAR.corners, "roll").tolist() == [1, -1, 1, -1]
    assert post_weights(FULL_CAR.corners, "warp").tolist() == [1, -1, -1, 1]
    assert post_weights(("front", "rear"), "pitch").tolist() == [1, -1]
    with pytest.raises(ScenarioError, match="needs a full car"):
        post_weights(("front", "rear"), "warp")


def test_the_api_refuses_what_the_command_refuses():
    with pytest.raises(InputError, match="mass_kg 300"):
        validate.api.frf(vehicle="paper-full-car", mass_kg=300.0)
    with pytest.raises(InputError, match="post applies to a whole car"):
        validate.api.frf(post="pitch")
    with pytest.raises(ScenarioError, match="needs a full car"):
        validate.api.frf(vehicle="paper-half-car", post="roll")


def test_whole_car_takes_static_corner_gains_only():
    tf = validate.api.controller(control.tf([-2500.0], [0.01, 1.0]), name="tf",
                             C_y=[[0.0, 0.0, 1.0, 0.0]])
    with pytest.raises(ScenarioError, match="static corner gains"):
        WholeCarFrfSweep((tf,), FULL_CAR, FULL_CAR.load_case(None), DELAY_S)


def test_cli_whole_car_writes_figure_and_json(capsys, tmp_path):
    out = tmp_path / "frf"
    code, text, _ = run("validate", ["frf", "--vehicle", "paper-half-car", "--post", "pitch",
                                     "--load-case", "driver", "--frequencies", "9",
                                     "--timestep-s", "4e-4", "--out", str(out)], capsys)
    assert code == 0 and "four-post pitch (front +1, rear -1)" in text, text
    doc = json.loads((out / "frf.json").read_text())
    assert doc["vehicle"] == "paper-half-car" and (out / "frf.png").stat().st_size > 0
    assert doc["sweep"]["load_case"] == "driver" and doc["sweep"]["post"] == "pitch"
    (c,) = doc["controllers"]
    assert c["corners"] == ["front", "rear"] and doc["hinf_replays"] == []
    assert c["worst_relative_difference"]["linear"]["gain"] < 1e-4
    assert c["worst_relative_difference"]["mujoco"]["gain"] < 1e-3
    assert len(c["exact"]["sprung_accel_m_per_s2"]) == 2  # one row per corner
    # The driver's load moves the CoM off m_s a b: the corners no longer decouple.
    assert c["whole_to_quarter_car_exact"]["worst_relative_difference"] > 1e-2


@pytest.mark.parametrize("args, bad", [
    (["--vehicle", "paper-full-car", "--mass", "300"], "--mass 300"),
    (["--vehicle", "paper-half-car", "--post", "roll"], "'roll' needs a full car"),
    (["--vehicle", "paper-full-car", "--load-case", "nope"], "'nope'"),
    (["--vehicle", "commonroad-bmw-320i"], "--allow-foreign-gains"),
    (["--vehicle", "paper-full-car", "--frequencies", "1,1"], "repeated"),
    (["--vehicle", "paper-full-car", "--frequencies", "1:10:201"], "cap of 200"),
    (["--vehicle", "paper-full-car", "--amplitude-m-per-s", "2"], "--amplitude-m-per-s"),
    (["--vehicle", "paper-full-car", "--delay-ms", "0.05"], "0.05"),
    (["--post", "pitch"], "--post pitch needs a whole car"),
    (["--load-case", "full"], "--load-case full needs a whole car")])
def test_cli_whole_car_refuses_bad_input(capsys, tmp_path, args, bad):
    refused("validate", ["frf", "--out", str(tmp_path / "x"), *args], capsys, bad)


@pytest.mark.slow
def test_full_sweep_on_the_whole_cars():
    # The default 16 frequencies on the decoupled full car, and the BMW (coupled, rear corners
    # clipped to the design range) rolled at six.
    full = run_whole_car_frf(WholeCarFrfSweep((_state(),), FULL_CAR, FULL_CAR.load_case(None),
                                              DELAY_S))
    _check_whole_car(full)
    assert np.max(abs(full.controllers[0].whole_to_quarter("mujoco") - 1)) < 1e-3
    _check_whole_car(run_whole_car_frf(WholeCarFrfSweep(
        (_state(),), BMW, BMW.load_case(None), DELAY_S, post="roll",
        frequencies_hz=default_frequencies_hz(6))))
