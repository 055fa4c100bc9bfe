"""The Python API of `designer`: certify gains and design them as functions that return the
typed results of the commands (`designer.lmi.Certificate`, `designer.search.DesignResult`),
with the same checks: gains designed for another vehicle are refused unless
`allow_foreign_gains`, and scheduled vertices must span the vehicle's design range.

    import designer
    cert = designer.certify(designer.paper_gains("state"))
    cert.is_feasible, cert.gamma1
    result = designer.design(vehicle="ctms-bus", feedback="state")
    designer.save_controller(result.gains, "bus-state.json")

Every argument is checked before any work (suite.checks): a wrong type or value raises an
InputError naming the keyword and the value, a `designer.errors.ParameterError` for a
parameter and a `designer.errors.GainsFileError` for a controller or gains argument (both
are InputErrors). A number is an int or a float (numpy scalars too), never a boolean or a
string; a matrix is nested lists or an array of finite numbers.
"""

from __future__ import annotations

import os
from importlib import resources
from typing import Any

import numpy as np

import designer.controllers as _controllers
import designer.gains as _gains
import designer.model as _model
import designer.vehicles as _vehicles
from designer.controllers import (
    LTIController,
    PythonController,
    as_run_on,
    controller_note,
    exact_grid_of,
)
from designer.errors import GainsFileError, ParameterError
from designer.gains import Gains
from designer.parameters import DEFAULT_GAMMA2, N_STATES, QuarterCar
from designer.vehicles import Vehicle
from suite import checks, files
from suite.errors import ClusterError, InputError

__all__ = ["certify", "design", "exact_analysis", "load_vehicle", "preset_names", "Vehicle", "plant",
           "Gains", "LTIController", "PythonController", "paper_gains", "load_controller",
           "save_controller", "lti_from_control", "python_controller"]

_SPECS = (Gains, LTIController, PythonController)
_VEHICLE_LIKE = "a preset name, the path of a vehicle file or a designer.Vehicle"


def vehicle_of(value: Any, *, keyword: str = "vehicle",
               error: type[InputError] = ParameterError) -> Vehicle:
    """The vehicle a `vehicle=` argument names: None (the paper's), a preset name, a vehicle
    TOML file or a Vehicle. `error` (naming `keyword`) for another type, or a name that is
    neither a preset nor a file; a vehicle file's own errors name the file and the key."""
    if isinstance(value, Vehicle):
        return value
    if value is None:
        return _vehicles.load_vehicle(None)
    if not checks.is_path(value):
        raise error(f"{keyword} must be {_VEHICLE_LIKE}, or None, got {checks.show(value)}")
    text = checks.path(keyword, value, error=error)
    text = os.fspath(text)
    is_preset_file = ("/" not in text and "\\" not in text and not text.startswith(".")
                      and resources.files(_vehicles.PRESET_PACKAGE).joinpath(f"{text}.toml").is_file())
    if not is_preset_file and not os.path.exists(text):
        raise error(f"{keyword} {text!r} is neither a preset "
                    f"({', '.join(_vehicles.preset_names())}) nor a vehicle file")
    return _vehicles.load_vehicle(text)


def _spec_of(value: Any, *, keyword: str, kinds: tuple[type, ...] = _SPECS,
             what: str = "a controller object (Gains, LTIController, PythonController) or the "
                         "path of a controller file") -> Any:
    """A controller spec given as an object of `kinds` or the path of a file (loaded and
    checked whole); GainsFileError naming `keyword` otherwise."""
    if isinstance(value, kinds):
        return value
    if checks.is_path(value):
        return _controllers.load_controller(checks.path(keyword, value, error=GainsFileError))
    raise GainsFileError(f"{keyword} must be {what}, got {checks.show(value)}")


