"""`validate road FILE` and `validate.scenarios.road.road`: measured profiles (ASAM's hand-made
OpenCRG samples in tests/data/roads, CSVs written here) on real MuJoCo and the linear model,
quarter car and whole car, the paper's car and another; every bad file one line, exit 2,
naming the file, before any work."""

import json
from pathlib import Path

import numpy as np
import pytest
from support_recording import read_text_documents

import validate
from designer.vehicles import load
from suite.errors import EXIT_BAD_INPUT, EXIT_OK, InputError
from validate.analysis.iri import iri_m_per_km
from validate.cli import main
from validate.scenarios.road import road_scenario, run_road
from validate.scenarios.whole_car import WholeCarBumpResult
from validate.sim.controllers import select_controllers
from validate.sim.profiles import read_profile

pytest.importorskip("pyopencrg")

DATA = Path(__file__).parent / "data" / "roads"
STRAIGHT = DATA / "handmade_straight.crg"  # 22 m, 1 m samples, NaN at v = +/-1.5 m
BANKED = DATA / "handmade_banked.crg"
IRI_PROFILE = Path(__file__).parent / "data" / "iri" / "profile_1.txt"  # 0.25 m samples
SPEED_KMH = 36.0  # 1 m samples every 0.1 s: 100 steps of 1 ms
# MuJoCo is an exact replica of the linear quarter car (RK4 at 1 ms: ~1e-7 of a peak here,
# measured 2.3e-7). A whole car's spatial struts follow the geometry the linear twin
# linearises: the banked sample's cross-fall (0.165 m over the 1.5 m track) rolls the body by
# 0.11 rad, and the peaks then differ by up to 2.5 % (measured; with fixed struts 0.4 %).
QUARTER_CAR_AGREEMENT = 1e-5
WHOLE_CAR_AGREEMENT = 5e-2
# Two readings of one profile (CSV in mm and the CRG it came from) differ by the print
# rounding of the CSV (1e-9 mm): far below the physics.
READERS_AGREE = 1e-9


@pytest.fixture(scope="module")
def quarter():
    """Every controller of the paper on its car over the straight CRG (through the API)."""
    return validate.road(STRAIGHT, ["passive", "state", "output"], speed_kmh=SPEED_KMH,
                         mass_kg=320.0)


