"""A whole car (half or full) with a load case on a two-track bump or random roads, on
MuJoCo and on its linear twin, every corner compared with the quarter car it was designed on.

One way through: `WholeCarBumpScenario` / `WholeCarRandomScenario` -> the road under each
corner (validate.sim.two_track) -> the MJCF car built for the load case (mjcf.whole_car) and
its linear twin (validate.sim.whole_car) -> both rollouts per controller, the same controller
at every corner scheduled on that corner's own mass -> per corner the numbers of Tables 2/4
(validate.analysis.metrics.metrics on the corner's quarter-car view), hard limits (eqs. (5),
(8) with the corner's own static load), lift-off and bump-stop events; for the body its heave,
pitch and roll accelerations and the seat's -> the quarter-car comparison: each corner's
quarter car (designer.vehicles.LoadedCar.corner_quarter_car: same corner mass, same road at
that wheel, same controller, schedule, delay and effects) run as batches of validate.sim.batch
(one per model for a bump's every corner and controller), and the ratio of the whole car's
peaks and RMS values to the quarter car's, model by model. Results are frozen; presentation only reads them.

Scheduling: a corner outside its axle's design range is scheduled at the nearest end of it
(or, with `extrapolate`, at its own mass: K(alpha) extrapolated), and the result carries a
warning for it (`warnings`).

Work: each whole-car rollout counts as one simulation per corner against the caps of
validate/sim/budget.py (a full car costs about four quarter cars per step), the quarter-car
comparisons as one each.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from designer.parameters import QuarterCar
from designer.vehicles import EMPTY_LOAD_CASE, CornerSchedule, LoadCase, WholeCar
from mjcf.quarter_car import Effects, check_timestep
from mjcf.quarter_car import build_model as build_quarter_car
from mjcf.whole_car import build_model as build_whole_car
from validate.analysis.comfort import WK, ComfortMetrics, comfort_metrics
from validate.analysis.events import Events, find_events
from validate.analysis.metrics import Metrics, metrics, relative_difference
from validate.analysis.paper_tables import QUANTITIES
from validate.errors import DivergedError, ScenarioError
from validate.scenarios import inputs
from validate.scenarios.bump import SETTLE_AFTER_BUMP_S
from validate.scenarios.random import (
    ACTIVE_LEAD_IN_S,
    MAX_RANDOM_ROADS,
    PASSIVE_LEAD_IN_S,
    RMS_QUANTITIES,
    check_roads,
)
from validate.sim import budget
from validate.sim.batch import DEFAULT_CHUNK_SIMS, rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import ControlLaw, Controller, check_controllers
from validate.sim.defaults import BUMP_TIMESTEP_S, RANDOM_N_ROADS, RANDOM_TIMESTEP_S
from validate.sim.roads import kmh_to_m_per_s
from validate.sim.timegrid import delay_steps, floor_to_grid_s
from validate.sim.trajectory import Trajectory
from validate.sim.two_track import (
    MeasuredTwoTrack,
    Pothole,
    TwoTrackBump,
    TwoTrackRandomRoad,
    sample_corners,
)
from validate.sim.whole_car import (
    BODY_QUANTITIES,
    WholeCarTrajectory,
    corner_law,
    linear_model,
)
from validate.sim.whole_car import rollout_linear as rollout_whole_linear
from validate.sim.whole_car import rollout_mujoco as rollout_whole_mujoco

MODELS = ("linear", "mujoco")
_DEFAULT_RANDOM_SPEED_M_PER_S = kmh_to_m_per_s(72.0)
# The batched quarter cars of the random-road comparison run on one thread: measured on the
# 2-core machine with other processes busy, 16 simulations cost 7.6 us per simulation-step on
# one thread against 17.6 us on two (threads wait for each other every step).
QUARTER_CAR_BATCH_THREADS = 1
# A body peak this small [m/s^2, rad/s^2] is round-off (the roll of a car on a symmetric road,
# ~1e-16): MuJoCo and the linear twin then agree, whatever the ratio of their round-offs says.
BODY_PEAK_ROUND_OFF = 1e-9


def _stats(values: np.ndarray) -> tuple[float, float]:
    return float(np.max(np.abs(values))), float(np.sqrt(np.mean(np.square(values))))


@dataclass(frozen=True)
class BodyMetrics:
    """Peaks of |value| and RMS of the body's heave, pitch and roll accelerations
    [m/s^2, rad/s^2, rad/s^2] and the seat's vertical acceleration [m/s^2], by
    BODY_QUANTITIES name; seat_comfort: ISO 2631-1 (Wk) of the seat's vertical acceleration,
    what the rider feels (the whole record filtered, the window evaluated)."""

    peaks: dict[str, float]
    rms: dict[str, float]
    seat_comfort: ComfortMetrics | None = None

    def to_json_dict(self) -> dict[str, Any]:
        return {"peaks": self.peaks, "rms": self.rms,
                "seat_comfort_iso2631": None if self.seat_comfort is None
                else self.seat_comfort.to_json_dict()}


def _body_metrics(trajectory: WholeCarTrajectory, window: slice = slice(None)) -> BodyMetrics:
    """The body's peaks and RMS over `window` of the samples, and the seat's comfort."""
    quantities = trajectory.body_quantities()
    series = {q: v[window] for q, v in quantities.items()}
    stats = {q: _stats(v) for q, v in series.items()}
    t = trajectory.time_s
    dt = float((t[-1] - t[0]) / (t.size - 1))
    start = window.start or 0
    seat = quantities["seat_accel_m_per_s2"][:window.stop]
    comfort = comfort_metrics(seat, dt, WK, discard_s=start * dt)
    return BodyMetrics({q: s[0] for q, s in stats.items()}, {q: s[1] for q, s in stats.items()},
                       comfort)


def after_lead_in(t: Trajectory, first: int) -> Trajectory:
    """The samples of `t` from step `first` on: the window after a lead-in."""
    if first == 0:
        return t
    return Trajectory(t.model, t.controller, t.time_s[first:], t.state[first:],
                      t.sprung_accel_m_per_s2[first:], t.actuator_force_n[first:],
                      t.commanded_force_n[first:], t.road_m[first:])


def metrics_after(t: Trajectory, car: QuarterCar, first: int) -> Metrics:
    """`metrics` over the window from step `first`; its ISO 2631-1 comfort filters the whole
    record and evaluates the window (the filter starts from rest with the car)."""
    m = metrics(after_lead_in(t, first), car)
    if first == 0:
        return m
    return replace(m, comfort=comfort_metrics(t.sprung_accel_m_per_s2, t.timestep_s, WK,
                                              discard_s=first * t.timestep_s))


def _ratios(whole: dict[str, float], quarter: dict[str, float], *, flat: bool = False
            ) -> dict[str, float]:
    """whole / quarter per quantity: nan on a flat wheel road (the quarter car's peaks are
    round-off) and where both are 0 (the passive force), inf where only the quarter car's is."""
    if flat:
        return {q: float("nan") for q in whole}
    return {q: (whole[q] / quarter[q] if quarter[q] else (float("nan") if not whole[q] else
                                                            float("inf"))) for q in whole}


