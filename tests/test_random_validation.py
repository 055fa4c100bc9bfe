"""Random-road validation: batched rollouts equal the single ones, the Figs. 5/9 claim on both
models, MuJoCo = linear within 1 %, and `validate random` (JSON, determinism, bad input)."""

import json

import numpy as np
import pytest
from support_recording import read_image_entities, read_text_documents

from designer.gains import paper_gains
from designer.parameters import PAPER_CAR
from mjcf.quarter_car import build_model
from suite.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_VERDICT
from validate.cli import main
from validate.present.recording import read_scalar_series
from validate.scenarios.random import RMS_QUANTITIES, RandomScenario, run_random
from validate.sim.batch import rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import select_controllers
from validate.sim.roads import Bump, RandomRoad, SampledRoad, sample
from validate.sim.rollout import rollout_linear, rollout_mujoco

# The batch runs the same arithmetic as the single rollouts (MuJoCo: bit-identical stepping,
# numpy's summation order may differ in the last bit of u = F x): 1e-9 in the units of each
# series is round-off with room, far below any physical difference.
BATCH_EQUALS_SINGLE_ABS = 1e-9
# MuJoCo (RK4, 1e-3 s) and the exact ZOH linear model are the same physics: issue 5 asks for
# agreement within 1 %; measured ~3e-7 on the mean RMS.
MODEL_AGREEMENT_REL = 0.01
MASSES_KG = (256.0, 320.0, 384.0)
DT_S = 1e-3


def _road(seed: int, duration_s: float = 1.5) -> SampledRoad:
    r = sample(RandomRoad.iso_class("C", speed_m_per_s=20.0, seed=seed), duration_s=duration_s,
               timestep_s=DT_S)
    return SampledRoad(r.time_s, r.displacement_m - r.displacement_m[0], r.velocity_m_per_s,
                       DT_S)


def test_batch_equals_single_rollouts():
    """Three masses, three delays, two gain sets and passive, random and bump roads."""
    cars = [PAPER_CAR.with_sprung_mass(m) for m in MASSES_KG]
    models = {c.sprung_mass_kg: build_model(c, timestep_s=DT_S) for c in cars}
    bump = sample(Bump(), duration_s=1.5, timestep_s=DT_S)
    cases = [(cars[0], paper_gains("state").state_gain_at(256.0), _road(1), 0),
             (cars[1], paper_gains("output").state_gain_at(320.0), _road(2), 10),
             (cars[2], paper_gains("state").state_gain_at(384.0), bump, 50),
             (cars[1], np.zeros(4), _road(3), 0)]
    F = np.array([c[1] for c in cases])
    roads = [c[2] for c in cases]
    delays = np.array([c[3] for c in cases])
    mj = rollout_mujoco_batch([models[c[0].sprung_mass_kg] for c in cases], F, roads,
                              delay_steps=delays)
    lin = rollout_linear_batch([c[0] for c in cases], F, roads, delay_steps=delays)
    assert mj.diverged == lin.diverged == (None,) * len(cases)
    for i, (car, gain, road, d) in enumerate(cases):
        single_mj = rollout_mujoco(models[car.sprung_mass_kg], gain, road, delay_steps=d)
        single_lin = rollout_linear(car, gain, road, delay_steps=d)
        for batch, single in ((mj, single_mj), (lin, single_lin)):
            got = batch.trajectory(i)
            for name in ("state", "sprung_accel_m_per_s2", "actuator_force_n",
                         "commanded_force_n", "road_m"):
                np.testing.assert_allclose(getattr(got, name), getattr(single, name), rtol=0,
                                           atol=BATCH_EQUALS_SINGLE_ABS, err_msg=f"{i} {name}")


def test_idle_stages_are_skipped_only_for_models_without_constraints():
    from mjcf.quarter_car import Effects
    from validate.sim.batch import _without_idle_stages

    plain = build_model(PAPER_CAR, timestep_s=DT_S).model
    assert _without_idle_stages(plain).opt.disableflags != 0 and plain.opt.disableflags == 0
    stops = build_model(PAPER_CAR, timestep_s=DT_S, effects=Effects(bump_stops=True)).model
    assert _without_idle_stages(stops) is stops


