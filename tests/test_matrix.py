"""Issue 18's matrix: every command x vehicle x controller set runs the same experiment.

Each cell runs the real command in-process (tests/cli_run.py) on real files and ends one of two
ways: it finishes with finite numbers for EVERY requested controller in its JSON, or it is exit 2
with one line on stderr and nothing before it (no progress line: no work was done). Which of the
two a cell may end in is written in `outcome()`: a cell the issue says must run is not allowed to
refuse. Sizes are small (1 road, --reduced, a tiny design budget, --no-recording) so the matrix
stays whole (report and envelope at --smoke, their size for "does it run"; jitter at --reduced,
with `-m slow`); cells that fail today are xfail(strict) with what breaks, so a fix forces the
mark off. The default set holds every cell but those `is_slow` names (each car and each kind of
controller still runs every command there).

Vehicles: the paper's car, a preset that is not the paper's, a file written here with its own
range (400-520 kg) and delay bound (35 ms: not a whole number of the 1 ms random-road step's
halves, so a command choosing its delays must choose them on its grid), and the two whole cars.
Controller sets: passive only (what a command runs with no controller given, where it has no
--controller), one static gains file, a state and an output pair, an lti file, a Python
controller, and (bump, random, certify) the published gains asked for by name.
"""

import json
import math
import textwrap
from dataclasses import dataclass

import numpy as np
import pytest
from cli_run import one_line_error, run
from matrix_cells import api_numbers_by_controller, finite_numbers, load_json, missing_controllers

import designer
import validate
from suite.errors import EXIT_BAD_INPUT, InputError

PAPER_STATE_K = [[-2852.9, 2837.2, -2667.6, -43.5], [-2960.8, 2811.7, -2416.0, -46.9]]
PAPER_OUTPUT_K = [[-4970.9, -2866.2], [-4935.6, -2333.0]]
OUTPUT_C = [[1, 0, 0, 0], [0, 0, 1, 0]]

# The test's own car: a light-SUV corner, heavier than the paper's, with its own range, a
# 35 ms bound and an actuator limit (envelope needs one).
SUV_TOML = textwrap.dedent("""\
    name = "matrix-suv"
    source = "written by tests/test_matrix.py: a heavier corner with its own range and bound"
    [quarter_car]
    sprung_mass_kg = 460.0
    unsprung_mass_kg = 50.0
    suspension_stiffness_n_per_m = 24000.0
    suspension_damping_n_s_per_m = 1400.0
    tyre_stiffness_n_per_m = 220000.0
    tyre_damping_n_s_per_m = 0.0
    max_suspension_deflection_m = 0.09
    [design]
    sprung_mass_range_kg = [400.0, 520.0]
    delay_bound_s = 0.035
    [actuator]
    force_limit_n = 1500.0
    """)

PYTHON_CONTROLLER = textwrap.dedent("""\
    class Skyhook:
        '''u = -c v_s: a sky damper on the sprung velocity.'''
        name = "mx-skyhook"
        C_y = [[0, 0, 1, 0]]
        def reset(self):
            pass
        def step(self, t_s, y):
            return -1500.0 * float(y[0])
    """)


@dataclass(frozen=True)
class Car:
    key: str
    whole: bool  # a half or full car: bump and random only, with no --mass
    mass_range_kg: tuple[float, float]  # a corner's design range (whole cars: every corner)
    delay_bound_ms: float
    paper: bool  # the paper's own car: the published gains are not foreign on it


CARS = {
    "paper": Car("paper", False, (256.0, 384.0), 50.0, True),
    "preset": Car("preset", False, (240.0, 360.0), 50.0, False),
    "file": Car("file", False, (400.0, 520.0), 35.0, False),
    "half": Car("half", True, (256.0, 384.0), 50.0, True),
    "full": Car("full", True, (256.0, 384.0), 50.0, True),
}
PRESET_NAMES = {"paper": "paper-table-1", "preset": "matlab-robust-control",
                "half": "paper-half-car", "full": "paper-full-car"}