# -- bump -------------------------------------------------------------------------------------


class _ScheduledCorners:
    """What a whole-car scenario derives from its car, load case and `extrapolate`: each
    corner's controller schedule and the warnings of corners outside their design range."""

    car: WholeCar
    load_case: LoadCase
    extrapolate: bool

    @property
    def schedule(self) -> tuple[CornerSchedule, ...]:
        return self.car.schedule(self.load_case, extrapolate=self.extrapolate)

    @property
    def warnings(self) -> tuple[str, ...]:
        """One line per corner outside its design range (none when only the passive
        suspension runs: nothing is scheduled)."""
        if all(c.is_passive for c in self.controllers):
            return ()
        return tuple(w for w in (s.warning() for s in self.schedule) if w)


@dataclass(frozen=True)
class WholeCarBumpScenario(_ScheduledCorners):
    """`car` carrying `load_case` over `road` (a two-track bump or pothole; its speed is the
    car's) at `timestep_s`, every controller at every corner with the actuator delay
    `delay_s`. effects: MuJoCo-only physics at every corner (and on the quarter cars it is
    compared with); suspension: the MJCF struts ("spatial" or "fixed"); extrapolate: schedule
    corners outside the design range at their own mass instead of clipping.

    A measured road (validate.sim.two_track.MeasuredTwoTrack) runs until the front wheels
    reach its end and every number is taken after `lead_in_s` [s] (validate.scenarios.road);
    an event (bump, pothole) runs until the car has settled, every number over the run."""

    car: WholeCar
    road: TwoTrackBump | Pothole | MeasuredTwoTrack
    delay_s: float
    timestep_s: float
    controllers: tuple[Controller, ...]
    load_case: LoadCase = EMPTY_LOAD_CASE
    effects: Effects = Effects()
    suspension: str = "spatial"
    extrapolate: bool = False
    compare_quarter_car: bool = True
    lead_in_s: float = 0.0

    def __post_init__(self) -> None:
        check_timestep(self.timestep_s)
        delay_steps(self.delay_s, self.timestep_s)  # whole steps, or ScenarioError
        if not self.controllers:
            raise ScenarioError("a whole-car bump needs at least one controller")
        self.car.loaded(self.load_case)  # the load case is the car's (or raises)
        budget.check_resolved("the bump", self.road.duration_s, self.timestep_s)
        steps = budget.check_steps("the whole-car bump", self.duration_s, self.timestep_s)
        n_c = len(self.car.corners)
        per_controller = 2 * n_c + (2 * n_c if self.compare_quarter_car else 0)
        budget.check_total("the whole-car bump", per_controller * len(self.controllers), steps,
                           roads_held=n_c)
        check_controllers(self.controllers, timestep_s=self.timestep_s,
                          sprung_mass_kg=self.schedule[0].scheduled_mass_kg)

    @property
    def delay_steps(self) -> int:
        """The delay as whole steps of the time grid, d = tau / dt."""
        return delay_steps(self.delay_s, self.timestep_s)

    @property
    def duration_s(self) -> float:
        """Until the rear wheels have left the event and the car has settled [s]: start,
        wheelbase and event at the car's speed, plus the quarter car's settling time; on a
        measured road until the front wheels reach its end (on the grid)."""
        if isinstance(self.road, MeasuredTwoTrack):
            return floor_to_grid_s(self.road.duration_s, self.timestep_s)
        v = self.road.speed_m_per_s
        return (self.road.start_m + self.car.wheelbase_m) / v + self.road.duration_s + \
            SETTLE_AFTER_BUMP_S



