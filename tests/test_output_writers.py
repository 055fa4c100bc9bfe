"""A command's outputs are a list of writers (validate.cli.options.Writer): each checked before
any work, written after it and before the table. The proof is `--csv FILE`
(validate.present.timeseries): every series of a bump or a random run, quarter and whole
car, read back with numpy and held to the JSON of the same run (peaks, RMS over the window),
on the paper's vehicles and on vehicles written here, with one controller and several.

Sizes are small: bumps at 1 ms, two short random roads at 2 ms and 144 km/h."""

from __future__ import annotations

import json
import re
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from cli_run import BIN, one_line_error, run

from designer.controllers import save_controller as save_gains
from designer.gains import paper_gains
from designer.parameters import STATE_NAMES
from suite.errors import EXIT_OK, EXIT_WRITE_FAILED
from validate.analysis.paper_tables import QUANTITIES

PRESETS = Path(__file__).resolve().parents[1] / "designer" / "data" / "vehicles"
BUMP = ["--timestep-s", "1e-3", "--no-recording"]
RANDOM = ["--tests", "2", "--timestep-s", "2e-3", "--speed-kmh", "144", "--no-recording"]
QUARTER_SERIES = (*STATE_NAMES, "sprung_accel_m_per_s2", "commanded_force_n", "actuator_force_n")
BODY_SERIES = ("heave_m", "pitch_rad", "roll_rad", "heave_accel_m_per_s2",
               "pitch_accel_rad_per_s2", "roll_accel_rad_per_s2", "seat_accel_m_per_s2")
MODELS = ("mujoco", "linear")


def _edit(text: str, changes: dict[str, str]) -> str:
    for key, value in changes.items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    return text


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """Vehicles off the paper's path (a quarter car and a half car with another range) and
    state gains spanning their range (hand-written: the published ones, re-labelled)."""
    folder = tmp_path_factory.mktemp("vehicles")
    suv = folder / "suv.toml"
    suv.write_text(_edit((PRESETS / "paper-table-1.toml").read_text(), {
        "name": '"light-suv-corner"', "sprung_mass_kg": "460.0", "unsprung_mass_kg": "50.0",
        "sprung_mass_range_kg": "[400.0, 520.0]", "delay_bound_s": "0.04"}))
    van = folder / "van.toml"
    van.write_text(_edit((PRESETS / "paper-half-car.toml").read_text(), {
        "name": '"light-van"', "sprung_mass_kg": "760.0", "cg_to_front_axle_m": "1.1",
        "cg_to_rear_axle_m": "1.4", "front_sprung_mass_range_kg": "[300.0, 480.0]",
        "rear_sprung_mass_range_kg": "[300.0, 480.0]"}))
    out = {"suv": suv, "van": van}
    for name, lo, hi in (("suv", 400.0, 520.0), ("van", 300.0, 480.0)):
        path = folder / f"{name}-state.json"
        save_gains(replace(paper_gains("state"), name=f"{name}-state",
                           vertex_sprung_mass_kg=(hi, lo), extra={}), path)
        out[f"{name}-gains"] = path
    return out


def _run(capsys, tmp_path: Path, argv: list[str]) -> tuple[np.ndarray, dict, str]:
    """Run `validate ARGV --json --csv`; the CSV read with numpy, the JSON, stdout."""
    csv, doc = tmp_path / "run.csv", tmp_path / "run.json"
    code, out, err = run("validate", [*argv, "--json", str(doc), "--csv", str(csv)], capsys)
    assert code == EXIT_OK, err[-2000:]
    lines = out.rstrip().splitlines()  # the verdict (wrapped to the width) ends every command
    verdict = next(i for i, line in enumerate(lines) if line.startswith("verdict: "))
    assert lines[verdict - 1] == f"time series written to {csv}"
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    header = csv.read_text().split("\n", 1)[0].split(",")
    assert list(data.dtype.names) == header and header[0] == "time_s"
    return data, json.loads(doc.read_text()), out


def _controllers(doc: dict) -> list[str]:
    return list(dict.fromkeys(e["controller"] for e in doc["results"]))


def _check_time(data: np.ndarray, dt: float) -> None:
    t = data["time_s"]
    np.testing.assert_allclose(t, np.arange(t.size) * dt, rtol=0, atol=1e-9)


def _expected_quarter(controllers: list[str]) -> list[str]:
    return ["time_s", "road_m", *(f"{c}.{m}.{q}" for c in controllers for m in MODELS
                                  for q in QUARTER_SERIES)]


