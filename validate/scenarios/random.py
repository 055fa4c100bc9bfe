"""Random roads of eqs. (44)-(45) on both models: RMS per road, mean over roads, active/passive
ratio (Figs. 5 and 9) and the PSD of the sprung acceleration (Figs. 6 and 10).

One way through: `RandomScenario` -> seeded roads -> batched rollouts (validate.sim.batch) on
MuJoCo and on the linear model -> `RandomResult`, which the CLI, the recording, the figures
and the report only read.

Choices (measured with the linear batch on class C at 72 km/h, 10 roads; see the report):
- **Roads.** Road i is `RandomRoad.iso_class(road_class, seed=rng)` drawn in sequence from
  `numpy.random.default_rng(seed)`; every controller, mass, delay and model sees the same
  roads (common random numbers), so the ratio compares like with like. Each road is shifted
  by -z_r(0) so that it starts at 0: both rollouts start the car in static equilibrium on a
  road at height 0 (the linear model's x = 0), and a constant offset changes nothing else.
- **Window.** The RMS and PSD are taken over exactly one road period L/v0 (5 s at 72 km/h),
  after a lead-in. The road is periodic, so once the start transient has died out the
  response is periodic and one period is the exact steady-state RMS of that road; the PSD
  of one period is a line spectrum at multiples of v0/L (0.2 Hz at 72 km/h).
- **Lead-in.** The transient of starting from rest decays with the slowest closed-loop mode.
  Passive (body mode, damping ratio 0.19 at 384 kg): after 5 s the RMS is within 1.2e-4
  (accel) and 3.6e-4 (x1) of steady state (3 s: 1.9e-3, 6.3e-3). The published active
  gains damp it: after 1 s every mass and delay 0-50 ms is within 3.2e-5 (accel), 3.6e-4
  (x1), 9e-6 (x2) (1.5 s: 4.3e-6, 3.5e-5). So passive runs `PASSIVE_LEAD_IN_S`, active
  `ACTIVE_LEAD_IN_S`. Designed gains with a slower mode would need more; the lead-in used is
  in every result.
- **Time step.** RK4 at 1e-3 s: MuJoCo vs linear ~3e-6 relative in acceleration (FACTS:
  RK4 ~4e-7 in state at 1e-3 s), and the sampled-data loop at 1 kHz changes the RMS ratio by
  1.1e-3 against 1e-4 s (0.8991 vs 0.9002, state feedback, 320 kg, 10 ms). Delays 0-50 ms
  in 5 ms steps are whole steps.
- **Roads barely matter.** The amplitudes s_n of eq. (45) are fixed and only the phases are
  random, so the steady-state mean square over a whole period, sum |H(j n omega_0)|^2 s_n^2/2,
  does not depend on the phases: the 50 roads give the same RMS up to the residual start
  transient (measured road-to-road spread 1.3e-3 relative at most). The paper's "50 random tests"
  are kept, and a reduced run with a few roads gives the same numbers.
- **Tyre load.** Dynamic tyre load relative to static as in eq. (8): k_t x2 / (9.8 (m_s + m_u)).
- **Beyond the paper** (the scenario's `extensions`, a validate.sim.loop.LoopExtensions, the
  paper's loop by default, and then every number is what it was): its delay profile replaces
  the constant delay of every active case (each of `delays_s` must lie within its bounds and
  names the case; the passive suspension has no actuator and runs as before), its mass
  estimator schedules K(alpha) on an online estimate (on every case, the passive one
  included, so that its estimate can be shown), its load events change the true sprung
  mass, at times counted from the start of the RMS window (after each case's lead-in, so the
  passive reference and the active cases see the event at the same point of the window).
  Such a result is labelled `outside_certificate`; each `RandomCase` carries a `LoopReport`
  per road and the frozen-time checks (validate.scenarios.loop_report). With load events the
  tyre-load RMS divides by the static load of the mass at each step.
"""

from __future__ import annotations

import collections
import functools
import math
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from designer.parameters import GRAVITY_M_PER_S2, PAPER_CAR, QuarterCar
from designer.vehicles import PAPER_VEHICLE_NAME, ScenarioDefaults
from mjcf.quarter_car import Effects, build_model, check_timestep
from suite.cluster import TaskRunner, run_tasks
from validate.analysis.comfort import WK, comfort_metrics
from validate.analysis.events import Events, find_events
from validate.errors import ScenarioError
from validate.scenarios import inputs, results
from validate.scenarios.loop_report import (
    FrozenTimeCheck,
    LoopReport,
    frozen_time_checks,
    frozen_time_checks_at,
    known_mass_references,
    loop_events,
    loop_report,
)
from validate.sim import budget
from validate.sim.batch import DEFAULT_CHUNK_SIMS, rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import ControlLaw, Controller, check_controllers
from validate.sim.defaults import RANDOM_N_ROADS, RANDOM_TIMESTEP_S
from validate.sim.delay import DelayProfile
from validate.sim.load import LoadEvent
from validate.sim.loop import PAPER_LOOP, LoopExtensions, LoopRecord, mis_scheduled
from validate.sim.roads import RandomRoad, SampledRoad, kmh_to_m_per_s, sample
from validate.sim.timegrid import delay_steps
from validate.sim.trajectory import Trajectory

