"""Every entry point runs the controllers it is asked for on any vehicle, or refuses in one
line before any work, from one scenario factory shared by the command line and the API.

The vehicle off the paper's path is a light SUV corner written here (400-520 kg, a 40 ms
delay bound); the whole car is CommonRoad's BMW (its corners are not the paper's) and the
paper's half and full car. Sizes are small (a 1 ms bump, one short random road)."""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from cli_run import one_line_error, run

import validate
from designer.controllers import save_controller as save_gains
from designer.gains import paper_gains
from suite.errors import EXIT_OK, InputError
from validate.analysis.comfort import WK, comfort_metrics
from validate.cli import main as validate_main
from validate.errors import ScenarioError
from validate.scenarios.whole_car import WholeCarBumpResult, WholeCarRandomResult

PRESETS = Path(__file__).resolve().parents[1] / "designer" / "data" / "vehicles"
FAST_BUMP = ["--timestep-s", "1e-3", "--no-recording"]
FAST_RANDOM = ["--tests", "1", "--timestep-s", "2e-3", "--speed-kmh", "144", "--no-recording"]


@pytest.fixture(scope="module")
def suv(tmp_path_factory) -> Path:
    """A quarter car that is not the paper's: another mass range and delay bound."""
    text = (PRESETS / "paper-table-1.toml").read_text()
    for key, value in (("name", '"light-suv-corner"'), ("sprung_mass_kg", "460.0"),
                       ("unsprung_mass_kg", "50.0"), ("suspension_stiffness_n_per_m", "26000.0"),
                       ("sprung_mass_range_kg", "[400.0, 520.0]"), ("delay_bound_s", "0.04")):
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    path = tmp_path_factory.mktemp("suv") / "suv.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def suv_gains(tmp_path_factory) -> Path:
    """Hand-written state gains spanning the SUV's range (they record no vehicle)."""
    g = paper_gains("state")
    path = tmp_path_factory.mktemp("suv-gains") / "suv-state.json"
    save_gains(replace(g, name="suv-state", vertex_sprung_mass_kg=(520.0, 400.0), extra={}), path)
    return path


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def _controllers_of(doc: dict) -> list[str]:
    return list(dict.fromkeys(e["controller"] for e in doc["results"]))


# -- 1. a requested controller runs, or the command refuses in one line -----------------------

@pytest.mark.parametrize("command", ["bump", "random"])
@pytest.mark.parametrize("selection", ["state", "output", "all"])
def test_published_gains_on_another_vehicle_are_refused_naming_the_flag(suv, capsys, command,
                                                                       selection):
    code, out, err = run("validate", [command, "--vehicle", str(suv), "--mass", "460",
                                      "--controller", selection, "--no-recording"], capsys)
    line = one_line_error(code, err, "--allow-foreign-gains", "--controller-file FILE", "light-suv-corner",
                          f"--controller {selection}")
    assert out == "" and "no published" in line


def test_the_flag_runs_the_published_gains_with_their_note(suv, tmp_path, capsys):
    out = tmp_path / "b.json"
    code, printed, err = run("validate", ["bump", "--vehicle", str(suv), "--mass", "460",
                                          "--allow-foreign-gains", "--json", str(out),
                                          *FAST_BUMP], capsys)
    assert code == EXIT_OK, err
    doc = _json(out)
    assert _controllers_of(doc) == ["passive", "state", "output"]  # the default is then all
    for e in doc["results"]:
        assert (e["note"] or "").startswith("FOREIGN GAINS") == (e["controller"] != "passive")
        assert np.isfinite(e["peaks"]["sprung_accel_m_per_s2"])
    assert printed.count("FOREIGN GAINS") == 2
    # one controller alone
    code, printed, err = run("validate", ["bump", "--vehicle", str(suv), "--mass", "460",
                                          "--allow-foreign-gains", "--controller", "output",
                                          "--json", str(out), *FAST_BUMP], capsys)
    assert code == EXIT_OK and _controllers_of(_json(out)) == ["output"], err