SETS = ("passive", "static", "pair", "lti", "python", "published")
COMMANDS = ("bump", "random", "report", "envelope", "compare", "jitter", "certify")
QUARTER_ONLY = {"report", "envelope", "compare", "jitter", "certify", "design"}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Per car: its --vehicle argument and controller files designed for its range (a static
    gains file written directly with vertex_sprung_mass_kg at the range ends, as
    designer/data/*.json), one Python controller file for all."""
    root = tmp_path_factory.mktemp("matrix")
    (root / "suv.toml").write_text(SUV_TOML)
    (root / "ctrl.py").write_text(PYTHON_CONTROLLER)
    out = {}
    for key, car in CARS.items():
        lo, hi = car.mass_range_kg
        vertices = [hi, lo]  # K1 at the heavy end (README: vertex convention)
        state = {"name": "mx-state", "feedback": "state", "C": np.eye(4).tolist(),
                 "K": PAPER_STATE_K, "vertex_sprung_mass_kg": vertices}
        output = {"name": "mx-output", "feedback": "output", "C": OUTPUT_C,
                  "K": PAPER_OUTPUT_K, "vertex_sprung_mass_kg": vertices}
        # A sky damper through a first-order filter: x_c' = -20 x_c + v_s, u = -100 x_c - 1000 v_s.
        lti = {"kind": "lti", "name": "mx-lti", "C_y": np.eye(4).tolist(), "A": [[-20.0]],
               "B": [[0, 0, 1, 0]], "C": [[-100.0]], "D": [[0, 0, -1000.0, 0]], "dt_s": None}
        paths = {}
        for kind, doc in (("state", state), ("output", output), ("lti", lti)):
            paths[kind] = root / f"{key}_{kind}.json"
            paths[kind].write_text(json.dumps(doc))
        vehicle = str(root / "suv.toml") if key == "file" else PRESET_NAMES[key]
        out[key] = {"vehicle": vehicle, "python": f"{root / 'ctrl.py'}:Skyhook", **paths}
    return out


# The commands that name a gains file in the role of the paper's state or output feedback by
# that role ("state", "output") and say which file holds it.
BY_ROLE = {"envelope"}
ROLES = {"mx-state": "state", "mx-output": "output"}


def requested(command, cset):
    """The controllers a cell asks for, by the name every result must carry."""
    names = {"passive": [], "static": ["mx-state"], "pair": ["mx-state", "mx-output"],
             "lti": ["mx-lti"], "python": ["mx-skyhook"],
             "published": ["paper-state-feedback", "paper-output-feedback"]}[cset]
    if command in BY_ROLE:
        names = [ROLES.get(n, n) for n in names]
    if command == "certify":
        return {"published": ["paper-state-feedback"]}.get(cset, names)
    if command == "compare":
        return names or ["skyhook"]  # the leaderboard ranks against passive, it is not a row
    return ["passive", *names]  # passive is every simulating command's reference


def controller_args(command, cset, car, f):
    """The command line that asks for the set `cset` of controllers on `car`."""
    gains = {"passive": [], "static": [f["state"]], "pair": [f["state"], f["output"]],
             "lti": [f["lti"]], "python": [], "published": []}[cset]
    python = ["--python-controller", f["python"]] if cset == "python" else []
    foreign = [] if car.paper else ["--allow-foreign-gains"]
    if command in ("bump", "random"):
        chosen = {"passive": ["--controller", "passive"],
                  "published": ["--controller", "all", *foreign]}.get(cset, [])
        return [*chosen, *[a for g in gains for a in ("--gains", str(g))], *python]
    if command == "compare":
        listed = {"passive": "passive", "published": "paper-state,paper-output"}.get(
            cset, ",".join(str(g) for g in gains))
        # With only a Python controller, skyhook is the built-in run beside it.
        return ["--controllers", listed or "skyhook", *python,
                *(foreign if cset == "published" else [])]
    if command == "certify":
        chosen = {"passive": [], "published": ["--paper", "state", *foreign]}.get(cset, [])
        return [*chosen, *[a for g in gains for a in ("--gains", str(g))], *python]
    # report, envelope, jitter: the command's own set, plus what is given.
    return [*[a for g in gains for a in ("--gains", str(g))], *python,
            *(foreign if cset == "published" else [])]


def full_size_cell(command, key, cset):
    """A sweep cell run at --reduced (figures and all) rather than --smoke: jitter, which has
    no smoke size (report and envelope at --reduced with figures on a car that is not the
    paper's: tests/test_sweeps_off_paper.py)."""
    return command == "jitter"


def command_line(command, cset, car, f, out, key):
    """The whole argv of a cell, with small sizes, and the JSON it writes."""
    vehicle = ["--vehicle", f["vehicle"]]
    lo, hi = car.mass_range_kg
    mass = [] if car.whole else ["--mass", f"{lo:g}"]
    bound = ["--delay-ms", f"{car.delay_bound_ms:g}"]
    ctrl = controller_args(command, cset, car, f)
    if command == "bump":
        return (["bump", *vehicle, *mass, *bound, *ctrl, "--timestep-s", "1e-3", "--no-recording", "--json",
                 str(out / "r.json")], out / "r.json")
    if command == "random":
        return (["random", *vehicle, *mass, *bound, *ctrl, "--tests", "1", "--no-recording",
                 "--json", str(out / "r.json")], out / "r.json")
    if command in ("report", "envelope", "jitter"):
        small = ["--random-timestep-s", "5e-3"] if command == "report" else []
        size = "--reduced" if command == "jitter" or full_size_cell(command, key, cset) else "--smoke"
        return ([command, *vehicle, *ctrl, size, *small, "--out", str(out / "d")],
                out / "d" / f"{command}.json")
    if command == "compare":
        # One mass (the range's light end) and one delay (the bound): compare's bumps run at
        # 0.1 ms, and each further mass or delay adds a share of the cell for nothing the
        # matrix asks (every controller with numbers). The default delays (0, half the bound
        # and the bound, chosen on the time grid) on the file car's 35 ms bound in one cell.
        masses = [] if car.whole else ["--masses", f"{lo:g}"]
        delays = [] if (key, cset) in COMPARE_DEFAULT_DELAYS else [
            "--delays-ms", f"{car.delay_bound_ms:g}"]
        return (["compare", *vehicle, *ctrl, *masses, *delays, "--tests", "1", "--out",
                 str(out / "d")], out / "d" / "compare.json")
    if command == "certify":
        return (["certify", *vehicle, *ctrl, "--json", str(out / "c.json")], out / "c.json")
    raise AssertionError(command)


def outcome(command, cset, car):
    """"run": the cell must finish with numbers; "either": a one-line refusal is also right."""
    if car.whole and command in QUARTER_ONLY:
        return "either"  # the command takes a quarter car (the issue asks no more of it)
    if command == "certify" and cset == "python":
        return "either"  # no LMI certificate or exact analysis of Python code
    if command == "certify" and cset == "pair":
        return "either"  # certify takes one controller file: two are refused in one line
    if command == "compare" and cset == "passive":
        return "either"  # compare always runs passive as its reference
    if command == "certify" and cset in ("passive", "published") and not car.paper:
        # The published gains' vertices (256-384 kg) do not span another car's range: a
        # certificate over it cannot be had from them, so a one-line refusal is right.
        return "either"
    return "run"


# Cells that fail today (issue 18, being fixed): each must fail, and an XPASS removes its mark.
XFAIL = {}


SWEEPS = ("report", "envelope", "jitter")


# compare's cells in the default set: every car and every kind of controller file once.
COMPARE_IN_DEFAULT_SET = {("paper", "static"), ("file", "pair"), ("preset", "python"),
                          ("preset", "lti")}
# The compare cells that run the default delays; the others run the bound alone.
COMPARE_DEFAULT_DELAYS = {("file", "pair")}
# envelope's and report's (quarter cars; their whole-car refusals all run): every car and
# every controller set once, the rest with `-m slow` (envelope --smoke is 5-30 s of CPU a
# cell on the 2-core machine, report --smoke 1-15 s; 10 cells of each left the default set).
ENVELOPE_IN_DEFAULT_SET = {("paper", "static"), ("file", "pair"), ("preset", "python"),
                           ("file", "lti"), ("file", "passive")}
REPORT_IN_DEFAULT_SET = {("paper", "pair"), ("file", "static"), ("preset", "python"),
                         ("preset", "lti"), ("file", "passive")}
SUBSET_IN_DEFAULT_SET = {"compare": COMPARE_IN_DEFAULT_SET, "envelope": ENVELOPE_IN_DEFAULT_SET,
                         "report": REPORT_IN_DEFAULT_SET}
# random on the whole cars (3-10 s of CPU a cell): each car and each controller set once in
# the default set (the quarter cars' random cells, 1-2 s each, all run there).
WHOLE_RANDOM_IN_DEFAULT_SET = {("half", "static"), ("half", "pair"), ("half", "published"),
                               ("full", "passive"), ("full", "lti"), ("full", "python")}


def is_slow(command, key, cset):
    """jitter has no size below --reduced (30-60 s of CPU a cell, its certificates and MuJoCo
    runs): its quarter-car cells run with `-m slow`, represented in the default run by
    tests/test_sweeps_off_paper.py (the user's controllers on a vehicle that is not the
    paper's) and tests/test_beyond_the_loop_cli.py (the paper's sweep and its numbers).
    compare, envelope and report (at --smoke) run each car and each kind of controller once
    (SUBSET_IN_DEFAULT_SET), random on the whole cars likewise (WHOLE_RANDOM_IN_DEFAULT_SET),
    the rest with `-m slow`. certify on a whole car solves one LMI per
    load case (about 16 s of CPU a half-car cell, 100 s a full-car one): the half car's
    published gains run in the default set, the other whole-car cells that solve with `-m slow`
    (the refusals of the pair, the lti and the Python controller run in the default set)."""
    if command == "certify" and CARS[key].whole:
        return cset in ("passive", "static", "published") and (key, cset) != ("half", "published")
    if command == "random" and CARS[key].whole:
        return (key, cset) not in WHOLE_RANDOM_IN_DEFAULT_SET
    if (command, key, cset) == ("certify", "paper", "passive"):
        return True  # certify's default is --paper state: the same solve as paper-published
    if command in SUBSET_IN_DEFAULT_SET and not CARS[key].whole:
        return (key, cset) not in SUBSET_IN_DEFAULT_SET[command]
    return command == "jitter" and not CARS[key].whole


def cells():
    for command in COMMANDS:
        for key in CARS:
            for cset in SETS:
                if cset == "published" and command not in ("bump", "random", "certify"):
                    continue  # the other commands run the published gains with nothing given
                reason = XFAIL.get((command, key, cset))
                marks = [pytest.mark.xfail(strict=True, reason=f"issue 18: {reason}")] if reason else []
                marks += [pytest.mark.slow] if is_slow(command, key, cset) else []
                yield pytest.param(command, key, cset, id=f"{command}-{key}-{cset}", marks=marks)


@pytest.mark.parametrize("command, key, cset", list(cells()))
def test_cell(files, tmp_path, capsys, command, key, cset):
    car = CARS[key]
    argv, json_path = command_line(command, cset, car, files[key], tmp_path, key)
    prog = "designer" if command == "certify" else "validate"
    code, out, err = run(prog, argv, capsys)
    if code == EXIT_BAD_INPUT:
        assert outcome(command, cset, car) == "either", \
            f"refused a cell that must run: {err.strip()[-500:]}"
        one_line_error(code, err)
        assert not json_path.exists()
        return
    names = requested(command, cset)
    if command == "certify":
        # exit 1 is certify's verdict "not certified" (or "not static gains: exact analysis only"),
        # with numbers: the certificate's or the exact analysis'.
        assert code in (0, 1), (code, err[-2000:])
        doc = load_json(json_path)
        text = json.dumps(doc)
        for name in names:  # certify takes one controller: its document names it
            assert f"'{name}'" in text or f'"{name}"' in text, (name, text[:500])
        assert list(finite_numbers({k: doc.get(k) for k in ("gamma1", "exact")})), doc
        return
    assert code == 0, (code, err[-2000:])
    doc = load_json(json_path)
    assert not missing_controllers(doc, names), (missing_controllers(doc, names), out[-1500:])
    if command in ("report", "envelope"):  # a smoke-size run says so
        assert doc["smoke"] is not full_size_cell(command, key, cset)
    if command in BY_ROLE:  # each role says which file holds it
        held = {c["controller"]: c["spec_name"] for c in doc["controllers"]}
        for spec_name, role in ROLES.items():
            if role in names:
                assert held[role] == spec_name, held


# -- designer design --method fast, a tiny budget, on every car ---------------------------------

# Output feedback's design on the other quarter cars with `-m slow` (~5 s of CPU each): state
# feedback designs on every car in the default set, output feedback on the paper's.
DESIGN_SLOW = {("output", "preset"), ("output", "file")}


@pytest.mark.parametrize("feedback, key", [
    pytest.param(f, k, id=f"{f}-{k}", marks=[pytest.mark.slow] if (f, k) in DESIGN_SLOW else [])
    for f in ("state", "output") for k in CARS])
def test_design_cell(files, tmp_path, capsys, key, feedback):
    """design makes a controller rather than taking one: its cells are car x feedback. Exit 1
    (not certified within the tiny budget) is its verdict, with the best gains written."""
    car = CARS[key]
    out = tmp_path / "designed.json"
    code, _, err = run("designer", ["design", "--vehicle", files[key]["vehicle"], "--feedback",
                                    feedback, "--method", "fast", "--population", "4",
                                    "--generations", "2", "--workers", "1", "--out", str(out)],
                       capsys)
    if car.whole:
        one_line_error(code, err, "whole car")
        assert not out.exists()
        return
    assert code in (0, 1), (code, err[-2000:])
    doc = load_json(out)
    K = np.asarray(doc["K"], dtype=float)
    assert K.shape == (2, 4 if feedback == "state" else 2) and np.isfinite(K).all()
    assert sorted(doc["vertex_sprung_mass_kg"]) == list(car.mass_range_kg)


# -- the Python API: the same experiment as the command line --------------------------------

def _controllers(cset, f):
    python = designer.python_controller  # a class given as code, not through a file
    module = {}
    exec(compile(PYTHON_CONTROLLER, "ctrl.py", "exec"), module)
    return {"static": [str(f["state"])], "pair": [str(f["state"]), str(f["output"])],
            "lti": [str(f["lti"])], "python": [python(module["Skyhook"])]}[cset]


def _check_api(result, names):
    found = api_numbers_by_controller(result)
    missing = [n for n in names if not found.get(n)]
    assert not missing, (missing, sorted(found))


API_CELLS = [("bump", k, s) for k in ("paper", "file", "full") for s in ("pair", "python")] + \
    [("random", k, s) for k in ("preset", "half") for s in ("static", "lti")] + \
    [("compare", "file", "lti"), ("certify", "file", "static"), ("certify", "paper", "pair")]
API_XFAIL = {}
# With `-m slow` (each ~10 s of CPU on the loaded 2-core machine): the half car's random roads
# run in the default set with the lti file, static gains on the preset; the full car's bump
# with the Python controller, the pair on the paper's car and through the command line.
API_SLOW = {("random", "half", "static"), ("bump", "full", "pair")}


def api_cells():
    for cell in API_CELLS:
        reason = API_XFAIL.get(cell)
        marks = [pytest.mark.xfail(strict=True, reason=f"issue 18: {reason}")] if reason else []
        marks += [pytest.mark.slow] if cell in API_SLOW else []
        yield pytest.param(*cell, id="api-" + "-".join(cell), marks=marks)


@pytest.mark.parametrize("entry, key, cset", list(api_cells()))
def test_api_cell(files, entry, key, cset):
    car, f = CARS[key], files[key]
    ctrls = _controllers(cset, f)
    names = requested("bump", cset)[1:]
    lo, _ = car.mass_range_kg
    delay_s = car.delay_bound_ms / 1e3
    where = {"mass_kg": lo} if not car.whole else {"load_case": "empty"}
    if entry == "bump":
        extra = {"bump_side": "both"} if car.whole else {}
        result = validate.bump(["passive", *ctrls], vehicle=f["vehicle"], delay_s=delay_s,
                               timestep_s=1e-3, **where, **extra)
    elif entry == "random":
        result = validate.random_road(["passive", *ctrls], vehicle=f["vehicle"], delay_s=delay_s,
                                      n_roads=1, **where)
    elif entry == "compare":
        # One mass and one delay, as the command line's compare cells (a second and third
        # mass tripled the cell, 40 s, for nothing it checks: every controller with numbers).
        masses = None if car.whole else (lo,)
        result = validate.compare(ctrls, vehicle=f["vehicle"], masses_kg=masses,
                                  delays_s=(delay_s,), n_roads=1)
    else:
        for path in ctrls:
            cert = designer.certify(path, vehicle=f["vehicle"])
            assert math.isfinite(cert.gamma1) or not cert.certified, cert
        return
    _check_api(result, ["passive", *names])


def test_a_refused_api_call_does_no_work_and_names_the_value(files):
    """The API's refusal is the command line's: an InputError naming the value, before work."""
    with pytest.raises(InputError, match="mass_kg"):
        validate.bump(["passive"], vehicle=files["file"]["vehicle"], mass_kg=256.0)
