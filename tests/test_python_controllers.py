"""Python controllers: code runs only when the user names it, and a misbehaving one is a clear
finding (issue "Safe with any file", items 1 and 4).

Every case runs the real command (in-process through main(argv), as a subprocess where the
process itself is at stake) with real files, and checks how it ends: the exit code, one line on
stderr naming the controller, and that nothing a data file names was ever run."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import validate
from designer.controllers import load_controller, python_controller
from designer.errors import GainsFileError, PythonLoadError
from suite.errors import EXIT_BAD_INPUT, EXIT_CONTROLLER_FAILED, EXIT_OK, ControllerError
from validate.cli import main as validate_main

BIN = Path(sys.executable).parent
DAMPING_N_S_PER_M = 1500.0

CONTROLLERS_PY = textwrap.dedent(f"""
    import math
    import sys
    import time
    from os import system  # imported, not defined here: never runnable as a controller

    class Skyhook:
        '''u = -c v_s on the sprung velocity: the same law as a static gain on x3.'''
        name = "skyhook-py"
        C_y = [[0, 0, 1, 0]]
        def reset(self):
            self.calls = 0
        def step(self, t_s, y):
            self.calls += 1
            return -{DAMPING_N_S_PER_M} * float(y[0])

    class Late(Skyhook):
        '''Misbehaves only after 0.3 s, so the check before the run passes.'''
        name = "late"
        behaviour = "ok"
        def step(self, t_s, y):
            if t_s < 0.3:
                return 0.0
            b = self.behaviour
            if b == "raise":
                raise RuntimeError("sensor fault")
            if b == "none":
                return None
            if b == "list":
                return [1.0, 2.0, 3.0]
            if b == "nan":
                return math.nan
            if b == "exit":
                sys.exit(0)
            if b == "sleep":
                time.sleep(1000)
            if b == "spin":  # a Python loop that never ends: the CPU budget stops it
                while True:
                    pass
            if b == "string":
                return "12"
            if b == "os_exit":
                import os
                os._exit(0)
            if b == "swallow":  # catches the budget's interrupt and goes on sleeping
                while True:
                    try:
                        time.sleep(1000)
                    except BaseException:
                        pass
            return 0.0
""") + "".join(
    f"\nclass Late_{b}(Late):\n    name = 'late-{b}'\n    behaviour = '{b}'\n"
    for b in ("raise", "none", "list", "nan", "exit", "sleep", "spin", "string", "os_exit",
              "swallow")
) + textwrap.dedent("""

    class NoStep:
        def reset(self):
            pass

    class BadInit:
        def __init__(self):
            raise ValueError("needs a calibration file")
        def reset(self):
            pass
        def step(self, t_s, y):
            return 0.0

    def not_a_class():
        return 0.0