@dataclass(frozen=True)
class CornerComparison:
    """One corner of one controller: both models' metrics (validate.analysis.metrics) and
    events, MuJoCo against the linear twin, and against the corner's quarter car.

    peak_relative_difference / max_abs_difference: MuJoCo vs linear, per quantity;
    quarter_car[model]: the quarter car's metrics on that model (None when not compared);
    peak_ratio[model] / rms_ratio[model]: whole car / quarter car per quantity (nan where the
    road under the wheel is flat, `flat_road`: the quarter car does not move, the corner does).
    """

    corner: str
    quarter_car_params: QuarterCar
    schedule: CornerSchedule
    linear: Metrics
    mujoco: Metrics
    events_linear: Events
    events_mujoco: Events
    peak_relative_difference: dict[str, float]
    max_abs_difference: dict[str, float]
    quarter_car: dict[str, Metrics | None]
    peak_ratio: dict[str, dict[str, float]]
    rms_ratio: dict[str, dict[str, float]]
    flat_road: bool = False

    def metrics_of(self, model: str) -> Metrics:
        return self.linear if model == "linear" else self.mujoco

    def events_of(self, model: str) -> Events:
        return self.events_linear if model == "linear" else self.events_mujoco

    @property
    def holds_hard_limits(self) -> bool:
        """Both models keep |x1| < z_max and the dynamic tyre load below the static one."""
        return self.linear.holds_hard_limits and self.mujoco.holds_hard_limits


@dataclass(frozen=True)
class WholeCarOutcome:
    """One controller's rollouts on both models; `diverged` holds the reason when one blew up
    (then there are no numbers). quarter_trajectories[(corner, model)]: the quarter-car
    rollouts each corner was compared with."""

    controller: Controller
    linear: WholeCarTrajectory | None
    mujoco: WholeCarTrajectory | None
    corners: tuple[CornerComparison, ...]
    body_linear: BodyMetrics | None
    body_mujoco: BodyMetrics | None
    diverged: str | None
    quarter_trajectories: dict[tuple[str, str], Trajectory] = field(default_factory=dict)

    def body_of(self, model: str) -> BodyMetrics | None:
        return self.body_linear if model == "linear" else self.body_mujoco

    @property
    def body_peak_relative_difference(self) -> dict[str, float]:
        """(MuJoCo - linear) / linear of each body peak; 0 where both are round-off."""
        out = {}
        for q in BODY_QUANTITIES:
            mj, lin = self.body_mujoco.peaks[q], self.body_linear.peaks[q]
            out[q] = 0.0 if max(mj, lin) < BODY_PEAK_ROUND_OFF else relative_difference(mj, lin)
        return out


@dataclass(frozen=True)
class WholeCarBumpResult:
    """The scenario, one outcome per controller, and what the runs cost (timings_s: wall
    time [s] of every whole-car and quarter-car rollout per model, and the steps each)."""

    scenario: WholeCarBumpScenario
    outcomes: tuple[WholeCarOutcome, ...]
    timings_s: dict[str, float]

    @property
    def any_diverged(self) -> bool:
        return any(o.diverged for o in self.outcomes)


class _QuarterCars:
    """The quarter-car rollouts of the comparison, each run once per distinct (car, road,
    controller, delay): symmetric corners share them. `prepare` runs every one asked for as one
    batch per model (validate.sim.batch: a simulation's numbers do not depend on its batch);
    `run` returns one, or raises the DivergedError its single rollout would."""

    def __init__(self, dt: float, effects: Effects):
        self._dt, self._effects = dt, effects
        self._models: dict[QuarterCar, Any] = {}
        self._runs: dict[tuple, tuple[Trajectory, Trajectory] | str] = {}
        self.seconds = {"linear": 0.0, "mujoco": 0.0}

    @staticmethod
    def _key(qc: QuarterCar, controller: Controller, mass_kg: float, road, steps: int) -> tuple:
        return (qc, controller.name, mass_kg, steps, road.displacement_m.tobytes())

    def prepare(self, runs: Sequence[tuple[QuarterCar, Controller, float, Any, int]]) -> None:
        """Run (quarter car, controller, scheduling mass [kg], road, delay steps) of every run
        not yet run, the linear ones as one batch and the MuJoCo ones as another."""
        todo = {}
        for run in runs:
            todo.setdefault(self._key(*run), run)
        todo = {k: r for k, r in todo.items() if k not in self._runs}
        if not todo:
            return
        runs = list(todo.values())
        for qc, *_ in runs:
            if qc not in self._models:
                self._models[qc] = build_quarter_car(qc, timestep_s=self._dt,
                                                     effects=self._effects)
        law = lambda: ControlLaw([c for _, c, *_ in runs], [m for _, _, m, *_ in runs],  # noqa: E731
                                 timestep_s=self._dt)
        roads = [r for *_, r, _ in runs]
        steps = np.array([d for *_, d in runs])
        t0 = time.perf_counter()
        lin = rollout_linear_batch([qc for qc, *_ in runs], law(), roads, delay_steps=steps)
        t1 = time.perf_counter()
        mj = rollout_mujoco_batch([self._models[qc] for qc, *_ in runs], law(), roads,
                                  delay_steps=steps, nthread=1)  # a few: threads cost CPU
        self.seconds["linear"] += t1 - t0
        self.seconds["mujoco"] += time.perf_counter() - t1
        for j, (key, (_, controller, *_)) in enumerate(todo.items()):
            name = controller.name
            failed = lin.divergences[j] or mj.divergences[j]  # the linear one first, as singly
            self._runs[key] = (failed.named(name) if failed else
                               (lin.trajectory(j, controller=name), mj.trajectory(j, controller=name)))

    def run(self, qc: QuarterCar, controller: Controller, mass_kg: float, road, steps: int
            ) -> tuple[Trajectory, Trajectory]:
        key = self._key(qc, controller, mass_kg, road, steps)
        if key not in self._runs:
            self.prepare([(qc, controller, mass_kg, road, steps)])
        out = self._runs[key]
        if isinstance(out, str):
            raise DivergedError(out)
        return out


