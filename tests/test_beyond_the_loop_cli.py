"""The loop beyond the paper's on the command line, end to end through main(argv): --delay-profile,
--mass-estimator and --load-event on `validate bump` and `validate random` (refused in one line
before any work when wrong; labelled "outside the certificate" in every output when outside it),
and `validate jitter --reduced`. Real simulations; the bumps run at 1e-3 s to stay cheap."""

import contextlib
import io
import json

import numpy as np
import pytest
from gfm import check_markdown
from support_recording import read_text_documents

from suite.errors import EXIT_BAD_INPUT, EXIT_OK
from validate.cli import main
from validate.present.formats import TERMINAL_WIDTH
from validate.present.recording import read_scalar_series

FAST = ["--timestep-s", "1e-3"]
SINUSOID = "sinusoidal,min_ms=10,max_ms=50,rate_hz=2"
# With the mass constant, K(alpha) on the estimate moves the bump's peaks by at most +0.0065 %
# against the true mass known (validate.sim.estimation, 1e-4 s); 0.1 % leaves room for 1e-3 s.
KNOWN_MASS_PEAK_REL = 1e-3
# The RLS estimate converges within 2 % in at most 0.12 s of excitation (tests/test_mass_estimation.py
# allows 0.25 s on the bump).
CONVERGENCE_TIME_S = 0.25
# Bump with +64 kg at its start, state feedback: the estimator costs +0.25 % of peak acceleration
# against gains switched at the instant, a schedule left at 320 kg +2.4 % (measured, 1e-3 and
# 1e-4 s); these bounds keep the sign and the order of magnitude.
BOARDING_COST_MAX_REL = 0.01
STALE_COST_MIN_REL = 0.01


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _fits(text: str) -> None:
    lines = [line for line in text.splitlines() if not line.startswith(("results written",
                                                                       "recording written"))]
    assert max(len(line) for line in lines) <= TERMINAL_WIDTH, max(lines, key=len)


BAD = [
    (["bump", "--delay-profile", "wobbly"], "--delay-profile 'wobbly': unknown kind 'wobbly'"),
    (["bump", "--delay-profile", "sinusoidal,min_ms=10,max_ms=50"], "missing key rate_hz"),
    (["bump", "--delay-profile", "sinusoidal,min_ms=10,max_ms=50,rate=2"],
     "unknown key 'rate' for sinusoidal"),
    (["bump", "--delay-profile", "sinusoidal,min_ms=10,max_ms=abc,rate_hz=2"],
     "max_ms=abc is not a number"),
    (["bump", "--delay-profile", "sinusoidal,min_ms=50,max_ms=10,rate_hz=2"],
     "max_ms=10 is below min_ms=50"),
    (["bump", "--delay-profile", "sinusoidal,min_ms=10,max_ms=50,rate_hz=nan"],
     "rate_hz=nan must be finite and > 0"),
    (["bump", "--delay-profile", "sinusoidal,min_ms=0.05,max_ms=50,rate_hz=2"],
     "min_ms=0.05 is not a whole number of time steps of 0.0001 s"),
    (["bump", "--delay-profile", "sawtooth,min_ms=0,max_ms=50,rate_hz=9000"],
     "rate_hz=9000 is above the Nyquist rate 5000 Hz"),
    (["bump", "--delay-profile", "sinusoidal,min_ms=10,max_ms=50,rate_hz=2,rate_hz=3"],
     "key 'rate_hz' given twice"),
    (["bump", "--delay-profile", "sinusoidal,min_ms"], "'min_ms' is not key=value"),
    (["bump", "--delay-ms", "20", "--delay-profile", "random,min_ms=0,max_ms=50"],
     "--delay-ms 20 does not apply with --delay-profile 'random,min_ms=0,max_ms=50'"),
    (["bump", "--delay-profile", "random,min_ms=0,max_ms=50,hold_probability=1"],
     "hold_probability=1 must be finite and >= 0 and < 1"),
    (["bump", "--delay-profile", "random,min_ms=0,max_ms=50,seed=-1"],
     "seed=-1 must be an integer >= 0"),
    (["bump", "--delay-profile", "random,min_ms=0,max_ms=50,period_ms=0.25"],
     "period_ms=0.25 is not a whole number of time steps"),
    (["bump", "--delay-profile", "packet-loss,loss_probability=1.5"],
     "loss_probability=1.5 must be finite and >= 0 and < 1"),
    (["bump", "--delay-profile", "constant,min_ms=5"], "unknown key 'min_ms' for constant"),
    (["bump", "--mass-estimator", "kalman"], "invalid choice: 'kalman'"),
    (["bump", "--mass-estimator", "rls", "--estimated-mass-kg", "300"],
     "give --mass-estimator rls or --estimated-mass-kg 300, not both"),
    (["bump", "--load-event", "jump,time_s=1,mass_kg=64"],
     "--load-event 'jump,time_s=1,mass_kg=64': unknown kind 'jump'"),
    (["bump", "--load-event", "step,time_s=1"], "missing key mass_kg"),
    (["bump", "--load-event", "step,time_s=1,mass_kg=0"], "mass_kg=0 must be finite and not 0"),
    (["bump", "--load-event", "step,time_s=-1,mass_kg=64"], "time_s=-1 must be finite and >= 0"),
    (["bump", "--load-event", "step,time_s=9,mass_kg=64"],
     "time_s=9 is after the end of the run, 3 s from the start of the run"),
    (["bump", "--load-event", "ramp,time_s=1,mass_kg=64"], "missing key duration_s"),
    (["bump", "--load-event", "ramp,time_s=1,mass_kg=64,duration_s=5"],
     "the ramp ends at 6 s, after the end of the run"),
    (["bump", "--load-event", "step,time_s=1,mass_kg=-400"],
     "load events take the sprung mass from 320 kg to -80 kg"),
    (["random", "--load-event", "step,time_s=6,mass_kg=64"],
     "time_s=6 is after the end of the run, 5 s from the start of the RMS window"),
    (["random", "--delay-profile", "sinusoidal,min_ms=10,max_ms=50,rate_hz=600"],
     "rate_hz=600 is above the Nyquist rate 500 Hz"),
]


