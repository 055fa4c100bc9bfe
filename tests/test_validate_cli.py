"""`validate bump` end to end through main(argv): output, JSON, recording, bad input."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from suite.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_VERDICT
from validate.cli import main
from validate.present.recording import read_scalar_series

README = Path(__file__).resolve().parents[1] / "README.md"


def test_bump_writes_json_and_a_recording_that_reads_back(tmp_path, capsys):
    out, rec = tmp_path / "r.json", tmp_path / "r.rrd"
    code = main(["bump", "--mass", "256", "--delay-ms", "50", "--json", str(out),
                 "--recording", str(rec)])
    assert code == EXIT_OK
    printed = capsys.readouterr().out
    assert "paper Table 2, tau = 50 ms" in printed and "paper Table 4, tau = 50 ms" in printed
    doc = json.loads(out.read_text())
    assert doc["mass_kg"] == 256.0 and doc["delay_s"] == 0.05
    pairs = {(r["controller"], r["model"]) for r in doc["results"]}
    assert pairs == {(c, m) for c in ("passive", "state", "output") for m in ("linear", "mujoco")}
    state_mj = next(r for r in doc["results"] if r["controller"] == "state" and r["model"] == "mujoco")
    assert set(state_mj["peaks"]) == {"sprung_accel_m_per_s2", "suspension_deflection_m",
                                      "tyre_deflection_m", "actuator_force_n"}
    assert state_mj["peaks"]["sprung_accel_m_per_s2"] == pytest.approx(2.6043, rel=0.01)

    series = read_scalar_series(rec)
    for controller in ("passive", "state", "output"):
        for model in ("mujoco", "linear"):
            t, v = series[f"/{controller}/sprung_accel_m_per_s2/{model}"]
            assert t[0] == 0.0 and t[-1] == pytest.approx(3.0) and np.all(np.isfinite(v))
        t, diff = series[f"/{controller}/suspension_deflection_m/difference"]
        assert np.max(np.abs(diff)) < 1e-8
    t, z_r = series["/road/z_r"]
    assert np.max(z_r) == pytest.approx(0.1)
    # The recorded peak (1 kHz) is the JSON peak to within the sampling of the plot.
    peak = np.max(np.abs(series["/state/sprung_accel_m_per_s2/mujoco"][1]))
    assert peak == pytest.approx(state_mj["peaks"]["sprung_accel_m_per_s2"], rel=2e-3)
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind


def test_designed_gains_file_replaces_the_published_ones(tmp_path, capsys):
    gains = {"name": "my-output", "C": [[1, 0, 0, 0], [0, 0, 1, 0]],
             "K": [[-4000.0, -2500.0], [-4000.0, -2000.0]], "vertex_sprung_mass_kg": [384, 256]}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(gains))
    out = tmp_path / "r.json"
    assert main(["bump", "--mass", "320", "--controller", "output", "--gains", str(path),
                 "--timestep-s", "1e-3", "--json", str(out), "--no-recording"]) == EXIT_OK
    doc = json.loads(out.read_text())
    assert {r["spec_name"] for r in doc["results"]} == {"my-output"}
    assert all(r["paper_peaks"] is None for r in doc["results"])  # not the paper's gains


def test_unstable_gains_are_reported_as_diverged(tmp_path, capsys, unstable_state_gains_path):
    path = unstable_state_gains_path
    out = tmp_path / "r.json"
    code = main(["bump", "--mass", "320", "--controller", "state", "--gains", str(path),
                 "--timestep-s", "1e-3", "--json", str(out), "--recording",
                 str(tmp_path / "r.rrd")])
    assert code == EXIT_VERDICT
    assert "DIVERGED" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["diverged"] is True and all("diverged" in r for r in doc["results"])
    # no NaN or Infinity as numbers (MuJoCo's words in a divergence reason may say "Nan")
    json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))


BAD_INPUTS = [
    (["--mass", "nan"], "--mass must be finite and > 0, got nan"),
    (["--mass", "-5"], "--mass must be finite and > 0, got -5.0"),
    (["--mass", "0"], "--mass must be finite and > 0, got 0.0"),
    (["--mass", "abc"], "not a number: 'abc'"),
    (["--mass", "500"], "--mass 500 kg is outside the design range 256-384 kg"),
    (["--mass", "256", "--delay-ms", "-1"], "--delay-ms must be finite and >= 0, got -1.0"),
    (["--mass", "256", "--delay-ms", "inf"], "--delay-ms must be finite and >= 0, got inf"),
    (["--mass", "256", "--delay-ms", "0.05"], "--delay-ms 0.05 is not a whole number of time steps"),
    (["--mass", "256", "--timestep-s", "0"], "timestep must be in (0, 0.01] s, got 0.0"),
    (["--mass", "256", "--timestep-s", "0.02"], "timestep must be in (0, 0.01] s, got 0.02"),
    (["--mass", "256", "--bump-height-m", "0"], "--bump-height-m must be finite and > 0, got 0.0"),
    (["--mass", "256", "--bump-length-m", "-3"], "--bump-length-m must be finite and > 0, got -3.0"),
    (["--mass", "256", "--speed-kmh", "0"], "--speed-kmh must be finite and > 0, got 0.0"),
    (["--mass", "256", "--gains", "/nonexistent/g.json"], "controller file not found: '/nonexistent/g.json'"),
    (["--mass", "256", "--controller", "fuzzy"], "invalid choice: 'fuzzy'"),
]


@pytest.mark.parametrize(("argv", "message"), BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_input_is_one_line_and_exit_2_before_any_simulation(tmp_path, capsys, argv, message):
    rec = tmp_path / "r.rrd"
    out = tmp_path / "r.json"
    code = main(["bump", *argv, "--json", str(out), "--recording", str(rec)])
    assert code == EXIT_BAD_INPUT
    err = capsys.readouterr()
    assert message in err.err
    assert len(err.err.strip().splitlines()) == 1
    assert err.out == ""  # nothing simulated, nothing printed
    assert not rec.exists() and not out.exists()


def test_help_exits_0(capsys):
    assert main(["bump", "--help"]) == EXIT_OK
    assert "--delay-ms" in capsys.readouterr().out


@pytest.mark.parametrize("content", ["{not json", json.dumps({"C": [[1, 0, 0, 0]], "K": [[1.0]],
                                                              "vertex_sprung_mass_kg": [384, 256]})])
def test_bad_gains_file_exit_2(tmp_path, capsys, content):
    path = tmp_path / "g.json"
    path.write_text(content)
    assert main(["bump", "--mass", "256", "--gains", str(path), "--no-recording"]) == EXIT_BAD_INPUT
    assert str(path) in capsys.readouterr().err


def test_mass_outside_range_runs_with_the_flag_and_warns(tmp_path, capsys):
    code = main(["bump", "--mass", "450", "--allow-mass-outside-range", "--controller", "state",
                 "--timestep-s", "1e-3", "--no-recording"])
    assert code == EXIT_OK
    assert "outside the design range" in capsys.readouterr().err


def test_readme_main_command_runs(tmp_path, monkeypatch, capsys):
    """The README's main job is `validate bump --mass 256`: run it as written (in a tmp cwd)."""
    assert re.search(r"\.venv/bin/validate bump --mass 256$", README.read_text(), re.M)
    monkeypatch.chdir(tmp_path)
    assert main(["bump", "--mass", "256"]) == EXIT_OK
    assert len(list((tmp_path / "recordings").glob("bump_256kg_0ms_*.rrd"))) == 1


def test_interrupted_recording_leaves_no_file(tmp_path, monkeypatch):
    """Ctrl-C while the recording is written: nothing under the final name, no temporary."""
    import validate.present.recording as recording

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(recording, "_bodies", interrupted)
    rec = tmp_path / "r.rrd"
    assert main(["bump", "--mass", "320", "--controller", "state", "--timestep-s", "1e-3",
                 "--recording", str(rec)]) == 130
    assert list(tmp_path.iterdir()) == []