def test_batch_reports_divergence_per_simulation():
    car = PAPER_CAR
    qc = build_model(car, timestep_s=DT_S)
    unstable = np.array([0.0, 0.0, 5000.0, 0.0])  # positive velocity feedback
    F = np.array([np.zeros(4), unstable])
    roads = [_road(0, 3.0)] * 2
    for out in (rollout_mujoco_batch([qc, qc], F, roads, delay_steps=0),
                rollout_linear_batch([car, car], F, roads, delay_steps=0)):
        assert out.diverged[0] is None
        assert out.diverged[1] is not None and "diverged" in out.diverged[1]


@pytest.fixture(scope="module")
def sweep():
    """Both published gain sets, three masses, delays 0/10/25/50 ms, 2 roads (the RMS over a
    whole road period does not depend on the phases, so more roads change no ratio)."""
    scenario = RandomScenario(controllers=select_controllers("all"), sprung_masses_kg=MASSES_KG,
                              delays_s=(0.0, 0.01, 0.025, 0.05), n_roads=2, seed=3,
                              psd_delays_s=(0.01,))
    return run_random(scenario)


def test_published_gains_beat_passive_at_every_mass_and_delay(sweep):
    """Figs. 5 and 9: the RMS ratio is below 1 for every mass and tau <= 50 ms."""
    assert not sweep.any_diverged
    for controller in ("state", "output"):
        for m in MASSES_KG:
            for d in sweep.scenario.delays_s:
                for model in ("mujoco", "linear"):
                    ratio = sweep.ratio_to_passive(controller, sprung_mass_kg=m, delay_s=d,
                                                   model=model)
                    assert 0.5 < ratio < 1.0, (controller, m, d, model, ratio)


def test_mujoco_and_linear_agree_within_one_percent(sweep):
    for case in sweep.cases:
        if case.model != "mujoco":
            continue
        lin = sweep.case(case.controller, sprung_mass_kg=case.sprung_mass_kg,
                         delay_s=case.delay_s, model="linear")
        for q in RMS_QUANTITIES:
            np.testing.assert_allclose(case.rms[q], lin.rms[q], rtol=MODEL_AGREEMENT_REL)
        if case.psd_freq_hz is not None:
            psd_lin = lin.psd_accel_m2_per_s4_per_hz
            significant = psd_lin > 1e-9 * psd_lin.max()  # above 40 Hz the road has no lines
            np.testing.assert_allclose(case.psd_accel_m2_per_s4_per_hz[significant],
                                       psd_lin[significant], rtol=MODEL_AGREEMENT_REL)


def test_psd_integrates_to_the_mean_square(sweep):
    """Parseval on the one-period periodogram: sum(PSD) df = mean over roads of RMS^2 (exact
    up to round-off, so any window or scaling slip shows)."""
    c = sweep.case("state", sprung_mass_kg=320.0, delay_s=0.01, model="linear")
    df = c.psd_freq_hz[1] - c.psd_freq_hz[0]
    assert df == pytest.approx(0.2)  # v0 / L = 20 m/s / 100 m
    mean_square = np.mean(c.rms["sprung_accel_m_per_s2"] ** 2)
    assert np.sum(c.psd_accel_m2_per_s4_per_hz) * df == pytest.approx(mean_square, rel=1e-9)


def _run_random(tmp_path, name, *extra):
    out = tmp_path / f"{name}.json"
    rec = tmp_path / f"{name}.rrd"
    code = main(["random", "--mass", "320", "--road", "C", "--speed-kmh", "72", "--delay-ms",
                 "10", "--tests", "2", "--json", str(out), "--recording", str(rec), *extra])
    return code, out, rec


