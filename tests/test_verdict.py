"""Every command ends with one verdict line per controller, and --strict turns a broken hard
limit, an instability, a MuJoCo-linear disagreement or an uncertified design into exit 1;
without it the exit stays 0. Each command runs for real (small sizes: a bump at 1 ms, one
random road), on a case that holds and on one that breaks a limit: a vehicle whose travel
limit z_max is tight (written here), or a rougher road class."""

import contextlib
import io
import math
import os
from pathlib import Path

import pytest

from designer.cli import main as designer_main
from suite.errors import EXIT_OK, EXIT_VERDICT
from suite.verdict import AGREEMENT_TOLERANCE, Verdict, exit_code, short, verdict_line
from validate.cli import main as validate_main

PRESETS = Path(__file__).resolve().parents[1] / "designer" / "data" / "vehicles"
DESIGNED = Path(__file__).resolve().parents[1] / "designer" / "data" / "designed_state_feedback.json"
# On the paper's bump at 320 kg peak |x1| is 0.0534 m (state) and 0.0518 m (output): a travel
# limit between them breaks the state feedback's and holds the output feedback's.
TIGHT_Z_MAX_M = 0.0525
FAST_BUMP = ["--timestep-s", "0.001", "--no-recording"]
ONE_ROAD = ["--tests", "1", "--no-recording"]


