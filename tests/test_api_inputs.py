"""Every public function of `validate` and `designer` checks its arguments before any work:
a wrong type or value raises the documented InputError (exactly the class listed here), its
message names the keyword, it comes before any simulation, design or write (no progress
line, within a fraction of a second), and every keyword of every public function is covered.
The docstrings document every keyword (units in brackets), what is returned and what is
raised."""

from __future__ import annotations

import inspect
import math
import os
import re
import time

import control
import numpy as np
import pytest

import designer
import validate
from designer.errors import GainsFileError, ParameterError, PythonLoadError
from designer.ga import GASettings
from designer.parameters import PAPER_CAR
from designer.vehicles import PAPER_VEHICLE
from mjcf.errors import ModelError
from suite.errors import ClusterError, InputError
from validate.errors import RoadError, ScenarioError

MODULES = {"validate": validate, "designer": designer}
ROAD = os.path.join(os.path.dirname(__file__), "data", "roads", "handmade_straight.crg")
PROGRESS: list[str] = []


class Skyhook:
    """A Python controller: u = -c dz_s/dt [N]."""

    def reset(self) -> None:
        pass

    def step(self, t_s: float, y: np.ndarray) -> float:
        return -2500.0 * float(y[2])


class NoStep:
    def reset(self) -> None:
        pass


def _base(function: str, tmp: str) -> dict:
    """Good arguments of each function, into which one bad one is put."""
    gains = designer.paper_gains("state")
    return {
        "validate.bump": dict(controllers=["passive"], mass_kg=320.0, progress=PROGRESS.append),
        "validate.random_road": dict(controllers=["passive"], mass_kg=320.0, n_roads=1,
                                     progress=PROGRESS.append),
        "validate.road": dict(path=ROAD, controllers=["passive"], speed_kmh=36.0, mass_kg=320.0,
                              progress=PROGRESS.append),
        "validate.frf": dict(controllers=["state"], frequencies_hz=[2.0], timestep_s=4e-4),
        "validate.compare": dict(progress=PROGRESS.append),  # the built-ins: minutes of work
        "validate.controller": dict(obj="passive"),
        "validate.load_vehicle": dict(name_or_path=None),
        "designer.certify": dict(gains=gains),
        "designer.exact_analysis": dict(controller=gains),
        "designer.design": dict(progress=False),
        "designer.plant": dict(car=PAPER_CAR),
        "designer.paper_gains": dict(feedback="state"),
        "designer.load_controller": dict(path=os.path.join(tmp, "missing.json")),
        "designer.save_controller": dict(controller=gains, path=os.path.join(tmp, "out.json")),
        "designer.lti_from_control": dict(system=control.ss([], [], [], [[0.0, 0.0, -1e3, 0.0]]),
                                          name="k", C_y=np.eye(4)),
        "designer.python_controller": dict(obj=Skyhook),
    }[function]


TF_IMPROPER = control.tf([1.0, 0.0, 0.0], [1.0])          # s^2: more zeros than poles
SS_DT_TRUE = control.ss([], [], [], [[0.0, 0.0, -1e3, 0.0]], True)
TF_4_IN = control.tf([[[1.0]] * 4], [[[1.0, 1.0]] * 4])   # one output, four inputs, proper
SS_TWO_OUT = control.ss([], [], [], np.ones((2, 4)))

