"""Vehicle files and presets: every preset loads and round-trips, every bad file is one
clear error naming the key (exit 2 on the command line), and a non-paper preset's passive
bump on both models matches an independent integration of eq. (1)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from designer.errors import ParameterError
from designer.vehicles import (
    PAPER_VEHICLE,
    ScenarioDefaults,
    load_vehicle,
    load_whole_car,
    preset_names,
    vehicle_from_toml,
)
from suite.errors import InputError
from validate.cli import main as validate_main

QUARTER_CAR_PRESETS = ("paper-table-1", "matlab-robust-control", "ctms-bus",
                       "quanser-active-suspension")


def test_the_shipped_quarter_car_presets_are_there():
    assert set(QUARTER_CAR_PRESETS) <= set(preset_names())


@pytest.mark.parametrize("name", QUARTER_CAR_PRESETS)
def test_every_preset_loads_with_provenance_and_round_trips(name):
    v = load_vehicle(name)
    assert v.name == name and v.source.strip()
    assert v.mass_range.contains(v.car.sprung_mass_kg)
    again = vehicle_from_toml(v.to_toml(), source="round trip")
    assert again == v and again.digest == v.digest and again.notes == v.notes
    # Every unconfirmed number says why in its notes.
    assert set(v.unconfirmed) <= set(v.notes), set(v.unconfirmed) - set(v.notes)


def test_the_presets_span_very_different_sizes():
    masses = [load_vehicle(n).car.sprung_mass_kg for n in QUARTER_CAR_PRESETS]
    assert max(masses) / min(masses) > 500  # a laboratory rig to a bus


def test_the_paper_preset_is_the_default_and_is_the_paper():
    assert load_vehicle(None) is PAPER_VEHICLE and PAPER_VEHICLE.is_paper
    assert not load_vehicle("ctms-bus").is_paper


GOOD = PAPER_VEHICLE.to_toml()


def _edit(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


BAD_FILES = [
    (_edit("sprung_mass_kg = 320.0", "sprung_mass_g = 320000.0"),
     "unknown key 'sprung_mass_g' (did you mean 'sprung_mass_kg'?)"),
    (_edit("tyre_stiffness_n_per_m = 200000.0\n", ""), "missing key(s) tyre_stiffness_n_per_m"),
    (_edit("delay_bound_s = 0.05\n", ""), "missing key 'delay_bound_s'"),
    (_edit("sprung_mass_kg = 320.0", 'sprung_mass_kg = "320 kg"'), "sprung_mass_kg"),
    (_edit("sprung_mass_kg = 320.0", "sprung_mass_kg = 400.0"),
     "[quarter_car] sprung_mass_kg 400 is outside [design] sprung_mass_range_kg [256, 384]"),
    (_edit("sprung_mass_range_kg = [256.0, 384.0]", "sprung_mass_range_kg = [256.0]"),
     "sprung_mass_range_kg"),
    (_edit("delay_bound_s = 0.05", "delay_bound_s = -0.05"), "delay_bound_s"),
    (_edit("bump_stops = false", 'bump_stops = "no"'), "bump_stops must be true or false"),
    (_edit("random_road_class = \"C\"", "random_road_class = \"E\""), "random_road_class"),
    ("wheelbase_m = 2.5\n" + GOOD, "unknown key 'wheelbase_m'"),
    ("name = 'x'\n[quarter_car\n", "is not TOML"),
    (_edit("[design]", "[desgin]"), "unknown key 'desgin'"),
]


@pytest.mark.parametrize("text, message", BAD_FILES)
def test_a_bad_vehicle_file_is_one_error_naming_the_key(text, message):
    with pytest.raises(InputError) as err:
        vehicle_from_toml(text, source="vehicle file 'v.toml'")
    assert message in str(err.value) and "v.toml" in str(err.value)


@pytest.mark.parametrize("text, message", BAD_FILES[:3])
def test_a_bad_vehicle_file_exits_2_on_every_command(tmp_path, capsys, text, message):
    path = tmp_path / "v.toml"
    path.write_text(text)
    for argv in (["bump", "--mass", "320", "--no-recording"],
                 ["compare", "--out", str(tmp_path / "out")]):
        assert validate_main([*argv, "--vehicle", str(path)]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def test_an_unknown_vehicle_name_lists_the_presets(capsys):
    assert validate_main(["bump", "--mass", "320", "--no-recording", "--vehicle", "no-such"]) == 2
    err = capsys.readouterr().err
    assert "'no-such'" in err and "ctms-bus" in err


def _passive_bump_ivp(car, bump, t_s):
    """Eq. (1) without actuator, integrated by scipy (adaptive RK45, tight tolerances)."""
    ms, mu = car.sprung_mass_kg, car.unsprung_mass_kg
    ks, cs = car.suspension_stiffness_n_per_m, car.suspension_damping_n_s_per_m
    kt, ct = car.tyre_stiffness_n_per_m, car.tyre_damping_n_s_per_m
    w = 2 * math.pi * bump.speed_m_per_s / bump.length_m

    def road(t):
        if 0.0 <= t <= bump.duration_s:
            return 0.5 * bump.height_m * (1 - math.cos(w * t)), 0.5 * bump.height_m * w * math.sin(w * t)
        return 0.0, 0.0

    def f(t, s):
        zs, zu, vs, vu = s
        zr, vr = road(t)
        fs = ks * (zs - zu) + cs * (vs - vu)
        return [vs, vu, -fs / ms, (fs - kt * (zu - zr) - ct * (vu - vr)) / mu]

    sol = solve_ivp(f, (t_s[0], t_s[-1]), [0, 0, 0, 0], t_eval=t_s, rtol=1e-10, atol=1e-12,
                    max_step=bump.duration_s / 200)
    zs, zu, vs, vu = sol.y
    zr = np.array([road(t)[0] for t in t_s])
    accel = np.array([f(t, s)[2] for t, s in zip(t_s, sol.y.T, strict=True)])
    return {"sprung_accel_m_per_s2": accel, "suspension_deflection_m": zs - zu,
            "tyre_deflection_m": zu - zr}


@pytest.mark.parametrize("name", ["ctms-bus", "quanser-active-suspension"])
def test_the_passive_bump_of_a_non_paper_preset_matches_solve_ivp(name):
    import validate

    v = load_vehicle(name)
    result = validate.bump(["passive"], mass_kg=v.car.sprung_mass_kg, vehicle=v)
    outcome = result.outcomes[0]
    bump = result.scenario.bump
    for model in (outcome.linear, outcome.mujoco):
        reference = _passive_bump_ivp(v.car, bump, model.time_s)
        for q, ref in reference.items():
            peak, ref_peak = np.max(np.abs(model.quantities()[q])), np.max(np.abs(ref))
            assert abs(peak / ref_peak - 1) < 1e-3, (name, q, peak, ref_peak)


@pytest.mark.parametrize("prog, argv", [
    ("designer", ["design", "--out", "unused-out"]),
    ("designer", ["bench"]),
    ("validate", ["compare", "--out", "unused-out"]),
    ("validate", ["report", "--out", "unused-out"]),
])
def test_a_whole_car_where_a_quarter_car_is_needed_is_one_clear_line(prog, argv, capsys,
                                                                      tmp_path, monkeypatch):
    from designer.cli import main as designer_main

    monkeypatch.chdir(tmp_path)
    main = designer_main if prog == "designer" else validate_main
    assert main([*argv, "--vehicle", "paper-full-car"]) == 2
    err = capsys.readouterr().err
    assert "'paper-full-car' is a whole car" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "unused-out").exists()


def test_quarter_car_presets_and_whole_car_presets_are_listed_apart():
    from designer.vehicles import whole_car_preset_names

    assert not set(preset_names()) & set(whole_car_preset_names())
    assert {"paper-half-car", "paper-full-car"} <= set(whole_car_preset_names())


@pytest.mark.parametrize("car", [PAPER_VEHICLE, load_whole_car("paper-half-car")],
                         ids=["quarter car", "whole car"])
def test_both_vehicle_types_check_their_extras_alike(car):
    """Vehicle and WholeCar hold the same extras (VehicleExtras) and refuse them alike when
    built in Python, not only when read from a file."""
    with pytest.raises(ParameterError, match=r"^actuator_lag = true needs \[actuator\] lag_s$"):
        replace(car, actuator_lag=True)
    with pytest.raises(ParameterError, match=rf"^vehicle {car.name!r} bump_height_m 1000 m is "
                                             r"outside \[1e-06, 10\] m"):
        replace(car, scenario=ScenarioDefaults(bump_height_m=1e3))
