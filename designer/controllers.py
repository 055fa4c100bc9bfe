"""Controller files: what the suite can validate besides the paper's static gains.

A controller file is JSON with a "kind" and a "name" (each result of a command is then named
by it):
  - "static" (the default when "kind" is absent): today's gains file (designer.gains):
    u = K(alpha(m_s)) C x, K per vertex;
  - "lti": a linear dynamic controller from the measurement y = C_y x (on the state of eq. (2))
    to the force u [N]:  x_c' = A x_c + B y,  u = C x_c + D y  (continuous time, "dt_s": null,
    discretised by zero-order hold at the control period), or x_c[k+1] = A x_c[k] + B y[k],
    u[k] = C x_c[k] + D y[k] (discrete, "dt_s" its sample time). Keys "kind", "name", "C_y",
    "A", "B", "C", "D", "dt_s", optional "control_period_s" (a whole number of simulation
    steps; default: the simulation step, or dt_s for a discrete controller), optional
    "vertex_sprung_mass_kg" with A, B, C, D given per vertex (lists of matrices), scheduled by
    alpha(m_s) like K(alpha). A controller without states has A 0x0 (written [[]] is refused:
    give "A": [], "B": [], "C": [] and only D);
  - "fmu": the mapping of a co-simulation FMU (FMI 2.0 or 3.0, designer.fmu) to the loop:
    keys "kind", "name", "fmu" (the FMU's path, relative to this file's folder), "C_y" (the
    measurement y = C_y x), "inputs" (the FMU's input variable for each row of C_y),
    "output" (its output variable: the force u [N]), optional "control_period_s" (a whole
    number of simulation steps; default the simulation step) and "scheduling_parameter"
    (a parameter set to the scheduling mass m_s [kg] before initialisation). The file is
    data; the FMU it maps holds a binary, so it runs only when the user names that FMU too
    (`--fmu-controller PATH.fmu`, or `fmu_controller` in the API). See `FMUController`.
A data file never names code: a file of kind "python" is refused (`load_controller`), and a
Python controller (nonlinear, or anything the two data kinds cannot say) is code the user
names where it runs: `--python-controller PATH.py:Class` on the command line, or a class or an
object given to the API (`python_controller`). See `PythonController`. Likewise a file of
kind "fmu" runs only beside the user's own naming of its FMU.
Every file may record the "vehicle" it was designed for (designer.vehicles.Vehicle.record());
designer.gains.vehicle_note decides whether it may run on another.

`lti_from_control` turns a python-control StateSpace or TransferFunction into an LTI
controller (and `save_controller` writes it).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import hashlib
import importlib.util
import math
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from designer.errors import GainsFileError, PythonLoadError
from designer.gains import Gains, check_vertex_masses, gains_from_dict, vehicle_note
from designer.model import vertex_weights
from designer.parameters import N_STATES
from suite import files
from suite.errors import EXIT_CONTROLLER_FAILED, ControllerError, InputError

_KINDS = ("static", "lti", "python", "fmu")  # "python" only to refuse it by name


@dataclass(frozen=True)
class StateSpace:
    """A, B, C, D of one controller: A (n, n), B (n, p), C (1, n), D (1, p); n may be 0."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def __post_init__(self) -> None:
        A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in
                      (self.A, self.B, self.C, self.D))
        n = 0 if self.A is None or np.asarray(self.A).size == 0 else A.shape[0]
        p = D.shape[1]
        A = A.reshape(n, n)
        B = B.reshape(n, p) if n else np.zeros((0, p))
        C = C.reshape(1, n) if n else np.zeros((1, 0))
        if D.shape[0] != 1:
            raise GainsFileError(f"D must have one row (one actuator force), got shape {D.shape}")
        for name, M in (("A", A), ("B", B), ("C", C), ("D", D)):
            if not np.all(np.isfinite(M)):
                raise GainsFileError(f"{name} must be finite")
        for name, value in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, name, value)

    @property
    def order(self) -> int:
        return self.A.shape[0]


def _matrix(value: Any, where: str, *, rows: int | None = None, cols: int | None = None
            ) -> np.ndarray:
    """A matrix that may be empty ([] for a controller without states)."""
    if value == [] or value == [[]]:
        return np.zeros((rows or 0, cols or 0))
    return files.matrix(value, where, rows=rows, cols=cols)


def _state_space(data: dict, where: str, *, inputs: int) -> StateSpace:
    D = files.matrix(data["D"], f"{where} D", rows=1, cols=inputs)
    if isinstance(data["A"], list) and len(data["A"]) > _MAX_LTI_ORDER:
        raise InputError(f"{where} A has {len(data['A'])} rows: over the cap of {_MAX_LTI_ORDER} "
                         f"controller states")
    A = _matrix(data["A"], f"{where} A")
    n = A.shape[0]
    if A.shape != (n, n):
        raise InputError(f"{where} A must be square, got {A.shape[0]} x {A.shape[1]}")
    B = _matrix(data["B"], f"{where} B", rows=n, cols=inputs) if n else np.zeros((0, inputs))
    C = _matrix(data["C"], f"{where} C", rows=1, cols=n) if n else np.zeros((1, 0))
    return StateSpace(A, B, C, D)


# The longest control period (and discrete sample time) an lti controller may have: slower than
# 1 Hz cannot act on a suspension's body (1-2 Hz) or wheel-hop (10-15 Hz) modes.
MAX_CONTROL_PERIOD_S = 1.0
# The largest lti controller the suite runs: synthesised suspension controllers have the
# plant's 4 states plus their weights' (tens at most); a 300-state controller under the 1 MiB
# file cap would take minutes per bump on both models.
_MAX_LTI_ORDER = 64