def _run(capsys, *argv):
    code = main(["road", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def _refused(capsys, *argv, says=()):
    code, out, err = _run(capsys, *argv)
    assert code == EXIT_BAD_INPUT, (out, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    for word in says:
        assert word in lines[0], lines[0]
    return lines[0]


def _csv(path: Path, header: str, rows) -> Path:
    def cell(v):
        return repr(float(v)) if isinstance(v, float | np.floating) else str(v)

    path.write_text(header + "\n" + "\n".join(",".join(map(cell, r)) for r in rows) + "\n")
    return path


# -- the quarter car ----------------------------------------------------------------------------


def test_quarter_car_runs_every_controller_on_both_models(quarter):
    assert [o.controller.name for o in quarter.outcomes] == ["passive", "state", "output"]
    first = quarter.scenario.first_step
    assert first == 1000  # the 1 s lead-in on a 1 ms grid
    passive = quarter.outcomes[0].comparison
    for o in quarter.outcomes:
        assert o.diverged is None
        c = o.comparison
        for q, d in c.peak_relative_difference.items():
            assert abs(d) < QUARTER_CAR_AGREEMENT, (o.controller.name, q, d)
        assert c.linear.holds_hard_limits and c.mujoco.holds_hard_limits
        assert o.events_mujoco.none
        assert np.isfinite(c.mujoco.comfort.a_w_m_per_s2)
        assert c.mujoco.comfort.discard_s == pytest.approx(1.0)
        # the window is the profile after the lead-in: 2.2 s - 1 s
        assert c.mujoco.comfort.duration_s == pytest.approx(1.2, abs=2e-3)
        if not o.controller.is_passive:  # the published gains ride better than passive
            assert c.mujoco.rms["sprung_accel_m_per_s2"] < passive.mujoco.rms["sprung_accel_m_per_s2"]


def test_the_wheel_meets_every_sample_on_a_step(quarter):
    profile = read_profile(STRAIGHT)
    z = profile.track(0.0)
    road_m = quarter.outcomes[0].mujoco.road_m
    np.testing.assert_allclose(road_m[::100], z - z[0], rtol=0, atol=1e-15)
    # linear between samples: the road velocity of every step is the sample's slope
    w = np.diff(road_m) / 1e-3
    np.testing.assert_allclose(w[:100], (z[1] - z[0]) * 10.0, rtol=1e-9, atol=1e-12)


def test_peaks_are_over_the_window_only(quarter):
    o = quarter.outcomes[0]
    first = quarter.scenario.first_step
    whole_run = float(np.max(np.abs(o.linear.sprung_accel_m_per_s2[first:])))
    assert o.comparison.linear.peaks["sprung_accel_m_per_s2"] == whole_run


def test_cli_gives_the_api_numbers_with_json_recording_and_csv(capsys, tmp_path, quarter):
    out_json, rec, csv = tmp_path / "r.json", tmp_path / "r.rrd", tmp_path / "r.csv"
    code, out, _ = _run(capsys, STRAIGHT, "--speed-kmh", SPEED_KMH, "--mass", 320, "--json",
                        out_json, "--recording", rec, "--csv", csv)
    assert code == EXIT_OK
    assert "IRI" in out and "lead-in of 1 s" in out
    doc = json.loads(out_json.read_text())
    by = {(r["controller"], r["model"]): r for r in doc["results"]}
    for o in quarter.outcomes:
        assert by[(o.controller.name, "mujoco")]["peaks"] == o.comparison.mujoco.peaks
    rough = doc["road"]["roughness"][0]
    z = read_profile(STRAIGHT).track(0.0)
    assert rough["iri"]["overall_m_per_km"] == iri_m_per_km(read_profile(STRAIGHT).distance_m,
                                                            z, segment_m=100.0).overall_m_per_km
    assert rough["iso8608"] is None and "too short" in rough["iso8608_note"]
    assert "Measured road" in read_text_documents(rec)["/scenario"]
    assert csv.read_text().splitlines()[0].startswith("time_s")


def test_one_controller_and_the_readers_agree(tmp_path, quarter):
    """The CRG's track at v = 0 written as a CSV in mm gives the CRG's numbers."""
    p = read_profile(STRAIGHT)
    rows = [(x, z * 1e3) for x, z in zip(p.distance_m, p.track(0.0), strict=True)]
    path = _csv(tmp_path / "straight.csv", "# the v = 0 m track of handmade_straight.crg\n"
                                           "distance [m],z [mm]", rows)
    r = validate.road(path, ["state"], speed_kmh=SPEED_KMH, mass_kg=320.0)
    assert len(r.outcomes) == 1
    mine, crg = r.outcomes[0].comparison.mujoco, quarter.outcomes[1].comparison.mujoco
    for q, v in crg.peaks.items():
        assert mine.peaks[q] == pytest.approx(v, rel=READERS_AGREE, abs=1e-12)


def test_a_public_measured_profile_as_csv_gives_its_iri(tmp_path):
    """The first 60 m of michalsorel/iri's profile_1 (0.25 m samples) at 90 km/h: every sample
    10 steps apart; the command's IRI is the IRI module's on the same numbers."""
    data = np.loadtxt(IRI_PROFILE)[:241]
    path = _csv(tmp_path / "p1.csv", "distance [m],z [m]", [tuple(map(float, r)) for r in data])
    scenario = road_scenario(load("paper-table-1"), select_controllers("passive"), path,
                             speed_m_per_s=25.0, mass_kg=384.0)
    result = run_road(scenario)
    assert not result.any_diverged

    (rough,) = scenario.roughness
    assert rough.iri.overall_m_per_km == iri_m_per_km(data[:, 0], data[:, 1]).overall_m_per_km
    assert rough.iri.segment_m_per_km.size == 0  # no whole 100 m segment in 60 m


# -- whole cars -------------------------------------------------------------------------------


def test_full_car_runs_its_wheels_at_half_the_track(capsys, tmp_path):
    out_json, rec = tmp_path / "w.json", tmp_path / "w.rrd"
    code, out, _ = _run(capsys, BANKED, "--speed-kmh", SPEED_KMH, "--vehicle", "paper-full-car",
                        "--json", out_json, "--recording", rec)
    assert code == EXIT_OK
    doc = json.loads(out_json.read_text())
    assert doc["road"]["left_offset_m"] == 0.75 and doc["road"]["right_offset_m"] == -0.75
    profile = read_profile(BANKED)
    for corner in ("front_left", "front_right"):
        row = next(r for r in doc["results"] if r["corner"] == corner and r["model"] == "mujoco")
        assert row["peaks"]["sprung_accel_m_per_s2"] > 0
    assert {r["controller"] for r in doc["results"]} == {"passive", "state", "output"}
    left, right = profile.track(0.75), profile.track(-0.75)
    assert not np.allclose(left - left[0], right - right[0])  # banked: two different tracks
    for c in doc["comparisons"]:
        for corner in c["corners"]:
            for q, d in corner["peak_relative_difference_mujoco_vs_linear"].items():
                assert abs(d) < WHOLE_CAR_AGREEMENT, (c["controller"], corner["corner"], q, d)
    assert "Road " in out and "lateral offset 0.75 m (left), -0.75 m (right)" in out
    assert rec.stat().st_size > 0


def test_a_half_car_and_another_vehicle_through_the_api():
    half = validate.road(BANKED, ["passive"], vehicle="paper-half-car", speed_kmh=SPEED_KMH,
                         track_offset_m=0.5)
    assert isinstance(half, WholeCarBumpResult)
    assert half.scenario.road.left_offset_m == half.scenario.road.right_offset_m == 0.5
    bmw = load("commonroad-bmw-320i")
    r = validate.road(BANKED, ["state"], vehicle=bmw, speed_kmh=SPEED_KMH,
                      allow_mass_outside_range=True, allow_foreign_gains=True)
    assert not r.any_diverged
    half_track = bmw.front_track_m / 2
    assert r.scenario.road.left_offset_m == pytest.approx(half_track)
    assert [o.controller.name for o in r.outcomes] == ["state"]


# -- checks: one line, exit 2, naming the file, before any work --------------------------------


def test_a_truncated_crg_is_refused(capsys, tmp_path):
    cut = tmp_path / "cut.crg"
    data = STRAIGHT.read_bytes()
    cut.write_bytes(data[:len(data) - 547])
    out_json = tmp_path / "x.json"
    line = _refused(capsys, cut, "--speed-kmh", SPEED_KMH, "--mass", 320, "--json", out_json,
                    says=(str(cut), "damaged"))
    assert "cross sections" in line
    assert not out_json.exists()


def test_a_damaged_binary_crg_is_refused(capsys, tmp_path):
    import pyopencrg

    binary = tmp_path / "b.crg"
    pyopencrg.read(str(STRAIGHT)).save(str(binary), fmt="KRBI")
    data = binary.read_bytes()
    binary.write_bytes(data[:len(data) - 37])
    _refused(capsys, binary, "--speed-kmh", SPEED_KMH, "--mass", 320, says=(str(binary), "damaged"))


def test_nan_on_the_wheel_track_is_refused_unless_filled(capsys):
    _refused(capsys, STRAIGHT, "--speed-kmh", SPEED_KMH, "--mass", 320, "--track-offset-m", 1.5,
             "--no-recording", says=(str(STRAIGHT), "NaN", "1.5 m", "--fill-nan"))
    for fill in ("linear", "crg"):
        code, out, _ = _run(capsys, STRAIGHT, "--speed-kmh", SPEED_KMH, "--mass", 320,
                            "--track-offset-m", 1.5, "--fill-nan", fill, "--controller",
                            "passive", "--no-recording")
        assert code == EXIT_OK and f"NaN filled {fill}" in out


def test_a_csv_nan_cell_is_refused_and_filled_linearly(capsys, tmp_path):
    rows = [(float(i), 0.0 if i != 7 else "") for i in range(23)]
    path = _csv(tmp_path / "gap.csv", "distance [m],z [mm]", rows)
    _refused(capsys, path, "--speed-kmh", SPEED_KMH, "--mass", 320, says=(str(path), "NaN"))
    filled = read_profile(path, fill_nan="linear")
    assert filled.track(0.0)[7] == 0.0


@pytest.mark.parametrize("header, rows, says", [
    ("distance,z", [(0.0, 0.0), (1.0, 0.0)], ("no unit",)),
    ("distance [m],z [furlong]", [(0.0, 0.0), (1.0, 0.0)], ("not a track",)),
    ("distance [m],z [m]", [(0.0, 0.0), (2.0, 0.0), (1.0, 0.0)], ("not increasing",)),
    ("distance [m],z [m]", [(0.0, 0.0), (1.0, "x")], ("not a number",)),
    ("distance [m],z [m]", [(0.0, 0.0), (1.0,)], ("truncated or damaged",)),
])
def test_bad_csv_files(capsys, tmp_path, header, rows, says):
    path = _csv(tmp_path / "bad.csv", header, rows)
    _refused(capsys, path, "--speed-kmh", SPEED_KMH, "--mass", 320, says=(str(path), *says))


def test_samples_off_the_time_grid_need_resample(capsys, tmp_path):
    line = _refused(capsys, STRAIGHT, "--speed-kmh", 35, "--mass", 320,
                    says=(str(STRAIGHT), "whole number", "--resample"))
    assert "1 m apart at --speed-kmh 35 km/h" in line
    # samples closer than a step are off the grid too (the wheel would skip samples)
    fine = _csv(tmp_path / "fine.csv", "distance [m],z [m]",
                [(i * 0.005, 0.0) for i in range(4401)])
    _refused(capsys, fine, "--speed-kmh", 36, "--mass", 320, says=("0.0005 s apart", "--resample"))
    s = road_scenario(load("paper-table-1"), select_controllers("passive"), STRAIGHT,
                      speed_m_per_s=35 / 3.6, mass_kg=320.0, resample=True)
    result = run_road(s)
    z = read_profile(STRAIGHT).track(0.0)
    t = result.outcomes[0].linear.time_s
    np.testing.assert_allclose(result.outcomes[0].linear.road_m,
                               np.interp(t * 35 / 3.6, np.arange(23.0), z - z[0]), atol=1e-15)


def test_a_profile_too_short_for_the_lead_in(capsys):
    _refused(capsys, STRAIGHT, "--speed-kmh", SPEED_KMH, "--mass", 320, "--lead-in-s", 2.2,
             says=(str(STRAIGHT), "too short", "--lead-in-s"))


def test_an_output_onto_the_road_file_is_refused(capsys, tmp_path):
    copy = tmp_path / "road.crg"
    copy.write_bytes(STRAIGHT.read_bytes())
    _refused(capsys, copy, "--speed-kmh", SPEED_KMH, "--mass", 320, "--json", copy,
             says=("--json", "same file as FILE"))
    assert copy.read_bytes() == STRAIGHT.read_bytes()


def test_offsets_options_and_the_api_are_checked(capsys):
    _refused(capsys, STRAIGHT, "--speed-kmh", SPEED_KMH, "--mass", 320, "--track-offset-m", 2,
             says=(str(STRAIGHT), "lateral offset 2 m"))
    _refused(capsys, STRAIGHT, "--speed-kmh", SPEED_KMH, "--mass", 320, "--delay-profile",
             "sinusoidal,min_ms=0,max_ms=10,rate_hz=1", says=("--delay-profile",))
    _refused(capsys, DATA / "missing.crg", "--speed-kmh", SPEED_KMH, "--mass", 320,
             says=("missing.crg",))
    with pytest.raises(InputError, match="speed_kmh is required"):
        validate.road(STRAIGHT, ["passive"], mass_kg=320.0)
    with pytest.raises(InputError, match="fill_nan"):
        validate.road(STRAIGHT, ["passive"], speed_kmh=36.0, mass_kg=320.0, fill_nan="zero")
    with pytest.raises(InputError, match="allow_foreign_gains"):
        validate.road(STRAIGHT, ["state"], vehicle="commonroad-bmw-320i", speed_kmh=36.0)


def test_opencrg_modifiers_are_applied_as_opencrg_does(tmp_path):
    """OpenCRG's default modifiers move the reference line's start to z = 0: a file whose line
    starts 2.13 m up (as ASAM's belgian_block.crg's does, in effect) reads from 0 there."""
    import pyopencrg

    z = np.zeros((11, 3))
    z[5, :] = 0.01
    path = tmp_path / "raised.crg"
    pyopencrg.CrgRoad(z, u_inc=1.0, v=np.array([-1.0, 0.0, 1.0]), z_start=2.13).save(
        str(path), fmt="LDFI")
    raw = pyopencrg.read(str(path))
    assert raw.uv_to_z(0.0, 0.0) == pytest.approx(2.13)
    profile = read_profile(path)
    np.testing.assert_allclose(profile.track(0.0), z[:, 1], atol=1e-12)