def control_system(system: Any, *, n_inputs: int, keyword: str = "system") -> Any:
    """A python-control StateSpace or TransferFunction checked as a controller from
    `n_inputs` measurements to one force, as a StateSpace: proper (no more zeros than poles),
    a time base that is 0 or None (continuous) or a sample time [s] > 0 (`dt=True`, an
    unspecified sample time, is refused), finite matrices. GainsFileError naming `keyword`."""
    import control

    if not isinstance(system, control.StateSpace | control.TransferFunction):
        raise GainsFileError(f"{keyword} must be a python-control StateSpace or "
                             f"TransferFunction, got {checks.show(system)}")
    dt = system.dt
    if dt is not None and not (checks.is_number(dt) and (dt == 0 or 0 < dt < np.inf)):
        hint = (" (dt=True is a discrete system of unspecified sample time: give the sample "
                "time in seconds)" if dt is True else "")
        raise GainsFileError(f"{keyword}.dt must be 0 or None (continuous time) or a sample time "
                             f"[s] > 0, got {checks.show(dt)}{hint}")
    if isinstance(system, control.TransferFunction):
        num, den = (getattr(system, f"{k}_list", None) or getattr(system, k) for k in ("num", "den"))
        for i in range(system.noutputs):
            for j in range(system.ninputs):
                n, d = (np.trim_zeros(np.atleast_1d(np.asarray(p[i][j], dtype=float)), "f")
                        for p in (num, den))
                if not (np.all(np.isfinite(n)) and np.all(np.isfinite(d))):
                    raise GainsFileError(f"{keyword}: the coefficients of input {j} must be finite")
                if len(n) > len(d):
                    raise GainsFileError(
                        f"{keyword} is improper (more zeros than poles): input {j} has a numerator "
                        f"of degree {len(n) - 1} over a denominator of degree {len(d) - 1}; a "
                        f"controller must be proper (add poles, e.g. a filter 1/(tau s + 1))")
        system = control.ss(system)
    if system.noutputs != 1 or system.ninputs != n_inputs:
        raise GainsFileError(f"{keyword} must map {n_inputs} measurements (the rows of C_y) to one "
                             f"force, got {system.ninputs} inputs and {system.noutputs} outputs")
    for name in "ABCD":
        if not np.all(np.isfinite(np.asarray(getattr(system, name), dtype=float))):
            raise GainsFileError(f"{keyword}: its matrix {name} must be finite")
    return system


def gamma2_of(value: Any, *, error: type[InputError] = ParameterError) -> float:
    """gamma_2, a finite number within the bounds of `designer certify --gamma2`
    (designer.cli.certify.GAMMA2_BOUNDS), or `error` naming "gamma2"."""
    from designer.cli.certify import GAMMA2_BOUNDS

    gamma2 = checks.number("gamma2", value, positive=True, error=error)
    lo, hi = GAMMA2_BOUNDS
    if not lo <= gamma2 <= hi:
        raise error(f"gamma2 must be in [{lo:g}, {hi:g}], got {checks.show(value)}")
    return gamma2


def _delay_bound_of(value: Any, v: Vehicle) -> float:
    """A delay bound [s] given for vehicle `v` (None: its own), within the vehicle's cap
    (designer.vehicles.check_delay_bound), or ParameterError naming "delay_bound_s"."""
    if value is None:
        return v.delay_bound_s
    delay_bound_s = checks.number("delay_bound_s", value, positive=True, error=ParameterError)
    try:
        return _vehicles.check_delay_bound("delay_bound_s", delay_bound_s, v.car, v.mass_range)
    except InputError as exc:
        raise ParameterError(str(exc)) from None


def measurement(value: Any, *, keyword: str, error: type[InputError] = ParameterError
                ) -> np.ndarray | None:
    """None, or a measurement matrix (p, 4) of finite numbers, not all zeros."""
    if value is None:
        return None
    return checks.matrix(keyword, value, cols=N_STATES, nonzero=True, error=error)