@dataclass(frozen=True)
class LTIController:
    """A linear dynamic controller u = K(s) y, y = C_y x (module docstring). One StateSpace, or
    one per vertex of `vertex_sprung_mass_kg` (scheduled by alpha(m_s), affine in 1/m_s)."""

    name: str
    C_y: np.ndarray
    systems: tuple[StateSpace, ...]
    dt_s: float | None = None
    control_period_s: float | None = None
    vertex_sprung_mass_kg: tuple[float, ...] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    kind = "lti"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise GainsFileError(f"name must be a string, got {self.name!r}")
        if not (isinstance(self.systems, tuple | list) and self.systems
                and all(isinstance(x, StateSpace) for x in self.systems)):
            raise GainsFileError(f"systems must be a non-empty tuple of StateSpace, got "
                                 f"{self.systems!r}")
        object.__setattr__(self, "systems", tuple(self.systems))
        if self.systems[0].order > _MAX_LTI_ORDER:
            raise GainsFileError(f"controller {self.name!r} has {self.systems[0].order} states, "
                                 f"over the cap of {_MAX_LTI_ORDER} (the work per step grows as "
                                 f"the square of the order; reduce it, e.g. by balanced "
                                 f"truncation)")
        try:
            C_y = np.atleast_2d(np.asarray(self.C_y, dtype=float))
        except (TypeError, ValueError):
            raise GainsFileError(f"C_y must be a p x {N_STATES} matrix of numbers, got "
                                 f"{self.C_y!r}") from None
        if C_y.ndim != 2 or C_y.shape[1] != N_STATES or not np.all(np.isfinite(C_y)) or not np.any(C_y):
            raise GainsFileError(f"C_y must be a finite, non-zero p x {N_STATES} matrix, "
                                 f"got shape {C_y.shape}")
        object.__setattr__(self, "C_y", C_y)
        orders = {s.order for s in self.systems}
        if len(orders) != 1 or any(s.D.shape[1] != C_y.shape[0] for s in self.systems):
            raise GainsFileError(f"every vertex system must have one order and {C_y.shape[0]} "
                                 f"inputs (the rows of C_y)")
        if self.vertex_sprung_mass_kg is not None and (
                len(self.vertex_sprung_mass_kg) != 2 or len(self.systems) != 2):
            raise GainsFileError("a scheduled controller gives two vertices, each with A, B, C, D")
        for name in ("dt_s", "control_period_s"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float | np.integer
                                                         | np.floating):
                raise GainsFileError(f"{name} must be a number [s], got {value!r}")
            if not (math.isfinite(value) and 0 < value <= MAX_CONTROL_PERIOD_S):
                raise GainsFileError(f"{name} must be > 0 and at most {MAX_CONTROL_PERIOD_S:g} s "
                                     f"(a suspension's modes lie at 1-15 Hz), got {value!r}")

    @property
    def order(self) -> int:
        return self.systems[0].order

    @property
    def is_discrete(self) -> bool:
        return self.dt_s is not None

    def at_mass(self, sprung_mass_kg: float) -> StateSpace:
        """The controller's matrices at m_s: the vertex systems weighted by alpha(m_s)."""
        if self.vertex_sprung_mass_kg is None:
            return self.systems[0]
        alpha = vertex_weights(self.vertex_sprung_mass_kg, sprung_mass_kg)
        return StateSpace(*(sum(a * getattr(s, k) for a, s in zip(alpha, self.systems,
                                                                  strict=True))
                            for k in "ABCD"))

    def to_json_dict(self) -> dict[str, Any]:
        def ss(s: StateSpace) -> dict[str, Any]:
            return {k: getattr(s, k).tolist() for k in "ABCD"}

        out: dict[str, Any] = {**self.extra, "kind": "lti", "name": self.name,
                               "C_y": self.C_y.tolist(), "dt_s": self.dt_s}
        if self.control_period_s is not None:
            out["control_period_s"] = self.control_period_s
        if self.vertex_sprung_mass_kg is None:
            out.update(ss(self.systems[0]))
        else:
            out["vertex_sprung_mass_kg"] = list(self.vertex_sprung_mass_kg)
            for k in "ABCD":
                out[k] = [getattr(s, k).tolist() for s in self.systems]
        return out


# -- Python controllers: code the user named, never a data file ------------------------------

# What the suite calls on a Python controller object: reset() before a run, step(t_s, y) -> u [N]
# once per control period.
_PYTHON_METHODS = ("reset", "step")


def _load_module(path: Path, *, where: str):
    """Run the file the user named as a module of its own, named by its path's hash (two files
    of one name do not clash); PythonLoadError naming `where` for anything it raises."""
    module_name = "suite_python_controller_" + hashlib.sha256(str(path).encode()).hexdigest()[:16]
    loader = importlib.util.spec_from_file_location(module_name, path)
    if loader is None or loader.loader is None:
        raise PythonLoadError(f"{where}: {str(path)!r} cannot be loaded as Python")
    module = importlib.util.module_from_spec(loader)
    sys.modules[module_name] = module  # as importlib's recipe does (dataclasses look it up)
    try:
        _within_budget(loader.loader.exec_module, (module,), _PYTHON_LOAD_BUDGET_S, where,
                       "running the file")
    except KeyboardInterrupt:
        raise
    except _Overran as exc:
        sys.modules.pop(module_name, None)
        raise PythonLoadError(f"{where}: running {str(path)!r} {exc.why} and was "
                              f"stopped") from None
    except BaseException as exc:  # SystemExit too: the user's file ends nothing but itself
        sys.modules.pop(module_name, None)
        raise PythonLoadError(f"{where}: running {str(path)!r} raised "
                              f"{type(exc).__name__}: {_first_line(exc)}") from None
    return module


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else "(no message)"