def run_whole_car_bump(scenario: WholeCarBumpScenario, *,
                       progress: Callable[[str], None] | None = None) -> WholeCarBumpResult:
    """Every controller of the scenario on both models over the two-track event, each corner
    compared with its quarter car. A diverged rollout is an outcome with `diverged` set."""
    s, dt = scenario, scenario.timestep_s
    steps = s.delay_steps
    loaded = s.car.loaded(s.load_case)
    road = sample_corners(s.road, loaded.corners, wheelbase_m=s.car.wheelbase_m,
                          duration_s=s.duration_s, timestep_s=dt)
    twin = linear_model(loaded)
    wcm = build_whole_car(s.car, s.load_case, timestep_s=dt, effects=s.effects,
                          suspension=s.suspension)
    schedule = s.schedule
    quarter = _QuarterCars(dt, s.effects)
    force_limit = s.effects.actuator_force_limit_n
    seconds = {"linear": 0.0, "mujoco": 0.0}
    first = int(round(s.lead_in_s / dt))  # every number from this step on
    if s.compare_quarter_car:  # every corner's quarter car of every controller: two batches
        quarter.prepare([(loaded.corner_quarter_car(corner), controller,
                          schedule[i].scheduled_mass_kg, road.road(corner), steps)
                         for controller in s.controllers
                         for i, corner in enumerate(loaded.corners)])
    outcomes = []
    for controller in s.controllers:
        if progress:
            progress(f"{controller.name}: {road.n_steps} steps on both models")
        lin = mj = None
        try:
            t0 = time.perf_counter()
            lin = rollout_whole_linear(twin, corner_law(controller, schedule, timestep_s=dt), road,
                                       delay_steps=steps, controller=controller.name)
            t1 = time.perf_counter()
            mj = rollout_whole_mujoco(wcm, corner_law(controller, schedule, timestep_s=dt), road,
                                      delay_steps=steps, controller=controller.name)
            seconds["linear"] += t1 - t0
            seconds["mujoco"] += time.perf_counter() - t1
        except DivergedError as exc:
            outcomes.append(WholeCarOutcome(controller, lin, mj, (), None, None, str(exc)))
            continue
        corners = []
        quarter_trajectories: dict[tuple[str, str], Trajectory] = {}
        diverged = None
        for i, corner in enumerate(loaded.corners):
            qc = loaded.corner_quarter_car(corner)
            whole = {"linear": lin.corner(corner), "mujoco": mj.corner(corner)}
            m = {model: metrics_after(t, qc, first) for model, t in whole.items()}
            quarter_m: dict[str, Metrics | None] = {"linear": None, "mujoco": None}
            peak_ratio: dict[str, dict[str, float]] = {}
            rms_ratio: dict[str, dict[str, float]] = {}
            flat = not np.any(road.road(corner).displacement_m)
            if s.compare_quarter_car:
                try:
                    q_lin, q_mj = quarter.run(qc, controller, schedule[i].scheduled_mass_kg,
                                              road.road(corner), steps)
                except DivergedError as exc:
                    diverged = f"quarter car of corner {corner}: {exc}"
                    break
                for model, t in (("linear", q_lin), ("mujoco", q_mj)):
                    quarter_trajectories[(corner, model)] = t
                    quarter_m[model] = metrics_after(t, qc, first)
                    peak_ratio[model] = _ratios(m[model].peaks, quarter_m[model].peaks, flat=flat)
                    rms_ratio[model] = _ratios(m[model].rms, quarter_m[model].rms, flat=flat)
            lin_q = after_lead_in(whole["linear"], first).quantities()
            mj_q = after_lead_in(whole["mujoco"], first).quantities()
            corners.append(CornerComparison(
                corner=corner, quarter_car_params=qc, schedule=schedule[i],
                linear=m["linear"], mujoco=m["mujoco"],
                events_linear=find_events(after_lead_in(whole["linear"], first), qc,
                                          delay_steps=steps, actuator_force_limit_n=force_limit),
                events_mujoco=find_events(after_lead_in(whole["mujoco"], first), qc,
                                          delay_steps=steps, actuator_force_limit_n=force_limit),
                peak_relative_difference={q: relative_difference(m["mujoco"].peaks[q],
                                                                 m["linear"].peaks[q])
                                          for q in QUANTITIES},
                max_abs_difference={q: float(np.max(np.abs(mj_q[q] - lin_q[q])))
                                    for q in QUANTITIES},
                quarter_car=quarter_m, peak_ratio=peak_ratio, rms_ratio=rms_ratio,
                flat_road=flat))
        if diverged:
            outcomes.append(WholeCarOutcome(controller, lin, mj, (), None, None, diverged))
            continue
        window = slice(first, None)
        outcomes.append(WholeCarOutcome(controller, lin, mj, tuple(corners),
                                        _body_metrics(lin, window), _body_metrics(mj, window), None,
                                        quarter_trajectories))
    timings = {"whole_car_linear_s": seconds["linear"], "whole_car_mujoco_s": seconds["mujoco"],
               "quarter_cars_linear_s": quarter.seconds["linear"],
               "quarter_cars_mujoco_s": quarter.seconds["mujoco"],
               "steps_per_rollout": float(road.n_steps)}
    return WholeCarBumpResult(s, tuple(outcomes), timings)


# -- random roads -----------------------------------------------------------------------------