# (function, keyword, bad value, error class). The error class is exact (no subclass).
SHARED_LOOP = [
    ("controllers", [], InputError), ("controllers", 5, InputError),
    ("controllers", [None], InputError), ("controllers", ["nope"], InputError),
    ("controllers", ["passive", "passive"], InputError),
    ("controllers", [TF_IMPROPER], GainsFileError), ("controllers", [SS_DT_TRUE], GainsFileError),
    ("mass_kg", "256", InputError), ("mass_kg", True, InputError),
    ("mass_kg", math.nan, InputError), ("mass_kg", -1.0, InputError),
    ("mass_kg", 10**400, InputError), ("mass_kg", 500.0, InputError),
    ("delay_s", "0.01", InputError), ("delay_s", -0.01, InputError),
    ("delay_s", math.inf, InputError), ("delay_s", 1e6, ScenarioError),  # 1e6 ran
    ("vehicle", 5, InputError), ("vehicle", "no-such-preset", InputError),
    ("vehicle", "", InputError),
    ("timestep_s", 0, InputError), ("timestep_s", "1e-4", InputError),
    ("timestep_s", 0.5, ModelError),
    ("effects", "x", InputError),
    ("estimated_mass_kg", "x", InputError), ("estimated_mass_kg", math.inf, InputError),
    ("estimated_mass_kg", 1000.0, InputError),
    ("delay_profile", "x", InputError),
    ("mass_estimator", 5, InputError), ("mass_estimator", "kalman", InputError),
    ("load_events", 5, InputError), ("load_events", [5], InputError),
    ("allow_mass_outside_range", "no", InputError), ("allow_mass_outside_range", 1, InputError),
    ("allow_foreign_gains", None, InputError),
    ("progress", 5, InputError),
]
ROAD_ONLY = {"estimated_mass_kg", "delay_profile", "mass_estimator", "load_events"}
CASES = (
    [("validate.bump", k, v, e) for k, v, e in SHARED_LOOP]
    + [("validate.bump", "delay_s", 0.00011, ScenarioError),  # not whole steps of 1e-4 s
       ("validate.bump", "road", "x", InputError),
       ("validate.bump", "load_case", "full", InputError),  # a quarter car has none
       ("validate.bump", "bump_side", "left", InputError)]
    + [("validate.random_road", k, v, e) for k, v, e in SHARED_LOOP]
    + [("validate.random_road", "delay_s", 0.0011, ScenarioError),  # not whole steps of 1 ms
       ("validate.random_road", "road_class", 5, InputError),
       ("validate.random_road", "road_class", "Z", InputError),
       ("validate.random_road", "speed_kmh", "72", InputError),
       ("validate.random_road", "speed_kmh", 0, InputError),
       ("validate.random_road", "n_roads", 0, InputError),
       ("validate.random_road", "n_roads", True, InputError),
       ("validate.random_road", "n_roads", 1.0, InputError),
       ("validate.random_road", "seed", -1, InputError),
       ("validate.random_road", "seed", 1.5, InputError),
       ("validate.random_road", "seed", True, InputError),
       ("validate.random_road", "seed", "0", InputError),
       ("validate.random_road", "load_case", "full", InputError),
       ("validate.random_road", "coherence", "in_phase", InputError)]
    + [("validate.road", k, v, e) for k, v, e in SHARED_LOOP if k not in ROAD_ONLY]
    + [("validate.road", "path", 5, InputError),
       ("validate.road", "speed_kmh", "36", InputError),
       ("validate.road", "speed_kmh", 0, InputError),
       ("validate.road", "speed_kmh", 35.0, RoadError),  # 2 cm samples: not whole 1 ms steps
       ("validate.road", "track_offset_m", math.nan, InputError),
       ("validate.road", "track_offset_m", 50.0, RoadError),
       ("validate.road", "lead_in_s", -1.0, InputError),
       ("validate.road", "resample", "yes", InputError),
       ("validate.road", "fill_nan", "zero", InputError),
       ("validate.road", "load_case", "full", InputError)]
    + [("validate.frf", "controllers", 5, InputError),
       ("validate.frf", "vehicle", "no-such-car", InputError),
       ("validate.frf", "mass_kg", "256", InputError),
       ("validate.frf", "delay_s", -1.0, InputError),
       ("validate.frf", "load_case", "full", InputError),  # a quarter car has no load cases
       ("validate.frf", "post", "pitch", InputError),  # nor posts
       ("validate.frf", "frequencies_hz", [1.0, 1.0], ScenarioError),
       ("validate.frf", "amplitude_m_per_s", 2.0, ScenarioError),
       ("validate.frf", "timestep_s", 0, InputError),
       ("validate.frf", "allow_mass_outside_range", "yes", InputError),
       ("validate.frf", "allow_foreign_gains", 1, InputError)]
    + [("validate.compare", "controllers", [], InputError),
       ("validate.compare", "controllers", ["passive"], InputError),
       ("validate.compare", "controllers", [5], InputError),
       ("validate.compare", "vehicle", 5, InputError),
       ("validate.compare", "masses_kg", "300", InputError),
       ("validate.compare", "masses_kg", [], InputError),
       ("validate.compare", "masses_kg", [True], InputError),
       ("validate.compare", "masses_kg", [200.0], InputError),
       ("validate.compare", "masses_kg", np.array([320.0, 200.0]), InputError),  # read whole
       ("validate.compare", "gamma2", 1e300, InputError),
       ("validate.compare", "delays_s", [-1.0], InputError),
       ("validate.compare", "delays_s", 0.05, InputError),
       ("validate.compare", "delays_s", [0.00011], ScenarioError),
       ("validate.compare", "delays_s", [0.06], InputError),  # all beyond the 50 ms bound
       ("validate.compare", "delays_s", [0.0, 2.0], ScenarioError),  # over the 1 s cap
       ("validate.compare", "n_roads", 0, InputError),
       ("validate.compare", "seed", -1, InputError),
       ("validate.compare", "bump_timestep_s", 3e-4, InputError),  # 1 ms not whole steps of it
       ("validate.compare", "bump_timestep_s", "1e-3", InputError),
       ("validate.compare", "gamma2", "20", InputError),
       ("validate.compare", "gamma2", 0, InputError),
       ("validate.compare", "effects", 1, InputError),
       ("validate.compare", "allow_mass_outside_range", "yes", InputError),
       ("validate.compare", "allow_foreign_gains", 0, InputError),
       ("validate.compare", "progress", "x", InputError)]
    + [("validate.controller", "obj", None, InputError),
       ("validate.controller", "obj", 5, InputError),
       ("validate.controller", "obj", "nope", InputError),
       ("validate.controller", "obj", "a\0b.json", InputError),
       ("validate.controller", "obj", TF_IMPROPER, GainsFileError),
       ("validate.controller", "obj", SS_DT_TRUE, GainsFileError),
       ("validate.controller", "obj", SS_TWO_OUT, GainsFileError),
       ("validate.controller", "name", 5, InputError),
       ("validate.controller", "name", "", InputError),
       ("validate.controller", "name", "lone \ud800 surrogate", InputError),
       ("validate.controller", "name", "line\nbreak", InputError),
       ("validate.controller", "C_y", "x", InputError),
       ("validate.controller", "C_y", np.full((4, 4), np.nan), InputError),
       ("validate.controller", "C_y", np.ones((4, 3)), InputError),
       ("validate.controller", "C_y", np.zeros((1, 4)), InputError),
       ("validate.controller", "C_y", [[True, False, False, False]], InputError),
       ("validate.controller", "C_y", np.eye(4), InputError),  # "passive" takes no C_y
       ("validate.controller", "vehicle", 3.5, InputError),
       ("validate.controller", "allow_foreign_gains", "yes", InputError),
       ("validate.load_vehicle", "name_or_path", 5, ParameterError),
       ("validate.load_vehicle", "name_or_path", "nope", ParameterError),
       ("validate.load_vehicle", "name_or_path", "", ParameterError)]
    + [("designer.certify", "gains", None, GainsFileError),
       ("designer.certify", "gains", 5, GainsFileError),
       ("designer.certify", "gains", "", GainsFileError),
       ("designer.certify", "vehicle", 5, ParameterError),
       ("designer.certify", "gamma2", "20", ParameterError),
       ("designer.certify", "gamma2", -1.0, ParameterError),
       ("designer.certify", "gamma2", True, ParameterError),
       ("designer.certify", "gamma2", 1e300, ParameterError),  # was an OverflowError
       ("designer.certify", "delay_variation", "rate:1", ParameterError),
       ("designer.certify", "delay_variation", "slow", ParameterError),
       ("designer.certify", "delay_variation", 0.5, ParameterError),
       ("designer.certify", "gamma2", 1e-300, ParameterError),  # was a LinAlgError
       ("designer.certify", "delay_bound_s", "0.05", ParameterError),
       ("designer.certify", "delay_bound_s", 0, ParameterError),
       ("designer.certify", "delay_bound_s", math.nan, ParameterError),
       ("designer.certify", "delay_bound_s", 1e9, ParameterError),  # never ended
       ("designer.certify", "delay_bound_s", 1e-9, ParameterError),
       ("designer.certify", "allow_foreign_gains", 0, ParameterError),
       ("designer.exact_analysis", "controller", None, GainsFileError),
       ("designer.exact_analysis", "controller", TF_4_IN, GainsFileError),
       ("designer.exact_analysis", "vehicle", [], ParameterError),
       ("designer.exact_analysis", "delay_bound_s", -1.0, ParameterError),
       ("designer.exact_analysis", "delay_bound_s", 1e6, ParameterError),  # never ended
       ("designer.design", "vehicle", 5, ParameterError),
       ("designer.design", "feedback", 5, ParameterError),
       ("designer.design", "feedback", "full", ParameterError),
       ("designer.design", "C", "x", ParameterError),
       ("designer.design", "C", np.zeros((1, 4)), ParameterError),
       ("designer.design", "C", np.ones((4, 3)), ParameterError),
       ("designer.design", "C", np.ones((5, 4)), ParameterError),
       ("designer.design", "method", "slow", ParameterError),
       ("designer.design", "gamma2", -1, ParameterError),
       ("designer.design", "gamma2", 1e160, ParameterError),
       ("designer.design", "seed", -1, ParameterError),
       ("designer.design", "seed", 1.5, ParameterError),
       ("designer.design", "settings", "x", ParameterError),
       ("designer.design", "settings", GASettings(), ParameterError),  # method "fast"
       ("designer.design", "n_workers", 0, ParameterError),
       ("designer.design", "n_workers", 2.0, ParameterError),
       ("designer.design", "n_workers", 10**6, ParameterError),
       ("designer.design", "scheduler", 5, ParameterError),
       ("designer.design", "scheduler", "nope", ClusterError),
       ("designer.design", "progress", "yes", ParameterError),
       ("designer.plant", "car", 5, ParameterError),
       ("designer.plant", "car", None, ParameterError),
       ("designer.paper_gains", "feedback", 5, ParameterError),
       ("designer.paper_gains", "feedback", [], ParameterError),
       ("designer.paper_gains", "feedback", "full", ParameterError),
       ("designer.load_controller", "path", 5, GainsFileError),
       ("designer.load_controller", "path", None, GainsFileError),
       ("designer.load_controller", "path", "", GainsFileError),
       ("designer.save_controller", "controller", 5, GainsFileError),
       ("designer.save_controller", "path", 5, ParameterError),
       ("designer.save_controller", "path", "", ParameterError),
       ("designer.lti_from_control", "system", None, GainsFileError),
       ("designer.lti_from_control", "system", TF_IMPROPER, GainsFileError),
       ("designer.lti_from_control", "system", SS_DT_TRUE, GainsFileError),
       ("designer.lti_from_control", "system", SS_TWO_OUT, GainsFileError),
       ("designer.lti_from_control", "name", None, ParameterError),
       ("designer.lti_from_control", "name", 5, ParameterError),
       ("designer.lti_from_control", "C_y", "x", ParameterError),
       ("designer.lti_from_control", "C_y", [[np.nan, 0, 1, 0]], ParameterError),
       ("designer.lti_from_control", "vehicle", 5, ParameterError),
       ("designer.lti_from_control", "control_period_s", 0, ParameterError),
       ("designer.lti_from_control", "control_period_s", True, ParameterError),
       ("designer.python_controller", "name", 5, ParameterError),
       ("designer.python_controller", "C_y", "x", ParameterError)]
    + [("designer.python_controller", "obj", 5, PythonLoadError),
       ("designer.python_controller", "obj", NoStep, PythonLoadError),
       ("validate.controller", "obj", NoStep, PythonLoadError),
       ("validate.bump", "controllers", [NoStep()], PythonLoadError)]
)