@dataclass(frozen=True)
class FileClass:
    """A class the user named on the command line, `PATH.py:Class`: the file (its sha256 when
    it was named, so that a worker process that loads it again loads the same code) and the
    class defined in it. Calling it builds one controller object. Picklable (the worker
    processes of --workers and Dask load the file themselves)."""

    path: str
    class_name: str
    sha256: str

    def describe(self) -> str:
        return f"{self.path}:{self.class_name}"

    def load_class(self) -> type:
        where = f"--python-controller {self.describe()!r}"
        module = _LOADED.get((self.path, self.sha256))
        if module is None:  # first use in this process: the file must be the one named
            data = files.read_bytes(self.path, what=f"{where}: file",
                                    max_bytes=_MAX_PYTHON_FILE_BYTES)
            if hashlib.sha256(data).hexdigest() != self.sha256:
                raise PythonLoadError(f"{where}: the file changed since it was named")
            module = _LOADED[(self.path, self.sha256)] = _load_module(Path(self.path),
                                                                      where=where)
        cls = getattr(module, self.class_name, None)
        if cls is None:
            raise PythonLoadError(f"{where}: the file defines no {self.class_name!r}")
        if not isinstance(cls, type) or cls.__module__ != module.__name__:
            raise PythonLoadError(f"{where}: {self.class_name!r} must be a class defined in "
                                  f"that file, got {type(cls).__name__} "
                                  f"{getattr(cls, '__module__', '?')}")
        return cls

    def __call__(self) -> Any:
        return _construct(self.load_class(), f"--python-controller {self.describe()!r}")


# The modules loaded from the files the user named, by (path, sha256): each file runs once
# per process, and every class named in it comes from that one run.
_LOADED: dict[tuple[str, str], Any] = {}
# A controller's source is code, not data, but it is still read whole before it runs.
_MAX_PYTHON_FILE_BYTES = 1 << 20


def _construct(cls: type, where: str) -> Any:
    try:
        return _within_budget(cls, (), _PYTHON_LOAD_BUDGET_S, where, f"{cls.__name__}()")
    except KeyboardInterrupt:
        raise
    except _Overran as exc:
        raise PythonLoadError(f"{where}: {cls.__name__}() {exc.why} and was stopped") from None
    except BaseException as exc:
        raise PythonLoadError(f"{where}: {cls.__name__}() raised {type(exc).__name__}: "
                              f"{_first_line(exc)}") from None


@dataclass(frozen=True)
class ObjectCopies:
    """Controller objects from the API: a class (called with no arguments) or an object
    (deep-copied, so that every simulation steps its own state)."""

    prototype: Any

    def describe(self) -> str:
        p = self.prototype
        cls = p if isinstance(p, type) else type(p)
        return f"{cls.__module__}.{cls.__qualname__}" + ("" if isinstance(p, type) else "()")

    def __call__(self) -> Any:
        if isinstance(self.prototype, type):
            return _construct(self.prototype, f"python controller {self.describe()!r}")
        try:
            return copy.deepcopy(self.prototype)
        except Exception as exc:
            raise PythonLoadError(f"python controller {self.describe()!r}: cannot copy the object "
                                  f"for each simulation ({type(exc).__name__}: "
                                  f"{_first_line(exc)})") from None


@dataclass(frozen=True)
class PythonController:
    """A controller in Python, for what the data kinds cannot say (nonlinear laws): an object
    with reset() and step(t_s, y) -> u [N], y = C_y x, one object per simulation, built by
    `factory` (a `FileClass` the user named on the command line, or `ObjectCopies` of what the
    API was given). Its class may set `name` (str) and `C_y` (p x 4; default the whole state).
    Built by `python_controller` and `python_controller_from_arg`, which check it whole before
    any simulation (`preflight`)."""

    name: str
    factory: FileClass | ObjectCopies
    C_y: np.ndarray = field(default_factory=lambda: np.eye(N_STATES))
    extra: dict[str, Any] = field(default_factory=dict)

    kind = "python"

    def __post_init__(self) -> None:
        object.__setattr__(self, "C_y", np.atleast_2d(np.asarray(self.C_y, dtype=float)))

    def new(self) -> Any:
        """A fresh controller object (one per simulation)."""
        return self.factory()

    def preflight(self) -> None:
        """Build one object, reset it and step it once on y = 0: every load error (exit 2) and
        a step that does not return one finite force (ControllerError, exit 4) is found here,
        before any simulation."""
        obj = self.new()
        where = f"python controller {self.name!r}, in its check before the run"
        checked_call(obj.reset, where=where, method="reset")
        checked_step(obj, 0.0, np.zeros(self.C_y.shape[0]), where=where)

    def to_json_dict(self) -> dict[str, Any]:
        # Written into results for provenance; a file of kind "python" is never loaded back.
        return {**self.extra, "kind": "python", "name": self.name,
                "code": self.factory.describe(), "C_y": self.C_y.tolist()}


# A step() or reset() that uses more CPU time than this, or waits _PYTHON_WAIT_FACTOR times as
# long in wall time (a sleep, a lock), is stopped: in the main thread by a watchdog, in any
# other thread (a Dask worker's) when it returns. A quarter-car step is microseconds; a second
# of CPU is a hang, not a slow controller. CPU time, not wall time, is the budget because on a
# loaded machine (load 16 on 2 cores, measured) a step's wall time passed 1 s while it waited
# for a core.
PYTHON_STEP_BUDGET_S = 1.0
_PYTHON_WAIT_FACTOR = 5.0
# Loading the file and building the object may import heavy libraries (a network's weights).
_PYTHON_LOAD_BUDGET_S = 60.0


class _Overran(BaseException):
    """Raised into a call that overran its budget (not an Exception: a bare `except Exception`
    in the user's code does not swallow it); its argument says which budget ran out."""

    @property
    def why(self) -> str:
        return self.args[0] if self.args else "ran past its budget"


def _overrun_text(cpu_budget_s: float, *, by_cpu: bool) -> str:
    """Which budget a call overran, as the messages state it."""
    if by_cpu:
        return f"used its budget of {cpu_budget_s:g} s of CPU time"
    return f"did not return within {_PYTHON_WAIT_FACTOR * cpu_budget_s:g} s"


# Where a call is made, as text or as a function giving it (built only for an error message).
Where = str | Callable[[], str]


