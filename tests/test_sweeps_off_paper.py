"""The sweep commands (report, envelope, compare, jitter) on a car that is not the paper's.

Issue 18: a report that ran only the paper's state and output roles (KeyError on a vehicle
given one gains file), delays chosen off the time grid for a 35 ms bound, a jitter sweep that
could not take the user's controller, and paper constants in what a person sees (grey lines
for every mass off 256/320/384 kg, a 50 ms bound on a 35 ms car, "as the paper states" for a
car it never studied). Every check reads what the commands wrote or drew: real simulations,
real files.
"""

import contextlib
import io
import json
import textwrap

import numpy as np
import pytest
from gfm import check_markdown

from designer.vehicles import vehicle_from_toml
from suite.errors import EXIT_BAD_INPUT, EXIT_OK
from validate.cli import main
from validate.present import figures as F
from validate.present.markdown import robustness_markdown
from validate.scenarios import envelope
from validate.scenarios.compare import CompareConfig
from validate.scenarios.report import ReportConfig
from validate.sim.controllers import select_controllers

# A light-SUV corner: its own range (400-520 kg) and a 35 ms bound, which is 3.5 steps of the
# random roads' 1 ms at a tenth of it (the paper's protocol's fifth is 7 ms, its half 17.5 ms).
SUV_TOML = textwrap.dedent("""\
    name = "sweeps-suv"
    source = "written by tests/test_sweeps_off_paper.py: a heavier corner, its own range and bound"
    [quarter_car]
    sprung_mass_kg = 450.0
    unsprung_mass_kg = 50.0
    suspension_stiffness_n_per_m = 25000.0
    suspension_damping_n_s_per_m = 1500.0
    tyre_stiffness_n_per_m = 220000.0
    tyre_damping_n_s_per_m = 0.0
    max_suspension_deflection_m = 0.09
    [design]
    sprung_mass_range_kg = [400.0, 520.0]
    delay_bound_s = 0.035
    [actuator]
    force_limit_n = 1500.0
    """)
# State feedback for it: `designer design --vehicle suv.toml --method fast --population 6
# --generations 8` on this car with a 40 ms bound (certified gamma1 14.67), K1 at 520 kg.
STATE_GAINS = {"name": "suv-state", "feedback": "state", "C": np.eye(4).tolist(),
               "K": [[11360.92, -3536.80, -902.10, 172.46], [19003.44, -2400.68, -795.25, -166.17]],
               "vertex_sprung_mass_kg": [520.0, 400.0]}
PYTHON_CONTROLLER = textwrap.dedent("""\
    class Skyhook:
        '''u = -c v_s: a sky damper on the sprung velocity.'''
        name = "skyhook-py"
        C_y = [[0, 0, 1, 0]]
        def reset(self):
            pass
        def step(self, t_s, y):
            return -2500.0 * float(y[0])
    """)
PAPER_CLAIMS = ("as the paper states", "Tables 2 and 4", "printed entries", "the paper states",
                "significant improvement", "11.25 Hz", "50 ms")


@pytest.fixture(scope="module")
def suv(tmp_path_factory):
    root = tmp_path_factory.mktemp("suv")
    (root / "suv.toml").write_text(SUV_TOML)
    (root / "state.json").write_text(json.dumps(STATE_GAINS))
    (root / "ctrl.py").write_text(PYTHON_CONTROLLER)
    return {"vehicle": str(root / "suv.toml"), "state": str(root / "state.json"),
            "python": f"{root / 'ctrl.py'}:Skyhook", "root": root}


def _main(argv):
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(argv)
    return code, printed.getvalue()


@pytest.fixture(scope="module")
def report(suv):
    out = suv["root"] / "report"
    # The random roads on a 2.5 ms step (2.5 times fewer steps; the delays follow its grid).
    code, printed = _main(["report", "--vehicle", suv["vehicle"], "--gains", suv["state"],
                           "--python-controller", suv["python"], "--reduced",
                           "--random-timestep-s", "2.5e-3", "--out", str(out)])
    assert code == EXIT_OK, printed
    return out, printed


def test_a_report_runs_tabulates_and_plots_exactly_the_controllers_it_is_given(report):
    out, _ = report
    doc = json.loads((out / "report.json").read_text())
    ran = {r["controller"] for b in doc["bumps"] for r in b["results"]}
    assert ran == {"passive", "state", "skyhook-py"}  # no published output feedback
    assert set(doc["certificates"]) == {"suv-state"}
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    # the static file in the state role takes Figs. 3-6; the Python controller its own four
    assert figures == sorted(["fig3_bump_state_0ms.png", "fig4_bump_state_35ms.png",
                              "fig5_rms_ratio_state.png", "fig6_psd_state.png",
                              "c2_bump_0ms.png", "c2_bump_35ms.png", "c2_rms_ratio.png",
                              "c2_psd.png", "robustness.png"])
    md = (out / "report.md").read_text()
    assert check_markdown(md)["tables"] >= 7
    for label in ("Fig. 3", "Fig. 6", "skyhook-py: bump, no delay", "skyhook-py: PSD"):
        assert f"![{label}](figures/" in md
    assert "### skyhook-py, a python controller: peaks of the bump response" in md
    assert "skyhook-py feedback" not in md


