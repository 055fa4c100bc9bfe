"""Issue 6: the hard-limit envelope, the gamma2 guarantee, robustness maps."""

import json
import math

import numpy as np
import pytest
from gfm import check_markdown

from designer.lmi import certify
from designer.parameters import DEFAULT_GAMMA2, PAPER_CAR
from mjcf.quarter_car import Effects, build_model
from suite.errors import EXIT_BAD_INPUT, EXIT_OK
from validate.analysis.events import find_events
from validate.analysis.metrics import metrics
from validate.cli import main
from validate.scenarios.bump import SETTLE_AFTER_BUMP_S
from validate.scenarios.envelope import (
    ENVELOPE_TIMESTEP_S,
    bump_input_energy_norm,
    envelope,
    guaranteed_height_m,
    random_envelope,
)
from validate.sim.controllers import select_controllers
from validate.sim.roads import Bump, kmh_to_m_per_s, sample
from validate.sim.rollout import rollout_mujoco

REALISTIC = Effects(one_sided_tyre=True, bump_stops=True, actuator_force_limit_n=1000.0)


def test_bump_energy_norm_matches_the_sampled_road():
    bump = Bump(height_m=0.07, length_m=6.0, speed_m_per_s=17.0)
    road = sample(bump, duration_s=bump.duration_s + 0.1, timestep_s=1e-5)
    numeric = math.sqrt(np.sum(road.velocity_m_per_s ** 2) * road.timestep_s)
    assert bump_input_energy_norm(bump) == pytest.approx(numeric, rel=1e-6)
    a_g = guaranteed_height_m(15.0, length_m=6.0, speed_m_per_s=17.0)
    assert 15.0 * bump_input_energy_norm(Bump(a_g, 6.0, 17.0)) == pytest.approx(1.0)


@pytest.fixture(scope="module")
def state_controller():
    controller = select_controllers("state")[0]
    cert = certify(controller.gains, gamma2=DEFAULT_GAMMA2)
    assert cert.is_feasible, "the published state gains must be certified at the default gamma2"
    return controller


def _mujoco(controller, mass, bump):
    car = PAPER_CAR.with_sprung_mass(mass)
    road = sample(bump, duration_s=bump.duration_s + SETTLE_AFTER_BUMP_S, timestep_s=ENVELOPE_TIMESTEP_S)
    mj = rollout_mujoco(build_model(car, timestep_s=ENVELOPE_TIMESTEP_S, effects=REALISTIC),
                        controller.state_gain_at(mass), road, delay_steps=50)
    return metrics(mj, car), find_events(mj, car, delay_steps=50, actuator_force_limit_n=1000.0)


@pytest.mark.parametrize("mass", [256.0, 384.0])
def test_a_road_within_the_guarantee_keeps_both_limits_in_mujoco(state_controller, mass):
    v = kmh_to_m_per_s(45.0)
    bump = Bump(height_m=guaranteed_height_m(DEFAULT_GAMMA2, length_m=10.0, speed_m_per_s=v),
                length_m=10.0, speed_m_per_s=v)
    assert DEFAULT_GAMMA2 * bump_input_energy_norm(bump) == pytest.approx(1.0)
    m, events = _mujoco(state_controller, mass, bump)
    assert m.holds_hard_limits and events.none


def test_a_road_beyond_the_guarantee_and_the_limits_breaks_them(state_controller):
    [point] = envelope([state_controller], gamma2=DEFAULT_GAMMA2, masses_kg=(384.0,),
                       speeds_kmh=(45.0,), delay_s=0.05)
    assert point.guarantee_holds and point.mujoco_confirms
    bump = Bump(height_m=1.3 * point.first_limit_height_m, speed_m_per_s=point.speed_m_per_s)
    assert DEFAULT_GAMMA2 * bump_input_energy_norm(bump) > 1.0
    m, events = _mujoco(state_controller, 384.0, bump)
    assert not events.none and (events.bump_stop or events.lift_off)


def test_envelope_points_agree_with_mujoco_and_the_guarantee_is_conservative():
    points = envelope(select_controllers("all"), gamma2=DEFAULT_GAMMA2, masses_kg=(256.0, 384.0),
                      speeds_kmh=(20.0, 100.0))
    assert all(p.mujoco_confirms for p in points)
    active = [p for p in points if p.controller != "passive"]
    assert all(p.guarantee_holds for p in active)
    assert all(p.guaranteed_height_m is None for p in points if p.controller == "passive")


def test_batched_envelopes_equal_one_controller_at_a_time():
    """The envelopes run every controller (and seed) of a speed as one batch per model: each
    point is the one the controller gets alone, value for value, in controller-major order."""
    controllers = select_controllers("all")
    for run, kw in ((envelope, dict(speeds_kmh=(20.0, 100.0))),
                    (random_envelope, dict(speeds_kmh=(72.0,), seeds=(0, 1)))):
        together = run(controllers, gamma2=DEFAULT_GAMMA2, masses_kg=(320.0,), **kw)
        alone = [p for c in controllers
                 for p in run([c], gamma2=DEFAULT_GAMMA2, masses_kg=(320.0,), **kw)]
        assert together == alone, run.__name__


def test_validate_envelope_reduced_writes_figures_and_report(tmp_path, capsys):
    out = tmp_path / "env"
    assert main(["envelope", "--reduced", "--out", str(out)]) == EXIT_OK
    for name in ("envelope.png", "envelope.pdf", "envelope_random.png", "robustness.png",
                 "robustness.pdf", "envelope.md", "envelope.json"):
        assert (out / name).stat().st_size > 0, name
    doc = json.loads((out / "envelope.json").read_text())
    assert doc["gamma2"] == DEFAULT_GAMMA2 and doc["certified"]["state"] is True
    assert {p["controller"] for p in doc["envelope"]} == {"passive", "state", "output"}
    margins = {d["controller"]: d["delay_margin_s"] for d in doc["delay_margin_s"]}
    assert margins["state"] > 0.05  # the design bound is inside the margin
    md = (out / "envelope.md").read_text()
    assert "### Findings" in md
    assert check_markdown(md)["tables"] >= 6  # 3 controllers, random roads, robustness x 2
    assert all(p["mujoco_confirms"] for p in doc["random_envelope"])
    # The terminal gets a summary and the path, not the whole markdown.
    printed = capsys.readouterr().out.splitlines()
    verdict = next(i for i, line in enumerate(printed) if line.startswith("verdict: "))
    assert str(out / "envelope.md") in printed[verdict - 1] and "|" not in "".join(printed)
    text = [line for line in printed if str(out) not in line]
    assert len(printed) <= 12 and max(len(line) for line in text) <= 100, printed


def test_validate_envelope_bad_input(tmp_path, capsys):
    assert main(["envelope", "--gamma2", "-1", "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "--gamma2 must be finite and > 0, got -1.0" in capsys.readouterr().err
    assert main(["envelope", "--delay-ms", "0.5", "--out", str(tmp_path)]) == EXIT_BAD_INPUT
