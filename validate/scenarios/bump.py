"""One way through: scenario -> road -> MJCF model -> both rollouts per controller -> comparison.

Compute first, present later: `run_bump` returns a frozen `BumpResult`; tables, JSON and
Rerun recordings only read it.

Beyond the paper (the scenario's `extensions`, a validate.sim.loop.LoopExtensions, the paper's
loop by default, and then every number is what it was): a delay profile (time-varying,
jittered or lossy, validate.sim.delay), a mass estimator (K(alpha) scheduled on an online
estimate, validate.sim.estimation) and load events (the sprung mass changes during the run,
validate.sim.load). Such a run is labelled `outside_certificate`; each `Outcome` then
carries a `LoopReport` per model (estimate trajectory, convergence, applied delay per step,
hard limits with the mass of every step) and the frozen-time exact stability checks of the
gains the run scheduled (validate.scenarios.loop_report). With an estimator,
`run_bump(..., mass_references=True)` also runs the same bump with the mass known (K(alpha)
on the true mass, switched at each load change: `validate.sim.estimation.KnownMass`) and,
with load events, with the schedule left at the starting mass: what estimation costs
(`BumpResult.relative_to_references`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from designer.parameters import PAPER_CAR, QuarterCar
from designer.vehicles import PAPER_VEHICLE_NAME
from mjcf.quarter_car import Effects, build_model, check_timestep
from suite.cluster import TaskRunner, run_tasks
from validate.analysis.events import Events, find_events
from validate.analysis.metrics import ModelComparison, compare_models
from validate.analysis.paper_tables import QUANTITIES, paper_peaks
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
from validate.sim.batch import rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import ControlLaw, Controller, check_controllers
from validate.sim.defaults import BUMP_TIMESTEP_S
from validate.sim.delay import DelayProfile
from validate.sim.load import LoadEvent
from validate.sim.loop import PAPER_LOOP, LoopExtensions, mis_scheduled
from validate.sim.roads import Bump, kmh_to_m_per_s, sample
from validate.sim.timegrid import delay_steps, n_steps
from validate.sim.trajectory import Trajectory

# After the bump the responses decay; 2.2 s more holds every peak (measured: the peaks of
# 3 s and of 10 s of simulation agree to every digit for the paper's 0.8 s bump).
SETTLE_AFTER_BUMP_S = 2.2


@dataclass(frozen=True)
class BumpScenario:
    """car is the true car that both models simulate; the controllers schedule K(alpha) on
    estimated_mass_kg (the true sprung mass when None). effects are MuJoCo-only physics.

    Beyond the paper (module docstring), `extensions`: its delay profile replaces the constant
    delay (delay_s must lie within its bounds: it names the run); its mass estimator schedules
    K(alpha) on an online estimate instead of estimated_mass_kg (give one or the other; the
    estimator's initial_mass_kg is its first estimate); its load events change the true sprung
    mass at their times [s] from the start of the run."""

    car: QuarterCar
    delay_s: float
    bump: Bump
    timestep_s: float
    controllers: tuple[Controller, ...]
    effects: Effects = Effects()
    estimated_mass_kg: float | None = None
    vehicle_name: str = PAPER_VEHICLE_NAME
    extensions: LoopExtensions = PAPER_LOOP

    def __post_init__(self) -> None:
        check_timestep(self.timestep_s)
        delay_steps(self.delay_s, self.timestep_s)  # whole steps, or ScenarioError
        budget.check_resolved("the bump", self.bump.duration_s, self.timestep_s)
        steps = budget.check_steps("the bump", self.duration_s, self.timestep_s)
        budget.check_total("the bump", 2 * len(self.controllers), steps)
        check_controllers(self.controllers, timestep_s=self.timestep_s,
                          sprung_mass_kg=self.scheduling_mass_kg)
        self.extensions.check(delay_s=self.delay_s, timestep_s=self.timestep_s,
                              estimated_mass_kg=self.estimated_mass_kg,
                              initial_mass_kg=self.car.sprung_mass_kg, n_steps=steps)

    @property
    def outside_certificate(self) -> str | None:
        """Why this run is outside the paper's certificate, or None (module docstring)."""
        reasons = (self.extensions.outside_certificate,
                   mis_scheduled(self.estimated_mass_kg, self.car.sprung_mass_kg))
        return "; ".join(r for r in reasons if r) or None

    @property
    def scheduling_mass_kg(self) -> float:
        return self.car.sprung_mass_kg if self.estimated_mass_kg is None else self.estimated_mass_kg

    @property
    def delay_steps(self) -> int:
        """The delay as whole steps of the time grid, d = tau / dt."""
        return delay_steps(self.delay_s, self.timestep_s)

    @property
    def duration_s(self) -> float:
        return self.bump.duration_s + SETTLE_AFTER_BUMP_S

    @property
    def is_paper_case(self) -> bool:
        """Table 1 car and the paper's bump: Tables 2/4 apply (at their masses and delays)."""
        return (self.bump == Bump() and not self.effects.any
                and self.scheduling_mass_kg == self.car.sprung_mass_kg
                and self.car == PAPER_CAR.with_sprung_mass(self.car.sprung_mass_kg)
                and self.outside_certificate is None)


@dataclass(frozen=True)
class Outcome:
    """One controller's rollouts on both models; `diverged` holds the reason when one blew up.
    events_*: where each model leaves the linear model's region (validate.analysis.events).
    loop_*: the extended loop's LoopReport per model (None for the paper's loop);
    frozen_time: the frozen-time exact stability of the gains the run scheduled, on the true
    plant (validate.scenarios.loop_report; () for the paper's loop and the passive one)."""

    controller: Controller
    linear: Trajectory | None
    mujoco: Trajectory | None
    comparison: ModelComparison | None
    diverged: str | None
    events_linear: Events | None = None
    events_mujoco: Events | None = None
    loop_linear: LoopReport | None = None
    loop_mujoco: LoopReport | None = None
    frozen_time: tuple[FrozenTimeCheck, ...] = ()

    @property
    def frozen_time_stable(self) -> bool | None:
        """Every frozen-time check stable (None when there are none)."""
        return all(c.stable for c in self.frozen_time) if self.frozen_time else None

    @property
    def name(self) -> str:
        """The controller's name."""
        return self.controller.name

    def __getitem__(self, model: int | str) -> Trajectory:
        """The trajectory of one model: outcome["mujoco"], outcome["linear"] (or 0 linear, 1
        mujoco); KeyError where that model diverged."""
        name = results.model_name(model)
        trajectory = getattr(self, name)
        if trajectory is None:
            raise KeyError(f"{self.controller.name} on {name}: diverged ({self.diverged})")
        return trajectory

    def series(self, model: int | str) -> dict[str, np.ndarray]:
        """One model's time series by name, each a numpy array in the unit its name ends in
        (time_s, sprung_accel_m_per_s2, suspension_deflection_m, tyre_deflection_m,
        actuator_force_n, commanded_force_n, road_m)."""
        return results.series(self[model])


# The key of the RMS sprung acceleration beside the peaks in `relative_to_references`.
_RMS_KEY = "rms_sprung_accel_m_per_s2"


@dataclass(frozen=True)
class MassReference:
    """The same bump with the sprung mass known, beside a run whose K(alpha) follows an online
    estimate (its active controllers only). label: "true mass known" (K(alpha) on the true
    mass, switched at the instant a load event changes it), or "schedule left at M kg" (the
    same load events and no estimator: the schedule stays at the starting mass)."""

    label: str
    result: BumpResult


@dataclass(frozen=True)
class BumpResult:
    """The scenario and one `Outcome` per controller, in the scenario's order;
    mass_references: the same bump with the mass known (`run_bump(mass_references=True)` with
    an estimator; () otherwise)."""

    scenario: BumpScenario
    outcomes: tuple[Outcome, ...]
    mass_references: tuple[MassReference, ...] = ()

    def relative_to_references(self, controller: str, model: str
                               ) -> tuple[tuple[str, dict[str, float | None]], ...]:
        """For one controller on one model ("linear" | "mujoco"): (label, {quantity: peak of
        this run / peak of the reference - 1, and "rms_sprung_accel_m_per_s2" likewise}) per
        mass reference; None where either run diverged."""
        out = []
        mine = next((o for o in self.outcomes if o.controller.name == controller), None)
        for ref in self.mass_references:
            theirs = next((o for o in ref.result.outcomes if o.controller.name == controller),
                          None)
            if mine is None or theirs is None:
                continue
            if mine.comparison is None or theirs.comparison is None:
                out.append((ref.label, {q: None for q in (*QUANTITIES, _RMS_KEY)}))
                continue
            a, b = getattr(mine.comparison, model), getattr(theirs.comparison, model)
            change = {q: a.peaks[q] / b.peaks[q] - 1.0 if b.peaks[q] else None
                      for q in QUANTITIES}
            ra, rb = a.rms["sprung_accel_m_per_s2"], b.rms["sprung_accel_m_per_s2"]
            change[_RMS_KEY] = ra / rb - 1.0 if rb else None
            out.append((ref.label, change))
        return tuple(out)

    @property
    def any_diverged(self) -> bool:
        return any(o.diverged for o in self.outcomes)

    @property
    def outside_certificate(self) -> str | None:
        """The scenario's label: why the run is outside the paper's certificate, or None."""
        return self.scenario.outside_certificate

    @property
    def controllers(self) -> tuple[str, ...]:
        """The controllers' names, in the order of `outcomes`."""
        return tuple(o.controller.name for o in self.outcomes)

    def __getitem__(self, key: int | str | tuple) -> Outcome | Trajectory:
        """By index or by name: result[0] or result["state"] is an Outcome;
        result["state", "mujoco"] (or ["state", 1]) its MuJoCo Trajectory."""
        if isinstance(key, tuple):
            controller, model = key
            return self[controller][model]
        return results.pick(self.outcomes, key, lambda o: o.controller.name, "controller")

    def to_dataframe(self):
        """Every time series as a pandas DataFrame (pandas is optional): the column time_s
        and one column per controller, model and quantity, named as --csv names them
        ("state.mujoco.sprung_accel_m_per_s2"); diverged runs left out."""
        columns: dict[str, np.ndarray] = {}
        for o in self.outcomes:
            for model in results.MODELS:
                if getattr(o, model) is None:
                    continue
                for name, values in o.series(model).items():
                    if name == "time_s":
                        columns.setdefault(name, values)
                    else:
                        columns[f"{o.controller.name}.{model}.{name}"] = values
        return results.dataframe(columns)

    def plot(self, **options):
        """A matplotlib Figure of the bump responses of every controller on both models
        (validate.present.plots.bump_plot: the options it takes)."""
        return results.plot("bump", self, **options)

    to_pandas = to_dataframe  # python-control's name for it (TimeResponseData.to_pandas)


def _mass_reference_scenarios(scenario: BumpScenario) -> tuple[tuple[str, BumpScenario], ...]:
    """(label, scenario) of the references of a run with an estimator (MassReference): the
    same bump with the mass known (`known_mass_references`)."""
    return known_mass_references(scenario, mass_kg=scenario.car.sprung_mass_kg,
                                 n_steps=n_steps(scenario.duration_s, scenario.timestep_s))


def run_bump(scenario: BumpScenario, *, progress: Callable[[str], None] | None = None,
             mass_references: bool = False) -> BumpResult:
    """Every controller of the scenario on both models over the sampled bump: rollouts,
    comparison with each other and with the paper, events. A diverged rollout is an
    Outcome with `diverged` set, never numbers. With `mass_references` and an estimator, the
    references of `_mass_reference_scenarios` run too (BumpResult.mass_references)."""
    outcomes = _outcomes(scenario, progress)
    references = []
    if mass_references:
        for label, reference in _mass_reference_scenarios(scenario):
            say = None if progress is None else (lambda m, label=label: progress(f"{label}: {m}"))
            references.append(MassReference(label, BumpResult(reference,
                                                              _outcomes(reference, say))))
    return BumpResult(scenario, outcomes, tuple(references))


def run_bumps(scenarios: Sequence[BumpScenario], *,
              progress: Callable[[str], None] | None = None) -> tuple[BumpResult, ...]:
    """`run_bump` of each scenario, in order, with the rollouts of the paper's loop batched
    per model across scenarios that share a bump, a time step and the MuJoCo effects (each
    simulation keeps its own mass, delay and controller): value for value what `run_bump`
    gives, in one batch instead of one per scenario (a MuJoCo batch of 3 simulations costs ~8
    us per simulated step, one of 18 ~3 us). Extended scenarios run one by one."""
    results: list[BumpResult | None] = [None] * len(scenarios)
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(scenarios):
        if not s.extensions.is_paper_loop:
            results[i] = run_bump(s, progress=progress)
        else:
            groups.setdefault((s.bump, s.timestep_s, s.effects), []).append(i)
    for members in groups.values():
        group = [scenarios[i] for i in members]
        for i, outcomes in zip(members, _batched_outcomes(group, progress), strict=True):
            results[i] = BumpResult(scenarios[i], outcomes)
    return tuple(results)


def run_bumps_on(runner: TaskRunner | None, scenarios: Sequence[BumpScenario], *,
                 progress: Callable[[str], None] | None = None) -> tuple[BumpResult, ...]:
    """`run_bumps` in this process (runner None or serial: one batch), or one task per
    scenario on `runner`'s workers; the same numbers either way."""
    if runner is None or runner.is_serial:
        return run_bumps(scenarios, progress=progress)
    return tuple(run_tasks(runner, run_bump, [dict(scenario=s) for s in scenarios],
                           progress=progress, what="bumps"))


def _outcomes(scenario: BumpScenario, progress: Callable[[str], None] | None
              ) -> tuple[Outcome, ...]:
    return _batched_outcomes([scenario], progress)[0]


def _batched_outcomes(scenarios: Sequence[BumpScenario], progress: Callable[[str], None] | None
                      ) -> list[tuple[Outcome, ...]]:
    """Every controller of every scenario (one bump, time step and effects for all; an
    extended scenario alone), each model as one batch: MuJoCo bit for bit its single
    rollouts, the linear model to the last bits, and a simulation's numbers do not depend on
    what else is in its batch (a constant delay profile gives the paper's loop's numbers)."""
    first = scenarios[0]
    dt, force_limit = first.timestep_s, first.effects.actuator_force_limit_n
    extended = not first.extensions.is_paper_loop
    if extended and len(scenarios) > 1:
        raise ValueError("an extended bump scenario runs alone")
    road = sample(first.bump, duration_s=first.duration_s, timestep_s=dt)
    models = {s.car: build_model(s.car, timestep_s=dt, effects=s.effects) for s in scenarios}
    sims = [(i, s, c) for i, s in enumerate(scenarios) for c in s.controllers]
    if progress:
        names = ", ".join(dict.fromkeys(c.name for _, _, c in sims))
        where = f" in {len(scenarios)} scenarios" if len(scenarios) > 1 else ""
        progress(f"{names}{where}: {road.velocity_m_per_s.size} steps on both models")
    law = ControlLaw([c for _, _, c in sims], [s.scheduling_mass_kg for _, s, _ in sims],
                     timestep_s=dt)
    steps = np.array([s.delay_steps for _, s, _ in sims])
    roads = [road] * len(sims)
    batches = {"linear": rollout_linear_batch([s.car for _, s, _ in sims], law, roads,
                                              delay_steps=steps, extensions=first.extensions),
               "mujoco": rollout_mujoco_batch([models[s.car] for _, s, _ in sims], law, roads,
                                              delay_steps=steps, extensions=first.extensions)}
    out: list[list[Outcome]] = [[] for _ in scenarios]
    for j, (i, scenario, controller) in enumerate(sims):
        car, d = scenario.car, int(steps[j])
        failed = {m: b.divergences[j] and b.divergences[j].named(controller.name)
                  for m, b in batches.items()}
        if failed["linear"]:  # both reasons when both diverged (MuJoCo's own words in the second)
            out[i].append(Outcome(controller, None, None, None, "; ".join(
                r for r in (failed["linear"], failed["mujoco"]) if r)))
            continue
        linear = batches["linear"].trajectory(j, controller=controller.name)
        if failed["mujoco"]:  # as the single rollouts: the linear run is kept
            out[i].append(Outcome(controller, linear, None, None, failed["mujoco"]))
            continue
        mujoco = batches["mujoco"].trajectory(j, controller=controller.name)
        paper = paper_peaks(controller.name, delay_s=scenario.delay_s,
                            sprung_mass_kg=car.sprung_mass_kg,
                            spec_name=controller.spec_name) if scenario.is_paper_case else None
        comparison = compare_models(linear, mujoco, car, spec_name=controller.spec_name, paper=paper)
        if not extended:
            out[i].append(Outcome(
                controller, linear, mujoco, comparison, None,
                events_linear=find_events(linear, car, delay_steps=d,
                                          actuator_force_limit_n=force_limit),
                events_mujoco=find_events(mujoco, car, delay_steps=d,
                                          actuator_force_limit_n=force_limit)))
            continue
        records = (linear.loop, mujoco.loop)
        out[i].append(Outcome(
            controller, linear, mujoco, comparison, None,
            events_linear=loop_events(linear, linear.loop, car, actuator_force_limit_n=force_limit),
            events_mujoco=loop_events(mujoco, mujoco.loop, car, actuator_force_limit_n=force_limit),
            loop_linear=loop_report(linear, linear.loop, car),
            loop_mujoco=loop_report(mujoco, mujoco.loop, car),
            frozen_time=_frozen_time(controller, car, scenario, records)))
    return [tuple(o) for o in out]


def _frozen_time(controller: Controller, car: QuarterCar, scenario, records
                 ) -> tuple[FrozenTimeCheck, ...]:
    """The frozen-time checks of one controller's runs (none for the passive suspension)."""
    if controller.is_passive:
        return ()
    if scenario.extensions.mass_estimator is not None:
        return frozen_time_checks(controller, car, records)
    return frozen_time_checks_at(controller, car, scheduling_mass_kg=scenario.scheduling_mass_kg,
                                 records=records)


def bump_scenario(vehicle, controllers: Sequence[Controller], *, mass_kg: float | None,
                  delay_s: float | None = None, timestep_s: float = BUMP_TIMESTEP_S,
                  bump_height_m: float | None = None, bump_length_m: float | None = None,
                  speed_m_per_s: float | None = None,
                  tyre_damping_n_s_per_m: float | None = None, effects: Effects | None = None,
                  estimated_mass_kg: float | None = None,
                  delay_profile: DelayProfile | None = None, mass_estimator=None,
                  load_events: Sequence[LoadEvent] = (), allow_mass_outside_range: bool = False,
                  names: inputs.Names = inputs.API,
                  warn: Callable[[str], None] = lambda _: None) -> BumpScenario:
    """The one `BumpScenario` factory of `validate bump` and `validate.bump`: the quarter car
    of `vehicle` (a designer.vehicles.Vehicle) at mass_kg [kg] over its bump (or one of the
    given height [m], length [m] and speed [m/s]), every keyword checked once and named by
    `names` (validate.scenarios.inputs); `warn` takes the warnings (a mass outside the design
    range with allow_mass_outside_range). Keywords as `validate.bump` documents them."""
    car = inputs.quarter_car(vehicle, names, mass_kg=mass_kg,
                             tyre_damping_n_s_per_m=tyre_damping_n_s_per_m,
                             allow_mass_outside_range=allow_mass_outside_range, warn=warn)
    timestep_s = inputs.time_step(names, timestep_s)
    delay_s, _ = inputs.delay(names, delay_s, timestep_s, delay_profile)
    d = vehicle.scenario
    bump = Bump(height_m=names.bounded("bump_height_m", names.number(
                    "bump_height_m", d.bump_height_m if bump_height_m is None else bump_height_m,
                    positive=True), "bump_height_m"),
                length_m=names.bounded("bump_length_m", names.number(
                    "bump_length_m", d.bump_length_m if bump_length_m is None else bump_length_m,
                    positive=True), "bump_length_m"),
                speed_m_per_s=inputs.speed(names, "speed_m_per_s", kmh_to_m_per_s(
                    d.bump_speed_kmh) if speed_m_per_s is None else speed_m_per_s,
                    "bump_speed_kmh"))
    effects = inputs.effects_of(vehicle, names, effects,
                                tyre_damping_n_s_per_m=car.tyre_damping_n_s_per_m)
    estimated_mass_kg, estimator = inputs.estimate(
        vehicle, names, estimated_mass_kg=estimated_mass_kg, mass_estimator=mass_estimator,
        allow_mass_outside_range=allow_mass_outside_range, warn=warn)
    events = inputs.load_events(names, load_events, initial_mass_kg=car.sprung_mass_kg,
                                duration_s=bump.duration_s + SETTLE_AFTER_BUMP_S, timestep_s=timestep_s,
                                counted_from="the start of the run")
    return BumpScenario(car=car, delay_s=delay_s, bump=bump, timestep_s=timestep_s,
                        controllers=tuple(controllers), effects=effects,
                        estimated_mass_kg=estimated_mass_kg, vehicle_name=vehicle.name,
                        extensions=LoopExtensions(delay_profile, estimator, events))