@dataclass(frozen=True)
class WholeCarRandomScenario(_ScheduledCorners):
    """`car` carrying `load_case` on `n_roads` seeded two-track roads of eqs. (44)-(45)
    (class `road_class`, left/right `coherence`, validate.sim.two_track), every controller at
    every corner with delay `delay_s`, both models. The passive suspension always runs (it is
    the reference of every ratio). RMS over one road period after a lead-in: the distance to
    the end of the fade-in ramp for the rear wheels, plus validate.scenarios.random's lead-in
    (5 s passive, 1 s active). keep_road: the road whose trajectories are kept."""

    car: WholeCar
    controllers: tuple[Controller, ...]
    delay_s: float
    load_case: LoadCase = EMPTY_LOAD_CASE
    road_class: str = "C"
    speed_m_per_s: float = _DEFAULT_RANDOM_SPEED_M_PER_S
    n_roads: int = 1
    seed: int = 0
    timestep_s: float = RANDOM_TIMESTEP_S
    coherence: str = "isotropic"
    effects: Effects = Effects()
    suspension: str = "spatial"
    extrapolate: bool = False
    keep_road: int | None = 0
    compare_quarter_car: bool = True

    def __post_init__(self) -> None:
        check_roads(self.n_roads, self.keep_road)
        check_timestep(self.timestep_s)
        delay_steps(self.delay_s, self.timestep_s)
        self.car.loaded(self.load_case)
        if not any(c.is_passive for c in self.controllers):
            object.__setattr__(self, "controllers",
                               (Controller("passive", None), *self.controllers))
        self.roads(count=1)  # the road class, speed and coherence are valid (or RoadError)
        budget.check_resolved("the random-road RMS window (one road period)", self.window_s,
                              self.timestep_s)
        steps = budget.check_steps("a whole-car random-road run",
                                   self.lead_in_s(Controller("passive", None)) + self.window_s,
                                   self.timestep_s)
        n_c = len(self.car.corners)
        per_road = sum(2 * n_c * (2 if self.compare_quarter_car else 1) for _ in self.controllers)
        budget.check_total("the whole-car random roads", per_road * self.n_roads, steps,
                           roads_held=n_c * self.n_roads)
        check_controllers(self.controllers, timestep_s=self.timestep_s,
                          sprung_mass_kg=self.schedule[0].scheduled_mass_kg)

    @property
    def delay_steps(self) -> int:
        """The active controllers' delay as whole steps of the time grid, d = tau / dt."""
        return delay_steps(self.delay_s, self.timestep_s)

    @property
    def track_width_m(self) -> float:
        """The lateral distance between the wheel paths: the front track (full car); a half
        car runs on one track, so the coherence does not enter (the front track of 1.5 m is
        then nominal)."""
        return self.car.front_track_m if self.car.is_full else 1.5

    def roads(self, count: int | None = None) -> list[TwoTrackRandomRoad]:
        """Road i drawn in sequence from numpy.random.default_rng(seed) (common random
        numbers: every controller and model sees the same roads)."""
        rng = np.random.default_rng(self.seed)
        return [TwoTrackRandomRoad.iso_class(self.road_class, speed_m_per_s=self.speed_m_per_s,
                                             track_width_m=self.track_width_m, seed=rng,
                                             coherence=self.coherence)
                for _ in range(self.n_roads if count is None else count)]

    @property
    def window_s(self) -> float:
        """One road period L / v0 [s]."""
        return self.roads(count=1)[0].period_s

    def lead_in_s(self, controller: Controller) -> float:
        """Until the rear wheels are past the fade-in, plus the quarter car's lead-in [s]."""
        ramp = self.roads(count=1)[0].ramp_length_m
        base = PASSIVE_LEAD_IN_S if controller.is_passive else ACTIVE_LEAD_IN_S
        return (ramp + self.car.wheelbase_m) / self.speed_m_per_s + base



@dataclass(frozen=True)
class RandomCornerCase:
    """One controller, one model, one corner over all roads: RMS and peaks over the window
    per road (n_roads,) by RMS_QUANTITIES / QUANTITIES name, events per road, and the
    quarter car's RMS per road on the same model (None when not compared)."""

    corner: str
    rms: dict[str, np.ndarray]
    peaks: dict[str, np.ndarray]
    events: tuple[Events | None, ...]
    quarter_rms: dict[str, np.ndarray] | None

    @property
    def mean_rms(self) -> dict[str, float]:
        return {q: float(np.mean(v)) for q, v in self.rms.items()}

    @property
    def max_peaks(self) -> dict[str, float]:
        return {q: float(np.max(v)) for q, v in self.peaks.items()}

    @property
    def rms_ratio_to_quarter_car(self) -> dict[str, float] | None:
        """Mean RMS of the whole car's corner over the quarter car's, per quantity."""
        if self.quarter_rms is None:
            return None
        return {q: float(np.mean(self.rms[q]) / np.mean(self.quarter_rms[q]))
                for q in RMS_QUANTITIES}

    def roads_with(self, event: str) -> int:
        return sum(bool(getattr(e, event)) for e in self.events if e is not None)


@dataclass(frozen=True)
class RandomCase:
    """One controller on one model over all roads: each corner, the body's RMS per road
    (n_roads,) by BODY_QUANTITIES name, and the reason each road diverged (or None)."""

    controller: Controller
    model: str
    lead_in_s: float
    corners: tuple[RandomCornerCase, ...]
    body_rms: dict[str, np.ndarray]
    body_peaks: dict[str, np.ndarray]
    diverged: tuple[str | None, ...]
    seat_a_w_m_per_s2: np.ndarray | None = None  # ISO 2631-1 Wk a_w at the seat, per road

    @property
    def any_diverged(self) -> bool:
        return any(self.diverged)

    def corner(self, name: str) -> RandomCornerCase:
        return next(c for c in self.corners if c.corner == name)