def test_a_report_on_another_car_makes_no_paper_claim_and_labels_its_own_bound(report):
    out, printed = report
    md = (out / "report.md").read_text()
    for claim in PAPER_CLAIMS:
        assert claim not in md, claim
    assert "| paper |" not in md  # no column of the paper's numbers for a car it never studied
    assert "delay bound 35 ms" in md and "## Bump peaks" in md
    assert "### Delay beyond the 35 ms design bound" in md
    assert "as the paper states" not in printed and "skyhook-py feedback" not in printed
    assert "Tables 2/4" not in printed and "bump peaks: every run finished" in printed
    # delays on the random roads' 2.5 ms grid: 0, a fifth of the bound (7 ms) floored to it, the
    # bound (14 steps)
    doc = json.loads((out / "report.json").read_text())
    assert doc["random"]["delays_s"] == [0.0, 0.005, 0.035]
    assert {b["delay_s"] for b in doc["bumps"]} == {0.0, 0.035}


def test_every_delay_a_sweep_chooses_lies_on_its_grid_for_any_bound(suv):
    vehicle = vehicle_from_toml(SUV_TOML, source="test")
    full = ReportConfig(vehicle=vehicle)
    assert full.delays_s == (0.0, 0.003, 0.007, 0.01, 0.014, 0.017, 0.021, 0.024, 0.028,
                             0.031, 0.035)
    assert ReportConfig(vehicle=vehicle, random_timestep_s=2.5e-3).psd_delay_s == 0.005
    controllers = select_controllers("passive")
    assert CompareConfig(controllers=controllers, vehicle=vehicle).delays_s == (0.0, 0.017, 0.035)
    assert envelope.delay_map_step_s(0.035, reduced=True) == 0.017
    with pytest.raises(Exception, match="delay map step 0.0175 s is not a whole number"):
        envelope.delay_map(controllers, delay_step_s=0.0175, masses_kg=(400.0,), car=vehicle.car)


def _robustness_rows(vehicle, controller):
    bump = ReportConfig(vehicle=vehicle).bump()
    masses = vehicle.table_masses_kg
    mass_rows = envelope.mass_estimate_map((controller,), errors=(-0.2, 0.0), masses_kg=masses,
                                           car=vehicle.car, bump=bump)
    delay_rows, margins = envelope.delay_map(
        (controller,), masses_kg=masses, car=vehicle.car, bump=bump,
        delay_step_s=envelope.delay_map_step_s(vehicle.delay_bound_s, reduced=True, smoke=True))
    return mass_rows, delay_rows, margins, bump


def test_the_robustness_figure_colours_each_mass_and_draws_the_vehicles_bound(suv, tmp_path):
    from designer.controllers import load_controller
    from validate.sim.controllers import Controller

    vehicle = vehicle_from_toml(SUV_TOML, source="test")
    controller = Controller("state", load_controller(suv["state"]))
    mass_rows, delay_rows, margins, bump = _robustness_rows(vehicle, controller)
    fig = F.robustness_figure(mass_rows, delay_rows, margins, delay_bound_s=0.035, bump=bump)
    by_label = {line.get_label(): line.get_color() for line in fig.axes[0].get_lines()
                if not line.get_label().startswith("_")}
    assert set(by_label) == {f"state, {m:g} kg" for m in (400, 450, 520)}
    assert len(set(by_label.values())) == 3 and "tab:gray" not in by_label.values()
    bounds = [line for line in fig.axes[1].get_lines() if line.get_label().startswith("design")]
    assert [line.get_label() for line in bounds] == ["design bound 35 ms"]
    assert list(bounds[0].get_xdata()) == [35.0, 35.0]
    title = fig._suptitle.get_text()
    assert "35 ms design bound" in title and "50 ms" not in title and "l = 10 m" in title
    md = robustness_markdown(mass_rows, delay_rows, margins, delay_bound_s=0.035, bump=bump)
    assert "Delay beyond the 35 ms design bound" in md and "paper" not in md
    F.save_figure(fig, tmp_path, "robustness")  # drawn to PNG without error


def test_masses_are_coloured_by_rank_and_the_envelope_title_fits_its_figure(suv):
    colours = F.mass_colors([520.0, 400.0, 450.0])
    assert colours == {400.0: "tab:red", 450.0: "tab:green", 520.0: "tab:blue"}
    assert F.mass_colors((256.0, 320.0, 384.0)) == dict(zip((256.0, 320.0, 384.0),
                                                           colours.values(), strict=True))
    many = F.mass_colors(np.linspace(300, 900, 12))
    assert len({tuple(c) for c in many.values()}) == 12
    vehicle = vehicle_from_toml(SUV_TOML, source="test")
    points = envelope.envelope(select_controllers("passive"), gamma2=None,
                               masses_kg=vehicle.table_masses_kg, speeds_kmh=(45.0,),
                               car=vehicle.car, force_limit_n=1500.0)
    fig = F.envelope_figure(points, length_m=10.0)
    lines = [line for line in fig.axes[0].get_lines() if line.get_linestyle() == "-"]
    assert len({line.get_color() for line in lines}) == 3
    fig.canvas.draw()
    box = fig._suptitle.get_window_extent()
    width, height = fig.canvas.get_width_height()
    assert 0 <= box.x0 and box.x1 <= width and box.y1 <= height, (box, width)