def _text(where: Where) -> str:
    return where if isinstance(where, str) else where()


class _OsExitCalled(BaseException):
    """os._exit called by a Python controller: turned into an exception while the suite calls
    it (os._exit would end the command at once with the controller's code, say 0)."""

    def __str__(self) -> str:
        return f"os._exit({self.args[0]!r})"


def _refuse_os_exit(code: int = 0) -> None:
    raise _OsExitCalled(code)


_REAL_OS_EXIT = os._exit


class _Watchdog:
    """Stops a call in the main thread that runs past its budget (CPU time of the main thread,
    or _PYTHON_WAIT_FACTOR times it in wall time): a daemon thread polls both and sends SIGALRM
    to the main thread (again every poll while it is late), whose handler raises _Overran
    into the call. A call that still has not returned HARD_STOP_S
    after its deadline (it swallows the exception, or sits in one long C call) ends the
    process with exit 4 and one line on stderr: a hang is never the outcome. A step costs two
    attribute writes (a timer set and cleared per step cost 17-60 us here, ten times a Python
    controller's step). Started on first use in each process; the handler passes a SIGALRM
    that is not its own to the handler it replaced."""

    POLL_S = 0.02
    HARD_STOP_S = 5.0

    def __init__(self) -> None:
        self.deadline: float | None = None  # wall clock [s]
        self.cpu_deadline: float | None = None  # the main thread's CPU clock [s]
        self.armed = 0  # which call is armed (counts arm()s)
        self.late = -1  # the call the watcher found late: a SIGALRM while it runs is ours
        self.why = ""  # which budget it overran
        self._cpu_clock: int | None = None
        self.where: Where = ""
        self.method = ""
        self.budget_s = 0.0
        self._pid: int | None = None
        self._previous: Any = None

    def arm(self, seconds: float, where: Where, method: str) -> None:
        if self._pid != os.getpid():  # first use, or a forked child (threads do not fork)
            self._start()
        self.where, self.method, self.budget_s = where, method, seconds
        self.armed += 1
        self.cpu_deadline = (None if self._cpu_clock is None
                             else time.clock_gettime(self._cpu_clock) + seconds)
        self.deadline = time.monotonic() + _PYTHON_WAIT_FACTOR * seconds

    def disarm(self) -> None:
        self.deadline = None

    def _start(self) -> None:
        self._previous = signal.signal(signal.SIGALRM, self._on_alarm)
        self._pid = os.getpid()
        try:  # this thread's CPU clock, readable from the watcher (Linux, macOS)
            self._cpu_clock = time.pthread_getcpuclockid(threading.main_thread().ident)
        except (AttributeError, OSError):
            self._cpu_clock = None  # wall time only
        threading.Thread(target=self._watch, args=(threading.main_thread().ident,),
                         name="python-controller-watchdog", daemon=True).start()

    def _on_alarm(self, signum, frame) -> None:
        if self.late == self.armed and self.deadline is not None:
            raise _Overran(self.why)
        if callable(self._previous):
            self._previous(signum, frame)

    def _overran_at(self) -> float | None:
        """When the armed call overran its budget (monotonic clock; `why` says which), or
        None: not (yet)."""
        deadline, cpu_deadline = self.deadline, self.cpu_deadline
        if deadline is None:
            return None
        now = time.monotonic()
        if cpu_deadline is not None and time.clock_gettime(self._cpu_clock) >= cpu_deadline:
            self.why = _overrun_text(self.budget_s, by_cpu=True)
            return now
        if now >= deadline:
            self.why = _overrun_text(self.budget_s, by_cpu=False)
            return deadline
        return None

    def _watch(self, main_ident: int) -> None:
        late_since = 0.0
        while True:
            time.sleep(self.POLL_S)
            armed = self.armed  # read first: a call armed after this is not the late one
            if self.deadline is None:
                continue
            if self.late != armed:
                overran = self._overran_at()
                if overran is None:
                    continue
                late_since, self.late = overran, armed
            if time.monotonic() >= late_since + self.HARD_STOP_S:
                line = (f"error: {_text(self.where)}: {self.method} {self.why} and did not "
                        f"stop {self.HARD_STOP_S:g} s after it was interrupted: the process "
                        f"was ended (exit {EXIT_CONTROLLER_FAILED})\n")
                with contextlib.suppress(OSError):
                    os.write(2, line.encode("utf-8", "replace"))
                _REAL_OS_EXIT(EXIT_CONTROLLER_FAILED)
            signal.pthread_kill(main_ident, signal.SIGALRM)


_WATCHDOG = _Watchdog()




def _within_budget(call: Any, args: tuple, seconds: float, where: Where, method: str) -> Any:
    """call(*args), stopped past `seconds` (main thread; elsewhere found when it returns), with
    os._exit turned into _OsExitCalled while it runs (main thread only: other threads of a
    Dask worker may need the real one)."""
    if threading.current_thread() is not threading.main_thread():
        start, start_cpu = time.monotonic(), time.thread_time()
        value = call(*args)
        if time.thread_time() - start_cpu > seconds:
            raise _Overran(_overrun_text(seconds, by_cpu=True))
        if time.monotonic() - start > _PYTHON_WAIT_FACTOR * seconds:
            raise _Overran(_overrun_text(seconds, by_cpu=False))
        return value
    _WATCHDOG.arm(seconds, where, method)
    os._exit = _refuse_os_exit
    try:
        return call(*args)
    finally:
        os._exit = _REAL_OS_EXIT
        _WATCHDOG.disarm()