@dataclass(frozen=True)
class WholeCarRandomResult:
    """Every controller on both models; the kept road's trajectories by (controller, model);
    what the runs cost (timings_s: wall time [s] per model of the whole-car rollouts and the
    batched quarter-car rollouts, and the simulated steps of each)."""

    scenario: WholeCarRandomScenario
    cases: tuple[RandomCase, ...]
    trajectories: dict[tuple[str, str], WholeCarTrajectory]
    timings_s: dict[str, float]

    @property
    def any_diverged(self) -> bool:
        return any(c.any_diverged for c in self.cases)

    def case(self, controller: str, model: str) -> RandomCase:
        return next(c for c in self.cases if c.controller.name == controller and c.model == model)

    def ratio_to_passive(self, controller: str, model: str, corner: str,
                         quantity: str = "sprung_accel_m_per_s2") -> float:
        """Mean RMS of the controller at `corner` over the passive suspension's."""
        active = self.case(controller, model).corner(corner).mean_rms[quantity]
        return active / self.case("passive", model).corner(corner).mean_rms[quantity]


def _rms_and_peaks(t: Trajectory, qc: QuarterCar, window: slice
                   ) -> tuple[dict[str, float], dict[str, float]]:
    q = {k: v[window] for k, v in t.quantities().items()}
    rms = {k: _stats(q[k])[1] for k in ("sprung_accel_m_per_s2", "suspension_deflection_m",
                                        "tyre_deflection_m")}
    rms["tyre_load_ratio"] = qc.tyre_stiffness_n_per_m * rms["tyre_deflection_m"] / \
        qc.static_tyre_load_n
    return rms, {k: _stats(v)[0] for k, v in q.items()}


def run_whole_car_random(scenario: WholeCarRandomScenario, *,
                         progress: Callable[[str], None] | None = None) -> WholeCarRandomResult:
    """Every controller on every road on both models (single rollouts), each corner's quarter
    car on the same wheel road (batched, validate.sim.batch); RMS over the window."""
    s, dt = scenario, scenario.timestep_s
    loaded = s.car.loaded(s.load_case)
    corners = loaded.corners
    twin = linear_model(loaded)
    wcm = build_whole_car(s.car, s.load_case, timestep_s=dt, effects=s.effects,
                          suspension=s.suspension)
    schedule = s.schedule
    quarter_cars = [loaded.corner_quarter_car(c) for c in corners]
    quarter_models = {qc: build_quarter_car(qc, timestep_s=dt, effects=s.effects)
                      for qc in set(quarter_cars)}
    roads = s.roads()
    n_window = int(round(s.window_s / dt))
    force_limit = s.effects.actuator_force_limit_n
    seconds = {"whole_car_linear_s": 0.0, "whole_car_mujoco_s": 0.0, "quarter_cars_linear_s": 0.0,
               "quarter_cars_mujoco_s": 0.0, "whole_car_steps": 0.0, "quarter_car_steps": 0.0}
    cases, trajectories = [], {}
    for controller in s.controllers:
        lead = s.lead_in_s(controller)
        i0 = int(round(lead / dt))
        window = slice(i0, i0 + n_window)
        sampled = [sample_corners(r, corners, wheelbase_m=s.car.wheelbase_m,
                                  duration_s=lead + s.window_s, timestep_s=dt) for r in roads]
        d = s.delay_steps if not controller.is_passive else 0
        store = {m: {"rms": np.full((len(corners), s.n_roads, len(RMS_QUANTITIES)), np.nan),
                     "peaks": np.full((len(corners), s.n_roads, len(QUANTITIES)), np.nan),
                     "body_rms": np.full((s.n_roads, len(BODY_QUANTITIES)), np.nan),
                     "body_peaks": np.full((s.n_roads, len(BODY_QUANTITIES)), np.nan),
                     "seat_a_w": np.full(s.n_roads, np.nan),
                     "events": [[None] * s.n_roads for _ in corners],
                     "diverged": [None] * s.n_roads} for m in MODELS}
        for r, road in enumerate(sampled):
            seconds["whole_car_steps"] += road.n_steps
            if progress:
                progress(f"{controller.name}: road {r + 1} of {s.n_roads}, {road.n_steps} steps "
                         f"on both models")
            for model, rollout, target in (("linear", rollout_whole_linear, twin),
                                           ("mujoco", rollout_whole_mujoco, wcm)):
                t0 = time.perf_counter()
                try:
                    traj = rollout(target, corner_law(controller, schedule, timestep_s=dt), road,
                                   delay_steps=d, controller=controller.name)
                except DivergedError as exc:
                    store[model]["diverged"][r] = str(exc)
                    continue
                finally:
                    seconds[f"whole_car_{model}_s"] += time.perf_counter() - t0
                if s.keep_road == r:
                    trajectories[(controller.name, model)] = traj
                for i, corner in enumerate(corners):
                    ct = traj.corner(corner)
                    rms, peaks = _rms_and_peaks(ct, quarter_cars[i], window)
                    store[model]["rms"][i, r] = [rms[q] for q in RMS_QUANTITIES]
                    store[model]["peaks"][i, r] = [peaks[q] for q in QUANTITIES]
                    store[model]["events"][i][r] = find_events(ct, quarter_cars[i], delay_steps=d,
                                                               actuator_force_limit_n=force_limit)
                bm = _body_metrics(traj, window)
                store[model]["body_rms"][r] = [bm.rms[q] for q in BODY_QUANTITIES]
                store[model]["body_peaks"][r] = [bm.peaks[q] for q in BODY_QUANTITIES]
                store[model]["seat_a_w"][r] = bm.seat_comfort.a_w_m_per_s2
        quarter = _random_quarter_cars(s, controller, schedule, quarter_cars, quarter_models,
                                       sampled, d, window, seconds) \
            if s.compare_quarter_car else None
        for model in MODELS:
            st = store[model]
            corner_cases = tuple(RandomCornerCase(
                corner=corner,
                rms={q: st["rms"][i, :, k].copy() for k, q in enumerate(RMS_QUANTITIES)},
                peaks={q: st["peaks"][i, :, k].copy() for k, q in enumerate(QUANTITIES)},
                events=tuple(st["events"][i]),
                quarter_rms=None if quarter is None else quarter[model][i])
                for i, corner in enumerate(corners))
            cases.append(RandomCase(
                controller=controller, model=model, lead_in_s=lead, corners=corner_cases,
                body_rms={q: st["body_rms"][:, k].copy() for k, q in enumerate(BODY_QUANTITIES)},
                body_peaks={q: st["body_peaks"][:, k].copy() for k, q in enumerate(BODY_QUANTITIES)},
                diverged=tuple(st["diverged"]), seat_a_w_m_per_s2=st["seat_a_w"].copy()))
    return WholeCarRandomResult(s, tuple(cases), trajectories, seconds)


