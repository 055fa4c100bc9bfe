"""Design parameter-dependent gains K_i by searching over them with the LMI certificate.

Problem (41) of the paper: minimise the certified gamma_1 over the vertex gains K_i, with
LMIs (35), (36), (39), (40) evaluated by designer.lmi for each candidate. Two methods share
one driver, one objective and one task runner:

- ``"ga"``: the paper's GA/LMI algorithm (Section 3, Fig. 2; designer.ga), from random binary
  chromosomes over [-1e4, 1e4] per gain, N_p = 80, N_g = 300 by default.
- ``"fast"`` (default): CMA-ES in a scaled gain space K = K_start + x * scale, started at a
  stabilising gain (`start_gains`: on the paper's car the published gains for its two C
  matrices and the least-squares projection K_state C^+ of the published state-feedback
  gains for any other C; on another car its LQR state feedback projected the same way).
  scale_j = max(|K_start,j|, _GAIN_SCALE_FLOOR), so every coordinate moves in relative terms.

Both rank a candidate by `designer.ga.objective_value`: gamma_1 if certified, otherwise
INFEASIBLE_OBJECTIVE + beta. Independent runs (R of them) are spawned from one seed with
numpy's SeedSequence and advanced in lockstep; each iteration evaluates the candidates of all
runs as one batch on the task runner (designer.evaluator, suite.cluster), so the answer
does not depend on where the tasks run or on the number of workers.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from dataclasses import asdict, dataclass, field
from importlib import metadata
from typing import Any, TextIO

import numpy as np

from designer.errors import ParameterError, SettingsError
from designer.evaluator import Evaluator, ProblemFactory, ProblemSpec, evaluations_per_second
from designer.ga import GARun, GASettings, check_count, objective_value
from designer.gains import Gains, paper_gains
from designer.parameters import (
    DEFAULT_GAMMA2,
    DELAY_BOUND_S,
    N_STATES,
    PAPER_CAR,
    PAPER_MASS_RANGE,
    MassRange,
    QuarterCar,
)
from designer.vehicles import PAPER_VEHICLE_NAME, Vehicle, load_vehicle, preset_names
from suite import files, signals
from suite.cluster import TaskRunner

# Section 4.2: the static output feedback measures x1 (suspension deflection) and x3
# (sprung-mass velocity).
_PAPER_OUTPUT_C = ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))
_STATE_C = tuple(tuple(float(i == j) for j in range(N_STATES)) for i in range(N_STATES))
FEEDBACK_C = {"state": _STATE_C, "output": _PAPER_OUTPUT_C}
METHODS = ("fast", "ga")

# A gain of 100 N/m or N s/m is small for this car (the published ones are ~40..5000), so a
# gain that starts near zero still moves on a meaningful scale.
_GAIN_SCALE_FLOOR = 100.0
# CMA-ES settings of the fast method (not tuned per case): 12 candidates per iteration is
# 4 + 3 ln(8) rounded up to a multiple of the cores here; a first step of 10 % of each gain.
FAST_POPULATION = 12
FAST_ITERATIONS = 120
_FAST_INITIAL_STEP = 0.10
# The fast method stops when its step is below this fraction of each gain's scale.
_FAST_STEP_TOLERANCE = 1.0e-4
# Safety net against a slow certificate: the fast method stops after this wall time even if
# it has iterations left (the acceptance budget is 5 minutes per design).
_FAST_MAX_WALL_TIME_S = 270.0
# A search beyond this many certificate evaluations is refused before it starts: four times
# the paper's whole protocol (50 runs of 80 x 300 = 1.2 million), days on two cores.
_MAX_EVALUATIONS = 5_000_000
# Progress lines when quiet (CI or no TTY): one every this many iterations, plus a summary.
_QUIET_EVERY = 25


# ---------------------------------------------------------------- the case


@dataclass(frozen=True)
class DesignCase:
    """What is designed for: car, sprung-mass range, measurement matrix C (n, 4), delay bound
    tau_bar [s], gamma_2 (the GH2 bound of eq. (38)) and the delay class the certificate is
    for ("constant": the paper's LMIs; "fast" or "rate:MU": designer.varying_delay)."""

    C: tuple[tuple[float, ...], ...] = _STATE_C
    car: QuarterCar = PAPER_CAR
    mass_range: MassRange = PAPER_MASS_RANGE
    delay_bound_s: float = DELAY_BOUND_S
    gamma2: float = DEFAULT_GAMMA2
    vehicle_name: str = PAPER_VEHICLE_NAME
    delay_variation: str = "constant"

    def __post_init__(self) -> None:
        from designer.varying_delay import delay_variation_of

        object.__setattr__(self, "C", as_measurement_matrix(self.C))
        object.__setattr__(self, "delay_variation",
                           delay_variation_of(self.delay_variation).label)
        for name in ("delay_bound_s", "gamma2"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} must be finite and > 0, got {value!r}")

    @property
    def vertex_sprung_mass_kg(self) -> tuple[float, float]:
        """Heaviest first: K row 0 belongs to m_s,max (designer.model's convention)."""
        return (self.mass_range.max_kg, self.mass_range.min_kg)

    @property
    def vehicle(self) -> Vehicle:
        """The vehicle this case designs for: its car, this range and this delay bound (a
        range or bound other than the preset's makes another vehicle, with another digest)."""
        base = load_vehicle(self.vehicle_name) if self.vehicle_name in preset_names() else None
        source = base.source if base is not None else "designer design"
        return Vehicle(name=self.vehicle_name, source=source, car=self.car,
                       mass_range=self.mass_range, delay_bound_s=float(self.delay_bound_s))

    @property
    def n_measurements(self) -> int:
        return len(self.C)

    @property
    def n_genes(self) -> int:
        return len(self.vertex_sprung_mass_kg) * self.n_measurements

    @property
    def feedback(self) -> str:
        return "state" if self.C == _STATE_C else "output"

    def problem_spec(self) -> ProblemSpec:
        return ProblemSpec(car=self.car, vertex_sprung_mass_kg=self.vertex_sprung_mass_kg,
                           C=self.C, delay_bound_s=float(self.delay_bound_s),
                           gamma2=float(self.gamma2), delay_variation=self.delay_variation)


def as_measurement_matrix(C: Any) -> tuple[tuple[float, ...], ...]:
    """C as nested tuples (n, 4) with 1 <= n <= 4 finite entries, or ParameterError."""
    try:
        array = np.array(C, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"C must be an n x 4 matrix of numbers, got {C!r}") from None
    if array.ndim != 2 or array.shape[1] != N_STATES or not 1 <= array.shape[0] <= N_STATES:
        raise ParameterError(f"C must be n x 4 with 1 <= n <= 4, got shape {array.shape}: "
                               f"{array.tolist()}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"C must be finite, got {array.tolist()}")
    if not np.any(array):
        raise ParameterError("C must measure something, got all zeros")
    return tuple(tuple(float(v) for v in row) for row in array)


def start_gains(case: DesignCase) -> tuple[np.ndarray, str]:
    """A stabilising start (N, n) for the fast method and where it came from.

    For the paper's car: the published gains when C is one of the paper's; otherwise the
    least-squares fit K_i C ~ K_state,i (K_i = K_state,i C^+) of the published state-feedback
    gains, which reproduces them exactly when C is invertible (for another mass range they are
    reused row by row, heaviest first). For another car: the LQR state feedback of
    designer.reference on its nominal mass, fitted to C the same way.
    """
    if case.car.with_sprung_mass(PAPER_CAR.sprung_mass_kg) == PAPER_CAR:
        for feedback, C in FEEDBACK_C.items():
            if case.C == C:
                return paper_gains(feedback).K.copy(), f"published {feedback}-feedback gains"
        state, source = paper_gains("state").K, "published state gains K C^+ (least squares)"
    else:
        from designer.reference import lqr

        state, source = lqr(case.vehicle).K, "LQR state feedback K C^+ (least squares)"
    return state @ np.linalg.pinv(np.array(case.C)), source


# ---------------------------------------------------------------- the fast method


@dataclass(frozen=True)
class FastSettings:
    """Settings of the fast method (CMA-ES from a stabilising start)."""

    population: int = FAST_POPULATION
    iterations: int = FAST_ITERATIONS
    runs: int = 1
    initial_step: float = _FAST_INITIAL_STEP
    step_tolerance: float = _FAST_STEP_TOLERANCE
    gain_scale_floor: float = _GAIN_SCALE_FLOOR
    max_wall_time_s: float = _FAST_MAX_WALL_TIME_S

    def __post_init__(self) -> None:
        check_count("population", self.population, minimum=4)
        check_count("iterations", self.iterations, minimum=1)
        check_count("runs", self.runs, minimum=1)
        for name in ("initial_step", "step_tolerance", "gain_scale_floor", "max_wall_time_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0 and not math.isnan(value)):
                raise SettingsError(f"{name} must be > 0, got {value!r}")

    def to_json_dict(self) -> dict:
        return asdict(self)


class CMAESRun:
    """(mu/mu_w, lambda)-CMA-ES (Hansen's tutorial, 2016) over x with gains K0 + x * scale.

    ask/tell like `designer.ga.GARun`; random numbers come only from `rng`.
    """

    def __init__(self, start: np.ndarray, scale: np.ndarray, *, settings: FastSettings,
                 rng: np.random.Generator):
        self.start, self.scale, self.rng = start, scale, rng
        d = start.size
        lam = settings.population
        mu = lam // 2
        w = math.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
        self.weights = w / w.sum()
        self.mueff = 1.0 / np.sum(self.weights ** 2)
        self.cc = (4 + self.mueff / d) / (d + 4 + 2 * self.mueff / d)
        self.cs = (self.mueff + 2) / (d + self.mueff + 5)
        self.c1 = 2 / ((d + 1.3) ** 2 + self.mueff)
        self.cmu = min(1 - self.c1,
                       2 * (self.mueff - 2 + 1 / self.mueff) / ((d + 2) ** 2 + self.mueff))
        self.damps = 1 + 2 * max(0.0, math.sqrt((self.mueff - 1) / (d + 1)) - 1) + self.cs
        self.chi_n = math.sqrt(d) * (1 - 1 / (4 * d) + 1 / (21 * d * d))
        self.lam, self.mu, self.d = lam, mu, d
        self.mean = np.zeros(d)
        self.sigma = settings.initial_step
        self.cov = np.eye(d)
        self.pc = np.zeros(d)
        self.ps = np.zeros(d)
        self.generation = 0
        self._y: np.ndarray | None = None

    def ask(self) -> np.ndarray:
        eigval, self._B = np.linalg.eigh(self.cov)
        self._D = np.sqrt(np.maximum(eigval, 0.0))
        z = self.rng.standard_normal((self.lam, self.d))
        self._y = (z * self._D) @ self._B.T
        return self.start + (self.mean + self.sigma * self._y) * self.scale

    def tell(self, objective: np.ndarray) -> None:
        order = np.argsort(objective, kind="stable")[: self.mu]
        y_w = self.weights @ self._y[order]
        self.mean = self.mean + self.sigma * y_w
        inv_sqrt = self._B @ np.diag(1 / np.maximum(self._D, 1e-300)) @ self._B.T
        self.ps = ((1 - self.cs) * self.ps
                   + math.sqrt(self.cs * (2 - self.cs) * self.mueff) * inv_sqrt @ y_w)
        self.generation += 1
        ps_norm = np.linalg.norm(self.ps)
        h_sigma = ps_norm / math.sqrt(1 - (1 - self.cs) ** (2 * self.generation)) < (
            (1.4 + 2 / (self.d + 1)) * self.chi_n)
        self.pc = ((1 - self.cc) * self.pc
                   + h_sigma * math.sqrt(self.cc * (2 - self.cc) * self.mueff) * y_w)
        rank_mu = (self._y[order].T * self.weights) @ self._y[order]
        self.cov = ((1 - self.c1 - self.cmu) * self.cov
                    + self.c1 * (np.outer(self.pc, self.pc)
                                 + (not h_sigma) * self.cc * (2 - self.cc) * self.cov)
                    + self.cmu * rank_mu)
        self.cov = 0.5 * (self.cov + self.cov.T)
        self.sigma *= math.exp((self.cs / self.damps) * (ps_norm / self.chi_n - 1))

    def step_size(self) -> float:
        """Largest standard deviation of a coordinate, in units of its scale."""
        return float(self.sigma * math.sqrt(np.max(np.diag(self.cov))))


# ---------------------------------------------------------------- progress


class Progress:
    """Progress lines on a stream (stderr): every iteration on a terminal; every
    _QUIET_EVERY-th and the last when the environment variable CI is set or the stream is not
    a TTY; none at all with `enabled=False`."""

    def __init__(self, stream: TextIO | None = None, *, enabled: bool = True,
                 every: int | None = None):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        if every is None:
            isatty = getattr(self.stream, "isatty", lambda: False)()
            every = _QUIET_EVERY if (os.environ.get("CI") or not isatty) else 1
        self.every = every

    def iteration(self, done: int, total: int, text: str) -> None:
        if self.enabled and (done % self.every == 0 or done == total or done == 1):
            print(f"[{done:>4}/{total}] {text}", file=self.stream, flush=True)

    def summary(self, text: str) -> None:
        if self.enabled:
            print(text, file=self.stream, flush=True)


# ---------------------------------------------------------------- driver


@dataclass
class _Best:
    """Best candidate so far: gains (N*n,), its ranking objective and certificate numbers."""

    objective: float = math.inf
    gains: np.ndarray | None = None
    is_feasible: bool = False
    gamma1: float = math.inf
    beta: float = math.inf

    def offer(self, gains: np.ndarray, objective: np.ndarray, evaluations) -> None:
        i = int(np.argmin(objective))
        if objective[i] < self.objective:
            self.objective = float(objective[i])
            self.gains = gains[i].copy()
            self.is_feasible = bool(evaluations.is_feasible[i])
            self.gamma1 = float(evaluations.gamma1[i])
            self.beta = float(evaluations.beta[i])


@dataclass
class _SearchOutcome:
    """How a search ended: the best overall and per run, iterations done, what stopped it."""

    best: _Best
    best_per_run: list[_Best]
    iterations_done: int
    stopped_by: str  # "iterations" | "step_tolerance" | "wall_time" | "interrupted"
    history: list[float] = field(default_factory=list)

    @property
    def interrupted(self) -> bool:
        return self.stopped_by == "interrupted"


def _drive(runs: list, evaluator: Evaluator, *, iterations: int, progress: Progress,
           label: str, best_per_run: list[_Best], converged=None,
           max_wall_time_s: float = math.inf) -> _SearchOutcome:
    """Advance ask/tell `runs` in lockstep for `iterations`, one batch per iteration."""
    start = time.perf_counter()
    history: list[float] = []
    stopped_by = "iterations"
    done = 0
    try:
        for _ in range(iterations):
            asked = [run.ask() for run in runs]
            gains = np.concatenate(asked)
            ev = evaluator(gains)
            objective = objective_value(ev)
            offset = 0
            for run, candidates, best in zip(runs, asked, best_per_run, strict=True):
                part = slice(offset, offset + len(candidates))
                offset = part.stop
                run.tell(objective[part])
                best.offer(candidates, objective[part], ev.take(part))
            done += 1
            overall = min(best_per_run, key=lambda b: b.objective)
            history.append(overall.objective)
            progress.iteration(done, iterations, _progress_text(
                label, overall, float(np.mean(ev.is_feasible)), evaluator))
            if converged is not None and converged():
                stopped_by = "step_tolerance"
                break
            if time.perf_counter() - start > max_wall_time_s:
                stopped_by = "wall_time"
                break
    except KeyboardInterrupt:
        stopped_by = "interrupted"
    overall = min(best_per_run, key=lambda b: b.objective)
    return _SearchOutcome(best=overall, best_per_run=best_per_run, iterations_done=done,
                          stopped_by=stopped_by, history=history)


def _progress_text(label: str, best: _Best, feasible_fraction: float,
                   evaluator: Evaluator) -> str:
    if best.is_feasible:
        head = f"best gamma1 {best.gamma1:.4f}"
    elif best.gains is None:
        head = "nothing evaluated yet"
    else:
        head = f"best infeasible, beta {best.beta:.3g}"
    return (f"{label}: {head}  feasible {100 * feasible_fraction:5.1f} %  "
            f"evals {evaluator.evaluations}  {evaluations_per_second(evaluator):.1f} eval/s")


def _search_ga(case: DesignCase, evaluator: Evaluator, *, settings: GASettings,
               seed: int, progress: Progress) -> _SearchOutcome:
    """The paper's GA/LMI algorithm, `settings.runs` independent runs from one seed."""
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(settings.runs)]
    runs = [GARun(settings, n_genes=case.n_genes, rng=rng) for rng in rngs]
    return _drive(runs, evaluator, iterations=settings.generations, progress=progress,
                  label="ga", best_per_run=[_Best() for _ in runs])


def _search_fast(case: DesignCase, evaluator: Evaluator, *, settings: FastSettings,
                 seed: int, progress: Progress, start: np.ndarray | None = None
                 ) -> _SearchOutcome:
    """CMA-ES from `start` (N, n) (default `start_gains(case)`), `settings.runs` runs."""
    if start is None:
        start, _ = start_gains(case)
    start = np.asarray(start, dtype=float).reshape(-1)
    scale = np.maximum(np.abs(start), settings.gain_scale_floor)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(settings.runs)]
    runs = [CMAESRun(start, scale, settings=settings, rng=rng) for rng in rngs]
    best_per_run = [_Best() for _ in runs]
    start_ev = evaluator(start[None, :])
    for best in best_per_run:  # the start is a candidate of every run
        best.offer(start[None, :], objective_value(start_ev), start_ev)

    def converged() -> bool:
        return all(run.step_size() < settings.step_tolerance for run in runs)

    return _drive(runs, evaluator, iterations=settings.iterations, progress=progress,
                  label="fast", best_per_run=best_per_run, converged=converged,
                  max_wall_time_s=settings.max_wall_time_s)


# ---------------------------------------------------------------- design


@dataclass
class DesignResult:
    """A designed gains set and how it was found. `gains.extra` holds what the file records."""

    gains: Gains
    is_feasible: bool
    gamma1: float
    evaluations: int
    wall_time_s: float
    interrupted: bool


def _versions() -> dict[str, str]:
    """Versions of what produced a design, recorded in the gains file."""
    out = {"python": platform.python_version()}
    for package in ("numpy", "scipy", "cvxpy", "clarabel"):
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            out[package] = "not installed"
    return out


def design(case: DesignCase, *, method: str = "fast",
           settings: GASettings | FastSettings | None = None, seed: int = 0,
           runner: TaskRunner | None = None, factory: ProblemFactory | None = None,
           progress: Progress | None = None, scheduler: str | None = None,
           n_workers: int | None = None) -> DesignResult:
    """Design gains for `case` by `method` ("fast" or "ga"). One seed fixes the whole result.

    The problem each worker evaluates is `factory` (default `case.problem_spec()`, the LMI
    certificate of designer.lmi). A task `runner` given is used and left open; otherwise one is
    made (`scheduler` address -> Dask, else a local process pool of `n_workers`, default all
    cores; one worker: in this process) and closed. Ctrl-C returns the best found so far with
    `interrupted` True: the first Ctrl-C stops the search; any later one (and any during the
    final certificate) is only counted, so the result is never lost to a second Ctrl-C.
    """
    if method not in METHODS:
        raise ParameterError(f"method must be one of {METHODS}, got {method!r}")
    if settings is None:
        settings = GASettings() if method == "ga" else FastSettings()
    expected = GASettings if method == "ga" else FastSettings
    if not isinstance(settings, expected):
        raise ParameterError(f"method {method!r} takes {expected.__name__}, "
                               f"got {type(settings).__name__}")
    factory = factory if factory is not None else case.problem_spec()
    progress = progress if progress is not None else Progress()
    check_work(settings)
    own_runner = runner is None
    with signals.interrupt_once() as sigint:
        if own_runner:
            runner = TaskRunner(scheduler=scheduler, n_workers=n_workers)
        started = time.perf_counter()
        try:
            evaluator = Evaluator(factory, runner)
            start, start_source = start_gains(case)
            if method == "ga":
                outcome = _search_ga(case, evaluator, settings=settings, seed=seed,
                                     progress=progress)
            else:
                outcome = _search_fast(case, evaluator, settings=settings, seed=seed,
                                       progress=progress, start=start)
            sigint.hold()  # from here on a Ctrl-C is only counted: the result is kept
            wall_time_s = time.perf_counter() - started
            if outcome.best.gains is None:
                raise KeyboardInterrupt  # interrupted before anything was evaluated
            K = outcome.best.gains.reshape(len(case.vertex_sprung_mass_kg), case.n_measurements)
            certificate = evaluator.certificate(K)
            reference = _published_reference(case, evaluator)
        finally:
            if own_runner:
                runner.close()
    interrupted = outcome.interrupted or sigint.count > 0
    gamma1 = _json_float(certificate["gamma1"])
    is_feasible = bool(certificate["certified"])
    extra = {
        "gamma1": _finite_or_none(gamma1),
        "gamma2": float(case.gamma2),
        "delay_bound_s": float(case.delay_bound_s),
        "delay_variation": case.delay_variation,
        "mass_range_kg": [case.mass_range.min_kg, case.mass_range.max_kg],
        "certified": is_feasible,
        "certificate": certificate,
        "method": method,
        "seed": int(seed),
        "settings": settings.to_json_dict(),
        "start": start_source if method == "fast" else "random binary chromosomes",
        "published_gamma1_same_gamma2": reference,
        "evaluations": evaluator.evaluations,
        "evaluations_requested": evaluator.requests,
        "iterations_done": outcome.iterations_done,
        "stopped_by": "interrupted" if interrupted else outcome.stopped_by,
        "interrupted": interrupted,
        "best_objective_per_iteration": [round(v, 6) for v in outcome.history],
        "wall_time_s": round(wall_time_s, 3),
        "executor": runner.description,
        "car": asdict(case.car),
        "vehicle": case.vehicle.record(),
        "versions": _versions(),
    }
    name = f"designed-{case.feedback}-feedback-{method}" + (
        "" if case.delay_variation == "constant" else f"-{case.delay_variation}")
    gains = Gains(C=np.array(case.C), K=K, vertex_sprung_mass_kg=case.vertex_sprung_mass_kg,
                  name=name, feedback=case.feedback, extra=extra)
    progress.summary(
        f"{method}: {'certified' if is_feasible else 'NOT certified'} gamma1 {gamma1:.4f}"
        f"{'' if reference is None else f' (published {reference:.4f})'} at gamma2 "
        f"{case.gamma2:g}; {evaluator.evaluations} evaluations in {wall_time_s:.1f} s; "
        f"stopped by {extra['stopped_by']}")
    return DesignResult(gains=gains, is_feasible=is_feasible, gamma1=gamma1,
                        evaluations=evaluator.evaluations, wall_time_s=wall_time_s,
                        interrupted=interrupted)


def _published_reference(case: DesignCase, evaluator: Evaluator) -> float | None:
    """gamma_1 of the published gains on the same problem, when the case is the paper's."""
    for feedback, C in FEEDBACK_C.items():
        if case.C == C and case.mass_range == PAPER_MASS_RANGE and (
                case.car.with_sprung_mass(PAPER_CAR.sprung_mass_kg) == PAPER_CAR):
            cert = evaluator.certificate(paper_gains(feedback).K)
            return _finite_or_none(_json_float(cert["gamma1"]))
    return None


def _json_float(value: Any) -> float:
    """A number of `Certificate.to_json_dict` back to float (the JSON convention of
    suite.files: "inf" unbounded, null no number)."""
    return files.number_or_unbounded(value)


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def write_design(result: DesignResult, path: str | os.PathLike) -> None:
    """Write the designed gains file atomically."""
    files.write_json(path, result.gains)


def check_work(settings: GASettings | FastSettings) -> None:
    """Refuse a search whose evaluations would exceed _MAX_EVALUATIONS, before any work."""
    population = settings.population
    iterations = settings.generations if isinstance(settings, GASettings) else settings.iterations
    total = population * (iterations + 1) * settings.runs
    if total > _MAX_EVALUATIONS:
        def show(n: int, fmt: str = "") -> str:  # a count of hundreds of digits by its size
            return format(n, fmt) if n < 1e15 else f"~1e{math.floor(n.bit_length() * math.log10(2))}"

        raise SettingsError(f"population {show(population)} x (iterations {show(iterations)} + "
                            f"1) x runs {show(settings.runs)} = {show(total, '.3g')} evaluations "
                            f"is over the cap of {_MAX_EVALUATIONS:.3g} (four times the paper's 50 "
                            f"runs of 80 x 300)")