def test_the_default_on_another_vehicle_is_passive_and_says_so_once(suv, suv_gains, tmp_path,
                                                                     capsys):
    out = tmp_path / "b.json"
    code, _, err = run("validate", ["bump", "--vehicle", str(suv), "--mass", "460",
                                    "--json", str(out), *FAST_BUMP], capsys)
    assert code == EXIT_OK and _controllers_of(_json(out)) == ["passive"]
    assert err.count("passive suspension only") == 1 and "--allow-foreign-gains" in err
    # with a file the user chose: quiet, and the file runs
    code, _, err = run("validate", ["bump", "--vehicle", str(suv), "--mass", "460", "--gains",
                                    str(suv_gains), "--json", str(out), *FAST_BUMP], capsys)
    assert code == EXIT_OK and _controllers_of(_json(out)) == ["passive", "suv-state"]
    assert "passive suspension only" not in err
    # the file takes the state role, so `--controller state` needs no flag
    code, _, err = run("validate", ["bump", "--vehicle", str(suv), "--mass", "460", "--gains",
                                    str(suv_gains), "--controller", "state", "--json", str(out),
                                    *FAST_BUMP], capsys)
    assert code == EXIT_OK and _controllers_of(_json(out)) == ["suv-state"], err


def test_the_readme_example_runs_the_papers_gains_on_another_quarter_car(suv, tmp_path, capsys):
    out = tmp_path / "r.json"
    code, printed, err = run("validate", ["random", "--vehicle", str(suv), "--mass", "460",
                                          "--allow-foreign-gains", "--json", str(out),
                                          *FAST_RANDOM], capsys)
    assert code == EXIT_OK, err
    doc = _json(out)
    assert _controllers_of(doc) == ["passive", "state", "output"]
    ratios = [e["rms_ratio_to_passive"]["sprung_accel_m_per_s2"] for e in doc["results"]
              if e["controller"] != "passive"]
    assert len(ratios) == 4 and all(np.isfinite(r) and r > 0 for r in ratios)


def test_the_api_runs_or_refuses_the_published_gains_as_the_command_line(suv):
    with pytest.raises(InputError, match="allow_foreign_gains=True") as refused:
        validate.bump(["state"], vehicle=suv, mass_kg=460.0, timestep_s=1e-3)
    assert "light-suv-corner" in str(refused.value)
    result = validate.bump(["state"], vehicle=suv, mass_kg=460.0, timestep_s=1e-3,
                           allow_foreign_gains=True)
    (outcome,) = result.outcomes
    assert outcome.controller.note.startswith("FOREIGN GAINS")
    several = validate.bump(["passive", "state", "output"], vehicle=suv, mass_kg=460.0,
                            timestep_s=1e-3, allow_foreign_gains=True)
    assert [o.controller.name for o in several.outcomes] == ["passive", "state", "output"]
    # the same state run alone and beside others: the same numbers
    assert (several.outcomes[1].comparison.mujoco.peaks
            == outcome.comparison.mujoco.peaks)
    default = validate.bump(vehicle=suv, mass_kg=460.0, timestep_s=1e-3)
    assert [o.controller.name for o in default.outcomes] == ["passive"]


# -- 2. one factory: the same scenario and the same refusals from both doors ------------------

def test_the_command_line_and_the_api_build_the_same_scenario(suv, capsys):
    import validate.cli.bump as cli_bump
    import validate.cli.random as cli_random
    from suite import cli
    from validate.scenarios.bump import bump_scenario
    from validate.scenarios.random import random_road_scenario
    from validate.sim.roads import kmh_to_m_per_s

    def parse(command, argv):
        p = cli.Parser(prog="validate")
        command.add_arguments(p)
        return p.parse_args(argv)

    argv = ["--vehicle", str(suv), "--mass", "430", "--delay-ms", "20", "--speed-kmh", "36",
            "--tyre-damping-n-s-per-m", "50", "--timestep-s", "1e-3", "--controller", "passive"]
    from_cli = cli_bump.scenario_from_args(parse(cli_bump, argv))
    from_api = bump_scenario(validate.load_vehicle(suv), from_cli.controllers, mass_kg=430.0,
                             delay_s=0.02, speed_m_per_s=kmh_to_m_per_s(36.0),
                             tyre_damping_n_s_per_m=50.0, timestep_s=1e-3)
    assert from_cli == from_api and from_cli.delay_steps == 20
    from_cli = cli_random.scenario_from_args(parse(cli_random, [*argv, "--tests", "2"]))
    from_api = random_road_scenario(validate.load_vehicle(suv), from_cli.controllers,
                                    mass_kg=430.0, delay_s=0.02, n_roads=2,
                                    speed_m_per_s=kmh_to_m_per_s(36.0),
                                    tyre_damping_n_s_per_m=50.0, timestep_s=1e-3)
    assert from_cli == from_api