def checked_call(call: Any, *args: Any, where: Where, method: str,
                 budget_s: float = PYTHON_STEP_BUDGET_S) -> Any:
    """`call(*args)` of a Python controller within its budget; ControllerError naming `where`
    (a string, or a function giving it: formatted only for an error, not at every step) and
    `method` if it raises, calls sys.exit or overruns (KeyboardInterrupt passes)."""
    try:
        return _within_budget(call, args, budget_s, where, f"{method}()")
    except _Overran as exc:
        raise ControllerError(f"{_text(where)}: {method}() {exc.why} and was stopped") from None
    except KeyboardInterrupt:
        raise
    except SystemExit as exc:
        raise ControllerError(f"{_text(where)}: {method}() called sys.exit({exc.code!r})") from None
    except ControllerError as exc:  # an FMU's FMI call that failed, named by designer.fmu
        raise ControllerError(f"{_text(where)}: {exc}") from None
    except _OsExitCalled as exc:
        raise ControllerError(f"{_text(where)}: {method}() called {exc}") from None
    except BaseException as exc:
        raise ControllerError(f"{_text(where)}: {method}() raised {type(exc).__name__}: "
                              f"{_first_line(exc)}") from None


def checked_step(obj: Any, t_s: float, y: np.ndarray, *, where: Where) -> float:
    """u = obj.step(t_s, y) as one finite force [N] (an int or float, a numpy scalar or a
    one-element array); ControllerError naming `where` and what it returned otherwise."""
    value = checked_call(obj.step, t_s, y, where=where, method="step")
    u = _one_force(value)
    if u is None or not math.isfinite(u):
        shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
        raise ControllerError(f"{_text(where)}: step() returned {shown} ({type(value).__name__}), "
                              f"not one finite force [N]")
    return u


def _one_force(value: Any) -> float | None:
    if isinstance(value, bool | np.bool_):
        return None
    if isinstance(value, np.ndarray):
        if value.size != 1 or value.dtype.kind not in "iuf":
            return None
        value = value.reshape(())[()]
    if isinstance(value, int | float | np.integer | np.floating):
        try:
            return float(value)
        except OverflowError:
            return None
    return None


def _class_of(obj: Any) -> type:
    return obj if isinstance(obj, type) else type(obj)


def _check_methods(obj: Any, where: str) -> None:
    cls = _class_of(obj)
    for method in _PYTHON_METHODS:
        if not callable(getattr(cls, method, None)):
            raise PythonLoadError(f"{where}: {cls.__name__} has no {method}() method (a Python "
                                  f"controller has reset() and step(t_s, y) -> u)")


def _declared(cls: Any, where: str, *, name: str | None, C_y: Any) -> tuple[str, np.ndarray]:
    """The controller's name and C_y: the arguments, else the class's attributes, else the
    class name and the whole state."""
    if name is None:
        name = getattr(cls, "name", None)
        name = name if isinstance(name, str) and name else _class_of(cls).__name__
    name = files.string(name, f"{where}: name")
    if C_y is None:
        C_y = getattr(cls, "C_y", None)
    if C_y is None:
        return name, np.eye(N_STATES)
    C_y = np.asarray(C_y, dtype=object).tolist() if not isinstance(C_y, list) else C_y
    return name, files.matrix(C_y, f"{where}: C_y", cols=N_STATES)


def python_controller(obj: Any, *, name: str | None = None, C_y: Any = None) -> PythonController:
    """A Python controller from the API: a class (built with no arguments for each simulation)
    or an object (deep-copied for each), with reset() and step(t_s, y) -> u [N]. `name`
    (default the class's `name` attribute, else its name) and `C_y` (p, 4) (default the
    class's `C_y`, else the whole state). Checked whole (`PythonController.preflight`).

    Raises PythonLoadError (an InputError) naming the controller for anything wrong."""
    where = f"python controller {_class_of(obj).__qualname__!r}"
    _check_methods(obj, where)
    name, C_y = _declared(obj, where, name=name, C_y=C_y)
    spec = PythonController(name, ObjectCopies(obj), C_y)
    spec.preflight()
    return spec


def python_controller_from_arg(text: str) -> PythonController:
    """The controller of `--python-controller PATH.py:Class`: the class defined in the file the
    user named, checked whole (`PythonController.preflight`). PythonLoadError otherwise."""
    where = f"--python-controller {text!r}"
    path_text, sep, class_name = text.rpartition(":")
    if not sep or not path_text.endswith(".py") or not class_name.isidentifier():
        raise PythonLoadError(f"{where}: give PATH.py:Class (a class defined in a Python file)")
    path = Path(path_text).resolve()
    data = files.read_bytes(path, what=f"{where}: file", max_bytes=_MAX_PYTHON_FILE_BYTES)
    factory = FileClass(str(path), class_name, hashlib.sha256(data).hexdigest())
    cls = factory.load_class()
    _check_methods(cls, where)
    name, C_y = _declared(cls, where, name=None, C_y=None)
    spec = PythonController(name, factory, C_y)
    spec.preflight()
    return spec


# -- FMU controllers: a binary the user named, mapped by data ---------------------------------


@dataclass(frozen=True)
class FmuInstances:
    """The instances of one FMU the user named (designer.fmu.FmuProgram, with its sha256 when
    it was named: a worker process that loads it again checks it is the same file), mapped to
    the loop by variable names. Called with the control period and the scheduling mass, builds
    one FmuInstance (one per simulation). Picklable."""

    program: Any  # designer.fmu.FmuProgram
    inputs: tuple[str, ...]
    output: str
    scheduling_parameter: str | None = None

    def describe(self) -> str:
        return self.program.path

    def __call__(self, *, period_s: float, mass_kg: float, name: str) -> Any:
        from designer.fmu import FmuInstance

        where = f"fmu controller {name!r}"
        p = self.program
        inputs = tuple(p.variable(v, ("input",), where).value_reference for v in self.inputs)
        output = p.variable(self.output, ("output",), where).value_reference
        parameter = None
        if self.scheduling_parameter is not None:
            parameter = (p.variable(self.scheduling_parameter, ("parameter",), where)
                         .value_reference, float(mass_kg))
        return FmuInstance(p, inputs=inputs, output=output, period_s=period_s,
                           parameter=parameter, name=name)