def _window(doc: dict, entry: dict) -> slice:
    dt = doc["timestep_s"]
    i0 = int(round(entry["lead_in_s"] / dt))
    return slice(i0, i0 + int(round(doc["window_s"] / dt)))


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


# -- quarter car --------------------------------------------------------------------------------

@pytest.mark.parametrize("case", ["paper, every controller", "suv, passive only",
                                  "suv, passive and a gains file"])
def test_quarter_car_bump_csv_holds_every_series_and_the_json_peaks(files, tmp_path, capsys,
                                                                    case):
    argv = {"paper, every controller": ["--mass", "256"],
            "suv, passive only": ["--vehicle", str(files["suv"]), "--mass", "460",
                                  "--controller", "passive"],
            "suv, passive and a gains file": ["--vehicle", str(files["suv"]), "--mass", "430",
                                              "--gains", str(files["suv-gains"])]}[case]
    data, doc, _ = _run(capsys, tmp_path, ["bump", *argv, *BUMP])
    controllers = _controllers(doc)
    assert len(controllers) == {"paper, every controller": 3, "suv, passive only": 1,
                                "suv, passive and a gains file": 2}[case]
    assert list(data.dtype.names) == _expected_quarter(controllers)
    _check_time(data, doc["timestep_s"])
    for e in doc["results"]:
        prefix = f"{e['controller']}.{e['model']}"
        for q in QUANTITIES:  # every peak of Tables 2/4, exactly (floats written exactly)
            assert np.max(np.abs(data[f"{prefix}.{q}"])) == e["peaks"][q], (prefix, q)
        assert _rms(data[f"{prefix}.sprung_accel_m_per_s2"]) == pytest.approx(
            e["rms"]["sprung_accel_m_per_s2"], rel=1e-12)
    # the road is the bump of the JSON; the passive force is zero
    assert np.max(data["road_m"]) == pytest.approx(doc["bump"]["height_m"], rel=1e-3)
    assert not np.any(data["passive.mujoco.actuator_force_n"])


@pytest.mark.parametrize("case", ["paper, every controller", "suv, passive only"])
def test_quarter_car_random_csv_is_the_first_road_of_every_run(files, tmp_path, capsys, case):
    argv = {"paper, every controller": ["--mass", "320"],
            "suv, passive only": ["--vehicle", str(files["suv"]), "--mass", "460",
                                  "--controller", "passive"]}[case]
    data, doc, _ = _run(capsys, tmp_path, ["random", *argv, *RANDOM])
    controllers = _controllers(doc)
    assert len(controllers) == (3 if case.startswith("paper") else 1)
    assert list(data.dtype.names) == _expected_quarter(controllers)
    _check_time(data, doc["timestep_s"])
    for e in doc["results"]:
        column = data[f"{e['controller']}.{e['model']}.sprung_accel_m_per_s2"]
        window = _window(doc, e)
        # each run from its start: a run's column ends with its window (nan after it)
        end = window.stop + 1
        assert np.all(np.isfinite(column[:end])) and np.all(np.isnan(column[end:]))
        per_road = e["rms_per_road"]["sprung_accel_m_per_s2"]
        assert _rms(column[window]) == pytest.approx(per_road[0], rel=1e-12)
        assert _rms(column[window]) != pytest.approx(per_road[1], rel=1e-9)  # road 0, not 1
    if case.startswith("paper"):  # the passive lead-in is the longer one
        assert np.isnan(data["state.mujoco.sprung_accel_m_per_s2"][-1])
        assert np.isfinite(data["passive.mujoco.sprung_accel_m_per_s2"][-1])


# -- whole car ----------------------------------------------------------------------------------

def _expected_whole(controllers: list[str], corners: list[str], *, quarter: bool) -> list[str]:
    names = ["time_s", *(f"{c}.road_m" for c in corners)]
    for c in controllers:
        for m in MODELS:
            names += [f"{c}.{m}.{k}.{q}" for k in corners for q in QUARTER_SERIES]
            names += [f"{c}.{m}.body.{q}" for q in BODY_SERIES]
            if quarter:
                names += [f"{c}.quarter_car_{m}.{k}.{q}" for k in corners for q in QUARTER_SERIES]
    return names


