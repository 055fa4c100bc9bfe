"""Where the design stops keeping its promises: the hard-limit envelope and robustness maps.

Envelope. For a bump of eq. (43) the linear model's response is proportional to the
bump height a, so one rollout per (controller, mass, speed) gives exactly the height at which
the linear model first breaks a hard limit (|x1| = z_max, eq. (5); dynamic tyre load = static
load, eq. (8)) or the command first exceeds the actuator limit. Below that height MuJoCo with
the realistic effects on (one-sided tyre, bump stops, force limit) is the same physics, so its
first lift-off, bump-stop contact or saturation cannot come earlier; MuJoCo is run just below
and just above the predicted height to show that it does not, and that it does come then.

The design's guarantee: by the generalised-H2 bound ||z2||_inf < gamma2 ||w||_2 (eq. (38)),
every road with gamma2 ||w||_2 <= 1 keeps both hard limits. For the bump,
||w||_2^2 = int (dz_r/dt)^2 dt = a^2 pi^2 v0 / (2 l), so the guaranteed height is
a_g(v0) = sqrt(2 l / v0) / (pi gamma2).

On random roads (eqs. (44)-(45)) the response scales with sqrt(S_g), so the same reasoning
gives the roughness at which the hard limits first break, per class of Table 3.

Robustness maps: peak and RMS sprung acceleration and the hard-limit margins against the
mass-estimate error and against delays beyond the design bound, up to the exact delay margin.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from designer.controllers import as_run_on, delayed_loop
from designer.exact import delay_margin_s
from designer.parameters import PAPER_CAR, PAPER_TABLE_MASSES_KG, QuarterCar
from designer.vehicles import PAPER_VEHICLE, ScenarioDefaults, Vehicle
from mjcf.quarter_car import Effects, build_model
from suite.cluster import TaskRunner, run_tasks
from validate.analysis.events import Events, find_events
from validate.analysis.metrics import metrics
from validate.errors import DivergedError, ScenarioError
from validate.scenarios.bump import SETTLE_AFTER_BUMP_S
from validate.sim.batch import rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import ControlLaw, Controller
from validate.sim.roads import Bump, RandomRoad, kmh_to_m_per_s, sample
from validate.sim.timegrid import delay_steps, floor_to_grid_s, whole_steps
from validate.sim.trajectory import Trajectory

# RK4 at 1 ms: peaks within 0.2 % of those at 0.1 ms (a 1 kHz controller instead of 10 kHz),
# ten times cheaper, and the bump-stop constraint (4 ms time constant) is still resolved.
ENVELOPE_TIMESTEP_S = 1e-3
# MuJoCo is checked at (1 -/+ this) times the height the linear model predicts.
BOUNDARY_CHECK_FRACTION = 0.02
REFERENCE_HEIGHT_M = 0.1  # the paper's bump height; any height gives the same boundary
DEFAULT_FORCE_LIMIT_N = PAPER_VEHICLE.actuator.force_limit_n
ENVELOPE_SPEEDS_KMH = (10.0, 20.0, 30.0, 45.0, 60.0, 80.0, 100.0, 120.0)
ENVELOPE_MASSES_KG = PAPER_TABLE_MASSES_KG  # the functions' defaults: the paper's car
MASS_ESTIMATE_ERRORS = tuple(float(e) for e in np.linspace(-0.2, 0.2, 9))
# Table 3: the roughness ranges S_g(Omega_0) of classes B, C, D [m^3] as the paper prints them;
# A and E name what lies below B and above D.
ROAD_CLASS_RANGES_M3 = {"A": (0.0, 8e-6), "B": (8e-6, 32e-6), "C": (32e-6, 128e-6),
                        "D": (128e-6, 512e-6), "E": (512e-6, math.inf)}
RANDOM_ENVELOPE_SPEEDS_KMH = (36.0, 72.0, 108.0)
# A random road is checked over its first period after this lead-in (validate.random_pipeline).
RANDOM_ENVELOPE_LEAD_IN_S = 1.0


def check_linear(controller: Controller, what: str) -> None:
    """The envelope rests on the response being proportional to the road: refuse a Python
    (possibly nonlinear) controller, for which it is not."""
    if not controller.is_linear:
        raise ScenarioError(f"{what} scales one linear rollout to every road height, which "
                            f"holds for linear controllers only; {controller.name!r} is a "
                            f"Python controller")


def bump_input_energy_norm(bump: Bump) -> float:
    """||w||_2 of eq. (7) for the bump of eq. (43), w = dz_r/dt [m/s * s^0.5]."""
    return bump.height_m * math.pi * math.sqrt(bump.speed_m_per_s / (2.0 * bump.length_m))


def guaranteed_height_m(gamma2: float, *, length_m: float, speed_m_per_s: float) -> float:
    """The bump height with gamma2 ||w||_2 = 1: every lower bump keeps both hard limits."""
    return math.sqrt(2.0 * length_m / speed_m_per_s) / (math.pi * gamma2)


@dataclass(frozen=True)
class EnvelopePoint:
    """One (controller, mass, speed): heights [m] at which each limit is first reached.

    linear_*_height_m: where the linear model reaches |x1| = z_max, the static tyre load, and
    the force limit (inf if it never does); first_limit_height_m: the lowest of the two hard
    limits; first_event_height_m: the lowest of all three (what MuJoCo with the realistic
    effects should first show). mujoco_below/above: MuJoCo's events at (1 -/+ check) times
    first_event_height_m. guaranteed_height_m: from gamma2 (None for the passive suspension).
    """

    controller: str
    sprung_mass_kg: float
    speed_m_per_s: float
    linear_suspension_height_m: float
    linear_tyre_height_m: float
    linear_saturation_height_m: float
    guaranteed_height_m: float | None
    mujoco_below: Events
    mujoco_above: Events

    @property
    def first_limit_height_m(self) -> float:
        return min(self.linear_suspension_height_m, self.linear_tyre_height_m)

    @property
    def first_event_height_m(self) -> float:
        return min(self.first_limit_height_m, self.linear_saturation_height_m)

    @property
    def mujoco_confirms(self) -> bool:
        """No MuJoCo event just below the predicted height, and one just above it."""
        return self.mujoco_below.none and not self.mujoco_above.none

    @property
    def guarantee_holds(self) -> bool | None:
        """The guaranteed height is below the measured hard-limit height (None: no guarantee)."""
        if self.guaranteed_height_m is None:
            return None
        return self.guaranteed_height_m <= self.first_limit_height_m


def _height_at_ratio_one(peak: float, limit: float | None) -> float:
    if limit is None or peak == 0.0:
        return math.inf
    return REFERENCE_HEIGHT_M * limit / peak


def envelope(controllers: Sequence[Controller], *, gamma2: float | None,
             masses_kg: Sequence[float] = ENVELOPE_MASSES_KG,
             speeds_kmh: Sequence[float] = ENVELOPE_SPEEDS_KMH, length_m: float = 10.0,
             delay_s: float = 0.0, force_limit_n: float = DEFAULT_FORCE_LIMIT_N,
             car: QuarterCar = PAPER_CAR, timestep_s: float = ENVELOPE_TIMESTEP_S,
             progress: Callable[[str], None] | None = None) -> list[EnvelopePoint]:
    """The bump envelope per (controller, mass, speed): the linear heights at which each
    limit is reached and MuJoCo with the realistic effects 2 % below and above the first.
    Per (mass, speed) every controller's linear rollout is one batch and its MuJoCo checks
    another (a simulation's numbers do not depend on what else is in its batch)."""
    effects = Effects(one_sided_tyre=True, bump_stops=True, actuator_force_limit_n=force_limit_n)
    steps = delay_steps(delay_s, timestep_s)
    factors = (1.0 - BOUNDARY_CHECK_FRACTION, 1.0 + BOUNDARY_CHECK_FRACTION)
    for controller in controllers:
        check_linear(controller, "the hard-limit envelope")
    points = []
    for mass in masses_kg:
        truth = car.with_sprung_mass(mass)
        qc = build_model(truth, timestep_s=timestep_s, effects=effects)
        for controller in controllers if progress else ():
            progress(f"envelope: {controller.name} at {mass:g} kg")
        n = len(controllers)
        per_speed = []  # per speed, one point per controller
        for speed_kmh in speeds_kmh if n else ():
            v = kmh_to_m_per_s(speed_kmh)
            bump = Bump(height_m=REFERENCE_HEIGHT_M, length_m=length_m, speed_m_per_s=v)
            duration = bump.duration_s + SETTLE_AFTER_BUMP_S
            road = sample(bump, duration_s=duration, timestep_s=timestep_s)
            lin = _batch(rollout_linear_batch, [truth] * n, controllers, mass, [road] * n,
                         steps, timestep_s)
            firsts = []
            for tr in lin:
                m = metrics(tr, truth)
                # Lift-off needs x2 > 0 (extension); compression never lifts the wheel.
                tyre_peak = float(np.max(tr.tyre_deflection_m))
                heights = dict(
                    suspension=_height_at_ratio_one(m.peaks["suspension_deflection_m"],
                                                    truth.max_suspension_deflection_m),
                    tyre=_height_at_ratio_one(tyre_peak, truth.static_tyre_load_n
                                              / truth.tyre_stiffness_n_per_m),
                    saturation=_height_at_ratio_one(m.peaks["actuator_force_n"], force_limit_n),
                )
                firsts.append((heights, min(heights.values())))
            checked = [(c, first * f) for c, (_, first) in zip(controllers, firsts, strict=True)
                       for f in factors]
            roads = [sample(Bump(height_m=h, length_m=length_m, speed_m_per_s=v),
                            duration_s=duration, timestep_s=timestep_s) for _, h in checked]
            mj = _batch(rollout_mujoco_batch, [qc] * len(checked), [c for c, _ in checked], mass,
                        roads, steps, timestep_s)
            events = [find_events(t, truth, delay_steps=steps, actuator_force_limit_n=force_limit_n)
                      for t in mj]
            per_speed.append([EnvelopePoint(
                c.name, mass, v, heights["suspension"], heights["tyre"], heights["saturation"],
                None if c.gains is None or gamma2 is None else
                guaranteed_height_m(gamma2, length_m=length_m, speed_m_per_s=v),
                events[2 * i], events[2 * i + 1])
                for i, (c, (heights, _)) in enumerate(zip(controllers, firsts, strict=True))])
        points += [p[i] for i in range(n) for p in per_speed]  # per controller, its speeds
    return points


def _batch(rollout, plants: Sequence, controllers: Sequence[Controller], mass_kg: float,
           roads: Sequence, steps: int, timestep_s: float) -> list[Trajectory]:
    """One batch of `rollout` (validate.sim.batch) of the controllers scheduled on mass_kg,
    as the trajectories the single rollouts give; DivergedError as a single rollout raises it
    (for the first diverged simulation). MuJoCo on one thread: for a few simulations the
    batch's threads cost twice the CPU time for no gain in wall time (measured, 6
    simulations); the envelope scales out by its tasks, one per mass."""
    law = ControlLaw(controllers, [mass_kg] * len(controllers), timestep_s=timestep_s)
    threads = {"nthread": 1} if rollout is rollout_mujoco_batch else {}
    out = rollout(plants, law, roads, delay_steps=steps, **threads)
    for i in out.failed[:1]:
        raise DivergedError(out.divergences[i].named(controllers[i].name))
    return [out.trajectory(i, controller=c.name) for i, c in enumerate(controllers)]


@dataclass(frozen=True)
class RobustnessRow:
    """One run of a robustness map: both models' sprung-acceleration peak and RMS [m/s^2] and
    hard-limit ratios (below 1 keeps the limit), or diverged."""

    controller: str
    sprung_mass_kg: float
    estimated_mass_kg: float
    delay_s: float
    peak_accel_linear: float
    peak_accel_mujoco: float
    rms_accel_linear: float
    rms_accel_mujoco: float
    suspension_ratio_mujoco: float
    tyre_ratio_mujoco: float
    diverged: bool = False


def _robustness_rows(runs: Sequence[tuple[Controller, QuarterCar, float, float]], *,
                     timestep_s: float, bump: Bump) -> list[RobustnessRow]:
    """The bump for each (controller, true car, estimated mass, delay), batched on both
    models (validate.sim.batch); a diverged run is a row marked diverged, never numbers.
    No runs (a Python controller has no delay margin to map up to) is no rows."""
    if not runs:
        return []
    road = sample(bump, duration_s=bump.duration_s + SETTLE_AFTER_BUMP_S, timestep_s=timestep_s)
    F = ControlLaw([c for c, *_ in runs], [est for _, _, est, _ in runs], timestep_s=timestep_s)
    d = np.array([delay_steps(tau, timestep_s) for *_, tau in runs])
    cars = [car for _, car, _, _ in runs]
    models = {car: build_model(car, timestep_s=timestep_s) for car in set(cars)}
    roads = [road] * len(runs)
    lin = rollout_linear_batch(cars, F, roads, delay_steps=d)
    mj = rollout_mujoco_batch([models[car] for car in cars], F, roads, delay_steps=d)
    rows = []
    for i, (c, car, est, tau) in enumerate(runs):
        if lin.diverged[i] or mj.diverged[i]:
            nan = math.nan
            rows.append(RobustnessRow(c.name, car.sprung_mass_kg, est, tau, nan, nan, nan, nan,
                                      nan, nan, diverged=True))
            continue
        ml, mm = metrics(lin.trajectory(i), car), metrics(mj.trajectory(i), car)
        rows.append(RobustnessRow(c.name, car.sprung_mass_kg, est, tau,
                                  ml.peaks["sprung_accel_m_per_s2"], mm.peaks["sprung_accel_m_per_s2"],
                                  ml.rms["sprung_accel_m_per_s2"], mm.rms["sprung_accel_m_per_s2"],
                                  mm.suspension_limit_ratio, mm.tyre_load_ratio))
    return rows


def mass_estimate_map(controllers: Sequence[Controller], *,
                      errors: Sequence[float] = MASS_ESTIMATE_ERRORS,
                      masses_kg: Sequence[float] = ENVELOPE_MASSES_KG, delay_s: float = 0.0,
                      car: QuarterCar = PAPER_CAR, timestep_s: float = ENVELOPE_TIMESTEP_S,
                      bump: Bump = Bump()) -> list[RobustnessRow]:
    """The bump (default the paper's) with the controller scheduled on m_s (1 + error);
    K(alpha) is extrapolated where the estimate leaves the design range."""
    runs = [(c, car.with_sprung_mass(m), m * (1.0 + e), delay_s)
            for c in controllers if not c.is_passive for m in masses_kg for e in errors]
    return _robustness_rows(runs, timestep_s=timestep_s, bump=bump)


def delay_map_step_s(delay_bound_s: float, *, reduced: bool, smoke: bool = False,
                     timestep_s: float = ENVELOPE_TIMESTEP_S) -> float:
    """The delay map's step [s]: a fifth of the vehicle's bound (reduced: a half; smoke: the
    bound), the largest grid time under it and at least one time step, so any bound maps on
    the grid."""
    parts = 1 if smoke else 2 if reduced else 5
    return max(floor_to_grid_s(delay_bound_s / parts, timestep_s), timestep_s)


def delay_map(controllers: Sequence[Controller], *, masses_kg: Sequence[float] = ENVELOPE_MASSES_KG,
              delay_step_s: float = 0.01, car: QuarterCar = PAPER_CAR,
              timestep_s: float = ENVELOPE_TIMESTEP_S, bump: Bump = Bump()
              ) -> tuple[list[RobustnessRow], dict]:
    """The bump (default the paper's) at delays 0, step, 2 step, ... up to the exact delay
    margin of each (controller, mass) whose loop has one (static gains and continuous linear
    controllers; not Python or discrete ones); returns the rows and the margins
    {(controller, mass): seconds}. The step must be whole time steps (`delay_map_step_s`
    chooses one for a bound)."""
    whole_steps(delay_step_s, timestep_s, what="delay map step", minimum=1)
    runs, margins = [], {}
    for c in controllers:
        if c.is_passive:
            continue
        for m in masses_kg:
            loop = delayed_loop(c.spec, car.with_sprung_mass(m), m)
            if loop is None:
                continue
            margin = delay_margin_s(loop.A, loop.A_d)
            margins[(c.name, m)] = margin
            top = margin if math.isfinite(margin) else 0.2
            for k in range(int(top / delay_step_s) + 1):
                runs.append((c, car.with_sprung_mass(m), m, k * delay_step_s))
    return _robustness_rows(runs, timestep_s=timestep_s, bump=bump), margins








def road_class_of(roughness_m3: float) -> str:
    """The class (A-E) of paper Table 3 whose roughness range holds `roughness_m3`."""
    return next(c for c, (lo, hi) in ROAD_CLASS_RANGES_M3.items() if lo <= roughness_m3 < hi)


@dataclass(frozen=True)
class RandomEnvelopePoint:
    """The roughness S_g(Omega_0) [m^3, Table 3 units] at which the linear model first breaks a
    hard limit on the worst of the seeded roads (the response scales with sqrt(S_g)), the
    roughness the gamma2 guarantee covers over the same record, and MuJoCo with the realistic
    effects run at (1 -/+ check)^2 times the limit on that road."""

    controller: str
    sprung_mass_kg: float
    speed_m_per_s: float
    limit_roughness_m3: float
    guaranteed_roughness_m3: float | None
    mujoco_below: Events
    mujoco_above: Events

    @property
    def limit_class(self) -> str:
        return road_class_of(self.limit_roughness_m3)

    @property
    def mujoco_confirms(self) -> bool:
        return self.mujoco_below.none and not self.mujoco_above.none


def random_envelope(controllers: Sequence[Controller], *, gamma2: float | None,
                    masses_kg: Sequence[float] = ENVELOPE_MASSES_KG,
                    speeds_kmh: Sequence[float] = RANDOM_ENVELOPE_SPEEDS_KMH,
                    seeds: Sequence[int] = (0, 1, 2), car: QuarterCar = PAPER_CAR,
                    timestep_s: float = ENVELOPE_TIMESTEP_S,
                    progress: Callable[[str], None] | None = None) -> list[RandomEnvelopePoint]:
    """Hard-limit envelope in road roughness: where each controller first breaks |x1| < z_max
    or lifts the wheel, per mass and speed (no actuator limit here: saturation is a property
    of the actuator, not of the road class)."""
    effects = Effects(one_sided_tyre=True, bump_stops=True)
    reference_m3 = 64e-6  # class C geometric mean, Table 3: only the scaling matters
    for controller in controllers:
        check_linear(controller, "the random-road envelope")
    points = []
    for mass in masses_kg:
        truth = car.with_sprung_mass(mass)
        qc = build_model(truth, timestep_s=timestep_s, effects=effects)
        static_compression_m = truth.static_tyre_load_n / truth.tyre_stiffness_n_per_m
        z_max = truth.max_suspension_deflection_m
        for controller in controllers if progress else ():
            progress(f"random envelope: {controller.name} at {mass:g} kg")
        n = len(controllers)
        per_speed = []  # per speed, one point per controller
        for speed_kmh in speeds_kmh if n else ():
            # Every (controller, seed) on one linear batch, every MuJoCo check on another.
            v = kmh_to_m_per_s(speed_kmh)
            sampled = []
            for seed in seeds:
                road = RandomRoad(reference_m3, v, seed)
                duration = RANDOM_ENVELOPE_LEAD_IN_S + road.period_s
                sampled.append(sample(road, duration_s=duration,
                                      timestep_s=timestep_s).starting_at_zero())
            runs = [(i, r) for i in range(n) for r in sampled]
            lin = _batch(rollout_linear_batch, [truth] * len(runs),
                         [controllers[i] for i, _ in runs], mass, [r for _, r in runs], 0,
                         timestep_s)
            worst: dict[int, tuple[float, object]] = {}  # per controller, its worst road
            for (i, r), tr in zip(runs, lin, strict=True):
                ratio = max(np.max(np.abs(tr.suspension_deflection_m)) / z_max,
                            np.max(tr.tyre_deflection_m) / static_compression_m)
                if i not in worst or ratio > worst[i][0]:
                    worst[i] = (ratio, r)
            checks = []
            for i, c in enumerate(controllers):
                ratio, r = worst[i]
                for factor in (1.0 - BOUNDARY_CHECK_FRACTION, 1.0 + BOUNDARY_CHECK_FRACTION):
                    amplitude = factor / ratio  # sqrt(S_g / S_ref) at (1 -/+ check) of the limit
                    checks.append((c, type(r)(r.time_s, amplitude * r.displacement_m,
                                              amplitude * r.velocity_m_per_s, r.timestep_s)))
            mj = _batch(rollout_mujoco_batch, [qc] * len(checks), [c for c, _ in checks], mass,
                        [r for _, r in checks], 0, timestep_s)
            events = [find_events(t, truth, delay_steps=0, actuator_force_limit_n=None) for t in mj]
            here = []
            for i, controller in enumerate(controllers):
                ratio, r = worst[i]
                limit = reference_m3 / ratio**2
                guarantee = None
                if controller.gains is not None and gamma2 is not None:
                    # ||w||_2 scales with sqrt(S_g): gamma2 ||w||_2 = 1 at this roughness.
                    guarantee = reference_m3 / (gamma2 * r.energy_norm) ** 2
                here.append(RandomEnvelopePoint(controller.name, mass, v, limit, guarantee,
                                                events[2 * i], events[2 * i + 1]))
            per_speed.append(here)
        points += [p[i] for i in range(n) for p in per_speed]  # per controller, its speeds
    return points


@dataclass(frozen=True)
class EnvelopeResult:
    """Everything `validate envelope` computes: the bump and random-road envelopes, the
    robustness maps (mass-estimate error, delay up to the exact margins [s] per (controller,
    mass)), and whether each gain set is LMI-certified at `gamma2` (None: passive)."""

    points: tuple[EnvelopePoint, ...]
    random_points: tuple[RandomEnvelopePoint, ...]
    mass_rows: tuple[RobustnessRow, ...]
    delay_rows: tuple[RobustnessRow, ...]
    margins: dict[tuple[str, float], float]
    gamma2: float
    certified: dict[str, bool | None]
    force_limit_n: float
    delay_s: float
    delay_bound_s: float  # the vehicle's
    bump: Bump  # the vehicle's bump of the robustness maps
    # controller name -> why it has no envelope (a Python controller: maps only)
    not_scaled: dict[str, str] = field(default_factory=dict)
    smoke: bool = False  # a smoke-size run: it runs, its numbers are not for conclusions
    # The controllers, each named by its role (a gains file in the paper's state or output
    # role is "state" / "output"; its file's name is its spec_name)
    controllers: tuple[Controller, ...] = ()




REDUCED_SPEEDS_KMH = (20.0, 45.0, 100.0)
REDUCED_MASS_ESTIMATE_ERRORS = (-0.2, 0.0, 0.2)
# A smoke-size run (--smoke): the range's ends at the vehicle's own bump speed, one road.
SMOKE_SPEEDS_KMH = (45.0,)
SMOKE_MASS_ESTIMATE_ERRORS = (-0.2, 0.2)


def mass_estimate_errors(*, reduced: bool, smoke: bool = False) -> tuple[float, ...]:
    """The mass-estimate errors of the robustness map at a run's size."""
    return (SMOKE_MASS_ESTIMATE_ERRORS if smoke else REDUCED_MASS_ESTIMATE_ERRORS if reduced
            else MASS_ESTIMATE_ERRORS)


def _certified(gains, *, gamma2: float, car: QuarterCar, delay_bound_s: float) -> bool:
    from designer.lmi import certify

    return bool(certify(gains, gamma2=gamma2, car=car, delay_bound_s=delay_bound_s).is_feasible)


def _concat(parts: Sequence[Sequence]) -> list:
    return [x for part in parts for x in part]


def run_envelope(controllers: Sequence[Controller], *, gamma2: float, delay_s: float = 0.0,
                 force_limit_n: float = DEFAULT_FORCE_LIMIT_N, reduced: bool = False,
                 smoke: bool = False, vehicle: Vehicle = PAPER_VEHICLE,
                 runner: TaskRunner | None = None,
                 progress: Callable[[str], None] | None = None) -> EnvelopeResult:
    """The whole of `validate envelope` (reduced: fewer speeds, seeds, errors and delays;
    smoke, smaller still: the range's ends at one speed, to check that it runs) for
    the vehicle: its table masses, its bump length, and the paper's speeds scaled by the
    ratio of the vehicle's bump (random-road) speed to the paper's 45 (72) km/h. The work is
    split into tasks per mass (and per controller for the certificates and the delay map),
    run on `runner` (None: in this process); every split gives the same numbers."""
    d = vehicle.scenario
    bump_scale = d.bump_speed_kmh / ScenarioDefaults().bump_speed_kmh
    road_scale = d.random_speed_kmh / ScenarioDefaults().random_speed_kmh
    masses, car = vehicle.table_masses_kg, vehicle.car
    if smoke:
        masses = (masses[0], masses[-1])
    reduced = reduced or smoke  # the sizes smoke does not set are reduced's
    controllers = tuple(controllers)
    speeds = SMOKE_SPEEDS_KMH if smoke else REDUCED_SPEEDS_KMH if reduced else ENVELOPE_SPEEDS_KMH
    bump = Bump(height_m=d.bump_height_m, length_m=d.bump_length_m,
                speed_m_per_s=kmh_to_m_per_s(d.bump_speed_kmh))
    # The envelopes scale one linear rollout to every road, so they hold for linear
    # controllers only; a Python controller (possibly nonlinear) gets the robustness maps.
    linear = tuple(c for c in controllers if c.is_linear)
    not_scaled = {c.name: "a Python controller may be nonlinear, so one rollout does not "
                          "scale to every road: no envelope, robustness maps only"
                  for c in controllers if not c.is_linear}
    points = _concat(run_tasks(runner, envelope, [dict(
        controllers=linear, gamma2=gamma2, delay_s=delay_s, force_limit_n=force_limit_n,
        speeds_kmh=tuple(v * bump_scale for v in speeds), masses_kg=(m,), car=car,
        length_m=d.bump_length_m) for m in masses], progress=progress, what="bump envelope"))
    road_speeds = (72.0,) if reduced else RANDOM_ENVELOPE_SPEEDS_KMH
    random_points = _concat(run_tasks(runner, random_envelope, [dict(
        controllers=linear, gamma2=gamma2, masses_kg=(m,), car=car,
        speeds_kmh=tuple(v * road_scale for v in road_speeds),
        seeds=(0,) if reduced else (0, 1, 2)) for m in masses],
        progress=progress, what="random-road envelope"))
    # A smoke-size run solves no LMI (None: no certificate; `designer certify` gives it).
    with_gains = [c for c in controllers if c.gains is not None and not smoke]
    verdicts = run_tasks(runner, _certified, [dict(
        gains=as_run_on(c.gains, vehicle), gamma2=gamma2, car=car,
        delay_bound_s=vehicle.delay_bound_s) for c in with_gains], progress=progress, what="certificates")
    certified = {c.name: None for c in controllers} | {
        c.name: v for c, v in zip(with_gains, verdicts, strict=True)}
    mass_rows = _concat(run_tasks(runner, mass_estimate_map, [dict(
        controllers=(c,), masses_kg=masses, car=car, bump=bump,
        errors=mass_estimate_errors(reduced=reduced, smoke=smoke))
        for c in controllers if not c.is_passive],
        progress=progress, what="robustness to the mass estimate"))
    delay_parts = run_tasks(runner, delay_map, [dict(
        controllers=(c,), masses_kg=(m,), car=car, bump=bump,
        delay_step_s=delay_map_step_s(vehicle.delay_bound_s, reduced=reduced, smoke=smoke))
        for c in controllers if not c.is_passive for m in masses],
        progress=progress, what="robustness to the delay")
    delay_rows = _concat(rows for rows, _ in delay_parts)
    margins = {k: v for _, part in delay_parts for k, v in part.items()}
    return EnvelopeResult(tuple(points), tuple(random_points), tuple(mass_rows),
                          tuple(delay_rows), margins, gamma2, certified, force_limit_n, delay_s,
                          vehicle.delay_bound_s, bump, not_scaled, smoke, controllers)