@dataclass(frozen=True)
class FMUController(PythonController):
    """A controller delivered as a co-simulation FMU (FMI 2.0 or 3.0): stepped like a Python
    controller (one instance per simulation, every step checked: a non-OK status or a force
    that is not finite is a ControllerError naming the controller and the step), once per
    `control_period_s` (default the simulation step): the inputs set to y_k = C_y x_k, the
    output read as u_k, then doStep(t_k, period). Built only by `fmu_controller`, from an FMU
    the caller named."""

    control_period_s: float | None = None
    scheduling_mass_kg: float | None = None  # preflight's mass (the law sets each run's)

    kind = "fmu"

    def new(self, *, period_s: float | None = None, mass_kg: float | None = None) -> Any:
        """A fresh instance (one per simulation) for the control period `period_s` [s] and
        the scheduling mass `mass_kg` [kg]."""
        return self.factory(period_s=period_s or self.control_period_s or 1e-3,
                            mass_kg=mass_kg or self.scheduling_mass_kg or 1.0, name=self.name)

    def preflight(self, timestep_s: float | None = None, mass_kg: float | None = None) -> None:
        """Instantiate, initialise and step once on y = 0 (ControllerError for a status
        that is not OK, before any simulation)."""
        period = self.control_period_s or timestep_s
        try:
            obj = self.new(period_s=period, mass_kg=mass_kg)
        except InputError:
            raise
        where = f"fmu controller {self.name!r}, in its check before the run"
        checked_call(obj.reset, where=where, method="reset")
        checked_step(obj, 0.0, np.zeros(self.C_y.shape[0]), where=where)

    def to_json_dict(self) -> dict[str, Any]:
        f = self.factory
        out = {**self.extra, "kind": "fmu", "name": self.name, "fmu": f.program.path,
               "fmu_sha256": f.program.sha256, "C_y": self.C_y.tolist(),
               "inputs": list(f.inputs), "output": f.output}
        if self.control_period_s is not None:
            out["control_period_s"] = self.control_period_s
        if f.scheduling_parameter is not None:
            out["scheduling_parameter"] = f.scheduling_parameter
        return out


_FMU_MAPPING_KEYS = ("kind", "name", "fmu", "C_y", "inputs", "output", "control_period_s",
                    "scheduling_parameter", "vehicle", "provenance", "source")


def fmu_controller(fmu: str | os.PathLike, mapping: dict[str, Any], *,
                   where: str | None = None) -> FMUController:
    """The controller of the FMU file `fmu` (which the caller names: this runs its binary),
    mapped by `mapping` (the keys of a controller file of kind "fmu", module docstring;
    "kind" and "fmu" optional here). Checked whole before it is returned: the FMU read, every
    variable name found, one instance initialised and stepped once on y = 0. InputError
    naming `where` (default the FMU) for a bad mapping or FMU; ControllerError for an FMU
    that fails its first step."""
    from designer.fmu import read_fmu

    where = where or f"FMU {os.fspath(fmu)!r}"
    if not isinstance(mapping, dict):
        raise InputError(f"{where}: the mapping must be a JSON object, got "
                         f"{type(mapping).__name__}")
    unknown = sorted(set(mapping) - set(_FMU_MAPPING_KEYS))
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))} of an fmu "
                         f"controller (keys: {', '.join(_FMU_MAPPING_KEYS)})")
    missing = [k for k in ("C_y", "inputs", "output") if k not in mapping]
    if missing:
        raise InputError(f"{where}: missing key(s) {', '.join(missing)} of an fmu controller")
    C_y = files.matrix(mapping["C_y"], f"{where}: C_y", cols=N_STATES)
    if not np.any(C_y):
        raise InputError(f"{where}: C_y must measure something, got all zeros")
    inputs = mapping["inputs"]
    if not (isinstance(inputs, list) and len(inputs) == C_y.shape[0]):
        raise InputError(f"{where}: inputs must list one FMU input variable per row of C_y "
                         f"({C_y.shape[0]}), got {inputs!r}"[:300])
    inputs = tuple(files.string(v, f"{where}: inputs[{i}]") for i, v in enumerate(inputs))
    if len(set(inputs)) != len(inputs):
        raise InputError(f"{where}: inputs name one variable twice: {list(inputs)}")
    output = files.string(mapping["output"], f"{where}: output")
    parameter = mapping.get("scheduling_parameter")
    if parameter is not None:
        parameter = files.string(parameter, f"{where}: scheduling_parameter")
    period = mapping.get("control_period_s")
    if period is not None:
        period = files.number(period, f"{where}: control_period_s", positive=True)
        if period > MAX_CONTROL_PERIOD_S:
            raise InputError(f"{where}: control_period_s must be at most "
                             f"{MAX_CONTROL_PERIOD_S:g} s, got {period!r}")
    name = files.string(mapping.get("name", Path(fmu).stem), f"{where}: name")
    program = read_fmu(fmu, where=where)
    factory = FmuInstances(program, inputs, output, parameter)
    for v in inputs:  # every name checked here, in one line, before any instance
        program.variable(v, ("input",), where)
    program.variable(output, ("output",), where)
    if parameter is not None:
        program.variable(parameter, ("parameter",), where)
    extra = {k: mapping[k] for k in ("vehicle", "provenance", "source") if k in mapping}
    spec = FMUController(name, factory, C_y, extra, period)
    spec.preflight(period or 1e-3)
    return spec


def _fmu_refusal(source: str, fmu_text: str) -> InputError:
    return InputError(f"{source}: kind 'fmu' runs the binary of the FMU {fmu_text!r}, and a "
                      f"data file never runs code: name the FMU yourself with --fmu-controller "
                      f"{fmu_text} (API: designer.controllers.fmu_controller)")