@pytest.mark.parametrize("option, keyword, message_cli, message_api, error", [
    (["--delay-ms", "3.5"], dict(delay_s=0.0035),
     "--delay-ms 3.5 is not a whole number of time steps of 0.001 s",
     "delay_s 0.0035 is not a whole number of time steps of 0.001 s", ScenarioError),
    (["--mass", "600"], dict(mass_kg=600.0),
     "--mass 600 kg is outside the design range 400-520 kg",
     "mass_kg 600 kg is outside the design range 400-520 kg", InputError),
    (["--tyre-damping-n-s-per-m", "-1"], dict(tyre_damping_n_s_per_m=-1.0),
     "--tyre-damping-n-s-per-m must be finite and >= 0",
     "tyre_damping_n_s_per_m must be finite and >= 0", InputError),
    (["--speed-kmh", "1e300"], dict(speed_m_per_s=1e300 / 3.6),
     "--speed-kmh 1e+300 km/h is outside", "speed_m_per_s", InputError),
])
def test_both_doors_refuse_the_same_values_in_their_own_words(suv, capsys, option, keyword,
                                                             message_cli, message_api, error):
    from validate.scenarios.bump import bump_scenario

    argv = ["bump", "--vehicle", str(suv), "--mass", "460", "--controller", "passive",
            "--timestep-s", "1e-3", "--no-recording", *option]
    code, _, err = run("validate", argv, capsys)
    one_line_error(code, err, message_cli)
    kwargs = {"mass_kg": 460.0, "timestep_s": 1e-3, **keyword}
    with pytest.raises(error, match=re.escape(message_api)):
        bump_scenario(validate.load_vehicle(suv), (), **kwargs)


# -- 3. the API runs the whole car, through the same factory ----------------------------------

def test_the_api_runs_the_whole_car_bump_as_the_command_line(tmp_path, capsys):
    out = tmp_path / "w.json"
    argv = ["bump", "--vehicle", "commonroad-bmw-320i", "--allow-foreign-gains", "--controller",
            "state", "--load-case", "driver", "--bump-side", "left", "--bump-height-m", "0.02",
            "--timestep-s", "2e-3", "--json", str(out), "--no-recording"]
    code, printed, err = run("validate", argv, capsys)
    assert code == EXIT_OK, err
    assert "clipped" in err  # the rear corners lie below the range: scheduled at its end
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = validate.bump(["passive", "state"], vehicle="commonroad-bmw-320i",
                               allow_foreign_gains=True, load_case="driver", bump_side="left",
                               road=validate.Bump(height_m=0.02), timestep_s=2e-3)
    assert isinstance(result, WholeCarBumpResult)
    assert any("clipped" in str(w.message) for w in caught)
    assert [o.controller.name for o in result.outcomes] == ["passive", "state"]
    state = result.outcomes[1]
    assert state.controller.note.startswith("FOREIGN GAINS")
    doc = _json(out)
    cli_peaks = {e["corner"]: e["peaks"]["sprung_accel_m_per_s2"] for e in doc["results"]
                 if e["controller"] == "state" and e["model"] == "mujoco"}
    api_peaks = {c.corner: c.metrics_of("mujoco").peaks["sprung_accel_m_per_s2"]
                 for c in state.corners}
    assert cli_peaks == api_peaks and len(api_peaks) == 4
    with pytest.raises(InputError, match="allow_foreign_gains=True"):
        validate.bump(["state"], vehicle="commonroad-bmw-320i", timestep_s=2e-3)
    with pytest.raises(InputError, match="mass_kg does not apply to a whole car"):
        validate.bump(["passive"], vehicle="paper-full-car", mass_kg=320.0)
    with pytest.raises(InputError, match="bump_side"):
        validate.bump(["passive"], vehicle="paper-half-car", bump_side="left")
    with pytest.raises(InputError, match="load_case"):
        validate.bump(["passive"], vehicle="paper-full-car", load_case="elephant")


