"""`validate compare`: one leaderboard across masses x delays on both models, which makes
plain the controller that loses stability inside the delay bound that the paper's design
keeps; its checks; its Python API; and the example a vehicle engineer starts from."""

import contextlib
import io
import json
import math
import runpy
import sys
from pathlib import Path

import pytest
from gfm import check_markdown

import validate
from designer.controllers import delayed_loop
from designer.exact import delay_margin_s
from designer.vehicles import PAPER_VEHICLE
from validate.cli import main as validate_main

ROOT = Path(__file__).resolve().parents[1]
# A skyhook damper ten times too stiff: exactly unstable beyond 19.0 ms at 256 kg (its
# delay margin), well inside the paper's 50 ms bound; a hand-written file (no vehicle).
STIFF_SKYHOOK = {"kind": "static", "name": "stiff-skyhook", "feedback": "state",
                 "C": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
                 "K": [[0, 0, -20000, 0], [0, 0, -20000, 0]],
                 "vertex_sprung_mass_kg": [384, 256]}


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """The command on the paper's car: the published state feedback, LQR and the stiff
    skyhook at the range's ends, without delay and at the bound."""
    tmp = tmp_path_factory.mktemp("compare")
    stiff = tmp / "stiff.json"
    stiff.write_text(json.dumps(STIFF_SKYHOOK))
    out = tmp / "out"
    argv = ["compare", "--controllers", f"paper-state,lqr,{stiff}", "--masses", "256,384",
            "--delays-ms", "0,50", "--tests", "1", "--out", str(out)]
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        code = validate_main(argv)
    PRINTED["compare"] = printed.getvalue()
    return code, out


PRINTED = {}


def test_compare_writes_the_leaderboard_as_markdown_json_and_a_figure(compared):
    code, out = compared
    assert code == 1  # the stiff skyhook diverges at 50 ms: a finding, exit 1
    assert sorted(p.name for p in out.iterdir()) == ["compare.json", "compare.md", "compare.pdf",
                                                     "compare.png", "manifest.json"]
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "compare.json").read_text())
    board = {row["controller"]: row for row in doc["leaderboard"]}
    assert [row["rank"] for row in doc["leaderboard"]] == [1, 2, 3]
    assert doc["leaderboard"][-1]["controller"] == "stiff-skyhook"
    assert doc["masses_kg"] == [256.0, 384.0] and doc["delays_s"] == [0.0, 0.05]
    paper = board["paper-state"]
    assert paper["keeps_to_delay_bound"] and paper["stable_to_delay_bound_exact"]
    assert paper["gamma1_certified"] == pytest.approx(11.8579, abs=1e-4)
    # MuJoCo and the linear model are the same physics here (no effects on).
    for q in ("mean_rms_ratio", "peak_accel_m_per_s2", "suspension_limit_ratio"):
        assert paper[q]["mujoco"] == pytest.approx(paper[q]["linear"], rel=1e-4), q
    assert len(paper["cells"]) == 4 and board["lqr"]["gamma1_certified"] == "inf"


def test_compare_makes_plain_who_loses_stability_inside_the_bound(compared):
    _, out = compared
    doc = json.loads((out / "compare.json").read_text())
    stiff = next(r for r in doc["leaderboard"] if r["controller"] == "stiff-skyhook")
    loop = delayed_loop(validate.controller(out.parent / "stiff.json").spec,
                        PAPER_VEHICLE.at_mass(256.0), 256.0)
    margin = delay_margin_s(loop.A, loop.A_d)
    assert 0.018 < margin < 0.020 and stiff["delay_margin_s"] == pytest.approx(margin, rel=1e-9)
    assert not stiff["keeps_to_delay_bound"] and stiff["stable_to_delay_bound_exact"] is False
    assert stiff["losses"][0] == f"unstable from {margin * 1e3:.1f} ms"
    assert any("diverged at 256 kg, 50 ms" in loss for loss in stiff["losses"])
    assert "stiff-skyhook" in doc["lost_where_paper_keeps"]
    md = (out / "compare.md").read_text()
    assert "stiff-skyhook loses inside the 50 ms bound what paper-state keeps" in md
    assert "record no vehicle" in md  # the hand-written file's note, on the leaderboard page
    assert "![compare](compare.png)" in md
    check_markdown(md)


def test_compare_prints_a_leaderboard_that_fits_a_terminal(compared):
    _, out = compared
    lines = PRINTED["compare"].splitlines()
    assert max(len(line) for line in lines) <= 100
    ranked = [row["controller"] for row in json.loads((out / "compare.json").read_text())[
        "leaderboard"]]
    for rank, name in enumerate(ranked, 1):
        assert any(line.startswith(f" {rank}  {name}") for line in lines), (rank, name, lines)


@pytest.mark.parametrize("argv, message", [
    (["--masses", "500"], "--masses 500 kg is outside the design range 256-384 kg"),
    (["--masses", "256,abc"], "--masses: not a number: 'abc'"),
    (["--masses", "256,256"], "--masses: '256,256' repeats a value"),
    (["--delays-ms", "0.5"], "--delays-ms 0.5 is not a whole number of time steps"),
    (["--delays-ms", "-10"], "must be finite and >= 0"),
    (["--controllers", "lqr,no-such"], "'no-such' is neither a built-in"),
    (["--controllers", "lqr,lqr"], "names one twice"),
    (["--tests", "0"], "--tests must be in [1, 200], got 0"),
    (["--gamma2", "nan"], "--gamma2 must be finite and > 0"),
    (["--bump-timestep-s", "3e-4"], "--bump-timestep-s 0.0003: the random roads' step 0.001 s "
                                    "must be a whole number of bump steps"),
    (["--bump-timestep-s", "0"], "--bump-timestep-s: timestep must be in (0,"),
])
def test_bad_compare_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert validate_main(["compare", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_the_api_compares_with_the_same_checks():
    from suite.errors import InputError

    with pytest.raises(InputError, match="masses_kg 200 kg is outside the design range"):
        validate.compare(["skyhook"], masses_kg=(200.0,))
    with pytest.raises(InputError, match="bump_timestep_s 0.0003: the random roads' step"):
        validate.compare(["skyhook"], bump_timestep_s=3e-4)
    # the quick bump step (a tenth of the paper's bump's steps): the same checks and verdict
    result = validate.compare(["skyhook"], masses_kg=(320.0,), delays_s=(0.0,), n_roads=1,
                              bump_timestep_s=1e-3)
    assert result.config.bump_timestep_s == 1e-3
    (standing,) = result.standings
    assert standing.name == "skyhook" and standing.keeps
    assert standing.delay_margin_s == pytest.approx(min(result.standing("skyhook")
                                                        .exact.delay_margin_s))
    assert math.isfinite(standing.gamma1)


def test_the_example_runs_and_writes_its_controller(tmp_path, monkeypatch, capsys):
    # Run as `python examples/lqr_on_a_preset.py DIR` runs it, in this process (a subprocess
    # spent a fresh interpreter's imports on it).
    monkeypatch.setattr(sys, "argv", ["lqr_on_a_preset.py", str(tmp_path)])
    runpy.run_path(str(ROOT / "examples" / "lqr_on_a_preset.py"), run_name="__main__")
    printed = capsys.readouterr().out
    assert "1. " in printed and "my-lqr" in printed
    written = json.loads((tmp_path / "my-lqr.json").read_text())
    assert written["kind"] == "lti" and written["vehicle"]["name"] == "matlab-robust-control"
