"""`validate compare`: the paper's design beside the controllers people try first, on one
vehicle, across masses x delays, on both models (`CompareConfig` -> `run_compare` ->
`CompareResult`; validate.present writes the leaderboard from it).

Per controller and (mass, delay), on the linear model and on MuJoCo (with the MuJoCo-only
effects that are on): the vehicle's bump (peak sprung acceleration, the hard-limit ratios
|x1|/z_max and tyre load / static load of eqs. (5) and (8)) and its random road (RMS sprung
acceleration over the passive suspension's). Per controller, over the whole mass range by
exact analysis (designer.exact, where the loop is a continuous linear one): the delay
margin, the H-inf norm for delays up to the bound and whether the loop stays stable up to
it; and the certified gamma_1 of the LMIs where they apply (static gains).

A controller *keeps* the vehicle up to its delay bound when every simulation stays finite,
both hard limits hold on both models at every mass and delay simulated, and (where exact
analysis applies) the loop is stable at every mass of the range for every delay up to the
bound. The leaderboard lists those first, then the rest, each group by its worst RMS ratio
up to the bound (a controller is as good as its worst mass and delay).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from designer.controllers import as_run_on, exact_grid_of
from designer.errors import CertificateError
from designer.exact import ExactGrid
from designer.gains import Gains, paper_gains
from designer.parameters import DEFAULT_GAMMA2
from designer.vehicles import PAPER_VEHICLE, Vehicle
from mjcf.quarter_car import Effects
from suite.cluster import TaskRunner, run_tasks
from suite.errors import InputError
from validate.analysis.metrics import Metrics
from validate.scenarios import results
from validate.scenarios.bump import BumpResult, BumpScenario, run_bumps_on
from validate.scenarios.inputs import Names, time_step
from validate.scenarios.random import RandomResult, RandomScenario, run_random_split
from validate.sim.controllers import Controller
from validate.sim.defaults import BUMP_TIMESTEP_S, RANDOM_TIMESTEP_S
from validate.sim.roads import Bump, kmh_to_m_per_s
from validate.sim.timegrid import floor_to_grid_s, is_whole_steps

# The built-in controllers, each computed from the vehicle: the paper's designs (published
# for its Table 1 car; designed by `designer design`'s fast method for any other vehicle)
# and the references of designer.reference.
BUILTIN_CONTROLLERS = ("paper-state", "paper-output", "lqr", "skyhook", "hinf")
# Random roads per (controller, mass, delay): enough to rank (the RMS ratio of 4 roads is
# within ~1 % of 50 roads' for the paper's car), a fraction of the paper's 50.
DEFAULT_N_ROADS = 4
# Delays simulated: none, half the bound and the bound, on the time grid (exact analysis
# covers the rest).
DELAY_FRACTIONS = (0.0, 0.5, 1.0)
MODELS = ("linear", "mujoco")


def bump_timestep(names: Names, timestep_s: Any) -> float:
    """The bump runs' time step [s] of `validate compare` and `validate.compare`, checked (a
    time step, `names` naming it): the random roads' step must be a whole number of it, so one
    delay grid serves both."""
    dt = time_step(names, timestep_s)
    if not is_whole_steps(RANDOM_TIMESTEP_S, dt):
        raise InputError(f"{names('timestep_s')} {dt!r}: the random roads' step "
                         f"{RANDOM_TIMESTEP_S:g} s must be a whole number of bump steps")
    return dt


@dataclass(frozen=True)
class CompareConfig:
    """What `validate compare` computes: the vehicle, its controllers (passive added as the
    reference), masses [kg] and delays [s], the MuJoCo-only effects, the random roads."""

    controllers: tuple[Controller, ...]
    vehicle: Vehicle = PAPER_VEHICLE
    masses_kg: tuple[float, ...] | None = None
    delays_s: tuple[float, ...] | None = None
    effects: Effects = Effects()
    n_roads: int = DEFAULT_N_ROADS
    seed: int = 0
    gamma2: float = DEFAULT_GAMMA2
    bump_timestep_s: float = BUMP_TIMESTEP_S
    random_timestep_s: float = RANDOM_TIMESTEP_S

    def __post_init__(self) -> None:
        v = self.vehicle
        if self.masses_kg is None:
            object.__setattr__(self, "masses_kg", v.table_masses_kg)
        if self.delays_s is None:
            # Chosen on the coarser of the two time grids (on both: they are multiples), so
            # that any bound works: half of 35 ms is 17 ms on a 1 ms grid.
            grid_s = max(self.bump_timestep_s, self.random_timestep_s)
            object.__setattr__(self, "delays_s", tuple(sorted(
                {floor_to_grid_s(f * v.delay_bound_s, grid_s) for f in DELAY_FRACTIONS})))
        bound = v.delay_bound_s
        if not any(d <= bound * (1 + 1e-9) for d in self.delays_s):
            raise InputError(f"delays_s {list(self.delays_s)}: none is within the delay bound "
                             f"{bound:g} s of vehicle {v.name!r}, up to which the leaderboard "
                             f"ranks (delays beyond it are shown beside)")
        if not self.controllers:
            raise InputError("compare needs at least one controller besides passive")
        names = [c.name for c in self.active]
        if len(set(names)) != len(names) or "passive" in names:
            raise InputError(f"controller names must differ (and not be 'passive'), got {names}")

    @property
    def active(self) -> tuple[Controller, ...]:
        return tuple(c for c in self.controllers if not c.is_passive)

    @property
    def passive(self) -> Controller:
        return Controller("passive", None)

    @property
    def notes(self) -> dict[str, str]:
        """Controller name -> the note every table carries (foreign or unrecorded gains)."""
        return {c.name: c.note for c in self.active if c.note}

    def bump(self) -> Bump:
        d = self.vehicle.scenario
        return Bump(height_m=d.bump_height_m, length_m=d.bump_length_m,
                    speed_m_per_s=kmh_to_m_per_s(d.bump_speed_kmh))

    def bump_scenarios(self) -> dict[tuple[float, float], BumpScenario]:
        """(mass, delay) -> the vehicle's bump; the passive suspension (no actuator, so no
        delay) runs at delay 0 only."""
        return {(m, d): BumpScenario(
                    car=self.vehicle.at_mass(m), delay_s=d, bump=self.bump(),
                    timestep_s=self.bump_timestep_s,
                    controllers=((self.passive,) if d == 0.0 else ()) + self.active,
                    effects=self.effects, vehicle_name=self.vehicle.name)
                for m in self.masses_kg for d in self.delays_s}

    def random_scenario(self) -> RandomScenario:
        d = self.vehicle.scenario
        return RandomScenario(controllers=(self.passive, *self.active),
                              sprung_masses_kg=tuple(self.masses_kg), delays_s=tuple(self.delays_s),
                              car=self.vehicle.car, road_class=d.random_road_class,
                              speed_m_per_s=kmh_to_m_per_s(d.random_speed_kmh),
                              n_roads=self.n_roads, seed=self.seed,
                              timestep_s=self.random_timestep_s, effects=self.effects,
                              vehicle_name=self.vehicle.name)

    def check(self) -> None:
        """Build every scenario once: each checks its inputs and work caps (ScenarioError)."""
        self.bump_scenarios()
        self.random_scenario()


@dataclass(frozen=True)
class Cell:
    """One controller at one (mass, delay): bump metrics and random-road RMS ratio to
    passive, per model (None where that model diverged, with the reason in `diverged`)."""

    controller: str
    sprung_mass_kg: float
    delay_s: float
    bump: dict[str, Metrics | None]
    rms_ratio: dict[str, float]
    diverged: str | None

    @property
    def holds_limits(self) -> bool:
        return self.diverged is None and all(m is not None and m.holds_hard_limits
                                             for m in self.bump.values())

    def worst_limit_ratio(self, model: str) -> float:
        """max(|x1|/z_max, tyre load / static) on the bump; inf if it diverged."""
        m = self.bump[model]
        return math.inf if m is None else max(m.suspension_limit_ratio, m.tyre_load_ratio)


@dataclass(frozen=True)
class Standing:
    """One controller's row of the leaderboard (worst over every mass and delay unless said).

    delay_margin_s: the smallest exact delay margin over the range (None: exact analysis
    does not apply, a Python or discrete controller); max_hinf: the largest exact H-inf norm
    over the range for delays up to the bound [(m/s^2)/(m/s)] (inf: unstable somewhere);
    gamma1: the certified bound (None: no certificate applies; inf: not certified)."""

    controller: Controller
    cells: tuple[Cell, ...]
    delay_bound_s: float
    exact: ExactGrid | None
    gamma1: float | None
    certificate_note: str | None

    @property
    def name(self) -> str:
        return self.controller.name

    @property
    def delay_margin_s(self) -> float | None:
        return None if self.exact is None else float(np.min(self.exact.delay_margin_s))

    @property
    def max_hinf(self) -> float | None:
        return None if self.exact is None else self.exact.max_hinf

    @property
    def stable_to_bound(self) -> bool | None:
        """Exact: stable at every mass of the range for every delay in [0, bound]."""
        margin = self.delay_margin_s
        return None if margin is None else margin > self.delay_bound_s

    @property
    def any_diverged(self) -> bool:
        return any(c.diverged for c in self.cells)

    @property
    def within_bound(self) -> tuple[Cell, ...]:
        """The cells at delays up to the bound (the verdict's; delays beyond are shown only)."""
        return tuple(c for c in self.cells if c.delay_s <= self.delay_bound_s * (1 + 1e-9))

    @property
    def keeps(self) -> bool:
        """Stable (exact, where it applies; every simulation finite) and within both hard
        limits on both models, at every mass and delay up to the bound."""
        return self.stable_to_bound is not False and all(c.holds_limits for c in self.within_bound)

    def worst(self, what: Callable[[Cell], float]) -> float:
        return max(what(c) for c in self.cells)

    def mean_rms_ratio(self, model: str) -> float:
        """Mean RMS ratio to passive over every mass and delay (nan if any diverged)."""
        return float(np.mean([c.rms_ratio[model] for c in self.cells]))

    def worst_rms_cell(self, model: str = "mujoco") -> Cell:
        """The cell up to the bound with the largest RMS ratio to passive (a diverged one,
        nan, counts as the worst)."""
        return max(self.within_bound, key=lambda c: (math.isnan(c.rms_ratio[model]),
                                                     c.rms_ratio[model]))

    def worst_rms_ratio(self, model: str = "mujoco") -> float:
        ratio = self.worst_rms_cell(model).rms_ratio[model]
        return math.inf if math.isnan(ratio) else ratio

    def peak_accel(self, model: str) -> float:
        return self.worst(lambda c: math.inf if c.bump[model] is None
                          else c.bump[model].peaks["sprung_accel_m_per_s2"])

    def bump_vdv(self, model: str) -> float:
        """The largest ISO 2631-1 vibration dose value (Wk) of the bump [m/s^1.75]."""
        return self.worst(lambda c: math.inf if c.bump[model] is None
                          else c.bump[model].comfort.vdv_m_per_s1_75)

    def limit_ratio(self, model: str, which: str) -> float:
        return self.worst(lambda c: math.inf if c.bump[model] is None
                          else getattr(c.bump[model], which))

    @property
    def losses(self) -> list[str]:
        """Where it loses stability or a limit inside the bound, in words (empty: keeps)."""
        out = []
        if self.stable_to_bound is False:
            margin = self.delay_margin_s
            out.append("unstable at tau = 0" if margin == 0.0
                       else f"unstable from {margin * 1e3:.1f} ms")
        for c in self.within_bound:
            where = f"{c.sprung_mass_kg:g} kg, {c.delay_s * 1e3:g} ms"
            if c.diverged:
                out.append(f"diverged at {where}")
                continue
            for model in MODELS:
                m = c.bump[model]
                label = "MuJoCo" if model == "mujoco" else "linear"
                if m.suspension_limit_ratio >= 1.0:
                    out.append(f"|x1| > z_max at {where} ({label})")
                if m.tyre_load_ratio >= 1.0:
                    out.append(f"tyre load > static at {where} ({label})")
        return list(dict.fromkeys(out))

    @property
    def comfort_loss(self) -> str | None:
        """Where the random road is rougher than on the passive suspension (up to the bound)."""
        worst = self.worst_rms_cell()
        if not worst.rms_ratio["mujoco"] > 1.0:
            return None
        return (f"rougher than passive at {worst.sprung_mass_kg:g} kg, "
                f"{worst.delay_s * 1e3:g} ms (RMS ratio {worst.rms_ratio['mujoco']:.3f})")

    @property
    def verdict(self) -> str:
        if self.keeps:
            bound = f"{self.delay_bound_s * 1e3:g} ms"
            how = "exact" if self.stable_to_bound else "simulated"
            text = f"keeps stability ({how}) and both limits up to {bound}"
        else:
            losses = self.losses
            more = f" (+{len(losses) - 2} more)" if len(losses) > 2 else ""
            text = "; ".join(losses[:2]) + more
        comfort = self.comfort_loss
        return text if comfort is None else f"{text}; {comfort}"


@dataclass(frozen=True)
class CompareResult:
    """Every computation of `validate compare`, with the wall time of each part."""

    config: CompareConfig
    bumps: dict[tuple[float, float], BumpResult]
    random: RandomResult
    standings: tuple[Standing, ...]  # leaderboard order
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def any_diverged(self) -> bool:
        return any(s.any_diverged for s in self.standings)

    def standing(self, name: str) -> Standing:
        for s in self.standings:
            if s.name == name:
                return s
        raise KeyError(name)

    @property
    def controllers(self) -> tuple[str, ...]:
        """The controllers' names in leaderboard order."""
        return tuple(s.name for s in self.standings)

    def __getitem__(self, key: int | str) -> Standing:
        """By rank or by name: result[0] is the leader's Standing, result["skyhook"] the
        skyhook's."""
        return results.pick(self.standings, key, lambda s: s.name, "controller")

    def to_dataframe(self):
        """One row per controller, mass, delay and model as a pandas DataFrame (pandas is
        optional): the bump's peak sprung acceleration [m/s^2] and hard-limit ratios, the
        random road's RMS ratio to passive, whether the cell is within the delay bound, and
        why it diverged (None)."""
        rows = []
        for rank, s in enumerate(self.standings, 1):
            for c in s.cells:
                for model in MODELS:
                    m = c.bump[model]
                    rows.append({
                        "rank": rank, "controller": s.name, "kind": s.controller.kind,
                        "sprung_mass_kg": c.sprung_mass_kg, "delay_s": c.delay_s,
                        "model": model, "within_bound": any(c is w for w in s.within_bound),
                        "peak_sprung_accel_m_per_s2":
                            math.nan if m is None else m.peaks["sprung_accel_m_per_s2"],
                        "suspension_limit_ratio": math.nan if m is None
                        else m.suspension_limit_ratio,
                        "tyre_load_ratio": math.nan if m is None else m.tyre_load_ratio,
                        "rms_ratio_to_passive": c.rms_ratio[model], "diverged": c.diverged})
        return results.dataframe(rows)

    def plot(self, **options):
        """A matplotlib Figure of the comparison (validate.present.figures.compare_figure)."""
        return results.plot("compare", self, **options)

    to_pandas = to_dataframe  # python-control's name for it (TimeResponseData.to_pandas)

    def lost_where_paper_keeps(self) -> dict[str, list[str]]:
        """Each controller that loses stability or a limit inside the bound where a paper
        design keeps both -> where it loses them (empty if no paper design keeps)."""
        keeping = [s for s in self.standings if s.name.startswith("paper-") and s.keeps]
        if not keeping:
            return {}
        return {s.name: s.losses for s in self.standings if not s.keeps}


# -- the built-in controllers ---------------------------------------------------------------


def builtin_controller(name: str, vehicle: Vehicle, *, gamma2: float = DEFAULT_GAMMA2,
                       progress: Callable[[str], None] | None = None) -> Controller:
    """One of BUILTIN_CONTROLLERS computed for the vehicle. The paper's designs are the
    published gains on its Table 1 car; on another vehicle they are designed here by
    `designer design`'s fast method (about 30 s each on two cores)."""
    from designer.reference import REFERENCE_DESIGNS

    if name in REFERENCE_DESIGNS:
        spec = REFERENCE_DESIGNS[name](vehicle)
        return Controller(name, spec)
    if name not in ("paper-state", "paper-output"):
        raise InputError(f"unknown controller {name!r}: choose from "
                         f"{', '.join(BUILTIN_CONTROLLERS)} or give a controller file")
    feedback = name.removeprefix("paper-")
    if vehicle.is_paper:
        return Controller(name, paper_gains(feedback))
    from designer.search import FEEDBACK_C, DesignCase, Progress, design

    if progress:
        progress(f"{name}: designing the paper's {feedback} feedback for {vehicle.name!r} "
                 f"(designer design --method fast)")
    case = DesignCase(C=FEEDBACK_C[feedback], car=vehicle.car, mass_range=vehicle.mass_range,
                      delay_bound_s=vehicle.delay_bound_s, gamma2=gamma2,
                      vehicle_name=vehicle.name)
    result = design(case, method="fast", progress=Progress(enabled=progress is not None))
    gains = result.gains
    note = None if result.is_feasible else (
        f"{name}: the design for {vehicle.name!r} is NOT certified at gamma2 {gamma2:g} (best "
        f"found kept)")
    return Controller(name, Gains(C=gains.C, K=gains.K,
                                  vertex_sprung_mass_kg=gains.vertex_sprung_mass_kg, name=name,
                                  feedback=gains.feedback, extra=gains.extra), note)


# -- the computation ----------------------------------------------------------------------


def _certificate(gains: Gains, vehicle: Vehicle, gamma2: float) -> tuple[float, str | None]:
    """(certified gamma_1 or inf, a note when not certified) at the vehicle's delay bound and
    the gamma_2 the gains record (else `gamma2`)."""
    from designer.lmi import certify

    g2 = float(gains.extra.get("gamma2") or gamma2)
    try:
        # foreign gains as they run on the vehicle: certified over its masses, not their own
        cert = certify(as_run_on(gains, vehicle), gamma2=g2, delay_bound_s=vehicle.delay_bound_s,
                       car=vehicle.car, exact_check=False)
    except CertificateError as exc:  # pragma: no cover - the certificate contradicting itself
        return math.inf, f"certificate failed: {exc}"
    if cert.is_feasible:
        return cert.gamma1, None
    return math.inf, f"not certified at gamma2 {g2:g} ({cert.status})"


def _cells(config: CompareConfig, controller: Controller,
           bumps: dict[tuple[float, float], BumpResult], random: RandomResult) -> tuple[Cell, ...]:
    cells = []
    for m in config.masses_kg:
        for d in config.delays_s:
            outcome = next(o for o in bumps[(m, d)].outcomes if o.controller.name == controller.name)
            metrics = {model: None if outcome.comparison is None
                       else getattr(outcome.comparison, model) for model in MODELS}
            ratios, reasons = {}, [outcome.diverged] if outcome.diverged else []
            for model in MODELS:
                case = random.case(controller.name, sprung_mass_kg=m, delay_s=d, model=model)
                ratios[model] = random.ratio_to_passive(controller.name, sprung_mass_kg=m,
                                                        delay_s=d, model=model)
                reasons += [f"random road {i} ({model}): {r}" for i, r in enumerate(case.diverged)
                            if r]
            cells.append(Cell(controller.name, m, d, metrics, ratios,
                              "; ".join(reasons[:1]) or None))
    return tuple(cells)


def _rank(s: Standing) -> tuple:
    """Those that keep the vehicle first, then by the worst RMS ratio up to the bound: a
    controller is as good as its worst mass and delay."""
    return (not s.keeps, s.worst_rms_ratio())


def _analysis(controller: Controller, vehicle: Vehicle, gamma2: float
              ) -> tuple[ExactGrid | None, float | None, str | None]:
    """(exact grid over the range, certified gamma_1 or None, certificate note) of one
    controller: a task of its own."""
    exact = exact_grid_of(controller.spec, vehicle.car, vehicle.mass_range, vehicle.delay_bound_s)
    if controller.gains is None:
        return exact, None, (f"no LMI certificate for a {controller.kind} controller (eqs. "
                             f"(31)-(40) are for static gains)")
    return (exact, *_certificate(controller.gains, vehicle, gamma2))


def run_compare(config: CompareConfig, *, runner: TaskRunner | None = None,
                progress: Callable[[str], None] | None = None) -> CompareResult:
    """Every controller of `config` on both models over the bump and the random roads at
    every mass and delay, its exact analysis over the range and its certificate; ranked.
    The work is split into tasks (a bump, the roads, one controller's analysis) run on
    `runner` (None: in this process); every split gives the same numbers."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    scenarios = config.bump_scenarios()
    bumps = dict(zip(scenarios, run_bumps_on(runner, list(scenarios.values()), progress=progress),
                     strict=True))
    timings["bumps"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    random = run_random_split(config.random_scenario(), runner, progress=progress)
    timings["random_roads"] = time.perf_counter() - t0

    v = config.vehicle
    t0 = time.perf_counter()
    if progress:
        progress(f"exact analysis over {v.mass_range.min_kg:g}-{v.mass_range.max_kg:g} kg, "
                 f"tau <= {v.delay_bound_s * 1e3:g} ms, and the LMI certificates")
    analyses = run_tasks(runner, _analysis, [dict(controller=c, vehicle=v, gamma2=config.gamma2)
                                            for c in config.active],
                         progress=progress, what="exact analysis")
    standings = [Standing(c, _cells(config, c, bumps, random), v.delay_bound_s, *analysis)
                 for c, analysis in zip(config.active, analyses, strict=True)]
    timings["analysis"] = time.perf_counter() - t0
    return CompareResult(config, bumps, random, tuple(sorted(standings, key=_rank)), timings)


def controllers_of(names: Sequence[str], vehicle: Vehicle, files: Sequence[tuple[Any, str | None]]
                   = (), *, gamma2: float = DEFAULT_GAMMA2,
                   progress: Callable[[str], None] | None = None) -> tuple[Controller, ...]:
    """The built-in controllers of `names` (in that order) then every controller file of
    `files` ((spec, note) pairs, named by their `name`)."""
    out = [builtin_controller(n, vehicle, gamma2=gamma2, progress=progress) for n in names]
    out += [Controller(spec.name, spec, note) for spec, note in files]
    return tuple(out)