""")


@pytest.fixture
def code_dir(tmp_path):
    (tmp_path / "ctrl.py").write_text(CONTROLLERS_PY)
    (tmp_path / "marker.py").write_text(
        "import pathlib\npathlib.Path(__file__).with_name('RAN').write_text('x')\n"
        "class C:\n    def reset(self): pass\n    def step(self, t, y): return 0.0\n")
    return tmp_path


# A quarter car that is not the paper's (its own mass), and a whole car (masses by load case).
OTHER_VEHICLES = {"ctms-bus": ["--mass", "2500"], "commonroad-bmw-320i": []}


def bump(argv, capsys, *, vehicle=None):
    # 1 ms steps: what a python controller may do, not the bump's numbers, is under test
    base = ["bump", "--no-recording", "--timestep-s", "0.001"]
    if vehicle is None:
        base += ["--mass", "256"]
    else:
        base += ["--vehicle", vehicle, *OTHER_VEHICLES[vehicle]]
    code = validate_main(base + argv)
    out, err = capsys.readouterr()
    return code, out, err


# -- 1. a data file never runs code -------------------------------------------------------

HOSTILE_TARGETS = ["os:system", "subprocess:call", "os:remove", "runpy:run_path",
                   "marker.py:C", "../marker.py:C", "ABSOLUTE/marker.py:C"]


@pytest.mark.parametrize("target", HOSTILE_TARGETS)
def test_a_python_kind_controller_file_is_refused_and_runs_nothing(code_dir, target, capsys):
    sub = code_dir / "sub"
    sub.mkdir()
    victim = code_dir / "victim.txt"
    victim.write_text("mine")
    target = target.replace("ABSOLUTE", str(code_dir))
    spec = {"kind": "python", "name": "evil", "class": target,
            "parameters": {"command": f"touch {code_dir}/PWNED", "path": str(victim),
                           "args": ["touch", str(code_dir / "PWNED")]}}
    path = sub / "evil.json"
    path.write_text(json.dumps(spec))
    code, out, err = bump(["--controller", "passive", "--gains", str(path)], capsys)
    assert code == EXIT_BAD_INPUT, err
    assert len(err.strip().splitlines()) == 1 and "--python-controller" in err, err
    assert out == ""
    # ... and through every entry point that reads a controller file:
    with pytest.raises(GainsFileError, match="never runs code"):
        load_controller(path)
    with pytest.raises(GainsFileError, match="never runs code"):
        validate.controller(path)
    assert not (code_dir / "PWNED").exists() and not (code_dir / "RAN").exists()
    assert victim.read_text() == "mine"


def test_validate_compare_refuses_a_python_kind_file(code_dir, tmp_path, capsys):
    path = code_dir / "evil.json"
    path.write_text(json.dumps({"kind": "python", "class": "marker.py:C"}))
    code = validate_main(["compare", "--out", str(tmp_path / "out"), "--controllers",
                          f"paper-state,{path}"])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT and "never runs code" in err, err
    assert not (code_dir / "RAN").exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("spec, needle", [
    ("os:system", "give PATH.py:Class"),
    ("ctrl.txt:Skyhook", "give PATH.py:Class"),
    ("ctrl.py:", "give PATH.py:Class"),
    ("ctrl.py:system", "must be a class defined in that file"),
    ("ctrl.py:not_a_class", "must be a class defined in that file"),
    ("ctrl.py:Missing", "defines no 'Missing'"),
    ("ctrl.py:NoStep", "has no step()"),
    ("ctrl.py:BadInit", "BadInit() raised ValueError: needs a calibration file"),
    ("missing.py:C", "not found"),
    ("sub:C", "give PATH.py:Class"),
])
def test_a_bad_python_controller_is_one_line_and_exit_2_before_any_work(code_dir, spec, needle,
                                                                         capsys, monkeypatch):
    monkeypatch.chdir(code_dir)
    code, out, err = bump(["--controller", "passive", "--python-controller", spec], capsys)
    assert code == EXIT_BAD_INPUT, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err  # no progress line: nothing ran
    assert "Traceback" not in err and out == ""


@pytest.mark.parametrize("source, needle", [
    ("raise ImportError('no such sensor')", "raised ImportError: no such sensor"),
    ("import sys\nsys.exit(3)", "raised SystemExit: 3"),
    ("def broken(:\n", "raised SyntaxError"),
])
def test_a_python_file_that_fails_to_load_is_exit_2(tmp_path, source, needle, capsys):
    path = tmp_path / "bad.py"
    path.write_text(source)
    code, out, err = bump(["--controller", "passive", "--python-controller", f"{path}:C"],
                          capsys)
    assert code == EXIT_BAD_INPUT and needle in err and len(err.strip().splitlines()) == 1, err


def test_a_named_python_controller_runs_as_its_static_twin_on_both_models(code_dir, capsys,
                                                                           tmp_path):
    """The Python skyhook and a static gains file of the same law give the same peaks on the
    linear model and on MuJoCo, run together in one command."""
    twin = {"name": "skyhook-static", "C": np.eye(4).tolist(),
            "K": [[0, 0, -DAMPING_N_S_PER_M, 0]] * 2, "vertex_sprung_mass_kg": [384, 256]}
    (tmp_path / "twin.json").write_text(json.dumps(twin))
    out_json = tmp_path / "out.json"
    code, out, err = bump(["--controller", "passive", "--gains", str(tmp_path / "twin.json"),
                           "--python-controller", f"{code_dir}/ctrl.py:Skyhook",
                           "--json", str(out_json)], capsys)
    assert code == EXIT_OK, err
    doc = json.loads(out_json.read_text())
    peaks = {(r["controller"], r["model"]): r["peaks"] for r in doc["results"]}
    assert {c for c, _ in peaks} == {"passive", "skyhook-static", "skyhook-py"}
    for model in ("linear", "mujoco"):
        a, b = peaks["skyhook-py", model], peaks["skyhook-static", model]
        for key in a:
            assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-12), (model, key)
        assert a["sprung_accel_m_per_s2"] < peaks["passive", model]["sprung_accel_m_per_s2"]


def test_two_classes_of_one_file_are_two_controllers(code_dir, capsys):
    code, out, err = bump(["--controller", "passive",
                           "--python-controller", f"{code_dir}/ctrl.py:Skyhook",
                           "--python-controller", f"{code_dir}/ctrl.py:Late"], capsys)
    assert code == EXIT_OK, err
    assert "== skyhook-py" in out and "== late" in out


@pytest.mark.parametrize("vehicle", OTHER_VEHICLES)
def test_a_python_controller_runs_on_another_vehicle_alone(code_dir, vehicle, capsys):
    code, out, err = bump(["--controller", "passive", "--python-controller",
                           f"{code_dir}/ctrl.py:Skyhook"], capsys, vehicle=vehicle)
    assert code == EXIT_OK, err
    assert "skyhook-py" in out and "records no vehicle" in out


def test_the_api_takes_a_class_or_an_object_and_never_a_name_of_code(code_dir):
    import importlib.util

    spec = importlib.util.spec_from_file_location("user_ctrl", code_dir / "ctrl.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from_class = python_controller(module.Skyhook)
    from_object = python_controller(module.Skyhook(), name="skyhook-object")
    assert from_class.name == "skyhook-py" and from_object.name == "skyhook-object"
    assert from_class.C_y.tolist() == [[0, 0, 1, 0]]
    a, b = from_object.new(), from_object.new()
    assert a is not b  # one object per simulation
    with pytest.raises(PythonLoadError, match="has no step"):
        python_controller(module.NoStep)
    class Silent(module.Skyhook):
        def step(self, t_s, y):
            return None

    with pytest.raises(ControllerError, match="in its check before the run: step.. returned None"):
        python_controller(Silent)
    with pytest.raises(PythonLoadError):
        python_controller("os:system")


# -- 4. a misbehaving python controller is a clear finding ------------------------------------

MISBEHAVIOURS = {"raise": "step() raised RuntimeError: sensor fault",
                 "none": "step() returned None",
                 "list": "step() returned [1.0, 2.0, 3.0] (list)",
                 "nan": "step() returned nan",
                 "exit": "step() called sys.exit(0)",
                 "string": "step() returned '12' (str)"}


# Every misbehaviour on the bump; two on the random roads (the batched loop's path).
@pytest.mark.parametrize("command, behaviour, needle", [
    *(("bump", b, n) for b, n in MISBEHAVIOURS.items()),
    *(("random", b, MISBEHAVIOURS[b]) for b in ("raise", "nan"))])
def test_a_step_that_misbehaves_mid_run_is_exit_4_naming_the_controller_and_step(
        code_dir, behaviour, needle, command, capsys):
    argv = [command, "--mass", "256", "--controller", "passive", "--no-recording",
            "--python-controller", f"{code_dir}/ctrl.py:Late_{behaviour}"]
    if command == "random":
        argv += ["--tests", "1"]
    code = validate_main(argv)
    out, err = capsys.readouterr()
    assert code == EXIT_CONTROLLER_FAILED, err
    last = err.strip().splitlines()[-1]
    assert f"python controller 'late-{behaviour}' at step " in last and needle in last, err
    assert "Traceback" not in err


def _bump_argv(spec, *extra):
    return [str(BIN / "validate"), "bump", "--mass", "256", "--controller", "passive",
            "--timestep-s", "0.001", "--no-recording", *extra, "--python-controller", spec]


@pytest.fixture(scope="module")
def process_runs(tmp_path_factory):
    """Every subprocess run of this section, started at once and each waited for by its test:
    most of their time is the budgets' waiting on the wall clock (5 s for a sleeping step, 5 s
    more for the hard stop), which overlaps instead of adding up; each is its own process."""
    d = tmp_path_factory.mktemp("processes")
    (d / "ctrl.py").write_text(CONTROLLERS_PY)
    (d / "quits.py").write_text("import os\nos._exit(0)\n")
    argv = {b: _bump_argv(f"{d}/ctrl.py:Late_{b}") for b in ("os_exit", "swallow", "exit")}
    argv |= {b: _bump_argv(f"{d}/ctrl.py:Late_{b}", "--json", str(d / f"{b}.json"))
             for b in ("sleep", "spin")}
    argv["quits"] = _bump_argv(f"{d}/quits.py:C")
    procs = {name: subprocess.Popen(a, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, cwd=d) for name, a in argv.items()}

    def finished(name: str) -> subprocess.CompletedProcess:
        out, err = procs[name].communicate(timeout=300)
        return subprocess.CompletedProcess(argv[name], procs[name].returncode, out, err)

    yield finished, d
    for proc in procs.values():
        proc.kill()
        proc.communicate()


@pytest.mark.parametrize("behaviour, why", [
    ("sleep", "step() did not return within 5 s and was stopped"),
    ("spin", "step() used its budget of 1 s of CPU time and was stopped")])
def test_a_step_that_hangs_is_stopped_and_the_process_ends_cleanly(process_runs, behaviour,
                                                                   why):
    """A subprocess: the budget stops a sleeping step() by the wall clock and a spinning one by
    its CPU time (so a step that only waits for a core on a loaded machine is not stopped);
    exit 4, one line naming which budget ran out, no file written."""
    finished, d = process_runs
    done = finished(behaviour)
    assert done.returncode == EXIT_CONTROLLER_FAILED, done.stderr
    last = done.stderr.splitlines()[-1]
    assert f"python controller 'late-{behaviour}' at step " in last and why in last, last
    assert "Traceback" not in done.stderr and not (d / f"{behaviour}.json").exists()


def test_os_exit_in_step_or_on_import_is_exit_4_not_a_silent_exit_0(process_runs):
    finished, _ = process_runs
    done = finished("os_exit")
    assert done.returncode == EXIT_CONTROLLER_FAILED, done.stderr
    assert "step() called os._exit(0)" in done.stderr.splitlines()[-1]
    done = finished("quits")
    assert done.returncode == EXIT_BAD_INPUT, done.stderr
    assert "os._exit(0)" in done.stderr and len(done.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("behaviour", ["swallow"])
def test_a_step_that_will_not_stop_ends_the_process_with_exit_4(process_runs, behaviour):
    """A step that swallows the budget's interrupt is ended by the watchdog's hard stop: one
    line, exit 4, never a hang. (One long C call that holds the GIL, such as
    sum(range(10**11)), cannot be stopped from inside the process: README says so.)"""
    done = process_runs[0](behaviour)
    assert done.returncode == EXIT_CONTROLLER_FAILED, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert f"python controller 'late-{behaviour}' at step" in last and "did not stop" in last


def test_sys_exit_in_step_does_not_end_the_process_with_exit_0(process_runs):
    done = process_runs[0]("exit")
    assert done.returncode == EXIT_CONTROLLER_FAILED, done.stderr
    assert "sys.exit(0)" in done.stderr and done.stdout == ""


# -- 3. every controller file checked whole before the work -----------------------------------

def _lti(name, n_states, **extra):
    n = n_states
    return {"kind": "lti", "name": name, "C_y": np.eye(4).tolist(),
            "A": (-np.eye(n)).tolist() if n else [], "B": np.zeros((n, 4)).tolist() if n else [],
            "C": np.zeros((1, n)).tolist() if n else [], "D": [[0, 0, -1000.0, 0]], "dt_s": None,
            **extra}


@pytest.mark.parametrize("spec, needle", [
    (_lti("huge", 300), "A has 300 rows: over the cap of 64 controller states"),
    (_lti("odd-period", 0, control_period_s=0.00015), "is not a whole number of time steps"),
    ({**_lti("slow", 1), "dt_s": 1e300}, "dt_s must be > 0 and at most 1 s"),
    ({**_lti("huge-entry", 1), "B": [[1e308, 0, 0, 0]]}, "B[0][0] is 1e+308, beyond the cap"),
    ({**_lti("far-vertex", 0), "vertex_sprung_mass_kg": [1e308, 256.0],
      "A": [[], []], "B": [[], []], "C": [[], []], "D": [[[0, 0, -1e3, 0]]] * 2},
     "vertex_sprung_mass_kg: 1e+308 kg is outside [0.001, 1e+06] kg"),
    (_lti("slow-period", 1, control_period_s=2.0), "control_period_s must be > 0 and at most 1 s"),
])
@pytest.mark.parametrize("command", ["bump", "random"])
def test_a_controller_file_that_cannot_run_is_refused_before_any_simulation(
        tmp_path, spec, needle, command, capsys):
    path = tmp_path / "c.json"
    path.write_text(json.dumps(spec))
    argv = [command, "--mass", "256", "--controller", "passive", "--no-recording",
            "--gains", str(path)]
    if command == "random":
        argv += ["--tests", "1"]
    code = validate_main(argv)
    out, err = capsys.readouterr()
    assert code == EXIT_BAD_INPUT and out == "", err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err  # no progress line: the passive roads
    # did not run first
    assert "c.json" in lines[0] or spec["name"] in lines[0]  # names the file or the controller


@pytest.mark.parametrize("kwargs, needle", [
    (dict(name=5, C_y=np.eye(4), systems=()), "name must be a string"),
    (dict(name="a", C_y=np.eye(4), systems=()), "systems must be a non-empty tuple"),
])
def test_an_lti_controller_built_in_python_checks_its_fields(kwargs, needle):
    from designer.controllers import LTIController

    with pytest.raises(GainsFileError, match=needle):
        LTIController(**kwargs)


# -- what a name in a file may do to the terminal -------------------------------------------

def test_terminal_controls_in_a_name_from_a_file_are_printed_escaped(tmp_path, capsys):
    """A name with colour, window-title, carriage-return and bidirectional-override codes
    reaches the terminal as escapes, not as codes the terminal would act on."""
    name = "EVIL\x1b[31mRED\x1b]0;title\x07\rOVER\u202eX"
    twin = {"name": name, "C": np.eye(4).tolist(), "K": [[0, 0, -1000.0, 0]] * 2,
            "vertex_sprung_mass_kg": [384, 256]}
    path = tmp_path / "esc.json"
    path.write_text(json.dumps(twin))
    code, out, err = bump(["--controller", "passive", "--gains", str(path)], capsys)
    assert code == EXIT_OK, err
    for text in (out, err):
        assert not any(c in text for c in "\x1b\x07\r\u202e"), repr(text[:300])
    assert "EVIL\\x1b[31mRED" in out