PASSIVE_LEAD_IN_S = 5.0
ACTIVE_LEAD_IN_S = 1.0
DEFAULT_TIMESTEP_S = RANDOM_TIMESTEP_S
DEFAULT_SPEED_M_PER_S = kmh_to_m_per_s(ScenarioDefaults.random_speed_kmh)
DEFAULT_N_ROADS = RANDOM_N_ROADS  # Section 4: "50 random tests are used to compute the expected rms values"
MODELS = ("mujoco", "linear")
# More seeded roads than this is a typo: the RMS over a whole road period barely depends on
# the road (only the phases of eq. (45) are random; measured spread 1.3e-3 over 50 roads).
MAX_RANDOM_ROADS = 100_000
RMS_QUANTITIES = ("sprung_accel_m_per_s2", "suspension_deflection_m", "tyre_deflection_m",
                  "tyre_load_ratio")


def check_roads(n_roads: int, keep_road: int | None) -> None:
    """ScenarioError unless n_roads is an integer > 0 and keep_road (the road whose series are
    kept, or None) one of them."""
    if not (isinstance(n_roads, int) and n_roads > 0):
        raise ScenarioError(f"n_roads must be an integer > 0, got {n_roads!r}")
    if keep_road is not None and not 0 <= keep_road < n_roads:
        raise ScenarioError(f"keep_road must be in [0, {n_roads}), got {keep_road!r}")


@dataclass(frozen=True)
class RandomScenario:
    """Every (controller, sprung mass, delay) on `n_roads` seeded roads, both models.

    The passive suspension has no actuator, so it runs once per mass (delay 0) and is the
    reference of every ratio; it is added when `controllers` lacks it. `psd_delays_s`: the
    delays at which the acceleration PSD is kept; `keep_road`: the road index whose full
    trajectories are kept (for a recording), or None.
    """

    controllers: tuple[Controller, ...]
    sprung_masses_kg: tuple[float, ...]
    delays_s: tuple[float, ...]
    car: QuarterCar = PAPER_CAR
    road_class: str = ScenarioDefaults.random_road_class
    speed_m_per_s: float = DEFAULT_SPEED_M_PER_S
    n_roads: int = DEFAULT_N_ROADS
    seed: int = 0
    timestep_s: float = DEFAULT_TIMESTEP_S
    psd_delays_s: tuple[float, ...] = ()
    keep_road: int | None = None
    # MuJoCo-only physics (off: the linear model's) and the mass K(alpha) is scheduled on
    # (None: the true sprung mass of each case).
    effects: Effects = Effects()
    estimated_mass_kg: float | None = None
    vehicle_name: str = PAPER_VEHICLE_NAME
    # Beyond the paper (module docstring): the paper's loop leaves every number as it was.
    extensions: LoopExtensions = PAPER_LOOP
    # False only for a part of a split scenario (`split_random`): no passive reference added.
    with_passive: bool = True
    # MuJoCo batch threads (0: as many as the batch keeps busy, validate.sim.batch.batch_threads,
    # and as many batches side by side as there are cores); a part run beside others takes 1.
    batch_threads: int = 0
    # ISO 2631-1 a_w of the sprung acceleration per road (`validate random`; off in sweeps,
    # whose figures do not show it: it costs a filter pass per simulation).
    comfort: bool = False

    def __post_init__(self) -> None:
        check_roads(self.n_roads, self.keep_road)
        check_timestep(self.timestep_s)
        for d in (*self.delays_s, *self.psd_delays_s):
            delay_steps(d, self.timestep_s)  # raises on a delay that is not whole steps
        if self.with_passive and not any(c.is_passive for c in self.controllers):
            object.__setattr__(self, "controllers",
                               (Controller("passive", None), *self.controllers))
        budget.check_resolved("the random-road RMS window (one road period)", self.window_s,
                              self.timestep_s)
        steps = budget.check_steps("a random-road run", PASSIVE_LEAD_IN_S + self.window_s,
                                   self.timestep_s)
        simulations = 2 * self.n_roads * sum(len(self.delays_of(c)) for c in self.controllers
                                             ) * len(self.sprung_masses_kg)
        budget.check_total("the random roads", simulations, steps, roads_held=self.n_roads)
        check_controllers(self.controllers, timestep_s=self.timestep_s,
                          sprung_mass_kg=self.estimated_mass_kg or self.sprung_masses_kg[0])
        window_steps = int(round(self.window_s / self.timestep_s))
        profiled = self.extensions.delay_profile is not None
        for d in self.delays_s or (0.0,):
            for m in self.sprung_masses_kg:
                self.extensions.check(delay_s=d if profiled else 0.0, timestep_s=self.timestep_s,
                                      estimated_mass_kg=self.estimated_mass_kg,
                                      initial_mass_kg=m, n_steps=window_steps)

    @property
    def outside_certificate(self) -> str | None:
        """Why these runs are outside the paper's certificate, or None."""
        reasons = (self.extensions.outside_certificate,
                   mis_scheduled(self.estimated_mass_kg, self.sprung_masses_kg))
        return "; ".join(r for r in reasons if r) or None

    def roads(self) -> list[RandomRoad]:
        rng = np.random.default_rng(self.seed)
        return [RandomRoad.iso_class(self.road_class, speed_m_per_s=self.speed_m_per_s, seed=rng)
                for _ in range(self.n_roads)]

    @property
    def window_s(self) -> float:
        """One road period L/v0 [s]."""
        return RandomRoad.iso_class(self.road_class, speed_m_per_s=self.speed_m_per_s).period_s

    def lead_in_s(self, controller: Controller) -> float:
        return PASSIVE_LEAD_IN_S if controller.is_passive else ACTIVE_LEAD_IN_S

    def delays_of(self, controller: Controller) -> tuple[float, ...]:
        return (0.0,) if controller.is_passive else self.delays_s