def _random_quarter_cars(s: WholeCarRandomScenario, controller: Controller, schedule,
                         quarter_cars, quarter_models, sampled, d: int, window: slice,
                         seconds: dict[str, float]) -> dict[str, list[dict[str, np.ndarray]]]:
    """Each corner's quarter car on its wheel's road of every road, batched; RMS per road."""
    corners = sampled[0].corners
    sims = [(i, r) for r in range(len(sampled)) for i in range(len(corners))]
    out = {m: [{q: np.full(len(sampled), np.nan) for q in RMS_QUANTITIES} for _ in corners]
           for m in MODELS}
    per_batch = budget.sims_per_batch(sampled[0].n_steps, DEFAULT_CHUNK_SIMS)
    for start in range(0, len(sims), per_batch):
        chunk = sims[start:start + per_batch]
        law = ControlLaw([controller] * len(chunk), [schedule[i].scheduled_mass_kg for i, _ in chunk],
                         timestep_s=s.timestep_s)
        roads = [sampled[r].road(corners[i]) for i, r in chunk]
        t0 = time.perf_counter()
        lin = rollout_linear_batch([quarter_cars[i] for i, _ in chunk], law, roads, delay_steps=d)
        t1 = time.perf_counter()
        mj = rollout_mujoco_batch([quarter_models[quarter_cars[i]] for i, _ in chunk], law, roads,
                                  delay_steps=d, nthread=QUARTER_CAR_BATCH_THREADS)
        seconds["quarter_cars_linear_s"] += t1 - t0
        seconds["quarter_cars_mujoco_s"] += time.perf_counter() - t1
        seconds["quarter_car_steps"] += len(chunk) * sampled[0].n_steps
        for model, bt in (("linear", lin), ("mujoco", mj)):
            for j, (i, r) in enumerate(chunk):
                if bt.diverged[j]:
                    continue
                rms, _ = _rms_and_peaks(bt.trajectory(j), quarter_cars[i], window)
                for q in RMS_QUANTITIES:
                    out[model][i][q][r] = rms[q]
    return out


# -- the factories of the command line and the API --------------------------------------------

_BUMP_SIDES = ("left", "right", "both")
# What a whole car refuses of the quarter car's keywords, and why.
_QUARTER_CAR_ONLY = {
    "mass_kg": "the load case (load_case) sets every corner's mass",
    "estimated_mass_kg": "each corner is scheduled on its own mass",
    "delay_profile": "its four delay lines are constant (delay_s)",
    "mass_estimator": "each corner is scheduled on its own known mass",
    "load_events": "its load is the load case, constant over the run",
}


def _whole_car_loop(car: WholeCar, names: inputs.Names, *, quarter_car_only: dict[str, Any],
                    load_case: Any, delay_s: Any, timestep_s: Any,
                    tyre_damping_n_s_per_m: Any, effects: Any, allow_mass_outside_range: Any
                    ) -> tuple[WholeCar, LoadCase, float, float, Effects, bool]:
    """What both whole-car scenarios check: the quarter car's keywords refused, c_t at every
    tyre, the load case, the time step, the delay and the effects."""
    from dataclasses import replace

    from suite import checks

    for keyword, value in quarter_car_only.items():
        if keyword not in _QUARTER_CAR_ONLY:
            raise TypeError(f"a whole-car scenario got an unexpected keyword {keyword!r}")
        if value not in (None, (), []):
            why = _QUARTER_CAR_ONLY[keyword]
            for word in ("load_case", "delay_s"):
                why = why.replace(word, names(word))
            raise ScenarioError(f"{names(keyword)} does not apply to a whole car: {why}")
    if tyre_damping_n_s_per_m is not None:
        ct = names.number("tyre_damping_n_s_per_m", tyre_damping_n_s_per_m, nonnegative=True)
        names.bounded("tyre_damping_n_s_per_m", ct, "tyre_damping_n_s_per_m")
        car = replace(car, front=replace(car.front, tyre_damping_n_s_per_m=ct),
                      rear=replace(car.rear, tyre_damping_n_s_per_m=ct))
    if load_case is not None:
        checks.string(names("load_case"), load_case)
    case = names.prefixed("load_case", lambda: car.load_case(load_case))
    timestep_s = inputs.time_step(names, timestep_s)
    delay_s, _ = inputs.delay(names, delay_s, timestep_s, None)
    damping = max(a.tyre_damping_n_s_per_m for a in (car.front, car.rear))
    effects = inputs.effects_of(car, names, effects, tyre_damping_n_s_per_m=damping)
    extrapolate = checks.boolean(names("allow_mass_outside_range"), allow_mass_outside_range)
    return car, case, timestep_s, delay_s, effects, extrapolate