def certify(gains: Gains | str | os.PathLike, *, vehicle: str | os.PathLike | Vehicle | None = None,
            gamma2: float = DEFAULT_GAMMA2, delay_bound_s: float | None = None,
            allow_foreign_gains: bool = False, delay_variation: str | None = None):
    """`designer certify`: the LMI certificate (31)-(40) of static gains on the vehicle at
    `gamma2` and the delay bound, checked against exact analysis.

    Parameters
    ----------
    gains : Gains, str or os.PathLike
        Static gains K(alpha): a designer.Gains or the path of a gains file.
    vehicle : str, os.PathLike, Vehicle or None
        A preset name, a vehicle file or a Vehicle (default None: the paper's); a whole car
        (a designer.vehicles.WholeCar, a whole-car preset or file) is certified whole.
    gamma2 : float
        The GH2 bound gamma_2 of eq. (38) [-], in [1e-3, 1e6].
    delay_bound_s : float or None
        The delay bound tau_bar [s], from 1e-4 s to the vehicle's cap (28 rad of its fastest
        passive mode, at most 1 s; designer.vehicles) (default None: the vehicle's).
    allow_foreign_gains : bool
        Certify gains designed for another vehicle (default False: refused).
    delay_variation : str or None
        None or "constant" (default): the paper's LMIs (31)-(40) for a constant delay;
        "fast" (tau(t) in [0, tau_bar], no rate bound) or "rate:MU" (|tau_dot| <= MU, 0 <= MU
        < 1): the time-varying-delay certificate of designer.varying_delay, whose gamma1
        bounds the L2 gain road velocity -> sprung-mass acceleration for every such tau(t).

    Returns
    -------
    designer.lmi.Certificate or designer.whole_car_exact.WholeCarResult
        Its `detail["exact_grid"]` is the exact (constant-delay) analysis; a time-varying
        certificate also has `detail["delay_variation"]` and `detail["method"]`. For a whole
        car (a WholeCar, a whole-car preset or file): a WholeCarResult, one certificate per
        load case and the exact analysis of the same loops (constant delay only).

    Raises
    ------
    InputError
        Before any solve: GainsFileError for `gains` (another type, a bad file, foreign gains),
        ParameterError for the other arguments and for a controller of another kind than static
        gains (use `exact_analysis`).
    """
    from designer.lmi import certify as lmi_certify
    from designer.varying_delay import CONSTANT, delay_variation_of

    variation = delay_variation_of(delay_variation)
    gamma2 = gamma2_of(gamma2)
    checks.optional_number("delay_bound_s", delay_bound_s, positive=True, error=ParameterError)
    allow = checks.boolean("allow_foreign_gains", allow_foreign_gains, error=ParameterError)
    whole = _whole_car_of(vehicle)
    if whole is not None:
        return _certify_whole_car(gains, whole, gamma2=gamma2, delay_bound_s=delay_bound_s,
                                  allow=allow, constant=variation.kind == CONSTANT)
    v = vehicle_of(vehicle)
    delay_bound_s = _delay_bound_of(delay_bound_s, v)
    spec = _spec_of(gains, keyword="gains",
                    what="a designer.Gains or the path of a gains file")
    if not isinstance(spec, Gains):
        raise ParameterError(f"gains {spec.name!r} is a {spec.kind} controller: the LMI "
                             f"certificate of (31)-(40) is for static gains K(alpha) only "
                             f"(exact_analysis applies to continuous linear controllers)")
    controller_note(spec, v, allow_foreign=allow, source=f"gains {spec.name!r}",
                    allow_flag="allow_foreign_gains=True")
    spec = as_run_on(spec, v)  # foreign gains: certified as run on v, over its range
    if variation.kind != CONSTANT:
        from designer.varying_delay import certify as varying_certify

        return varying_certify(spec, variation=variation, gamma2=gamma2, car=v.car,
                               delay_bound_s=delay_bound_s)
    return lmi_certify(spec, gamma2=gamma2, car=v.car, delay_bound_s=delay_bound_s)


def _whole_car_of(value: Any) -> _vehicles.WholeCar | None:
    """The whole car a `vehicle=` argument names (a WholeCar, a whole-car preset or file), or
    None for anything else (vehicle_of then checks it as a quarter car)."""
    if isinstance(value, _vehicles.WholeCar):
        return value
    if isinstance(value, str) and value in _vehicles.whole_car_preset_names():
        return _vehicles.load_whole_car(value)
    if checks.is_path(value) and os.path.isfile(value):
        loaded = _vehicles.load(value)
        return loaded if isinstance(loaded, _vehicles.WholeCar) else None
    return None


def _certify_whole_car(gains: Any, car: _vehicles.WholeCar, *, gamma2: float,
                       delay_bound_s: float | None, allow: bool, constant: bool):
    """`certify` on a whole car (designer.whole_car_exact.certify_whole_car)."""
    from designer.whole_car_exact import certify_whole_car

    if not constant:
        raise ParameterError("delay_variation: the whole-car certificate is for a constant "
                             "delay only")
    corner = car.corner_vehicles[0]
    tau = _delay_bound_of(delay_bound_s, corner)
    spec = _spec_of(gains, keyword="gains", what="a designer.Gains or the path of a gains file")
    if not isinstance(spec, Gains):
        raise ParameterError(f"gains {spec.name!r} is a {spec.kind} controller: the whole-car "
                             f"certificate is for static corner gains K(alpha) only")
    for v in car.corner_vehicles:
        controller_note(spec, v, allow_foreign=allow, source=f"gains {spec.name!r}",
                        allow_flag="allow_foreign_gains=True")
    return certify_whole_car(car, spec, delay_bound_s=tau, gamma2=gamma2)