@dataclass(frozen=True)
class RandomCase:
    """One controller at one mass and delay on one model, over all roads.

    rms[q] (n_roads,) per quantity of RMS_QUANTITIES (over the window); diverged[i] the
    reason road i diverged, or None; psd_freq_hz / psd_accel (mean over the non-diverged
    roads, one-sided, (m/s^2)^2/Hz) when the delay is one of the scenario's psd_delays_s.
    """

    controller: str
    spec_name: str
    model: str
    sprung_mass_kg: float
    delay_s: float
    lead_in_s: float
    rms: dict[str, np.ndarray]
    diverged: tuple[str | None, ...]
    psd_freq_hz: np.ndarray | None = None
    psd_accel_m2_per_s4_per_hz: np.ndarray | None = None
    events: tuple[Events | None, ...] = ()  # per road, over the whole record (validate/events.py)
    # The extended loop only (module docstring): per road, None where it diverged; and the
    # frozen-time checks of the gains the case scheduled over all its roads.
    loop: tuple[LoopReport | None, ...] = ()
    frozen_time: tuple[FrozenTimeCheck, ...] = ()
    # ISO 2631-1 a_w (Wk) of the sprung acceleration per road [m/s^2] (nan where it
    # diverged), when the scenario asks for it (`RandomScenario.comfort`), else None.
    a_w_m_per_s2: np.ndarray | None = None
    # The hard limits per road over its whole record (lead-in and window; nan where it
    # diverged): max |x1| / z_max (eq. (5)) and max k_t |x2| / static load (eq. (8)).
    peak_suspension_limit_ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))
    peak_tyre_load_ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def mean_a_w_m_per_s2(self) -> float | None:
        """Mean over roads of a_w (nan if any road diverged; None when not computed)."""
        if self.a_w_m_per_s2 is None:
            return None
        return float("nan") if self.any_diverged else float(np.mean(self.a_w_m_per_s2))

    def comfort_json(self) -> dict | None:
        """ISO 2631-1 (Wk) of the sprung acceleration: mean and per-road a_w, or None."""
        if self.a_w_m_per_s2 is None:
            return None
        return {"weighting": WK.name, "a_w_m_per_s2": self.mean_a_w_m_per_s2,
                "a_w_per_road_m_per_s2": [None if np.isnan(v) else float(v)
                                          for v in self.a_w_m_per_s2]}

    def roads_with(self, event: str) -> int:
        """How many roads show `event` ("lift_off", "bump_stop", "saturation") at least once."""
        return sum(bool(getattr(e, event)) for e in self.events if e is not None)

    @property
    def any_diverged(self) -> bool:
        return any(self.diverged)

    @property
    def mean_rms(self) -> dict[str, float]:
        """Mean over roads of each RMS (nan if any road diverged: never a number then)."""
        if self.any_diverged:
            return {q: float("nan") for q in self.rms}
        return {q: float(np.mean(v)) for q, v in self.rms.items()}