def _run(main, argv):
    """(exit code, stdout, stderr) of a command run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _verdict(out: str) -> str:
    """The verdict that ends the output, its lines joined: one sentence starting "verdict: ",
    wrapped to the terminal width (continuations indented), the only one."""
    lines = out.rstrip().splitlines()
    starts = [i for i, line in enumerate(lines) if line.startswith("verdict: ")]
    assert len(starts) == 1, lines[-4:]
    tail = lines[starts[0]:]
    assert all(line.startswith("  ") for line in tail[1:]), tail
    assert max(len(line) for line in tail) <= 100, tail
    return " ".join(line.strip() for line in tail)


def _tight(tmp: Path, preset: str) -> str:
    """The preset with every z_max set to TIGHT_Z_MAX_M, as a vehicle file."""
    text = (PRESETS / f"{preset}.toml").read_text()
    assert "max_suspension_deflection_m = 0.08" in text
    text = text.replace("max_suspension_deflection_m = 0.08",
                        f"max_suspension_deflection_m = {TIGHT_Z_MAX_M}")
    text = text.replace(f'name = "{preset}"', f'name = "tight-{preset}"', 1)
    path = tmp / f"tight-{preset}.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("verdict")


@pytest.fixture(scope="module")
def bumps(tmp):
    """The quarter-car bump: the paper's car with --strict and a recording named relative to
    the working folder; the tight car without and with --strict."""
    tight = _tight(tmp, "paper-table-1")
    here = os.getcwd()
    os.chdir(tmp)
    try:
        holds = _run(validate_main, ["bump", "--mass", "320", "--timestep-s", "0.001",
                                     "--recording", str(tmp / "r.rrd"), "--strict"])
    finally:
        os.chdir(here)
    broken = ["bump", "--vehicle", tight, "--mass", "320", "--allow-foreign-gains", *FAST_BUMP]
    return {"holds": holds, "broken": _run(validate_main, broken),
            "strict": _run(validate_main, [*broken, "--strict"])}


def test_bump_that_holds_says_so_and_passes_strict(bumps):
    code, out, err = bumps["holds"]
    assert code == EXIT_OK, err[-2000:]
    line = _verdict(out)
    for name in ("passive", "state", "output"):
        assert f"{name} held (limits, stable, MuJoCo=linear " in line, line
    assert "== passive\n" in out and "(passive)" not in out  # the name said once
    assert "recording written to r.rrd (view" in out  # relative to the working folder


def test_bump_column_of_mujoco_against_linear_is_one_format(bumps):
    """MJ/lin-1 (the 5th column) is e-notation in every row: it showed '+2.8e-06' beside
    '+0.043 %' (the percent of relative())."""
    _, out, _ = bumps["holds"]
    rows = [line for line in out.splitlines() if line.startswith(("peak accel", "peak |x"))]
    assert rows
    for row in rows:
        cell = row[46:56].strip()
        assert cell == "0" or ("e" in cell and "%" not in cell), row


def test_bump_that_breaks_a_limit_says_which_and_exits_0_without_strict(bumps):
    code, out, err = bumps["broken"]
    assert code == EXIT_OK, err[-2000:]
    line = _verdict(out)
    assert "state broke suspension travel 1.0" in line and " of limit" in line, line
    assert "output held (limits, stable" in line, line
    assert "passive broke suspension travel" in line  # reported; not what --strict gates


def test_bump_that_breaks_a_limit_exits_1_with_strict(bumps):
    code, out, _ = bumps["strict"]
    assert code == EXIT_VERDICT
    assert _verdict(out) == _verdict(bumps["broken"][1])


@pytest.fixture(scope="module")
def roads():
    """One random road: the paper's class C (with a long design name) with --strict; class D,
    where the tyre lifts off, without and with --strict."""
    holds = ["random", "--mass", "320", *ONE_ROAD, "--gains", str(DESIGNED), "--strict"]
    rough = ["random", "--mass", "320", "--road", "D", "--controller", "state", *ONE_ROAD]
    return {"holds": _run(validate_main, holds), "broken": _run(validate_main, rough),
            "strict": _run(validate_main, [*rough, "--strict"])}


def test_random_road_that_holds_passes_strict_and_its_table_fits_long_names(roads):
    code, out, err = roads["holds"]
    assert code == EXIT_OK, err[-2000:]
    line = _verdict(out)
    assert "designed-state-feedback-fast held (limits, stable, MuJoCo=linear" in line, line
    rows = [r for r in out.splitlines() if r.split()[1:2] in (["mujoco"], ["linear"])]
    assert len(rows) == 6, rows
    assert len({r.index(r.split()[1]) for r in rows}) == 1  # one model column for every name
    assert "[m/s^2]" in out and "[m]" in out  # the header has units


def test_random_road_that_breaks_a_limit_exits_0_then_1_with_strict(roads):
    code, out, err = roads["broken"]
    assert code == EXIT_OK, err[-2000:]
    line = _verdict(out)
    assert "state broke tyre load" in line, line
    code, out, _ = roads["strict"]
    assert code == EXIT_VERDICT and _verdict(out) == line


@pytest.fixture(scope="module")
def whole_car(tmp):
    """A half car's bump at 1 ms, state feedback: the paper's half car with --strict, the
    tight one with --strict."""
    tight = _tight(tmp, "paper-half-car")
    return {"holds": _run(validate_main, ["bump", "--vehicle", "paper-half-car", "--controller",
                                          "state", *FAST_BUMP, "--strict"]),
            "strict": _run(validate_main, ["bump", "--vehicle", tight, "--controller", "state",
                                           "--allow-foreign-gains", *FAST_BUMP, "--strict"])}


def test_whole_car_bump_verdict_and_strict(whole_car):
    code, out, err = whole_car["holds"]
    assert code == EXIT_OK, err[-2000:]
    assert "state held (limits, finite, MuJoCo=linear" in _verdict(out)
    code, out, err = whole_car["strict"]
    assert code == EXIT_VERDICT, err[-2000:]
    assert "state broke suspension travel 1.0" in _verdict(out)


@pytest.mark.slow
def test_whole_car_random_road_that_breaks_a_limit_exits_1_with_strict():
    code, out, err = _run(validate_main, ["random", "--vehicle", "paper-half-car", "--road", "D",
                                          "--controller", "state", *ONE_ROAD, "--strict"])
    assert code == EXIT_VERDICT, err[-2000:]
    assert "state broke tyre load" in _verdict(out)


def test_compare_that_breaks_a_limit_exits_1_with_strict(tmp):
    tight = _tight(tmp, "paper-table-1")
    code, out, err = _run(validate_main, [
        "compare", "--vehicle", tight, "--controllers", "skyhook", "--masses", "320",
        "--delays-ms", "0", "--tests", "1", "--bump-timestep-s", "1e-3", "--out",
        str(tmp / "compare"), "--strict"])
    assert code == EXIT_VERDICT, err[-2000:]
    line = _verdict(out)
    assert line.startswith("verdict: skyhook broke suspension travel"), line
    assert "certified" in line  # what held is said too


@pytest.mark.slow
def test_compare_that_holds_passes_strict(tmp):
    code, out, err = _run(validate_main, [
        "compare", "--controllers", "paper-state,skyhook", "--masses", "320", "--delays-ms",
        "0,50", "--tests", "1", "--out", str(tmp / "compare-paper"), "--strict"])
    assert code == EXIT_OK, err[-2000:]
    line = _verdict(out)
    for name in ("paper-state", "skyhook"):
        assert f"{name} held (limits, stable, MuJoCo=linear" in line and "certified" in line


def test_certify_verdict_not_certified_exits_1():
    code, out, _ = _run(designer_main, ["certify", "--gamma2", "0.001"])
    assert code == EXIT_VERDICT  # certify is strict by itself: not certified is a verdict
    assert _verdict(out) == "verdict: paper-state-feedback broke not certified (held stable)"


@pytest.mark.slow
def test_certify_verdict_held():
    code, out, err = _run(designer_main, ["certify"])
    assert code == EXIT_OK, err[-2000:]
    assert _verdict(out).startswith("verdict: paper-state-feedback held (stable, certified "
                                    "gamma1 = 11.85")


def test_bench_verdict_against_its_target():
    from designer.cli.bench import TARGET_MEDIAN_MS, bench_held, bench_verdict

    def measured(ms, statuses):
        return {"median_ms": ms, "categories": {"paper_state": {"statuses": statuses}}}

    fast = measured(TARGET_MEDIAN_MS / 2, {"optimal": 3})
    assert bench_held(fast) and bench_verdict(fast).startswith("verdict: held: ")
    for slow in (measured(TARGET_MEDIAN_MS * 2, {"optimal": 3}),
                 measured(1.0, {"optimal": 2, "solver_failed": 1})):
        assert not bench_held(slow) and bench_verdict(slow).startswith("verdict: broke: ")


@pytest.mark.slow
def test_bench_command_ends_with_its_verdict_and_strict_follows_it(tmp):
    import json

    from designer.cli.bench import bench_held

    path = tmp / "bench.json"
    code, out, err = _run(designer_main, ["bench", "--repeats", "2", "--processes", "0",
                                          "--json", str(path), "--strict"])
    held = bench_held(json.loads(path.read_text()))
    assert code == (EXIT_OK if held else EXIT_VERDICT), err[-2000:]
    assert _verdict(out).startswith("verdict: held: " if held else "verdict: broke: ")


def test_verdict_words_and_strict_exit():
    held = Verdict("state", {"suspension travel": 0.67, "tyre load": 0.24}, True,
                   agreement=3e-6)
    assert held.text() == "state held (limits, stable, MuJoCo=linear 3e-6)"
    broke = Verdict("output", {"suspension travel": 1.07, "tyre load": 0.3}, True,
                    agreement=2 * AGREEMENT_TOLERANCE)
    assert broke.text() == ("output broke suspension travel 1.07 of limit, MuJoCo!=linear "
                            "2e-3 > 0.001 (held stable)")
    reference = Verdict("passive", {"suspension travel": 1.5}, gated=False)
    assert verdict_line([held, reference]).startswith("verdict: state held")
    assert exit_code([held, reference], strict=True) == EXIT_OK  # the reference is not gated
    assert exit_code([held, broke], strict=False) == EXIT_OK
    assert exit_code([held, broke], strict=True) == EXIT_VERDICT
    assert exit_code([held], strict=False, code=EXIT_VERDICT) == EXIT_VERDICT  # a divergence
    assert Verdict("x", {"tyre load": math.nan}).broke == ["tyre load nan of limit"]
    assert Verdict("x", diverged="step 12").text() == "x broke diverged"
    assert [short(v) for v in (0, 2.8e-6, 1.2e-13, 0.043)] == ["0", "3e-6", "1e-13", "0.043"]


@pytest.mark.slow
def test_report_and_envelope_verdicts_of_smoke_runs():
    """What `validate report` and `validate envelope` end with (validate.present.verdict):
    every bump and road of a controller merged. A smoke run solves no LMI, so its verdict
    claims no certificate (a reduced run's certificates: test_report, test_envelope)."""
    from designer.gains import paper_gains
    from designer.vehicles import PAPER_VEHICLE
    from validate.present.verdict import verdicts
    from validate.scenarios import envelope
    from validate.scenarios.report import ReportConfig, build_report
    from validate.sim.controllers import Controller

    chosen = (Controller("passive", None), Controller("state", paper_gains("state")))
    found = verdicts(envelope.run_envelope(chosen, gamma2=20.0, delay_s=0.0, force_limit_n=1000.0,
                                           reduced=True, smoke=True, vehicle=PAPER_VEHICLE))
    assert verdict_line(found, width=1000) == ("verdict: passive held (finite); state held "
                                               "(limits, finite)")
    report = build_report(ReportConfig(chosen=chosen, reduced=True, smoke=True,
                                       vehicle=PAPER_VEHICLE, seed=0, random_timestep_s=1e-3))
    state = next(v for v in verdicts(report) if v.controller == "state")
    assert not state.certified and state.stable and state.agreement < AGREEMENT_TOLERANCE
    worst = max(o.comparison.mujoco.tyre_load_ratio for b in report.bumps.values()
                for o in b.outcomes if o.controller.name == "state")
    assert state.limits["tyre load"] >= worst  # the bumps' worst is in it, and the roads'


@pytest.mark.slow
def test_jitter_verdict_of_a_small_sweep():
    """What `validate jitter` ends with: per design, the points inside its certificate."""
    from validate.present.verdict import verdicts
    from validate.scenarios.jitter import JitterSweep, run_jitter

    sweep = JitterSweep(sprung_masses_kg=(320.0,), kinds=("sinusoidal",), rates_hz=(2.0,),
                        amplitudes_s=(0.01,), n_roads=1, include_constant=False)
    line = verdict_line(verdicts(run_jitter(sweep)), width=1000)
    assert line == "verdict: state held (limits, stable); output held (limits, stable)"
