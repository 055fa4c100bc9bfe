"""Controllers beyond static gains, on both models: a static gain written as an lti
controller is the static path to 1e-9; an lti controller's exact H-inf at tau = 0 is
python-control's norm of its closed loop; a first-order dynamic controller agrees between
MuJoCo and the linear model; gains for another vehicle are refused, or with the flag run
with a note on every output."""

import json

import control
import numpy as np
import pytest

import designer
import validate
from designer.controllers import LTIController, StateSpace, exact_grid_of, save_controller
from designer.errors import GainsFileError
from designer.model import plant
from designer.reference import hinf, skyhook
from designer.vehicles import PAPER_VEHICLE, load_vehicle
from validate.analysis.paper_tables import QUANTITIES
from validate.cli import main as validate_main


def _as_lti(gains) -> LTIController:
    """Static gains K_i C per vertex as an lti controller with D only (C_y = C)."""
    systems = tuple(StateSpace(np.zeros((0, 0)), np.zeros((0, gains.C.shape[0])),
                               np.zeros((1, 0)), K.reshape(1, -1)) for K in gains.K)
    return LTIController(f"{gains.name}-as-lti", gains.C, systems,
                         vertex_sprung_mass_kg=gains.vertex_sprung_mass_kg)


@pytest.mark.parametrize("feedback, mass_kg, delay_s", [("state", 256.0, 0.05),
                                                        ("output", 340.0, 0.02)])
def test_static_gains_as_an_lti_controller_give_the_static_results(feedback, mass_kg, delay_s):
    gains = designer.paper_gains(feedback)
    # 1 ms steps: the two paths agree to 1e-9 at any step (the delays are whole steps)
    result = validate.bump([gains, _as_lti(gains)], mass_kg=mass_kg, delay_s=delay_s,
                           timestep_s=1e-3)
    static, lti = result.outcomes
    assert lti.controller.kind == "lti"
    for model in ("linear", "mujoco"):
        a, b = getattr(static, model).quantities(), getattr(lti, model).quantities()
        for q in QUANTITIES:
            scale = np.max(np.abs(a[q]))
            assert np.max(np.abs(a[q] - b[q])) <= 1e-9 * scale, (model, q)


def test_static_gains_as_an_lti_file_give_the_static_random_road_results(tmp_path):
    gains = designer.paper_gains("state")
    save_controller(_as_lti(gains), tmp_path / "lti.json")
    result = validate.random_road([gains, tmp_path / "lti.json"], mass_kg=300.0, delay_s=0.01,
                                  n_roads=2)
    for model in ("linear", "mujoco"):
        a = result.case(gains.name, sprung_mass_kg=300.0, delay_s=0.01, model=model)
        b = result.case(f"{gains.name}-as-lti", sprung_mass_kg=300.0, delay_s=0.01, model=model)
        for q, v in a.rms.items():
            np.testing.assert_allclose(b.rms[q], v, rtol=1e-9)


def test_the_exact_hinf_of_an_lti_controller_at_zero_delay_is_python_controls_norm():
    """The reference H-inf controller (4 states, from x1 and x3) on the paper's car: the
    exact grid's tau = 0 column against python-control's norm of the same loop built by its
    own interconnection (lower LFT, u = K y)."""
    spec = hinf(PAPER_VEHICLE)
    # A delay bound of 0: every cell is computed on its own (designer.exact.loop_grid), so the
    # tau = 0 column is the one of the 50 ms grid, at a fifth of its cost.
    grid = exact_grid_of(spec, PAPER_VEHICLE.car, PAPER_VEHICLE.mass_range, 0.0)
    assert grid.delay_s[0] == 0.0
    for i, m in enumerate(grid.sprung_mass_kg):
        p = plant(PAPER_VEHICLE.at_mass(m))
        # Generalised plant: inputs [w, u], outputs [z1 = sprung acceleration, y = C_y x].
        P = control.ss(p.A, np.hstack([p.B1, p.B2]),
                       np.vstack([p.C1, spec.C_y]),
                       np.block([[np.zeros((1, 1)), p.D12], [np.zeros((2, 2))]]))
        s = spec.systems[0]
        K = control.ss(s.A, s.B, s.C, s.D)
        closed = P.lft(K, nu=1, ny=2)
        assert grid.hinf[i, 0] == pytest.approx(control.norm(closed, "inf", tol=1e-10), rel=1e-5)