@dataclass(frozen=True)
class RandomResult:
    """Every case on both models, the RMS of each road, and the kept road's trajectories."""

    scenario: RandomScenario
    cases: tuple[RandomCase, ...]
    road_rms_m: np.ndarray  # (n_roads,) RMS of each road over its window [m]
    trajectories: dict[tuple[str, float, float, str], Trajectory] = field(default_factory=dict)
    # What the rollouts cost: wall seconds in each model's batched rollouts and the simulated
    # steps each model took (summed over the parts of a split run).
    costs: dict[str, float] = field(default_factory=dict)
    # With an estimator: the same roads with the mass known (`run_random(mass_references=True)`).
    mass_references: tuple[RandomMassReference, ...] = ()

    def case(self, controller: str, *, sprung_mass_kg: float, delay_s: float,
             model: str) -> RandomCase:
        for c in self.cases:
            if (c.controller == controller and c.model == model
                    and c.sprung_mass_kg == sprung_mass_kg
                    and (c.controller == "passive" or abs(c.delay_s - delay_s) < 1e-12)):
                return c
        raise KeyError((controller, sprung_mass_kg, delay_s, model))

    def ratio_to_passive(self, controller: str, *, sprung_mass_kg: float, delay_s: float,
                         model: str, quantity: str = "sprung_accel_m_per_s2") -> float:
        """Mean RMS of the controller over mean RMS of the passive suspension (Figs. 5, 9)."""
        passive = self.case("passive", sprung_mass_kg=sprung_mass_kg, delay_s=0.0, model=model)
        active = self.case(controller, sprung_mass_kg=sprung_mass_kg, delay_s=delay_s, model=model)
        return active.mean_rms[quantity] / passive.mean_rms[quantity]

    @property
    def any_diverged(self) -> bool:
        return any(c.any_diverged for c in self.cases)

    @property
    def outside_certificate(self) -> str | None:
        """The scenario's label: why the runs are outside the paper's certificate, or None."""
        return self.scenario.outside_certificate

    @property
    def controllers(self) -> tuple[str, ...]:
        """The controllers' names, in the scenario's order."""
        return tuple(c.name for c in self.scenario.controllers)

    def __getitem__(self, key: int | str | tuple) -> RandomCase | tuple[RandomCase, ...]:
        """By index or by name: result[0] is cases[0]; result["state"] every case of that
        controller (each mass, delay and model); result["state", "mujoco"] its one case on
        MuJoCo where the run has one mass and one delay (validate.random_road), else use
        case()."""
        if isinstance(key, int):
            return self.cases[key]
        if isinstance(key, str):
            results.pick(self.scenario.controllers, key, lambda c: c.name, "controller")
            return tuple(c for c in self.cases if c.controller == key)
        controller, model = key
        found = [c for c in self[controller] if c.model == results.model_name(model)]
        if len(found) != 1:
            raise KeyError(f"{controller!r} on {model}: {len(found)} cases (masses x delays); "
                           f"pick one with case(controller, sprung_mass_kg=, delay_s=, model=)")
        return found[0]

    def trajectory(self, controller: str, model: int | str = "mujoco", *,
                   sprung_mass_kg: float | None = None, delay_s: float | None = None
                   ) -> Trajectory:
        """The kept road's Trajectory (scenario.keep_road: road 0 of validate.random_road) of
        one controller on one model, at the run's one mass and delay unless given."""
        model = results.model_name(model)
        for (name, mass, delay, m), t in self.trajectories.items():
            if (name == controller and m == model
                    and (sprung_mass_kg is None or mass == sprung_mass_kg)
                    and (delay_s is None or abs(delay - delay_s) < 1e-12)):
                return t
        raise KeyError(f"no kept trajectory of {controller!r} on {model} (kept: "
                       f"{sorted({k[0] for k in self.trajectories})})")

    def to_dataframe(self):
        """One row per case and road as a pandas DataFrame (pandas is optional): controller,
        model, sprung_mass_kg, delay_s, road, the RMS of each of RMS_QUANTITIES ("rms_" and
        its name), a_w_m_per_s2 where computed, the hard-limit ratios of the road and why it
        diverged (None)."""
        rows = []
        for c in self.cases:
            for road in range(self.scenario.n_roads):
                row = {"controller": c.controller, "model": c.model,
                       "sprung_mass_kg": c.sprung_mass_kg, "delay_s": c.delay_s, "road": road}
                row |= {f"rms_{q}": float(v[road]) for q, v in c.rms.items()}
                if c.a_w_m_per_s2 is not None:
                    row["a_w_m_per_s2"] = float(c.a_w_m_per_s2[road])
                if c.peak_suspension_limit_ratio.size:
                    row["peak_suspension_limit_ratio"] = float(c.peak_suspension_limit_ratio[road])
                    row["peak_tyre_load_ratio"] = float(c.peak_tyre_load_ratio[road])
                row["diverged"] = c.diverged[road]
                rows.append(row)
        return results.dataframe(rows)

    def plot(self, **options):
        """A matplotlib Figure of the PSD of sprung acceleration of every controller on both
        models (validate.present.plots.random_plot)."""
        return results.plot("random", self, **options)

    to_pandas = to_dataframe  # python-control's name for it (TimeResponseData.to_pandas)

    def relative_to_references(self, controller: str, model: str, *, sprung_mass_kg: float,
                               delay_s: float) -> tuple[tuple[str, dict[str, float | None]], ...]:
        """For one case on one model ("linear" | "mujoco"): (label, {quantity: mean RMS of this
        run / the reference's - 1}) per mass reference; None where either run diverged."""
        out = []
        here = self.case(controller, sprung_mass_kg=sprung_mass_kg, delay_s=delay_s,
                         model=model).mean_rms
        for ref in self.mass_references:
            there = ref.result.case(controller, sprung_mass_kg=sprung_mass_kg, delay_s=delay_s,
                                    model=model).mean_rms
            out.append((ref.label, {q: None if not (np.isfinite(here[q]) and np.isfinite(there[q])
                                                    and there[q] > 0) else here[q] / there[q] - 1
                                    for q in RMS_QUANTITIES}))
        return tuple(out)


@dataclass(frozen=True)
class RandomMassReference:
    """The same roads with the sprung mass known, beside runs whose K(alpha) follows an online
    estimate (active controllers only), labelled as the bump's (`MassReference`): "true mass
    known" (K(alpha) on the true mass, switched when a load event changes it) or "schedule
    left at M kg" (the same load events and no estimator)."""

    label: str
    result: RandomResult


def mass_reference_scenarios(scenario: RandomScenario
                             ) -> tuple[tuple[str, RandomScenario], ...]:
    """(label, scenario) of the references of a run with an estimator: the same roads with the
    mass known (`known_mass_references`; its known mass on the RMS window's clock, as the load
    events count, shifted by each run's lead-in when it runs). One sprung mass per scenario
    with load events (the known mass replays that mass's)."""
    if scenario.extensions.load_events and len(scenario.sprung_masses_kg) != 1:
        raise ScenarioError("a known-mass reference with load events needs one sprung mass, got "
                            f"{len(scenario.sprung_masses_kg)}")
    return known_mass_references(scenario, mass_kg=scenario.sprung_masses_kg[0],
                                 n_steps=int(round(scenario.window_s / scenario.timestep_s)))


@dataclass(frozen=True)
class _Sim:
    case: int
    road: int
    controller: Controller
    car: QuarterCar
    delay_steps: int


def _rms_of(state: np.ndarray, accel: np.ndarray, car: QuarterCar,
            sprung_mass_kg: np.ndarray | None = None) -> dict[str, float]:
    x1, x2 = state[:, 0], state[:, 1]
    rms = lambda v: float(np.sqrt(np.mean(np.square(v))))  # noqa: E731
    if sprung_mass_kg is None:
        tyre_load = rms(car.tyre_stiffness_n_per_m * x2) / car.static_tyre_load_n
    else:  # a load event changes the static load
        tyre_load = rms(car.tyre_stiffness_n_per_m * x2
                        / (GRAVITY_M_PER_S2 * (sprung_mass_kg + car.unsprung_mass_kg)))
    return {"sprung_accel_m_per_s2": rms(accel), "suspension_deflection_m": rms(x1),
            "tyre_deflection_m": rms(x2), "tyre_load_ratio": tyre_load}


def rms_over_window(state: np.ndarray, accel: np.ndarray, car: QuarterCar,
                    sprung_mass_kg: np.ndarray | None = None) -> dict[str, float]:
    """The RMS of each of RMS_QUANTITIES over the samples given: state (n, 4), accel (n,)
    [m/s^2], sprung_mass_kg (n,) the true mass per sample when it changes (None: the car's)."""
    return _rms_of(state, accel, car, sprung_mass_kg)