def check_fmus_mapped(specs: Sequence[Any], fmus: Sequence[str | os.PathLike]) -> None:
    """InputError for an FMU the user named (--fmu-controller) that no loaded controller file
    maps: it would be named and silently not run."""
    used = [s.factory.program.path for s in specs if isinstance(s, FMUController)]
    for f in fmus:
        if not any(_same_file(f, u) for u in used):
            raise InputError(f"--fmu-controller {os.fspath(f)!r}: no --controller-file of kind fmu "
                             f"maps it (its inputs, output and C_y: designer export-fmu "
                             f"--mapping FILE writes one)")


def _same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


# What a controller file or object describes. A run names each one: validate.sim.controllers.Controller.
ControllerSpec = Gains | LTIController | PythonController


def _controller_from_dict(data: Any, *, source: str, default_name: str) -> ControllerSpec:
    """A controller of any kind from a parsed file; GainsFileError naming `source` and the
    field for anything wrong."""
    if not isinstance(data, dict):
        raise GainsFileError(f"{source}: top level must be a JSON object, got {type(data).__name__}")
    kind = data.get("kind", "static")
    if kind not in _KINDS:
        raise GainsFileError(f"{source}: kind must be one of {', '.join(_KINDS)}, got {kind!r}")
    if kind == "static":
        return gains_from_dict({k: v for k, v in data.items() if k != "kind"}, source=source,
                               default_name=default_name)
    try:
        name = files.string(data.get("name", default_name), f"{source}: name")
        extra = {k: v for k, v in data.items() if k in ("vehicle", "provenance", "source")}
        if kind == "python":
            raise InputError(f"{source}: kind 'python' names code, and a data file never runs "
                             f"code; name the class yourself: --python-controller PATH.py:Class "
                             f"(or pass the class to the API)")
        if kind == "fmu":
            fmu_text = data.get("fmu")
            raise _fmu_refusal(source, fmu_text if isinstance(fmu_text, str) else "PATH.fmu")
        missing = [k for k in ("C_y", "A", "B", "C", "D", "dt_s") if k not in data]
        if missing:
            raise InputError(f"{source}: missing key(s) {', '.join(missing)} of an lti controller")
        C_y = files.matrix(data["C_y"], f"{source}: C_y", cols=N_STATES)
        p = C_y.shape[0]
        dt = None if data["dt_s"] is None else files.number(data["dt_s"], f"{source}: dt_s",
                                                             positive=True)
        period = (files.number(data["control_period_s"], f"{source}: control_period_s",
                               positive=True) if data.get("control_period_s") is not None else None)
        vertices = None
        if "vertex_sprung_mass_kg" in data:
            vertices = files.number_list(data["vertex_sprung_mass_kg"],
                                         f"{source}: vertex_sprung_mass_kg", length=2, positive=True)
            check_vertex_masses(vertices, f"{source}: vertex_sprung_mass_kg")
            if vertices[0] == vertices[1]:
                raise InputError(f"{source}: vertex_sprung_mass_kg must be two distinct masses")
            for k in "ABCD":
                if not isinstance(data[k], list) or len(data[k]) != 2:
                    raise InputError(f"{source}: {k} must list one matrix per vertex (2)")
            systems = tuple(_state_space({k: data[k][i] for k in "ABCD"},
                                         f"{source}: vertex {i}", inputs=p) for i in range(2))
        else:
            systems = (_state_space(data, f"{source}:", inputs=p),)
        return LTIController(name, C_y, systems, dt, period, vertices, extra)
    except InputError as exc:
        message = str(exc)  # a check of the built controller does not know the file: name it
        raise GainsFileError(message if message.startswith(source) else f"{source}: {message}"
                             ) from None


def controller_note(spec: ControllerSpec, vehicle: Any, *, allow_foreign: bool,
                    source: str, allow_flag: str = "--allow-foreign-gains") -> str | None:
    """Whether a controller may run on `vehicle` and the note every table must then carry
    (designer.gains.vehicle_note), with scheduled vertices that must span the vehicle's
    design range (foreign controllers, allowed, may not: the note then says K(alpha) is
    extrapolated). GainsFileError naming `source` otherwise."""
    note = vehicle_note(spec, vehicle, allow_foreign=allow_foreign, allow_flag=allow_flag)
    vertices = getattr(spec, "vertex_sprung_mass_kg", None)
    if vertices is not None:
        r = vehicle.mass_range
        if min(vertices) > r.min_kg or max(vertices) < r.max_kg:
            where = (f"vertex_sprung_mass_kg [{', '.join(f'{m:g}' for m in vertices)}] does not "
                     f"span the design range {r.min_kg:g}-{r.max_kg:g} kg")
            if note is None or not note.startswith("FOREIGN"):
                raise GainsFileError(f"{source}: {where}")
            note += f"; its {where} (K(alpha) is extrapolated there)"
    return note


def as_run_on(gains: Gains, vehicle: Any) -> Gains:
    """`gains` as the suite runs them on `vehicle`: when their vertices do not span its design
    range (foreign gains, allowed: controller_note), K(alpha) re-expressed at the range's ends.
    K(alpha) is affine in 1/m_s (eq. (42)), so it is the same law, extrapolated as the
    simulations extrapolate it; a certificate and an exact grid of it then cover the
    vehicle's masses, not the masses of the car the gains were designed for."""
    r = vehicle.mass_range
    v = gains.vertex_sprung_mass_kg
    if min(v) <= r.min_kg and max(v) >= r.max_kg:
        return gains
    ends = (r.max_kg, r.min_kg) if v[0] > v[1] else (r.min_kg, r.max_kg)
    return dataclasses.replace(gains, K=np.stack([gains.gain_at(m) for m in ends]),
                               vertex_sprung_mass_kg=ends)