def test_the_api_runs_the_half_car_on_random_roads():
    result = validate.random_road(["passive", "state"], vehicle="paper-half-car", n_roads=1,
                                  timestep_s=2e-3, speed_kmh=144.0, load_case="driver")
    assert isinstance(result, WholeCarRandomResult)
    assert {c.controller.name for c in result.cases} == {"passive", "state"}
    corner = result.case("state", "mujoco").corner("front")
    assert np.isfinite(corner.mean_rms["sprung_accel_m_per_s2"])
    assert all(c.note is None for c in result.scenario.controllers)  # the paper's corners


def test_whole_car_refusal_and_a_quiet_passive_run(tmp_path, capsys):
    code, _, err = run("validate", ["bump", "--vehicle", "commonroad-bmw-320i", "--controller",
                                    "all", "--no-recording"], capsys)
    one_line_error(code, err, "--allow-foreign-gains", "--controller-file FILE", "commonroad-bmw-320i")
    out = tmp_path / "p.json"
    code, printed, err = run("validate", ["bump", "--vehicle", "commonroad-bmw-320i",
                                          "--load-case", "driver", "--bump-height-m", "0.02",
                                          "--timestep-s", "2e-3", "--json", str(out),
                                          "--no-recording"], capsys)
    assert code == EXIT_OK, err
    assert "clipped" not in err and "clipped" not in printed  # nothing is scheduled
    assert err.count("passive suspension only") == 1
    assert _json(out)["warnings"] == []


# -- 4. smaller: a_w on random roads, estimator times, the synopsis ---------------------------

def test_random_roads_report_iso_2631_a_w_in_the_table_and_json(suv, tmp_path, capsys):
    out = tmp_path / "r.json"
    code, printed, err = run("validate", ["random", "--vehicle", str(suv), "--mass", "460",
                                          "--json", str(out), *FAST_RANDOM], capsys)
    assert code == EXIT_OK, err
    assert "a_w Wk" in printed
    doc = _json(out)
    for e in doc["results"]:
        a_w = e["comfort_iso2631"]["a_w_m_per_s2"]
        assert 0 < a_w < e["rms"]["sprung_accel_m_per_s2"] * 2
    # the same number from the kept road's trajectory, weighted independently here
    result = validate.random_road(["passive"], vehicle=suv, mass_kg=460.0, n_roads=1,
                                  timestep_s=2e-3, speed_kmh=144.0)
    s = result.scenario
    case = result.case("passive", sprung_mass_kg=460.0, delay_s=0.0, model="mujoco")
    t = result.trajectories[("passive", 460.0, 0.0, "mujoco")]
    lead = int(round(case.lead_in_s / s.timestep_s))
    window = int(round(s.window_s / s.timestep_s))
    expected = comfort_metrics(t.sprung_accel_m_per_s2[:lead + window], s.timestep_s, WK,
                               discard_s=lead * s.timestep_s).a_w_m_per_s2
    assert case.a_w_m_per_s2[0] == pytest.approx(expected, rel=1e-12)
    mujoco = next(e for e in doc["results"] if e["model"] == "mujoco")
    assert mujoco["comfort_iso2631"]["a_w_m_per_s2"] == pytest.approx(expected, rel=1e-12)


def test_estimator_segment_times_count_from_the_rms_window(tmp_path, capsys):
    out = tmp_path / "e.json"
    code, _, err = run("validate", ["random", "--mass", "320", "--mass-estimator", "rls",
                                    "--load-event", "step,time_s=1,mass_kg=40",
                                    "--controller", "all", "--json", str(out), *FAST_RANDOM],
                       capsys)
    assert code == EXIT_OK, err
    doc = _json(out)
    starts = {}
    for e in doc["results"]:
        (road,) = e["loop_per_road"]
        segments = road["estimation"]["segments"]
        assert segments[0]["start_s"] < 0  # the lead-in, before the window
        starts[(e["controller"], e["model"])] = segments[1]["start_s"]
    assert len({e["controller"] for e in doc["results"]}) == 3
    for start in starts.values():  # the event at 1 s: at 1 s for passive and active alike
        assert start == pytest.approx(1.0, abs=2e-3)


def test_the_synopsis_shows_mass_as_required(capsys):
    for command in ("bump", "random"):
        assert validate_main([command, "--help"]) == EXIT_OK
        usage = capsys.readouterr().out.split("\n\n")[0]
        assert "--mass KG" in usage and "[--mass KG]" not in usage