def run_random(scenario: RandomScenario, *, chunk_sims: int = DEFAULT_CHUNK_SIMS,
               progress: Callable[[str], None] | None = None,
               mass_references: bool = False) -> RandomResult:
    """Run every case of the scenario on both models (batched), reduce to RMS and PSD. With
    `mass_references` and an estimator, the references of `mass_reference_scenarios` run too
    (RandomResult.mass_references)."""
    result = _run_random(scenario, chunk_sims=chunk_sims, progress=progress)
    if not mass_references:
        return result
    references = []
    for label, reference in mass_reference_scenarios(scenario):
        say = None if progress is None else (lambda m, label=label: progress(f"{label}: {m}"))
        references.append(RandomMassReference(label, _run_random(reference, chunk_sims=chunk_sims,
                                                                 progress=say)))
    return replace(result, mass_references=tuple(references))


def _run_random(scenario: RandomScenario, *, chunk_sims: int,
                progress: Callable[[str], None] | None) -> RandomResult:
    s, dt = scenario, scenario.timestep_s
    roads = s.roads()
    window = roads[0].period_s
    n_window = int(round(window / dt))
    cars = {m: s.car.with_sprung_mass(m) for m in s.sprung_masses_kg}
    models = {m: build_model(car, timestep_s=dt, effects=s.effects) for m, car in cars.items()}
    force_limit = s.effects.actuator_force_limit_n
    extended = not s.extensions.is_paper_loop

    case_keys: list[tuple[Controller, float, float]] = []
    sims_by_lead: dict[float, list[_Sim]] = {}
    for controller in s.controllers:
        for m in s.sprung_masses_kg:
            for d in s.delays_of(controller):
                case_keys.append((controller, m, d))
                for r in range(s.n_roads):
                    sims_by_lead.setdefault(s.lead_in_s(controller), []).append(
                        _Sim(len(case_keys) - 1, r, controller, cars[m], delay_steps(d, dt)))

    n_cases = len(case_keys)
    rms = {model: np.full((n_cases, s.n_roads, len(RMS_QUANTITIES)), np.nan) for model in MODELS}
    a_w = {model: np.full((n_cases, s.n_roads), np.nan) for model in MODELS}
    limits = {model: np.full((n_cases, s.n_roads, 2), np.nan) for model in MODELS}
    diverged = {model: [[None] * s.n_roads for _ in range(n_cases)] for model in MODELS}
    events = {model: [[None] * s.n_roads for _ in range(n_cases)] for model in MODELS}
    loops = {model: [[None] * s.n_roads for _ in range(n_cases)] for model in MODELS}
    records: list[list[LoopRecord]] = [[] for _ in range(n_cases)]
    psd_sum: dict[tuple[str, int], np.ndarray] = {}
    psd_freq = None
    psd_cases = {i for i, (c, _, d) in enumerate(case_keys)
                 if any(abs(d - p) < 1e-12 for p in s.psd_delays_s)
                 or (c.is_passive and s.psd_delays_s)}
    trajectories: dict[tuple[str, float, float, str], Trajectory] = {}
    road_rms = np.zeros(s.n_roads)
    costs = {"mujoco_s": 0.0, "linear_s": 0.0, "steps_per_model": 0.0}

    threads = _chunk_threads(s, sum(len(sims) for sims in sims_by_lead.values()))
    sampled: dict[float, tuple[SampledRoad, ...]] = {}
    chunks: list[tuple[float, int, int, list[_Sim]]] = []  # lead, first, of how many, sims
    for lead, sims in sims_by_lead.items():
        i0 = int(round(lead / dt))
        sampled[lead] = sampled_roads(s, lead + window, threads=threads)
        for r, road in enumerate(sampled[lead]):
            z = road.displacement_m[i0:i0 + n_window]
            road_rms[r] = np.sqrt(np.mean(np.square(z - np.mean(z))))
        size = _chunk_size(len(sims), int(round((lead + window) / dt)), chunk_sims, threads)
        chunks += [(lead, a, len(sims), sims[a:a + size]) for a in range(0, len(sims), size)]

    def simulate(item: tuple[float, int, int, list[_Sim]]) -> tuple[dict, float, float]:
        lead, _, _, chunk = item
        F = ControlLaw([c.controller for c in chunk],
                       [s.estimated_mass_kg or c.car.sprung_mass_kg for c in chunk],
                       timestep_s=dt)
        rds = [sampled[lead][c.road] for c in chunk]
        d = np.array([c.delay_steps for c in chunk])
        # The passive suspension has no actuator: its delay line stays the constant one.
        ext = s.extensions.shifted(lead)
        unprofiled = replace(ext, delay_profile=None)
        each = [unprofiled if c.controller.is_passive else ext for c in chunk]
        t0 = time.perf_counter()
        out = {"mujoco": rollout_mujoco_batch([models[c.car.sprung_mass_kg] for c in chunk],
                                              F, rds, delay_steps=d,
                                              nthread=1 if threads > 1 else s.batch_threads,
                                              extensions=each)}
        t1 = time.perf_counter()
        out["linear"] = rollout_linear_batch([c.car for c in chunk], F, rds, delay_steps=d,
                                             extensions=each)
        return out, t1 - t0, time.perf_counter() - t1

    def started(item: tuple[float, int, int, list[_Sim]]) -> None:
        lead, first, total, chunk = item
        if progress:
            progress(f"roads: simulations {first + 1}-{first + len(chunk)} of {total} "
                     f"({lead + window:g} s, {int(round((lead + window) / dt))} steps each)")

    for (lead, _, _, chunk), (out, mujoco_s, linear_s) in zip(
            chunks, _in_order(simulate, chunks, threads=threads, started=started), strict=True):
        i0 = int(round(lead / dt))
        # Batches run side by side count their share of the cores' time.
        costs["mujoco_s"] += mujoco_s / threads
        costs["linear_s"] += linear_s / threads
        costs["steps_per_model"] += len(chunk) * (sampled[lead][0].velocity_m_per_s.size + 1)
        for model, bt in out.items():
            diverged_of = bt.diverged  # a tuple over the batch, built once
            for j, sim in enumerate(chunk):
                diverged[model][sim.case][sim.road] = diverged_of[j]
                if diverged_of[j]:
                    continue
                win = slice(i0, i0 + n_window)
                traj = bt.trajectory(j, controller=sim.controller.name)
                if bt.loop is None:
                    events[model][sim.case][sim.road] = find_events(
                        traj, sim.car, delay_steps=sim.delay_steps,
                        actuator_force_limit_n=force_limit)
                    values = _rms_of(bt.state[j, win], bt.sprung_accel_m_per_s2[j, win],
                                     sim.car)
                else:
                    record = bt.loop.record(j)
                    events[model][sim.case][sim.road] = loop_events(
                        traj, record, sim.car, actuator_force_limit_n=force_limit)
                    loops[model][sim.case][sim.road] = loop_report(traj, record, sim.car)
                    records[sim.case].append(record)
                    values = _rms_of(bt.state[j, win], bt.sprung_accel_m_per_s2[j, win],
                                     sim.car, record.sprung_mass_kg[win]
                                     if s.extensions.load_events else None)
                rms[model][sim.case, sim.road] = [values[q] for q in RMS_QUANTITIES]
                peak = np.max(np.abs(bt.state[j, :, :2]), axis=0)
                limits[model][sim.case, sim.road] = (
                    peak[0] / sim.car.max_suspension_deflection_m,
                    sim.car.tyre_stiffness_n_per_m * peak[1] / sim.car.static_tyre_load_n)
                if s.comfort:  # the whole record filtered, the window evaluated
                    a_w[model][sim.case, sim.road] = comfort_metrics(
                        bt.sprung_accel_m_per_s2[j, :i0 + n_window], dt, WK,
                        discard_s=i0 * dt).a_w_m_per_s2
                if sim.case in psd_cases:
                    from scipy.signal import periodogram  # here: ~0.75 s of CPU to import

                    psd_freq, p = periodogram(bt.sprung_accel_m_per_s2[j, win], fs=1.0 / dt,
                                              window="boxcar", detrend=False,
                                              scaling="density")
                    key = (model, sim.case)
                    psd_sum[key] = psd_sum.get(key, 0.0) + p
                if s.keep_road is not None and sim.road == s.keep_road:
                    controller, m, dl = case_keys[sim.case]
                    trajectories[(controller.name, m, dl, model)] = bt.trajectory(
                        j, controller=controller.name)

    frozen = [_frozen_time(controller, cars[m], s, records[i])
              for i, (controller, m, _) in enumerate(case_keys)] if extended else None
    cases = []
    for model in MODELS:
        for i, (controller, m, d) in enumerate(case_keys):
            div = tuple(diverged[model][i])
            n_ok = sum(x is None for x in div)
            psd = psd_sum.get((model, i))
            cases.append(RandomCase(
                controller=controller.name, spec_name=controller.spec_name, model=model,
                sprung_mass_kg=m, delay_s=d, lead_in_s=s.lead_in_s(controller),
                rms={q: rms[model][i, :, k].copy() for k, q in enumerate(RMS_QUANTITIES)},
                diverged=div, events=tuple(events[model][i]),
                psd_freq_hz=psd_freq if psd is not None else None,
                psd_accel_m2_per_s4_per_hz=psd / n_ok if psd is not None and n_ok else None,
                loop=tuple(loops[model][i]) if extended else (),
                frozen_time=frozen[i] if frozen is not None else (),
                a_w_m_per_s2=a_w[model][i].copy() if s.comfort else None,
                peak_suspension_limit_ratio=limits[model][i, :, 0].copy(),
                peak_tyre_load_ratio=limits[model][i, :, 1].copy()))
    # The kept road's series in case order, whichever batch ran them.
    kept = {key: trajectories[key] for model in MODELS for c, m, d in case_keys
            if (key := (c.name, m, d, model)) in trajectories}
    return RandomResult(s, tuple(cases), road_rms, kept, costs)