@pytest.mark.parametrize(("argv", "message"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_a_bad_new_option_is_one_line_and_exit_2_before_any_simulation(tmp_path, capsys, argv,
                                                                        message):
    rec, out = tmp_path / "r.rrd", tmp_path / "r.json"
    code, stdout, err = _run([argv[0], "--mass", "320", *argv[1:], "--json", str(out),
                              "--recording", str(rec)], capsys)
    assert code == EXIT_BAD_INPUT, err
    assert len(err.strip().splitlines()) == 1, err  # one line, no progress: nothing ran
    assert message in err, err
    assert stdout == "" and not rec.exists() and not out.exists()


def test_a_whole_car_refuses_the_new_options_in_one_line(capsys):
    for option, value in (("--delay-profile", SINUSOID), ("--mass-estimator", "rls"),
                          ("--load-event", "step,time_s=1,mass_kg=64")):
        code, out, err = _run(["bump", "--vehicle", "paper-half-car", option, value,
                               "--no-recording"], capsys)
        assert code == EXIT_BAD_INPUT and out == ""
        assert f"{option} does not apply to a whole car" in err and len(err.splitlines()) == 1


def test_a_sinusoidal_delay_is_labelled_outside_the_certificate_everywhere(tmp_path, capsys,
                                                                          monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default recording name must say what ran
    out = tmp_path / "r.json"
    code, stdout, _ = _run(["bump", "--mass", "320", "--controller", "state", *FAST,
                            "--delay-profile", SINUSOID, "--json", str(out)], capsys)
    assert code == EXIT_OK
    _fits(stdout)
    assert "outside the certificate: sinusoidal delay 10-50 ms at 2 Hz" in " ".join(
        stdout.split())
    assert "no paper values" in stdout and "frozen-time check" in stdout
    # 10-50 ms, held over a 1 ms step: inside the state gains' fast-varying bound at 320 kg
    assert "inside the time-varying certificate (largest age of an applied command" in " ".join(
        stdout.split())
    doc = json.loads(out.read_text())
    assert doc["outside_certificate"].startswith("sinusoidal delay 10-50 ms at 2 Hz")
    assert doc["delay_profile"]["kind"] == "sinusoidal" and doc["delay_s"] == 0.05
    state = [r for r in doc["results"] if r["controller"] == "state"]
    assert {r["model"] for r in state} == {"linear", "mujoco"}
    for r in state:
        assert 0.01 <= r["loop"]["max_applied_delay_s"] <= 0.05 and r["loop"]["holds_hard_limits"]
        assert "series" not in r["loop"]  # 3001 steps: in the recording, not the JSON
    comparison = next(c for c in doc["comparisons"] if c["controller"] == "state")
    assert comparison["frozen_time_stable"] is True
    [check] = comparison["frozen_time_checks"]
    assert check["delay_margin_s"] > check["max_applied_delay_s"] == pytest.approx(0.05)
    [rec] = (tmp_path / "recordings").glob("*.rrd")
    assert "sinusoidal10-50ms2Hz" in rec.name
    assert "outside the certificate: sinusoidal delay" in read_text_documents(rec)["/scenario"]
    series = read_scalar_series(rec)
    t, delay = series["/state/loop/applied_delay/mujoco"]
    assert delay.min() >= 0.01 - 1e-12 and delay.max() <= 0.05 + 1e-12 and np.ptp(delay) > 0.03


def test_an_explicit_constant_profile_gives_the_default_runs_numbers(tmp_path, capsys):
    docs = {}
    for name, extra in (("default", []), ("constant", ["--delay-profile", "constant"])):
        out = tmp_path / f"{name}.json"
        # state feedback alone (the output feedback's loop runs the same code: two thirds
        # fewer of the paper's 0.1 ms bump runs)
        code, stdout, _ = _run(["bump", "--mass", "256", "--delay-ms", "50", "--controller",
                                "state", *extra, "--json", str(out), "--no-recording"], capsys)
        assert code == EXIT_OK and "outside the certificate" not in stdout
        assert "paper Table 2, tau = 50 ms" in stdout  # still the paper's case
        docs[name] = json.loads(out.read_text())
    default, constant = docs["default"], docs["constant"]
    assert constant["outside_certificate"] is None and default["outside_certificate"] is None
    assert constant["delay_profile"]["kind"] == "constant" and default["delay_profile"] is None
    assert {r["controller"] for r in default["results"]} == {"state"}
    for a, b in zip(default["results"], constant["results"], strict=True):
        for key in ("controller", "model", "peaks", "rms", "hard_limits", "paper_peaks",
                    "comfort_iso2631", "events"):
            assert a[key] == b[key], (a["controller"], a["model"], key)
    for a, b in zip(default["comparisons"], constant["comparisons"], strict=True):
        assert a["max_abs_difference_mujoco_vs_linear"] == b["max_abs_difference_mujoco_vs_linear"]


def test_a_mass_estimator_reports_convergence_frozen_time_and_the_known_mass_run(tmp_path,
                                                                                capsys):
    out = tmp_path / "r.json"
    code, stdout, _ = _run(["bump", "--mass", "384", "--controller", "state", *FAST,
                            "--mass-estimator", "rls", "--json", str(out), "--no-recording"],
                           capsys)
    assert code == EXIT_OK
    _fits(stdout)
    flat = " ".join(stdout.split())
    assert "outside the certificate: K(alpha) is scheduled on an online estimate" in flat
    assert "estimate: time to stay within 2 % of 384 kg" in flat
    assert "frozen-time check of K(alpha) on the true plant" in flat and "stable" in flat
    assert "against the true mass known (MuJoCo / linear): accel" in flat
    doc = json.loads(out.read_text())
    assert doc["mass_estimator"]["name"] == "rls" and doc["mass_references"] == ["true mass known"]
    state = [r for r in doc["results"] if r["controller"] == "state"]
    for r in state:
        assert r["loop"]["estimation"]["convergence_time_s"] < CONVERGENCE_TIME_S
        assert abs(r["loop"]["estimation"]["final_error_fraction"]) < 0.02
        [ref] = r["relative_to_mass_references"]
        assert ref["reference"] == "true mass known"
        change = ref["relative_change"]
        assert all(abs(v) < KNOWN_MASS_PEAK_REL for v in change.values()), change
    comparison = next(c for c in doc["comparisons"] if c["controller"] == "state")
    assert comparison["frozen_time_stable"] is True
    visited = {c["scheduling_mass_kg"] for c in comparison["frozen_time_checks"]}
    assert 320.0 in visited and max(visited) <= 384.0 and len(visited) > 10


def test_load_events_on_the_bump_and_on_random_roads(tmp_path, capsys):
    out = tmp_path / "bump.json"
    code, stdout, _ = _run(["bump", "--mass", "320", "--controller", "state", *FAST,
                            "--mass-estimator", "rls", "--load-event", "step,time_s=0,mass_kg=64",
                            "--json", str(out), "--no-recording"], capsys)
    assert code == EXIT_OK
    _fits(stdout)
    flat = " ".join(stdout.split())
    assert "load events: +64 kg at 0 s" in flat and "for a constant mass" in flat
    assert "after the last load change (384 kg from 0.001 s)" in flat
    doc = json.loads(out.read_text())
    assert doc["load_events"] == [{"time_s": 0.0, "mass_change_kg": 64.0, "ramp_duration_s": 0.0,
                                   "ramp_step_s": 0.01, "rate_kg_per_s": None}]
    assert doc["mass_references"] == ["true mass known", "schedule left at 320 kg"]
    mj = next(r for r in doc["results"] if (r["controller"], r["model"]) == ("state", "mujoco"))
    changes = {x["reference"]: x["relative_change"]["sprung_accel_m_per_s2"]
               for x in mj["relative_to_mass_references"]}
    # what estimation costs against gains switched at the instant, and what it saves against
    # a schedule left at the starting mass
    assert 0 < changes["true mass known"] < BOARDING_COST_MAX_REL
    assert changes["schedule left at 320 kg"] < -STALE_COST_MIN_REL
    assert mj["loop"]["holds_hard_limits"]

    out, rec = tmp_path / "random.json", tmp_path / "random.rrd"
    code, stdout, _ = _run(["random", "--mass", "320", "--controller", "state", "--tests", "1",
                            "--load-event", "ramp,time_s=1,mass_kg=64,duration_s=2",
                            "--json", str(out), "--recording", str(rec)], capsys)
    assert code == EXIT_OK
    _fits(stdout)
    flat = " ".join(stdout.split())
    assert "load events: +64 kg ramped over 1-3 s" in flat
    assert "outside the certificate: the sprung mass changes during the run" in flat
    assert "state (MuJoCo = linear): hard limits hold on 1 of 1 roads" in flat
    doc = json.loads(out.read_text())
    assert doc["load_events"][0]["ramp_duration_s"] == 2.0
    state = next(r for r in doc["results"] if (r["controller"], r["model"]) == ("state", "mujoco"))
    [road] = state["loop_per_road"]
    assert road["holds_hard_limits"] and road["estimation"] is None
    assert state["frozen_time_stable"] is True
    t, mass = read_scalar_series(rec)["/state/loop/mass/true"]
    assert mass[0] == 320.0 and mass[-1] == pytest.approx(384.0)
    # the ramp starts 1 s into the RMS window, after the active suspension's 1 s lead-in
    assert t[np.argmax(mass > 320.0)] == pytest.approx(2.0, abs=0.02)


def test_random_roads_with_an_estimator_report_the_known_mass_runs(tmp_path, capsys):
    out = tmp_path / "random.json"
    code, stdout, _ = _run(["random", "--mass", "320", "--controller", "state", "--tests", "1",
                            "--mass-estimator", "rls", "--load-event", "step,time_s=1,mass_kg=64",
                            "--json", str(out), "--no-recording"], capsys)
    assert code == EXIT_OK
    _fits(stdout)
    flat = " ".join(stdout.split())
    assert "state against the true mass known (MuJoCo / linear): rms accel +" in flat
    assert "state against the schedule left at 320 kg (MuJoCo / linear): rms accel -" in flat
    doc = json.loads(out.read_text())
    assert doc["mass_references"] == ["true mass known", "schedule left at 320 kg"]
    for model in ("linear", "mujoco"):
        entry = next(r for r in doc["results"] if (r["controller"], r["model"]) == ("state", model))
        changes = {x["reference"]: x["relative_change_of_rms"]["sprung_accel_m_per_s2"]
                   for x in entry["relative_to_mass_references"]}
        assert 0 < changes["true mass known"] < BOARDING_COST_MAX_REL
        assert changes["schedule left at 320 kg"] < 0
    passive = next(r for r in doc["results"] if r["controller"] == "passive")
    assert "relative_to_mass_references" not in passive


@pytest.fixture(scope="module")
def jitter_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("jitter") / "jitter"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["jitter", "--reduced", "--out", str(out)]) == EXIT_OK
    return out, printed.getvalue()


def test_validate_jitter_reduced_writes_its_markdown_json_and_figure(jitter_run):
    out, printed = jitter_run
    for name in ("jitter.md", "jitter.json", "jitter.png", "jitter.pdf"):
        assert (out / name).stat().st_size > 1000, name
    assert (out / "jitter.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "jitter.md").read_text()
    assert check_markdown(md)["tables"] == 2  # one per design
    assert "**time-varying delays: " in md and "outside the time-varying certificate" in md
    assert "![jitter](jitter.png)" in md
    assert "## Findings" in md and "| 256 | constant | 150 | unstable |" in md
    doc = json.loads((out / "jitter.json").read_text())
    assert doc["vehicle"] == "paper-table-1" and doc["outside_certificate"].startswith("time-var")
    first = {(f["design"], f["sprung_mass_kg"], f["kind"], f["rate_hz"]): f
             for f in doc["first_failures"]}
    constant = first[("state", 256.0, "constant", None)]
    # the sweep's stability test meets the exact margin: 140.3 ms holds at 100, fails at 150
    assert constant["first_failure_amplitude_s"] == 0.15 and constant["reason"] == "unstable"
    assert constant["constant_delay_margin_s"] == pytest.approx(0.1403, abs=1e-4)
    # fast jitter: a fresh command overtakes the stale ones, the loop holds to 400 ms
    assert first[("state", 256.0, "sinusoidal", 10.0)]["first_failure_amplitude_s"] is None
    # slow random jitter fails on a hard limit, not stability, above the constant margin
    slow = first[("state", 256.0, "random", 0.5)]
    assert slow["reason"] == "hard limit" and slow["first_failure_amplitude_s"] > 0.14
    lines = [line for line in printed.splitlines() if str(out) not in line]
    assert "certificate: time-varying delays" in printed
    assert max(len(line) for line in lines) <= 100
    printed_lines = printed.splitlines()  # the path, then the verdict that ends every command
    verdict = next(i for i, line in enumerate(printed_lines) if line.startswith("verdict: "))
    assert str(out / "jitter.md") in printed_lines[verdict - 1]


def test_validate_jitter_bad_input_exits_2_before_any_work(tmp_path, capsys):
    plain = tmp_path / "plain"
    plain.write_text("x")
    for argv, message in ((["--out", str(plain)], "is not a folder"),
                          (["--vehicle", "ctms-bus", "--out", str(tmp_path / "j")],
                           "pass --allow-foreign-gains")):
        code, out, err = _run(["jitter", "--reduced", *argv], capsys)
        assert code == EXIT_BAD_INPUT and out == "" and len(err.strip().splitlines()) == 1
        assert message in err
    assert not (tmp_path / "j").exists()


def test_the_api_takes_the_options_beyond_the_loop():
    """validate.bump / random_road take a DelayProfile, a mass estimator and load events as
    the command line does: a constant profile changes no number, an estimator brings its
    known-mass runs, a bad estimator is refused."""
    import validate
    from suite.errors import InputError
    from validate.sim.delay import DelayProfile
    from validate.sim.load import LoadEvent

    plain = validate.bump(["state"], mass_kg=256, delay_s=0.02, timestep_s=1e-3)
    constant = validate.bump(["state"], mass_kg=256, timestep_s=1e-3,
                             delay_profile=DelayProfile.constant(0.02))
    assert constant.scenario.delay_s == 0.02  # named by the profile's delay
    for a, b in zip(plain.outcomes, constant.outcomes, strict=True):
        np.testing.assert_array_equal(a.mujoco.state, b.mujoco.state)
    estimated = validate.random_road(["state"], mass_kg=320, n_roads=1, mass_estimator="rls",
                                     load_events=[LoadEvent.step(1.0, 64.0)])
    assert "online estimate" in estimated.outside_certificate
    assert [r.label for r in estimated.mass_references] == ["true mass known",
                                                            "schedule left at 320 kg"]
    with pytest.raises(InputError, match="'kalman'"):
        validate.bump(["state"], mass_kg=320, mass_estimator="kalman")