def _first_order_skyhook(c_n_s_per_m: float = 2500.0, tf_s: float = 0.01) -> LTIController:
    """u = -c / (tf s + 1) * dz_s/dt: a skyhook damper behind a first-order filter."""
    K = control.tf([-c_n_s_per_m], [tf_s, 1.0])
    return designer.lti_from_control(K, name="filtered-skyhook", C_y=[[0.0, 0.0, 1.0, 0.0]],
                                     vehicle=PAPER_VEHICLE)


@pytest.mark.parametrize("delay_s", [0.0, 0.03])
def test_a_first_order_dynamic_controller_agrees_between_mujoco_and_linear(delay_s):
    # On 1 ms steps: the models agree to ~2e-8 there (1e-12 on 0.1 ms), at a tenth of the cost
    result = validate.bump([_first_order_skyhook()], mass_kg=320.0, delay_s=delay_s,
                           timestep_s=1e-3)
    outcome = result.outcomes[0]
    assert outcome.diverged is None and outcome.controller.kind == "lti"
    for q in QUANTITIES:
        assert abs(outcome.comparison.peak_relative_difference[q]) < 5e-3, q
    # ... and it acts: the force is the filtered skyhook's, not zero.
    assert outcome.comparison.mujoco.peaks["actuator_force_n"] > 100.0


def test_a_python_control_system_is_taken_directly_and_written_as_an_lti_file(tmp_path):
    K = control.tf([-2500.0], [0.01, 1.0])
    c = validate.controller(K, name="tf", C_y=[[0.0, 0.0, 1.0, 0.0]])
    save_controller(c.spec, tmp_path / "tf.json")
    data = json.loads((tmp_path / "tf.json").read_text())
    assert data["kind"] == "lti" and data["name"] == "tf" and data["dt_s"] is None
    assert data["vehicle"]["name"] == PAPER_VEHICLE.name
    assert set(data) >= {"C_y", "A", "B", "C", "D"}
    again = validate.controller(tmp_path / "tf.json")
    np.testing.assert_allclose(again.spec.systems[0].A, c.spec.systems[0].A)


@pytest.fixture(scope="module")
def bus_gains(tmp_path_factory):
    """Skyhook gains designed for the bus: a file that records the bus."""
    path = tmp_path_factory.mktemp("foreign") / "bus-skyhook.json"
    save_controller(skyhook(load_vehicle("ctms-bus")), path)
    return path


def test_gains_for_another_vehicle_are_refused_by_the_command_line(bus_gains, capsys):
    assert validate_main(["bump", "--mass", "320", "--gains", str(bus_gains),
                          "--no-recording"]) == 2
    err = capsys.readouterr().err
    assert "designed for vehicle 'ctms-bus'" in err and "--allow-foreign-gains" in err


def test_gains_for_another_vehicle_are_refused_by_the_api(bus_gains):
    with pytest.raises(GainsFileError, match="allow_foreign_gains=True"):
        validate.bump([bus_gains], mass_kg=320.0)
    with pytest.raises(GainsFileError, match="allow_foreign_gains=True"):
        designer.certify(bus_gains)


def test_the_flag_runs_foreign_gains_with_a_note_on_every_output(bus_gains, tmp_path, capsys):
    for command in ("bump", "random"):  # (the note, not the numbers: the bump on 1 ms steps)
        out = tmp_path / f"{command}.json"
        extra = ["--tests", "1"] if command == "random" else ["--timestep-s", "0.001"]
        assert validate_main([command, "--mass", "320", "--gains", str(bus_gains),
                              "--allow-foreign-gains", "--controller", "passive",
                              "--json", str(out), "--no-recording", *extra]) == 0
        table = capsys.readouterr().out
        assert "FOREIGN GAINS" in table, command
        assert "FOREIGN GAINS" in out.read_text(), command
    result = validate.bump([bus_gains], mass_kg=320.0, allow_foreign_gains=True,
                           timestep_s=1e-3)
    assert result.outcomes[0].controller.note.startswith("FOREIGN GAINS")


def test_a_mass_outside_the_range_is_refused_by_the_api_unless_allowed():
    from suite.errors import InputError

    with pytest.raises(InputError, match="mass_kg 500 kg is outside the design range"):
        validate.bump(["passive"], mass_kg=500.0)
    with pytest.warns(UserWarning, match="outside the design range"):
        validate.bump(["passive"], mass_kg=500.0, allow_mass_outside_range=True,
                      timestep_s=1e-3)