def test_validate_random_json_recording_and_determinism(tmp_path, capsys):
    code, out, rec = _run_random(tmp_path, "a", "--seed", "7")
    assert code == EXIT_OK
    doc = json.loads(out.read_text())
    pairs = {(r["controller"], r["model"]) for r in doc["results"]}
    assert pairs == {(c, m) for c in ("passive", "state", "output") for m in ("linear", "mujoco")}
    for r in doc["results"]:
        assert set(r["rms"]) >= {"sprung_accel_m_per_s2", "suspension_deflection_m",
                                 "tyre_deflection_m"}
        if r["controller"] != "passive":
            assert 0 < r["rms_ratio_to_passive"]["sprung_accel_m_per_s2"] < 1
        assert len(r["rms_per_road"]["sprung_accel_m_per_s2"]) == 2
    printed = capsys.readouterr().out
    assert "ratio accel" in printed

    series = read_scalar_series(rec)
    t, v = series["/state/sprung_accel_m_per_s2/mujoco"]
    assert t[-1] == pytest.approx(6.0) and np.all(np.isfinite(v))  # 1 s lead-in + 5 s window
    assert np.max(np.abs(series["/state/suspension_deflection_m/difference"][1])) < 1e-6
    # The recording's results table carries the printed numbers; the PSD is an image.
    state = next(r for r in doc["results"] if r["controller"] == "state" and r["model"] == "mujoco")
    table = read_text_documents(rec)["/results"]
    assert f"| state | mujoco | {state['rms']['sprung_accel_m_per_s2']:.4f} |" in table
    assert f"{state['rms_ratio_to_passive']['sprung_accel_m_per_s2']:.4f}" in table
    assert "/psd" in read_image_entities(rec)

    # The same seed gives the same numbers and series; another seed other roads. (The RMS over
    # a whole road period does not depend on the phases, so compare the road itself.)
    _, again, rec_again = _run_random(tmp_path, "b", "--seed", "7")
    assert json.loads(again.read_text()) == doc
    series_again = read_scalar_series(rec_again)
    for entity in ("/road/z_r", "/state/sprung_accel_m_per_s2/mujoco"):
        np.testing.assert_array_equal(series_again[entity][1], series[entity][1])
    _, _, rec_other = _run_random(tmp_path, "c", "--seed", "8")
    z_other = read_scalar_series(rec_other)["/road/z_r"][1]
    assert np.max(np.abs(z_other - series["/road/z_r"][1])) > 1e-3


@pytest.mark.parametrize(("args", "message"), [
    (["--road", "E"], "unknown road class 'E'"),
    (["--speed-kmh", "0"], "--speed-kmh must be finite and > 0"),
    (["--speed-kmh", "-72"], "--speed-kmh must be finite and > 0"),
    (["--tests", "0"], "--tests must be in [1, 100000], got 0"),
    (["--tests", "-3"], "--tests must be in [1, 100000], got -3"),
    (["--tests", "2.5"], "not an integer"),
    (["--seed", "-1"], "seed must be >= 0"),
    (["--delay-ms", "0.5"], "not a whole number of time steps"),
    (["--json", "/nonexistent-folder/x.json"], "does not exist"),
    (["--recording", "/nonexistent-folder/x.rrd"], "does not exist"),
])
def test_validate_random_bad_input_exits_2_with_one_line(args, message, capsys):
    assert main(["random", "--mass", "320", *args]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_validate_random_reports_unstable_gains_as_diverged(tmp_path, capsys, unstable_state_gains_path):
    path = unstable_state_gains_path
    out = tmp_path / "r.json"
    code = main(["random", "--mass", "320", "--controller", "state", "--gains", str(path),
                 "--tests", "1", "--json", str(out), "--no-recording"])
    assert code == EXIT_VERDICT
    assert "DIVERGED" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["diverged"] is True  # and no NaN or Infinity (MuJoCo's words may say "Nan"):
    json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    state = [r for r in doc["results"] if r["controller"] == "state"]
    assert all(r["diverged"] and r["rms"]["sprung_accel_m_per_s2"] is None for r in state)


def test_cli_default_timestep_is_the_pipelines():
    """Written twice only so that `validate --help` needs no mujoco import; kept equal here."""
    from validate.cli import options
    from validate.scenarios import random

    assert options.RANDOM_TIMESTEP_S == random.DEFAULT_TIMESTEP_S