def _function(qualified: str):
    module, name = qualified.split(".")
    return getattr(MODULES[module], name)


def _label(case) -> str:
    function, keyword, value, _ = case
    return f"{function}-{keyword}={type(value).__name__}:{str(value)[:20]}"


@pytest.fixture(scope="module", autouse=True)
def warm():
    """Load what every call needs once, so that the time of a refusal is the checks' alone."""
    import designer.cli.certify  # noqa: F401  (the modules the functions import when called)
    import designer.cli.design  # noqa: F401
    import designer.evaluator  # noqa: F401
    import designer.lmi  # noqa: F401
    import designer.search  # noqa: F401
    validate.controller(control.tf([-1.0], [0.01, 1.0]), C_y=[[0.0, 0.0, 1.0, 0.0]])
    designer.load_vehicle("ctms-bus")


@pytest.mark.parametrize("case", CASES, ids=_label)
def test_a_bad_argument_is_refused_naming_its_keyword_before_any_work(case, tmp_path):
    function, keyword, value, error = case
    kwargs = {**_base(function, str(tmp_path)), keyword: value}
    PROGRESS.clear()
    started = time.perf_counter()
    with pytest.raises(InputError) as info:
        _function(function)(**kwargs)
    elapsed = time.perf_counter() - started
    assert type(info.value) is error, f"{type(info.value).__name__}: {info.value}"
    message = str(info.value)
    assert re.search(rf"(^|\W){re.escape(keyword)}(\W|$)", message), message
    assert "\n" not in message and len(message) < 400, message
    # Before any work: no simulation started, nothing written, only checks.
    assert PROGRESS == [] and os.listdir(tmp_path) == []
    assert elapsed < 1.0, f"{elapsed:.2f} s: work ran before the refusal"