@pytest.mark.parametrize("case", ["paper full car, state only", "van, passive and a gains file"])
def test_whole_car_bump_csv_per_corner_and_body_matches_the_json(files, tmp_path, capsys, case):
    argv = {"paper full car, state only": ["--vehicle", "paper-full-car", "--controller", "state"],
            "van, passive and a gains file": ["--vehicle", str(files["van"]),
                                              "--gains", str(files["van-gains"])]}[case]
    data, doc, _ = _run(capsys, tmp_path, ["bump", *argv, *BUMP])
    controllers = _controllers(doc)
    assert len(controllers) == (1 if "state only" in case else 2)
    assert list(data.dtype.names) == _expected_whole(controllers, doc["corners"], quarter=True)
    _check_time(data, doc["timestep_s"])
    for e in doc["results"]:
        prefix = f"{e['controller']}.{e['model']}"
        for q in QUANTITIES:
            assert np.max(np.abs(data[f"{prefix}.{e['corner']}.{q}"])) == e["peaks"][q]
            assert np.max(np.abs(data[f"{e['controller']}.quarter_car_{e['model']}."
                                      f"{e['corner']}.{q}"])) == e["quarter_car"]["peaks"][q]
        for q, peak in e["body"]["peaks"].items():
            assert np.max(np.abs(data[f"{prefix}.body.{q}"])) == peak, (prefix, q)


@pytest.mark.parametrize("case", ["paper half car, every controller", "van, passive only"])
def test_whole_car_random_csv_is_the_first_road_per_corner_and_body(files, tmp_path, capsys,
                                                                    case):
    argv = {"paper half car, every controller": ["--vehicle", "paper-half-car"],
            "van, passive only": ["--vehicle", str(files["van"]),
                                  "--controller", "passive"]}[case]
    data, doc, _ = _run(capsys, tmp_path, ["random", *argv, *RANDOM])
    controllers = _controllers(doc)
    assert len(controllers) == (3 if "every" in case else 1)
    assert list(data.dtype.names) == _expected_whole(controllers, doc["corners"], quarter=False)
    _check_time(data, doc["timestep_s"])
    for e in doc["results"]:
        prefix, window = f"{e['controller']}.{e['model']}", _window(doc, e)
        column = data[f"{prefix}.{e['corner']}.sprung_accel_m_per_s2"]
        per_road = e["rms_per_road"]["sprung_accel_m_per_s2"]
        assert _rms(column[window]) == pytest.approx(per_road[0], rel=1e-12)
        assert _rms(column[window]) != pytest.approx(per_road[1], rel=1e-9)
        seat = data[f"{prefix}.body.seat_accel_m_per_s2"][window]
        assert _rms(seat) == pytest.approx(e["body"]["rms_per_road"]["seat_accel_m_per_s2"][0],
                                           rel=1e-12)


# -- outputs checked before any work, written whole or not at all --------------------------------

def test_csv_equal_to_another_output_or_an_input_is_refused_before_any_work(files, tmp_path,
                                                                            capsys):
    same = tmp_path / "same"
    one_line_error(*run("validate", ["bump", "--mass", "256", *BUMP, "--json", str(same),
                                     "--csv", str(same)], capsys)[::2],
                   "--csv", "is the same file as --json")
    assert not same.exists()
    rec = tmp_path / "r.rrd"
    one_line_error(*run("validate", ["random", "--mass", "256", "--tests", "1", "--recording",
                                     str(rec), "--csv", str(rec)], capsys)[::2],
                   "--csv", "is the same file as --recording")
    for option, path in (("--vehicle", files["suv"]), ("--controller-file", files["suv-gains"])):
        before = path.read_bytes()
        one_line_error(*run("validate", ["bump", "--vehicle", str(files["suv"]), "--mass", "460",
                                         "--gains", str(files["suv-gains"]), *BUMP,
                                         "--csv", str(path)], capsys)[::2],
                       f"--csv {str(path)!r} is the same file as {option}")
        assert path.read_bytes() == before
    # a whole car too, and a --csv that cannot be written (its folder is a file)
    one_line_error(*run("validate", ["bump", "--vehicle", str(files["van"]), "--controller",
                                     "passive", *BUMP, "--csv", str(files["van"])], capsys)[::2],
                   "is the same file as --vehicle")
    one_line_error(*run("validate", ["random", "--vehicle", "paper-half-car", *RANDOM,
                                     "--csv", str(files["suv"] / "x.csv")], capsys)[::2],
                   "--csv", "is not a folder")