def exact_analysis(controller: Any, *, vehicle: str | os.PathLike | Vehicle | None = None,
                   delay_bound_s: float | None = None):
    """Exact H-inf norm, spectral abscissa, delay margin and every stability interval of the
    delayed loop over the vehicle's mass range and delays up to the bound.

    Parameters
    ----------
    controller : Gains, LTIController, PythonController, str or os.PathLike
        A static or linear controller, or the path of a controller file.
    vehicle : str, os.PathLike, Vehicle or None
        A preset name, a vehicle file or a Vehicle (default None: the paper's).
    delay_bound_s : float or None
        The largest delay analysed [s], from 1e-4 s to the vehicle's cap (as for `certify`)
        (default None: the vehicle's bound).

    Returns
    -------
    designer.exact.ExactGrid or None
        None for a discrete or a Python controller (no continuous-time loop).

    Raises
    ------
    InputError
        Before any analysis: GainsFileError for `controller`, ParameterError for the others.
    """
    checks.optional_number("delay_bound_s", delay_bound_s, positive=True, error=ParameterError)
    v = vehicle_of(vehicle)
    delay_bound_s = _delay_bound_of(delay_bound_s, v)
    spec = _spec_of(controller, keyword="controller")
    return exact_grid_of(spec, v.car, v.mass_range, delay_bound_s)


def design(*, vehicle: str | os.PathLike | Vehicle | None = None, feedback: str = "state",
           C: Any = None, method: str = "fast", gamma2: float = DEFAULT_GAMMA2, seed: int = 0,
           settings: Any = None, n_workers: int | None = None, scheduler: str | None = None,
           progress: bool = True):
    """`designer design`: gains K_i minimising the certified gamma_1 for the vehicle.

    Parameters
    ----------
    vehicle : str, os.PathLike, Vehicle or None
        A preset name, a vehicle file or a Vehicle (default None: the paper's).
    feedback : str
        "state" or the paper's "output"; used when `C` is None.
    C : array_like or None
        A measurement matrix y = C x (n x 4, 1 <= n <= 4, finite, not all zeros) instead of
        `feedback`.
    method : str
        "fast" (CMA-ES) or the paper's "ga".
    gamma2 : float
        The GH2 bound gamma_2 of eq. (38) [-], in [1e-3, 1e6].
    seed : int
        The one seed of the whole search, an integer >= 0.
    settings : designer.search.FastSettings, designer.ga.GASettings or None
        The search settings of `method` (default None: its defaults).
    n_workers : int or None
        Local worker processes, 1 to 256 (default None: all cores; 1 runs in-process).
    scheduler : str or None
        A Dask scheduler address tcp://HOST:PORT (default None: local processes).
    progress : bool
        Print progress lines on stderr.

    Returns
    -------
    designer.search.DesignResult
        Its `gains` record the vehicle.

    Raises
    ------
    InputError
        Before any search: ParameterError naming the argument (SettingsError for settings
        that make no sense, suite.errors.ClusterError for a malformed scheduler address).
    """
    from designer.cli.design import MAX_WORKERS
    from designer.ga import GASettings
    from designer.search import FEEDBACK_C, METHODS, DesignCase, FastSettings, Progress
    from designer.search import design as search_design
    from suite.cluster import check_scheduler_address

    err = ParameterError
    feedback = checks.string("feedback", feedback, choices=tuple(FEEDBACK_C), error=err)
    C = measurement(C, keyword="C")
    if C is not None and C.shape[0] > N_STATES:
        raise ParameterError(f"C must have 1 to {N_STATES} rows, got {C.shape[0]}")
    method = checks.string("method", method, choices=METHODS, error=err)
    gamma2 = gamma2_of(gamma2)
    seed = checks.integer("seed", seed, minimum=0, error=err)
    expected = GASettings if method == "ga" else FastSettings
    checks.instance("settings", settings, expected, f"a {expected.__name__} (method {method!r})",
                    error=err)
    if n_workers is not None:
        n_workers = checks.integer("n_workers", n_workers, minimum=1, maximum=MAX_WORKERS,
                                   error=err)
    if scheduler is not None:
        try:
            check_scheduler_address(checks.string("scheduler", scheduler, error=err))
        except ClusterError as exc:  # its message names the command line's option
            raise ClusterError(str(exc).replace("--scheduler", "scheduler", 1)) from None
    progress = checks.boolean("progress", progress, error=err)
    v = vehicle_of(vehicle)
    case = DesignCase(C=FEEDBACK_C[feedback] if C is None else C, car=v.car,
                      mass_range=v.mass_range, delay_bound_s=v.delay_bound_s, gamma2=gamma2,
                      vehicle_name=v.name)
    return search_design(case, method=method, settings=settings, seed=seed,
                         n_workers=n_workers, scheduler=scheduler,
                         progress=Progress(enabled=progress))