def _parameters(fn) -> list[str]:
    return [p for p in inspect.signature(fn).parameters]


def _public_functions() -> list[tuple[object, list[str]]]:
    """Each public function once, with the names it is exported under."""
    names: dict[object, list[str]] = {}
    for module_name, module in MODULES.items():
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj):
                names.setdefault(obj, []).append(f"{module_name}.{name}")
    return sorted(names.items(), key=lambda item: item[1][0])


PUBLIC = _public_functions()


def test_every_keyword_of_every_public_function_is_tried_with_a_bad_value():
    tried = {(f, k) for f, k, _, _ in CASES}
    missing = [f"{names[0]}({k})" for fn, names in PUBLIC for k in _parameters(fn)
               if not any((q, k) in tried for q in names)]
    assert not missing, missing
    assert len(PUBLIC) >= 14


def test_numpy_scalars_are_numbers_and_the_run_is_the_same():
    plain = validate.bump(["passive"], mass_kg=320.0, delay_s=0.0, timestep_s=1e-3)
    numpy = validate.bump(["passive"], mass_kg=np.float64(320.0), delay_s=np.float32(0.0),
                          timestep_s=np.float64(1e-3))
    np.testing.assert_array_equal(plain.outcomes[0].mujoco.state, numpy.outcomes[0].mujoco.state)
    spec = designer.lti_from_control(control.ss([], [], [], np.array([[0, 0, -1000, 0]])),
                                     name="k", C_y=np.eye(4, dtype=np.int64),
                                     control_period_s=np.float32(1e-3))
    assert spec.systems[0].D.tolist() == [[0.0, 0.0, -1000.0, 0.0]]