def whole_car_bump_scenario(car: WholeCar, controllers: tuple[Controller, ...], *,
                            load_case: str | None = None, bump_side: str | None = None,
                            delay_s: float | None = None, timestep_s: float = BUMP_TIMESTEP_S,
                            bump_height_m: float | None = None, bump_length_m: float | None = None,
                            speed_m_per_s: float | None = None,
                            tyre_damping_n_s_per_m: float | None = None,
                            effects: Effects | None = None, allow_mass_outside_range: bool = False,
                            names: inputs.Names = inputs.API,
                            **quarter_car_only: Any) -> WholeCarBumpScenario:
    """The one factory of `validate bump --vehicle WHOLE_CAR` and `validate.bump(...,
    vehicle=WHOLE_CAR)`: `car` carrying the load case `load_case` (default "empty") over a
    two-track bump of the car's defaults (or the given height [m], length [m], speed [m/s])
    on `bump_side` ("left", "right" or "both", the default; a half car has both), every
    keyword checked once and named by `names`. The quarter car's mass_kg,
    estimated_mass_kg, delay_profile, mass_estimator and load_events are refused when given
    (_QUARTER_CAR_ONLY); allow_mass_outside_range schedules a corner outside its axle's range
    at its own mass instead of clipping it."""
    from suite import checks

    car, case, timestep_s, delay_s, effects, extrapolate = _whole_car_loop(
        car, names, quarter_car_only=quarter_car_only, load_case=load_case, delay_s=delay_s,
        timestep_s=timestep_s, tyre_damping_n_s_per_m=tyre_damping_n_s_per_m, effects=effects,
        allow_mass_outside_range=allow_mass_outside_range)
    side = "both" if bump_side is None else checks.string(names("bump_side"), bump_side,
                                                          choices=_BUMP_SIDES)
    if not car.is_full and side != "both":
        raise ScenarioError(f"{names('bump_side')} {side}: a half car has one track (no roll); "
                            f"use both")
    d = car.scenario
    road = TwoTrackBump(
        height_m=names.bounded("bump_height_m", names.number(
            "bump_height_m", d.bump_height_m if bump_height_m is None else bump_height_m,
            positive=True), "bump_height_m"),
        length_m=names.bounded("bump_length_m", names.number(
            "bump_length_m", d.bump_length_m if bump_length_m is None else bump_length_m,
            positive=True), "bump_length_m"),
        speed_m_per_s=inputs.speed(names, "speed_m_per_s", kmh_to_m_per_s(d.bump_speed_kmh)
                                   if speed_m_per_s is None else speed_m_per_s,
                                   "bump_speed_kmh"),
        side=side)
    return WholeCarBumpScenario(car=car, road=road, delay_s=delay_s, timestep_s=timestep_s,
                                controllers=tuple(controllers), load_case=case, effects=effects,
                                extrapolate=extrapolate)


def whole_car_random_scenario(car: WholeCar, controllers: tuple[Controller, ...], *,
                              load_case: str | None = None, delay_s: float | None = None,
                              timestep_s: float = RANDOM_TIMESTEP_S,
                              road_class: str | None = None, speed_m_per_s: float | None = None,
                              n_roads: int = RANDOM_N_ROADS, seed: int = 0,
                              coherence: str | None = None,
                              tyre_damping_n_s_per_m: float | None = None,
                              effects: Effects | None = None,
                              allow_mass_outside_range: bool = False,
                              names: inputs.Names = inputs.API,
                              **quarter_car_only: Any) -> WholeCarRandomScenario:
    """The one factory of `validate random --vehicle WHOLE_CAR` and `validate.random_road(...,
    vehicle=WHOLE_CAR)`: `n_roads` seeded two-track roads of class `road_class` (default the
    car's) at speed_m_per_s [m/s], left/right `coherence` ("isotropic", the default, or
    "in_phase"), `car` carrying `load_case`; keywords and refusals as
    `whole_car_bump_scenario`."""
    from suite import checks
    from validate.sim.two_track import COHERENCES

    car, case, timestep_s, delay_s, effects, extrapolate = _whole_car_loop(
        car, names, quarter_car_only=quarter_car_only, load_case=load_case, delay_s=delay_s,
        timestep_s=timestep_s, tyre_damping_n_s_per_m=tyre_damping_n_s_per_m, effects=effects,
        allow_mass_outside_range=allow_mass_outside_range)
    d = car.scenario
    road_class = inputs.road_class(names, road_class, d.random_road_class)
    speed = inputs.speed(names, "speed_m_per_s", kmh_to_m_per_s(d.random_speed_kmh)
                         if speed_m_per_s is None else speed_m_per_s, "random_speed_kmh")
    n_roads = names.integer("n_roads", n_roads, minimum=1, maximum=MAX_RANDOM_ROADS)
    seed = names.integer("seed", seed, minimum=0)
    coherence = "isotropic" if coherence is None else checks.string(
        names("coherence"), coherence, choices=COHERENCES)
    return WholeCarRandomScenario(car=car, controllers=tuple(controllers), delay_s=delay_s,
                                  load_case=case, road_class=road_class, speed_m_per_s=speed,
                                  n_roads=n_roads, seed=seed, timestep_s=timestep_s,
                                  coherence=coherence, effects=effects, extrapolate=extrapolate)