def load_controller(path: str | os.PathLike, *, fmus: Sequence[str | os.PathLike] = ()
                    ) -> ControllerSpec:
    """Read and check a controller file of any kind (size cap, UTF-8, strict JSON, fields).
    A file of kind "fmu" becomes an FMUController only if the FMU it maps ("fmu", relative to
    the file's folder) is one of `fmus`, the FMUs the user named (compared as files: a hard
    link or another spelling is the same FMU); otherwise it is refused, naming the opt-in."""
    source = f"controller file {str(path)!r}"
    try:
        data = files.read_json(path, what="controller file")
    except InputError as exc:
        raise GainsFileError(str(exc)) from None
    if isinstance(data, dict) and data.get("kind") == "fmu":
        fmu_text = data.get("fmu")
        if not isinstance(fmu_text, str) or not fmu_text:
            raise GainsFileError(f"{source}: key 'fmu' must name the FMU file it maps, got "
                                 f"{fmu_text!r}"[:300])
        fmu_path = Path(path).parent / fmu_text
        named = next((f for f in fmus if _same_file(f, fmu_path)), None)
        if named is None:
            raise GainsFileError(str(_fmu_refusal(source, str(fmu_path))))
        mapping = {k: v for k, v in data.items() if k not in ("kind", "fmu")}
        mapping.setdefault("name", Path(path).stem)
        try:
            return fmu_controller(named, mapping, where=source)
        except GainsFileError:
            raise
        except InputError as exc:
            raise GainsFileError(str(exc)) from None
    return _controller_from_dict(data, source=source, default_name=Path(path).stem)


def save_controller(controller: ControllerSpec, path: str | os.PathLike) -> None:
    """Write a controller file of any kind atomically."""
    files.write_json(path, controller)


def lti_from_control(system: Any, *, name: str, C_y: np.ndarray,
                     vehicle: Any | None = None, control_period_s: float | None = None
                     ) -> LTIController:
    """An LTI controller from a python-control StateSpace or TransferFunction from y = C_y x
    (as many inputs as C_y has rows) to the force u [N] (one output). Discrete systems keep
    their sample time as dt_s."""
    import control

    if isinstance(system, control.TransferFunction):
        system = control.ss(system)
    if not isinstance(system, control.StateSpace):
        raise GainsFileError(f"expected a python-control StateSpace or TransferFunction, got "
                             f"{type(system).__name__}")
    C_y = np.atleast_2d(np.asarray(C_y, dtype=float))
    if system.ninputs != C_y.shape[0] or system.noutputs != 1:
        raise GainsFileError(f"the controller must map {C_y.shape[0]} measurements (rows of C_y) "
                             f"to one force, got {system.ninputs} inputs, {system.noutputs} outputs")
    dt = None if not system.dt else float(system.dt)
    extra = {"vehicle": vehicle.record()} if vehicle is not None else {}
    return LTIController(name, C_y, (StateSpace(system.A, system.B, system.C, system.D),), dt,
                         control_period_s, None, extra)


@dataclass(frozen=True)
class DelayedLoop:
    """Loop (14) with a controller, as a retarded delay system in the state X (the plant's,
    then the controller's): X' = A X + A_d X(t - tau) + B w, z1 = C X + C_d X(t - tau) + D w,
    w = dz_r/dt [m/s], z1 the sprung acceleration [m/s^2]."""

    A: np.ndarray
    A_d: np.ndarray
    B: np.ndarray
    C: np.ndarray
    C_d: np.ndarray
    D: np.ndarray


def delayed_loop(spec: ControllerSpec | None, car: Any, sprung_mass_kg: float) -> DelayedLoop | None:
    """The delayed closed loop of `car` (its sprung mass is the plant's) with a static or a
    continuous linear controller scheduled on `sprung_mass_kg`; None where exact
    continuous-time analysis does not apply (a discrete or Python controller). The passive
    suspension (spec None) is the loop with a zero gain."""
    from designer.exact import lti_closed_loop
    from designer.model import plant

    p = plant(car)
    if spec is None or isinstance(spec, Gains):
        F = np.zeros((1, N_STATES)) if spec is None else spec.state_gain_at(sprung_mass_kg)[None]
        ss = StateSpace(np.zeros((0, 0)), np.zeros((0, N_STATES)), np.zeros((1, 0)), F)
        C_y = np.eye(N_STATES)
    elif isinstance(spec, LTIController) and not spec.is_discrete:
        ss, C_y = spec.at_mass(sprung_mass_kg), spec.C_y
    else:
        return None
    A0, A_d, B, C, C_d, D = lti_closed_loop(p.A, p.B1, p.B2, p.C1, p.D12, C_y,
                                            ss.A, ss.B, ss.C, ss.D)
    return DelayedLoop(A0, A_d, B, C, C_d, D)


def exact_grid_of(spec: ControllerSpec, car: Any, mass_range: Any, delay_bound_s: float):
    """designer.exact's grid (masses across the range x delays in [0, tau_bar]) for any
    controller with a continuous-time loop; None for a discrete or Python controller."""
    from designer.exact import default_grid, loop_grid
    from designer.parameters import tyre_hop_floor_gamma1

    if delayed_loop(spec, car, car.sprung_mass_kg) is None:
        return None
    masses, delays = default_grid(mass_range, delay_bound_s)

    def loop_at(m: float):
        loop = delayed_loop(spec, car.with_sprung_mass(m), m)
        return loop.A, loop.B, loop.C, loop.A_d, loop.C_d, loop.D

    omega_tyre = math.sqrt(car.tyre_stiffness_n_per_m / car.unsprung_mass_kg)
    # A loop whose numbers the analysis cannot resolve (an lti file with entries of 1e-308 or
    # 5e-324: a division by a vanishing trace, roots of non-finite coefficients) is a one-line
    # refusal naming the controller, not numpy's warnings and a LinAlgError traceback.
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            return loop_grid(loop_at, masses, delays,
                             floor_gamma1=tyre_hop_floor_gamma1(car, mass_range),
                             extra_rad_per_s=(omega_tyre,))
        except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError,
                RuntimeWarning) as exc:
            raise GainsFileError(f"controller {spec.name!r}: the exact analysis cannot resolve "
                                 f"its closed loop's numbers ({type(exc).__name__}: "
                                 f"{_first_line(exc)})") from None