def test_a_csv_that_fails_to_write_leaves_no_file_and_the_other_outputs_whole(tmp_path, capsys,
                                                                                monkeypatch):
    """The work done, the JSON written, then the CSV's rename fails (its name became a folder
    during the run): exit 3 in one line, nothing under the CSV's name, no temporary file."""
    import validate.present.timeseries as timeseries

    csv, doc = tmp_path / "t.csv", tmp_path / "t.json"
    real = timeseries.bump_csv

    def then_block_the_name(result):
        csv.mkdir()  # a real OS failure at the rename: a folder where the file goes
        return real(result)

    monkeypatch.setattr(timeseries, "bump_csv", then_block_the_name)
    code, out, err = run("validate", ["bump", "--mass", "256", *BUMP, "--json", str(doc),
                                      "--csv", str(csv)], capsys)
    assert code == EXIT_WRITE_FAILED, err
    last = err.strip().splitlines()[-1]
    assert "could not write" in last and str(csv) in last
    assert out == ""  # the table comes after every file
    assert csv.is_dir() and not any(csv.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.json"]  # no .tmp left
    assert json.loads(doc.read_text())["results"]


def test_the_loop_beyond_the_paper_adds_its_series_equal_to_the_json(tmp_path, capsys):
    """A delay profile, an estimator and a load event: each active run also has its applied
    delay, true mass, estimate and scheduling mass, equal to the JSON's series (a 3 ms bump
    has 1001 samples, short enough for the JSON to hold them)."""
    data, doc, _ = _run(capsys, tmp_path, [
        "bump", "--mass", "256", "--controller", "state", "--timestep-s", "3e-3",
        "--mass-estimator", "rls", "--load-event", "step,time_s=1,mass_kg=64",
        "--delay-profile", "sinusoidal,min_ms=0,max_ms=21,rate_hz=2", "--no-recording"])
    loop_series = {"applied_delay_s": "applied_delay_s", "sprung_mass_kg": "sprung_mass_kg",
                   "estimated_mass_kg": "estimate_kg", "scheduling_mass_kg": "scheduling_mass_kg"}
    for e in doc["results"]:
        prefix = f"{e['controller']}.{e['model']}"
        series = e["loop"]["series"]
        for column, key in loop_series.items():
            expected = np.array([np.nan if v is None else v for v in series[key]], dtype=float)
            np.testing.assert_array_equal(data[f"{prefix}.{column}"], expected)
        assert data[f"{prefix}.sprung_mass_kg"][0] == 256 and data[f"{prefix}.sprung_mass_kg"][-1] == 320
        assert np.nanmax(data[f"{prefix}.applied_delay_s"]) == e["loop"]["max_applied_delay_s"]


def test_a_broken_stdout_loses_no_csv(tmp_path):
    """Every file is written before the table: a reader that stops after one line (head -1)
    still leaves the whole CSV."""
    csv = tmp_path / "r.csv"
    command = (f"{BIN / 'validate'} bump --mass 256 {' '.join(BUMP)} --csv {csv} | head -1; "
               f"exit ${{PIPESTATUS[0]}}")
    done = subprocess.run(["bash", "-c", command], capture_output=True, text=True, timeout=300)
    assert done.returncode == EXIT_OK, done.stderr
    assert len(done.stdout.splitlines()) == 1 and "Traceback" not in done.stderr
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    assert data.shape == (3001,) and np.all(np.isfinite(data["output.mujoco.actuator_force_n"]))


@pytest.mark.parametrize("command", ["bump", "random"])
def test_help_says_what_the_csv_holds(command, capsys):
    code, out, _ = run("validate", [command, "--help"], capsys)
    text = " ".join(out.split())
    assert code == EXIT_OK
    assert "--csv FILE" in text and "one row per time step" in text
    assert "Random roads: the first road only" in text


def test_columns_are_exact_padded_and_named_safely(tmp_path):
    """Floats round-trip bit for bit, a shorter run is nan after its end, and a controller's
    name from a file becomes one safe part of a column name (distinct names stay distinct)."""
    from validate.present.timeseries import column_name, csv_bytes

    values = np.array([0.1, -0.0, 1e-300, 2.5e300, np.pi, -1 / 3])
    path = tmp_path / "t.csv"
    path.write_bytes(csv_bytes(np.arange(6) * 1e-3, [("a.b_m", values), ("short_m", values[:2])]))
    data = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    assert data["a.b_m"].tobytes() == values.tobytes()
    assert np.isnan(data["short_m"][2:]).all() and data["short_m"][0] == 0.1
    assert column_name("state") == "state" and column_name("suv-state+2@x") == "suv-state+2@x"
    odd = [column_name(n) for n in ("my gains.v2", "my_gains_v2", "a,b", "a b", "")]
    assert all(re.fullmatch(r"[A-Za-z0-9_+@-]+", n) for n in odd) and len(set(odd)) == len(odd)
    assert odd[1] == "my_gains_v2" and odd[0].startswith("my_gains_v2_")