def test_python_control_time_bases():
    """dt 0 or None: continuous; dt > 0: discrete at that sample time; dt=True refused."""
    D = [[0.0, 0.0, -1e3, 0.0]]
    assert validate.controller(control.ss([], [], [], D, 0)).spec.dt_s is None
    assert validate.controller(control.ss([], [], [], D, None)).spec.dt_s is None
    discrete = validate.controller(control.ss([[0.5]], [[1.0, 0, 0, 0]], [[1.0]], [[0.0] * 4],
                                              np.float64(0.002)))
    assert discrete.spec.dt_s == 0.002 and discrete.spec.is_discrete
    with pytest.raises(GainsFileError, match=r"dt=True .*unspecified sample time"):
        validate.controller(control.tf([1.0], [1.0, 0.5], True), C_y=[[0.0, 0.0, 1.0, 0.0]])
    with pytest.raises(GainsFileError, match="improper"):
        designer.lti_from_control(control.tf([1.0, 0.0], [1.0]), name="d", C_y=[[0, 0, 1, 0]])
    proper = control.tf([1.0, 0.0], [0.01, 1.0])  # a filtered derivative: as many zeros as poles
    assert validate.controller(proper, C_y=[[0, 0, 1, 0]]).spec.order == 1


def test_a_python_controller_runs_as_given_and_as_the_same_linear_law():
    """A class and an object with reset()/step() run through the API like the static linear
    controller u = -2500 dz_s/dt they compute (same trajectories to the last digit)."""
    lti = validate.controller(control.ss([], [], [], [[0.0, 0.0, -2500.0, 0.0]]), name="lti")
    obj = validate.controller(Skyhook(), name="object")
    result = validate.bump([Skyhook, obj, lti], mass_kg=320.0, delay_s=0.01, timestep_s=1e-3)
    by_class, by_object, linear = result.outcomes
    assert by_class.controller.name == "Skyhook" and by_class.controller.kind == "python"
    for outcome in (by_class, by_object):
        np.testing.assert_array_equal(outcome.mujoco.state, linear.mujoco.state)
    assert linear.comparison.mujoco.peaks["actuator_force_n"] > 100.0