def test_jitter_sweeps_the_users_controllers_on_the_vehicles_grid(suv):
    """At the smoke size (the structure of the sweep: its controllers, masses, grid and
    text; the reduced sweep, its figure and its numbers on the paper's car are
    tests/test_beyond_the_loop_cli.py's)."""
    out = suv["root"] / "jitter"
    code, printed = _main(["jitter", "--vehicle", suv["vehicle"], "--gains", suv["state"],
                           "--python-controller", suv["python"], "--smoke", "--out", str(out)])
    assert code == EXIT_OK, printed
    assert "a smoke-size run draws no figure" in printed
    assert sorted(p.name for p in out.iterdir()) == ["jitter.json", "jitter.md", "manifest.json"]
    doc = json.loads((out / "jitter.json").read_text())
    assert doc["sweep"]["designs"] == ["suv-state", "skyhook-py"]  # each named by its file
    assert doc["sweep"]["sprung_masses_kg"] == [400.0, 520.0] and doc["sweep"]["smoke"]
    # 0 to 8 bounds (280 ms) in steps of two bounds, each whole steps of 1 ms
    assert doc["sweep"]["amplitudes_s"] == [round(0.07 * i, 12) for i in range(5)]
    margins = {(m["design"], m["sprung_mass_kg"]): m["margin_s"]
               for m in doc["constant_delay_margin_s"]}
    assert margins[("suv-state", 400.0)] > 0.035 and margins[("skyhook-py", 400.0)] is None
    assert {p["design"] for p in doc["points"]} == {"suv-state", "skyhook-py"}
    md = (out / "jitter.md").read_text()
    assert "paper's designs" not in md and "published gains" not in md
    assert "## suv-state\n" in md and "## skyhook-py\n" in md
    assert "none: not a linear loop" in md
    assert "its numbers are not for conclusions" in md and "## Figure" not in md


def test_jitter_without_a_controller_for_another_car_is_one_line(suv, capsys, tmp_path):
    code = main(["jitter", "--vehicle", suv["vehicle"], "--reduced", "--out",
                 str(tmp_path / "j")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_BAD_INPUT and len(err) == 1
    assert "--controller-file FILE" in err[0] and "--allow-foreign-gains" in err[0]
    assert not (tmp_path / "j").exists()


def test_compare_reports_a_delay_beyond_the_bound_beside_the_ranked_ones(suv):
    out = suv["root"] / "compare"
    code, printed = _main(["compare", "--vehicle", suv["vehicle"], "--controllers", suv["state"],
                           "--masses", "400", "--delays-ms", "0,35,60", "--tests", "1",
                           "--out", str(out)])
    assert code == EXIT_OK, printed
    doc = json.loads((out / "compare.json").read_text())
    assert doc["delays_s"] == [0.0, 0.035, 0.06]
    [state] = [s for s in doc["leaderboard"] if s["controller"] == "suv-state"]
    cells = {c["delay_s"]: c for c in state["cells"]}
    assert set(cells) == {0.0, 0.035, 0.06} and cells[0.06]["rms_ratio_to_passive"]["mujoco"] > 0
    md = (out / "compare.md").read_text()
    assert "| suv-state | 400 | 60 |" in md and "delay bound 35 ms" in md


def test_envelope_maps_a_python_controller_and_labels_the_vehicles_bound(suv):
    """The envelopes scale one rollout (linear controllers only): a Python controller gets the
    robustness maps and says why it has no envelope, instead of refusing the whole command."""
    out = suv["root"] / "envelope"
    code, printed = _main(["envelope", "--vehicle", suv["vehicle"], "--python-controller",
                           suv["python"], "--smoke", "--out", str(out)])
    assert code == EXIT_OK, printed
    doc = json.loads((out / "envelope.json").read_text())
    assert {p["controller"] for p in doc["envelope"]} == {"passive"}
    rows = [r for r in doc["mass_estimate"] if r["controller"] == "skyhook-py"]
    # the smoke size: the range's ends, two estimate errors
    assert len(rows) == 2 * 2 and all(r["peak_accel_mujoco"] > 0 for r in rows)
    assert {r["sprung_mass_kg"] for r in rows} == {400.0, 520.0}
    md = (out / "envelope.md").read_text()
    assert "- skyhook-py: a Python controller may be nonlinear" in md
    assert "### Delay beyond the 35 ms design bound" in md and "50 ms" not in md