def load_vehicle(name_or_path: str | os.PathLike | None) -> Vehicle:
    """A vehicle: a preset by name, or a vehicle file by path, every key checked.

    Parameters
    ----------
    name_or_path : str, os.PathLike or None
        A preset name (`preset_names()`), the path of a vehicle TOML file, or None for the
        paper's vehicle.

    Returns
    -------
    Vehicle

    Raises
    ------
    InputError
        ParameterError for another type or a name that is neither a preset nor a file; an
        InputError naming the file and the key for a bad vehicle file.
    """
    return vehicle_of(name_or_path, keyword="name_or_path")


def preset_names() -> tuple[str, ...]:
    """The quarter cars that ship with the package (designer/data/vehicles/NAME.toml; the
    whole cars there are designer.vehicles.WholeCar).

    Returns
    -------
    tuple of str
        Their names, sorted.
    """
    return _vehicles.preset_names()


def plant(car: QuarterCar | Vehicle) -> Any:
    """The linear plant of eqs. (3) and (10) at the car's sprung mass, as a python-control
    `StateSpace` with named signals.

    States x = [x1, x2, x3, x4] of eq. (2), deviations from static equilibrium:
    "suspension_deflection_m" (z_s - z_u), "tyre_deflection_m" (z_u - z_r),
    "sprung_velocity_m_per_s", "unsprung_velocity_m_per_s". Inputs [w, u]:
    "road_velocity_m_per_s" (w = dz_r/dt) and "actuator_force_n" (u, pushing the bodies
    apart). Outputs [z1, z2]: "sprung_accel_m_per_s2" (z1 = C1 x + D12 u),
    "suspension_limit_ratio" (x1 / z_max) and "tyre_load_ratio" (k_t x2 over the static tyre
    load), both signed; a hard limit holds while their magnitude stays below 1.

    Sign convention: python-control's `lqr` returns K for u = -K x; the suite's gains files
    hold K for u = K C x (eq. (13)). A python-control design enters the suite as the
    controller `control.ss([], [], [], -K)`, or as gains with K negated.

    Parameters
    ----------
    car : QuarterCar or Vehicle
        The quarter car (a Vehicle stands for its nominal car, `vehicle.car`, and names the
        system).

    Returns
    -------
    control.StateSpace
        A (4, 4), B = [B1 B2] (4, 2), C = [C1; C2] (3, 4), D = [0 D12; 0 0] (3, 2) in SI
        units, continuous time; `sys[:, "actuator_force_n"]` is the plant from the force
        alone. The matrices of eq. (10) one by one are `designer.model.plant(car)`.

    Raises
    ------
    InputError
        ParameterError if `car` is neither.
    """
    name = car.name if isinstance(car, Vehicle) else "quarter_car"
    car = car.car if isinstance(car, Vehicle) else car
    checks.instance("car", car, QuarterCar, "a designer.parameters.QuarterCar or a Vehicle",
                    optional=False, error=ParameterError)
    return _model.plant(car).state_space(name=name)


def paper_gains(feedback: str) -> Gains:
    """The published gains of Section 4.1 ("state") or 4.2 ("output").

    Parameters
    ----------
    feedback : str
        "state" or "output".

    Returns
    -------
    Gains

    Raises
    ------
    InputError
        ParameterError for another value.
    """
    checks.string("feedback", feedback, choices=tuple(_gains.PAPER_GAINS_FILES),
                  error=ParameterError)
    return _gains.paper_gains(feedback)