def test_save_controller_refuses_before_writing(tmp_path):
    folder = tmp_path / "a-folder"
    folder.mkdir()
    (folder / "kept.txt").write_text("mine")
    with pytest.raises(InputError, match="path"):
        designer.save_controller(designer.paper_gains("state"), folder)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="path"):
        designer.save_controller(designer.paper_gains("state"), fifo)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-folder", "fifo"]
    assert (folder / "kept.txt").read_text() == "mine"
    designer.save_controller(designer.paper_gains("state"), tmp_path / "ok.json")
    np.testing.assert_array_equal(designer.load_controller(tmp_path / "ok.json").K,
                                  designer.paper_gains("state").K)


def test_the_vehicle_argument_takes_a_name_a_path_or_a_vehicle(tmp_path):
    assert designer.load_vehicle(None) is PAPER_VEHICLE
    assert validate.controller("passive", vehicle=PAPER_VEHICLE).is_passive
    bus = designer.load_vehicle("ctms-bus")
    assert designer.plant(bus).A.shape == (4, 4)
    with pytest.raises(InputError, match="whole car"):
        designer.load_vehicle("paper-half-car")


@pytest.mark.parametrize("keyword, value", [
    ("C", "x"), ("C", [["1", 0, 0, 0]]), ("K", [[True], [1.0]]), ("K", [[1.0], [math.nan]]),
    ("vertex_sprung_mass_kg", "ab"), ("vertex_sprung_mass_kg", (384.0, "256")), ("name", 5)])
def test_gains_built_in_python_take_numbers_only(keyword, value):
    """designer.Gains refuses what np.asarray would have turned into numbers ("1", True)."""
    good = dict(C=[[0.0, 0.0, 1.0, 0.0]], K=[[-2000.0], [-1500.0]],
                vertex_sprung_mass_kg=(384.0, 256.0))
    with pytest.raises(GainsFileError, match=rf"^{keyword}\W"):
        designer.Gains(**{**good, keyword: value})
    assert designer.Gains(**good).K.shape == (2, 1)


@pytest.mark.parametrize("make, keyword", [
    (lambda: validate.Effects(one_sided_tyre="yes"), "one_sided_tyre"),
    (lambda: validate.Effects(bump_stops=1), "bump_stops"),
    (lambda: validate.Effects(actuator_force_limit_n="5"), "actuator_force_limit_n"),
    (lambda: validate.Effects(actuator_lag_s=True), "actuator_lag_s"),
    (lambda: validate.Bump(height_m=True), "bump_height_m"),
    (lambda: validate.Bump(length_m="10"), "bump_length_m"),
    (lambda: validate.Bump(speed_m_per_s=10**400), "speed_m_per_s")])
def test_the_exported_value_classes_take_booleans_and_numbers_only(make, keyword):
    with pytest.raises(InputError, match=rf"^{keyword} must be"):
        make()
    assert validate.Bump(height_m=np.float32(0.05)).duration_s == pytest.approx(0.8)
    assert validate.Effects(bump_stops=np.bool_(True)).any