def _frozen_time(controller: Controller, car: QuarterCar, s: RandomScenario,
                 records: list[LoopRecord]) -> tuple[FrozenTimeCheck, ...]:
    """The frozen-time checks of one case over its roads on both models (none for passive)."""
    if controller.is_passive or not records:
        return ()
    if s.extensions.mass_estimator is not None:
        return frozen_time_checks(controller, car, records)
    return frozen_time_checks_at(controller, car,
                                 scheduling_mass_kg=s.estimated_mass_kg or car.sprung_mass_kg,
                                 records=records)


# Batches side by side hold at least this many simulations each: below it a batch's fixed
# per-step cost (~20 us a step on each model) outweighs what running side by side saves.
MIN_SIMS_SIDE_BY_SIDE = 32


def _chunk_threads(s: RandomScenario, n_sims: int) -> int:
    """How many batches of the n_sims simulations run side by side, each on one MuJoCo
    thread: one per core of `batch_threads` (0: every core). A batch's Python part (road
    writes, state reads, the delay line, the checks, the whole linear model: about a tenth of
    its time) then runs while the others step, where one batch on every core leaves them idle
    during it. 1 (one batch at a time on `batch_threads` threads) for a part of a split
    scenario (batch_threads 1), a small run, and code controllers (Python, FMU), which run on
    the caller's thread."""
    if s.batch_threads == 1 or not all(c.is_linear for c in s.controllers):
        return 1
    return max(1, min(s.batch_threads or os.cpu_count() or 1, n_sims // MIN_SIMS_SIDE_BY_SIDE))


def _chunk_size(n_sims: int, steps_each: int, chunk_sims: int, threads: int) -> int:
    """Simulations per batch: at most `chunk_sims` and the memory budget of the batches held
    at once; side by side, a whole number of rounds of `threads` equal batches."""
    if threads == 1:
        return budget.sims_per_batch(steps_each, chunk_sims)
    held = threads + 1  # those running and the one being read
    most = max(1, budget.sims_per_batch(steps_each, chunk_sims * held) // held)
    return math.ceil(n_sims / (threads * math.ceil(n_sims / (threads * most))))


def _in_order(function: Callable[[Any], Any], items: Sequence[Any], *, threads: int,
              started: Callable[[Any], None] = lambda _: None) -> Iterator[Any]:
    """function(item) for each item, yielded in order, up to `threads` of them computing at
    once on daemon threads (nothing waits for them: an interrupt of the caller ends the command
    at once); `started(item)` is called on the caller's thread as each starts."""
    def start(item: Any) -> Future:
        started(item)
        future: Future = Future()

        def run() -> None:
            try:
                future.set_result(function(item))
            except BaseException as exc:  # raised on the caller's thread by result()
                future.set_exception(exc)
        threading.Thread(target=run, daemon=True).start()
        return future

    if threads <= 1:
        for item in items:
            started(item)
            yield function(item)
        return
    pending = collections.deque(start(item) for item in items[:threads])
    for k in range(threads, len(items) + threads):
        result = pending.popleft().result()
        if k < len(items):
            pending.append(start(items[k]))
        yield result


@functools.lru_cache(maxsize=4)
def _sampled(road_class: str, speed_m_per_s: float, seed: int, n_roads: int, timestep_s: float,
             duration_s: float, threads: int) -> tuple[SampledRoad, ...]:
    rng = np.random.default_rng(seed)
    roads = [RandomRoad.iso_class(road_class, speed_m_per_s=speed_m_per_s, seed=rng)
             for _ in range(n_roads)]
    out = tuple(_in_order(lambda r: sample(r, duration_s=duration_s, timestep_s=timestep_s)
                          .starting_at_zero(), roads, threads=threads))
    for road in out:  # shared by every run of this process that asks for them
        for a in (road.time_s, road.displacement_m, road.velocity_m_per_s):
            a.setflags(write=False)
    return out


def sampled_roads(s: RandomScenario, duration_s: float, *, threads: int = 1
                  ) -> tuple[SampledRoad, ...]:
    """The scenario's seeded roads (`RandomScenario.roads`) on its time grid over duration_s
    [s], each starting at 0 (read-only). Kept for the next call: every task of a split sweep
    that a worker process runs needs the same roads (sampling 50 roads of 200 harmonics is
    ~2-4 s of CPU for each lead-in). Sampled on `threads` threads (numpy's sine computes
    outside the GIL)."""
    return _sampled(s.road_class, s.speed_m_per_s, s.seed, s.n_roads, s.timestep_s, duration_s,
                    threads)


# A task of a split scenario holds at most about this many simulations: one batch's worth,
# so splitting costs no batching efficiency (validate.sim.batch.DEFAULT_CHUNK_SIMS); on a
# large cluster fewer, down to one delay's roads, so that every worker gets several tasks.
# Two tasks a worker keep the batches large (a batch's fixed cost is ~40 us a step on the
# two models: 0.4 us a sim-step at 110 simulations, 0.7 at 55) while the longest-first order
# of `run_random_split` keeps the tail short: the last tasks are the short passive ones.
SIMS_PER_TASK = DEFAULT_CHUNK_SIMS
TASKS_PER_WORKER = 2


def sims_per_task(scenario: RandomScenario, n_workers: int) -> int:
    """The task size for `n_workers`: TASKS_PER_WORKER tasks each, within [n_roads,
    SIMS_PER_TASK] simulations."""
    total = scenario.n_roads * sum(len(scenario.delays_of(c)) for c in scenario.controllers
                                   ) * len(scenario.sprung_masses_kg)
    return max(scenario.n_roads, min(SIMS_PER_TASK, total // (TASKS_PER_WORKER * n_workers)))


def split_random(scenario: RandomScenario, *, sims_per_task: int = SIMS_PER_TASK
                 ) -> list[RandomScenario]:
    """The scenario as independent parts to run anywhere (`run_random_split`): the passive
    suspension per mass, and each (controller, mass) with its delays in groups of at most
    `sims_per_task` simulations (n_roads each). Every part shares the scenario's seeded roads."""
    s = scenario
    per_group = max(1, sims_per_task // s.n_roads)
    parts = []
    for c in s.controllers:
        for m in s.sprung_masses_kg:
            delays = s.delays_of(c)
            groups = math.ceil(len(delays) / per_group)
            size = math.ceil(len(delays) / groups)  # balanced: 11 delays in 4 + 4 + 3
            for i in range(0, len(delays), size):
                parts.append(replace(s, controllers=(c,), sprung_masses_kg=(m,),
                                     delays_s=s.delays_s if c.is_passive else delays[i:i + size],
                                     with_passive=False, batch_threads=1))
    return parts


def merge_random(scenario: RandomScenario, parts: Sequence[RandomResult]) -> RandomResult:
    """The results of `split_random`'s parts as the result of the whole scenario, its cases in
    the order `run_random` gives them (model, controller, mass, delay)."""
    s = scenario
    order = {(c.name, m, d): i for i, (c, m, d) in enumerate(
        (c, m, d) for c in s.controllers for m in s.sprung_masses_kg for d in s.delays_of(c))}
    models = {model: k for k, model in enumerate(MODELS)}
    cases = sorted((c for part in parts for c in part.cases),
                   key=lambda c: (models[c.model], order[(c.controller, c.sprung_mass_kg,
                                                          c.delay_s)]))
    trajectories = {k: v for part in parts for k, v in part.trajectories.items()}
    costs = {k: sum(p.costs.get(k, 0.0) for p in parts) for k in parts[0].costs}
    return RandomResult(s, tuple(cases), parts[0].road_rms_m, trajectories, costs)


def run_random_split(scenario: RandomScenario, runner: TaskRunner | None = None, *,
                     progress: Callable[[str], None] | None = None) -> RandomResult:
    """`run_random` as the tasks of `split_random` on `runner` (None: in this process, as one
    run); the numbers do not depend on the split (each simulation is independent)."""
    if runner is None:
        return run_random(scenario, progress=progress)
    parts = split_random(scenario, sims_per_task=sims_per_task(scenario, runner.n_workers))
    # Longest first: the last tasks, which can leave a worker idle while another finishes, are
    # then the shortest (the passive parts: one delay).
    order = sorted(range(len(parts)), key=lambda i: -simulated_steps(parts[i]))
    results = run_tasks(runner, run_random, [dict(scenario=parts[i]) for i in order],
                        progress=progress, what="random-road tasks")
    by_part = dict(zip(order, results, strict=True))
    return merge_random(scenario, [by_part[i] for i in range(len(parts))])


def simulated_steps(s: RandomScenario) -> int:
    """Simulated steps of a random-road scenario on both models."""
    return sum(2 * s.n_roads * len(s.delays_of(c)) * len(s.sprung_masses_kg)
               * round((s.lead_in_s(c) + s.window_s) / s.timestep_s) for c in s.controllers)


def single_case_scenario(controllers: Sequence[Controller], *, car: QuarterCar, delay_s: float,
                         **kwargs) -> RandomScenario:
    """`validate random`: one car and one delay; PSD and ISO 2631-1 a_w at that delay; road 0
    kept for recording."""
    return RandomScenario(controllers=tuple(controllers), sprung_masses_kg=(car.sprung_mass_kg,),
                          delays_s=(delay_s,), car=car, psd_delays_s=(delay_s,), keep_road=0,
                          comfort=True, **kwargs)


def random_road_scenario(vehicle, controllers: Sequence[Controller], *, mass_kg: float | None,
                         delay_s: float | None = None, timestep_s: float = RANDOM_TIMESTEP_S,
                         road_class: str | None = None, speed_m_per_s: float | None = None,
                         n_roads: int = RANDOM_N_ROADS, seed: int = 0,
                         tyre_damping_n_s_per_m: float | None = None,
                         effects: Effects | None = None, estimated_mass_kg: float | None = None,
                         delay_profile: DelayProfile | None = None, mass_estimator=None,
                         load_events: Sequence[LoadEvent] = (),
                         allow_mass_outside_range: bool = False,
                         names: inputs.Names = inputs.API,
                         warn: Callable[[str], None] = lambda _: None) -> RandomScenario:
    """The one factory of `validate random` and `validate.random_road` for a quarter car:
    `n_roads` seeded roads of class `road_class` (default the vehicle's) at speed_m_per_s
    [m/s] under `vehicle` (a designer.vehicles.Vehicle) at mass_kg [kg] and one delay, every
    keyword checked once and named by `names` (validate.scenarios.inputs; `warn` takes the
    warnings). Load events count from the start of the RMS window."""
    car = inputs.quarter_car(vehicle, names, mass_kg=mass_kg,
                             tyre_damping_n_s_per_m=tyre_damping_n_s_per_m,
                             allow_mass_outside_range=allow_mass_outside_range, warn=warn)
    timestep_s = inputs.time_step(names, timestep_s)
    delay_s, _ = inputs.delay(names, delay_s, timestep_s, delay_profile)
    d = vehicle.scenario
    road_class = inputs.road_class(names, road_class, d.random_road_class)
    speed = inputs.speed(names, "speed_m_per_s", kmh_to_m_per_s(d.random_speed_kmh)
                         if speed_m_per_s is None else speed_m_per_s, "random_speed_kmh")
    n_roads = names.integer("n_roads", n_roads, minimum=1, maximum=MAX_RANDOM_ROADS)
    seed = names.integer("seed", seed, minimum=0)
    effects = inputs.effects_of(vehicle, names, effects,
                                tyre_damping_n_s_per_m=car.tyre_damping_n_s_per_m)
    estimated_mass_kg, estimator = inputs.estimate(
        vehicle, names, estimated_mass_kg=estimated_mass_kg, mass_estimator=mass_estimator,
        allow_mass_outside_range=allow_mass_outside_range, warn=warn)
    window_s = RandomRoad.iso_class(road_class, speed_m_per_s=speed).period_s
    events = inputs.load_events(names, load_events, initial_mass_kg=car.sprung_mass_kg,
                                duration_s=window_s, timestep_s=timestep_s,
                                counted_from="the start of the RMS window")
    return single_case_scenario(
        tuple(controllers), car=car, delay_s=delay_s, road_class=road_class,
        speed_m_per_s=speed, n_roads=n_roads, seed=seed, timestep_s=timestep_s,
        effects=effects, estimated_mass_kg=estimated_mass_kg, vehicle_name=vehicle.name,
        extensions=LoopExtensions(delay_profile, estimator, events))