def load_controller(path: str | os.PathLike) -> Gains | LTIController:
    """Read and check a controller file of any data kind (static or lti): size cap, UTF-8,
    strict JSON, every field. A file never names code (kind "python" is refused).

    Parameters
    ----------
    path : str or os.PathLike
        The controller file.

    Returns
    -------
    Gains or LTIController

    Raises
    ------
    InputError
        GainsFileError naming `path` for another type, or naming the file and the field.
    """
    return _controllers.load_controller(checks.path("path", path, error=GainsFileError))


def save_controller(controller: Gains | LTIController, path: str | os.PathLike) -> None:
    """Write a controller file (static gains or an lti controller) atomically.

    Parameters
    ----------
    controller : Gains or LTIController
        What to write; a Python controller is code, not data, and has no file.
    path : str or os.PathLike
        The file to write (its folder must exist and be writable).

    Returns
    -------
    None

    Raises
    ------
    InputError
        Before anything is written: GainsFileError for `controller`, InputError naming
        `path` for a path that cannot be written. WriteError (exit 3) if the write fails.
    """
    checks.instance("controller", controller, (Gains, LTIController),
                    "a Gains or an LTIController (a Python controller is code and has no file)",
                    optional=False, error=GainsFileError)
    files.check_output_file("path", checks.path("path", path, error=ParameterError))
    _controllers.save_controller(controller, path)


def lti_from_control(system: Any, *, name: str, C_y: Any,
                     vehicle: str | os.PathLike | Vehicle | None = None,
                     control_period_s: float | None = None) -> LTIController:
    """An LTI controller from a python-control system from y = C_y x to the force u [N].

    Parameters
    ----------
    system : control.StateSpace or control.TransferFunction
        Proper (no more zeros than poles), as many inputs as C_y has rows, one output [N];
        continuous (dt 0 or None) or discrete with a sample time dt [s] > 0 (dt=True, an
        unspecified sample time, is refused); kept as the controller's dt_s.
    name : str
        The controller's name (non-empty).
    C_y : array_like
        The measurement matrix (p x 4, finite, not all zeros) on the state of eq. (2).
    vehicle : str, os.PathLike, Vehicle or None
        The vehicle the controller is designed for, recorded in its file (default None:
        none recorded).
    control_period_s : float or None
        The control period [s], finite and > 0 (default None: the simulation step, or dt).

    Returns
    -------
    LTIController

    Raises
    ------
    InputError
        GainsFileError for `system`, ParameterError for the other arguments.
    """
    err = ParameterError
    name = checks.string("name", name, error=err)
    C_y = checks.matrix("C_y", C_y, cols=N_STATES, nonzero=True, error=err)
    period = checks.optional_number("control_period_s", control_period_s, positive=True, error=err)
    v = None if vehicle is None else vehicle_of(vehicle)
    system = control_system(system, n_inputs=C_y.shape[0])
    return _controllers.lti_from_control(system, name=name, C_y=C_y, vehicle=v,
                                         control_period_s=period)


def python_controller(obj: Any, *, name: str | None = None, C_y: Any = None) -> PythonController:
    """A Python controller from a class (built with no arguments for each simulation) or an
    object (deep-copied for each) with reset() and step(t_s, y) -> u [N], checked whole: one
    object is built, reset and stepped once before it is returned.

    Parameters
    ----------
    obj : type or object
        The class or the object.
    name : str or None
        The controller's name (default None: the class's `name` attribute, else its name).
    C_y : array_like or None
        The measurement matrix y = C_y x (p x 4, finite, not all zeros; default None: the
        class's `C_y`, else the whole state).

    Returns
    -------
    PythonController

    Raises
    ------
    InputError
        ParameterError for `name` or `C_y`; PythonLoadError naming the controller for an
        object without reset() and step(), or one that cannot be built, reset or copied;
        ControllerError (not an InputError) for a step() that does not return one finite
        force.
    """
    if name is not None:
        checks.string("name", name, error=ParameterError)
    C_y = measurement(C_y, keyword="C_y")
    return checks.prefixed("obj", lambda: _controllers.python_controller(
        obj, name=name, C_y=None if C_y is None else C_y.tolist()))
