"""How much delay jitter a delayed controller takes: RMS ratio to passive on the vehicle's
random road and bump peaks against the jitter's amplitude and rate, up to where the loop
loses stability or a hard limit. Each point is inside the time-varying certificate
(designer.varying_delay, fast-varying delay at the frozen mass) when the largest age of an
applied command over its hold is within the design's certified bound, outside otherwise
(`JitterPoint.certificate`, validate.scenarios.loop_report); an inside point's measured L2 gain
(road velocity to sprung acceleration, each run from rest) is below the certified gamma1
(tests/test_jitter_certificate.py).

The sweep (`JitterSweep` -> `run_jitter` -> `JitterResult`, frozen; `to_json_dict` for the
maintainer's figure and markdown):
  - designs: the controllers swept (any kind; default the published gains, "state" and
    "output"), static gains scheduled on the true mass; masses: the vehicle's (the paper's
    256, 320, 384 kg); amplitudes up to AMPLITUDE_SPAN_BOUNDS delay bounds, on the grid;
  - a jitter series is (kind, rate): "sinusoidal" and "sawtooth" delays between base_delay_s
    and base_delay_s + amplitude at rate_hz, "random" a delay drawn uniformly from the whole
    steps of that interval every 1/rate_hz s (validate.sim.delay); and the reference series
    "constant": the constant delay base_delay_s + amplitude (rate None);
  - each series runs the amplitudes in increasing order and stops after its first failure;
  - per point, on both models (batched, validate.sim.batch): the mean over `n_roads` roads of
    the RMS sprung acceleration over one road period after the active lead-in
    (validate.scenarios.random) over the passive suspension's mean RMS (ratio < 1: better
    than passive), and the bump of eq. (43) followed by `settle_s` of settling: its peaks,
    its hard-limit ratios (eqs. (5) and (8)), and its decay ratio, the peak |x1| over the
    last DECAY_WINDOW_S over the peak |x1| over the DECAY_WINDOW_S after the bump.
A point fails when either model diverges (validate.sim.rollout's bounds) or its bump response
does not decay (decay ratio >= UNSTABLE_DECAY_RATIO: the loop is unstable, as no exact test
exists for a time-varying delay), or when a bump hard limit breaks (|x1| >= z_max or the
dynamic tyre load above the static load). The random road's hard-limit ratios are reported
but do not fail a point: on class C at 72 km/h the wheel lifts off at 256 kg with the
passive suspension already. The largest delay actually applied is reported with each point
(a newer command overtakes one still in flight, so a sawtooth to tau_max applies less), and
each design's constant-delay margin (designer.exact.delay_margin_s) at each mass beside it.
Time step 1e-3 s: delays of whole milliseconds, a tenth of the cost, and the bump's peaks move
by at most 0.36 % against the paper's 1e-4 s (measured on MuJoCo: passive and both published
designs, 256/320/384 kg, 0 and 50 ms).

Measured (default sweep, 2 roads, 2027 points, 468 s on 2 cores; MuJoCo = linear to 1.1e-7 in
bump peaks and 1.8e-7 in RMS ratios at every point):
  - Constant delay: the sweep's stability test finds the exact margins, unstable at 150 / 160
    / 180 ms for the state gains at 256 / 320 / 384 kg (margins 140.3 / 158.4 / 176.0 ms) and
    140 / 150 / 170 ms for the output gains (138.0 / 148.7 / 161.1 ms).
  - Jitter over [0, A]: a hard limit (the bump's tyre load, eq. (8), or |x1| < z_max) breaks
    first, never stability. Worst is slow random jitter (a new delay every 2 s): the state gains
    fail at A = 190 / 210 / 230 ms, when the applied delay has held 162 / 179 / 196 ms, just above
    each constant margin, long enough to grow. A 0.5 Hz sinusoid fails at 220 / 240 / 280 ms.
    Fast jitter (2-10 Hz sinusoid or sawtooth, 10 Hz random) held up to A = 400 ms at every
    mass: a fresh command overtakes the stale ones each time the delay comes down, so the
    applied delay stays short (77-83 ms at 10 Hz for A = 400 ms). Holding is not helping: the
    RMS ratio to passive reaches 1 (no benefit) from A = 130-200 ms for slow jitter.
  - Jitter over [50 ms, 50 ms + A] (state gains, 256 and 384 kg): constant fails at 150 / 180 ms;
    slow random jitter at tau_max = 180 / 230 ms, a 0.5 Hz sinusoid at 220 / 270 ms; fast jitter
    held to tau_max = 350 ms. The ride is no better than passive from A = 50-110 ms at 256 kg.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from designer.controllers import delayed_loop
from designer.exact import delay_margin_s
from designer.parameters import PAPER_CAR, PAPER_TABLE_MASSES_KG, QuarterCar
from mjcf.quarter_car import build_model, check_timestep
from validate.errors import ScenarioError
from validate.scenarios.loop_report import TimeVaryingCertificate, time_varying_certificate
from validate.scenarios.random import ACTIVE_LEAD_IN_S, RandomScenario, rms_over_window, run_random
from validate.sim import budget
from validate.sim.batch import rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import (
    ControlLaw,
    Controller,
    check_controllers,
    select_controllers,
)
from validate.sim.delay import DelayProfile
from validate.sim.loop import LoopExtensions
from validate.sim.roads import Bump, RandomRoad, SampledRoad, kmh_to_m_per_s, sample
from validate.sim.timegrid import delay_grid_s

JITTER_KINDS = ("sinusoidal", "sawtooth", "random")
MODELS = ("mujoco", "linear")
# The bump response must have decayed over the settling: peak |x1| in the last second over
# the peak in the first second after the bump. A stable loop of the published gains decays by
# orders of magnitude over 5 s; a ratio of 1 or more is a mode that does not decay.
DECAY_WINDOW_S = 1.0
UNSTABLE_DECAY_RATIO = 1.0
# Settling after the bump: long enough for DECAY_WINDOW_S at each end and four seconds of
# decay between them.
DEFAULT_SETTLE_S = 6.0
# Amplitudes [s] of the default sweep: 0-400 ms in 10 ms steps, past the published designs'
# constant-delay margins (138-176 ms).
DEFAULT_AMPLITUDES_S = tuple(round(0.01 * i, 3) for i in range(41))
DEFAULT_RATES_HZ = (0.5, 2.0, 10.0)
DEFAULT_TIMESTEP_S = 1e-3
# The upper delay bound base + amplitude is rounded to this many decimals [s], so that sums
# such as 0.1 + 0.2 come out as the whole steps they were meant as.
DELAY_DECIMALS = 12
# A vehicle's sweep: amplitudes from 0 to this many delay bounds (the paper's 400 ms, past
# the published designs' constant-delay margins of about three bounds), in steps of a fifth
# of the bound (reduced: of the bound), each on the time grid; at most the delay cap.
AMPLITUDE_SPAN_BOUNDS = 8
AMPLITUDE_STEPS = 40
# `validate jitter --reduced` (CI): every design at the ends of the range, a slow and a fast
# sinusoid and random delay, 0-8 bounds in steps of the bound, one road: ~140 points for two
# designs, 10-20 s on 2 cores, with the same first failures as the full sweep to within a step.
REDUCED_KINDS = ("sinusoidal", "random")
REDUCED_RATES_HZ = (0.5, 10.0)
REDUCED_AMPLITUDE_STEPS = 8
REDUCED_N_ROADS = 1
# `validate jitter --smoke` (does the sweep run on this vehicle and these controllers?): the
# range's ends, the slow random delay (the first to fail in the full sweep) beside the
# constant one, 0-8 bounds in steps of two bounds, one road, the shortest settling that holds
# both decay windows, no figure: a sixth of the reduced sweep's simulated time. Its numbers
# are not for conclusions (jitter.md says so); the certificates are computed as in any run.
SMOKE_KINDS = ("random",)
SMOKE_RATES_HZ = (0.5,)
SMOKE_AMPLITUDE_STEPS = 4
SMOKE_SETTLE_S = 2 * DECAY_WINDOW_S


def published_designs() -> tuple[Controller, ...]:
    """The paper's published state- and output-feedback gains, named by role."""
    return tuple(c for c in select_controllers("all") if not c.is_passive)


def amplitudes_s(delay_bound_s: float, *, timestep_s: float, reduced: bool,
                 smoke: bool = False) -> tuple[float, ...]:
    """The jitter amplitudes [s] of a vehicle's sweep: 0 to AMPLITUDE_SPAN_BOUNDS bounds (at
    most the suite's delay cap) in AMPLITUDE_STEPS (reduced: REDUCED_AMPLITUDE_STEPS; smoke:
    SMOKE_AMPLITUDE_STEPS) steps, on the time grid (validate.sim.timegrid.delay_grid_s;
    rounded to DELAY_DECIMALS so that 150 steps of 1 ms read 0.15)."""
    top_s = min(AMPLITUDE_SPAN_BOUNDS * delay_bound_s, budget.MAX_DELAY_S)
    n = (SMOKE_AMPLITUDE_STEPS if smoke else REDUCED_AMPLITUDE_STEPS if reduced
         else AMPLITUDE_STEPS)
    return tuple(round(a, DELAY_DECIMALS) for a in delay_grid_s(top_s, timestep_s, n + 1))


@dataclass(frozen=True)
class JitterSweep:
    """What to sweep (module docstring). amplitudes_s ascending [s]; rates_hz [Hz] (for
    "random", the redraw rate: 1/rate must be whole steps); base_delay_s [s] the delay's lower
    bound; hold_probability of the random delay; n_roads seeded roads from `seed`."""

    controllers: tuple[Controller, ...] = field(default_factory=published_designs)
    sprung_masses_kg: tuple[float, ...] = PAPER_TABLE_MASSES_KG
    kinds: tuple[str, ...] = JITTER_KINDS
    rates_hz: tuple[float, ...] = DEFAULT_RATES_HZ
    amplitudes_s: tuple[float, ...] = DEFAULT_AMPLITUDES_S
    base_delay_s: float = 0.0
    hold_probability: float = 0.0
    include_constant: bool = True
    car: QuarterCar = PAPER_CAR
    road_class: str = "C"
    speed_m_per_s: float = 20.0
    n_roads: int = 2
    seed: int = 0
    timestep_s: float = DEFAULT_TIMESTEP_S
    bump: Bump = Bump()
    settle_s: float = DEFAULT_SETTLE_S
    smoke: bool = False  # a smoke-size run: it runs, its numbers are not for conclusions

    def __post_init__(self) -> None:
        check_timestep(self.timestep_s)
        if not self.controllers or any(c.is_passive for c in self.controllers):
            raise ScenarioError(f"a jitter sweep needs active controllers (passive is its "
                                f"reference), got {[c.name for c in self.controllers]}")
        if len(set(self.designs)) != len(self.designs):
            raise ScenarioError(f"controller names must differ, got {list(self.designs)}")
        for k in self.kinds:
            if k not in JITTER_KINDS:
                raise ScenarioError(f"jitter kind must be one of {', '.join(JITTER_KINDS)}, got {k!r}")
        amps = tuple(float(a) for a in self.amplitudes_s)
        if not amps or any(b <= a for a, b in zip(amps, amps[1:], strict=False)) or amps[0] < 0:
            raise ScenarioError(f"amplitudes_s must be >= 0 and strictly increasing, got {amps!r}")
        object.__setattr__(self, "amplitudes_s", amps)
        if not (isinstance(self.n_roads, int) and self.n_roads > 0):
            raise ScenarioError(f"n_roads must be an integer > 0, got {self.n_roads!r}")
        if self.settle_s < 2 * DECAY_WINDOW_S:
            raise ScenarioError(f"settle_s must be at least {2 * DECAY_WINDOW_S:g} s (two decay "
                                f"windows), got {self.settle_s!r}")
        for series in self.series_keys():
            for a in amps:
                self.profile(series, a).check(self.timestep_s)  # whole steps, or ScenarioError
        window = RandomRoad.iso_class(self.road_class, speed_m_per_s=self.speed_m_per_s).period_s
        steps = budget.check_steps("a jitter random-road run", ACTIVE_LEAD_IN_S + window,
                                   self.timestep_s)
        sims = len(self.series_keys()) * len(amps) * (self.n_roads + 1) * 2
        budget.check_total("the jitter sweep", sims, steps)
        # Every controller checked whole before any simulation, as every command does (an lti
        # control period off the grid was refused after the first amplitude had run).
        for m in self.sprung_masses_kg:
            check_controllers(self.controllers, timestep_s=self.timestep_s, sprung_mass_kg=m)

    @property
    def designs(self) -> tuple[str, ...]:
        """The names of the controllers swept."""
        return tuple(c.name for c in self.controllers)

    def series_keys(self) -> tuple[tuple[str, str, float | None, float], ...]:
        """(design, kind, rate_hz, sprung mass) of every series; kind "constant" has rate None."""
        kinds = [(k, r) for k in self.kinds for r in self.rates_hz]
        if self.include_constant:
            kinds.append(("constant", None))
        return tuple((d, k, r, float(m)) for d in self.designs for m in self.sprung_masses_kg
                     for k, r in kinds)

    def profile(self, series: tuple, amplitude_s: float) -> DelayProfile:
        """The delay profile of one series at one amplitude [s]."""
        _, kind, rate, _ = series
        lo, hi = self.base_delay_s, round(self.base_delay_s + amplitude_s, DELAY_DECIMALS)
        if kind == "constant" or hi == lo:
            return DelayProfile.constant(hi)
        if kind == "random":
            return DelayProfile.random(lo, hi, hold_probability=self.hold_probability,
                                       seed=self.seed, control_period_s=1.0 / rate)
        if kind == "sinusoidal":
            return DelayProfile.sinusoidal(lo, hi, rate_hz=rate)
        return DelayProfile.sawtooth(lo, hi, rate_hz=rate)

    def to_json_dict(self) -> dict:
        """The settings, in the JSON convention."""
        return {"designs": list(self.designs),
                "controllers": [{"name": c.name, "kind": c.kind, "note": c.note}
                                for c in self.controllers],
                "sprung_masses_kg": list(self.sprung_masses_kg),
                "kinds": list(self.kinds), "rates_hz": list(self.rates_hz),
                "amplitudes_s": list(self.amplitudes_s), "base_delay_s": self.base_delay_s,
                "hold_probability": self.hold_probability,
                "include_constant": self.include_constant, "road_class": self.road_class,
                "speed_m_per_s": self.speed_m_per_s, "n_roads": self.n_roads, "seed": self.seed,
                "timestep_s": self.timestep_s, "settle_s": self.settle_s, "smoke": self.smoke,
                "bump": {"height_m": self.bump.height_m, "length_m": self.bump.length_m,
                         "speed_m_per_s": self.bump.speed_m_per_s},
                "decay_window_s": DECAY_WINDOW_S, "unstable_decay_ratio": UNSTABLE_DECAY_RATIO}


def jitter_sweep(vehicle=None, *, controllers: tuple[Controller, ...] | None = None,
                 reduced: bool = False, smoke: bool = False) -> JitterSweep:
    """The sweep of `validate jitter` on a vehicle (designer.vehicles.Vehicle; None: the
    paper's) of `controllers` (None: the published gains): its car, its range's ends and
    nominal mass (the ends only when reduced or smoke), its random road and bump, amplitudes
    from its delay bound; the full sweep of the defaults above, the reduced one or the smoke
    one (smoke wins over reduced)."""
    from designer.vehicles import load_vehicle

    v = load_vehicle(None) if vehicle is None else vehicle
    d = v.scenario
    masses = tuple(float(m) for m in v.table_masses_kg)
    common = dict(controllers=published_designs() if controllers is None else tuple(controllers),
                  amplitudes_s=amplitudes_s(v.delay_bound_s, timestep_s=DEFAULT_TIMESTEP_S,
                                            reduced=reduced, smoke=smoke),
                  car=v.car, road_class=d.random_road_class,
                  speed_m_per_s=kmh_to_m_per_s(d.random_speed_kmh),
                  bump=Bump(height_m=d.bump_height_m, length_m=d.bump_length_m,
                            speed_m_per_s=kmh_to_m_per_s(d.bump_speed_kmh)))
    if smoke:
        return JitterSweep(sprung_masses_kg=(masses[0], masses[-1]), kinds=SMOKE_KINDS,
                           rates_hz=SMOKE_RATES_HZ, n_roads=REDUCED_N_ROADS,
                           settle_s=SMOKE_SETTLE_S, smoke=True, **common)
    if not reduced:
        return JitterSweep(sprung_masses_kg=masses, **common)
    return JitterSweep(sprung_masses_kg=(masses[0], masses[-1]), kinds=REDUCED_KINDS,
                       rates_hz=REDUCED_RATES_HZ, n_roads=REDUCED_N_ROADS, **common)


@dataclass(frozen=True)
class ModelPoint:
    """One jitter point on one model. rms_ratio: mean RMS sprung acceleration over the
    passive one's (nan if a road diverged); random_* the largest hard-limit ratios over the
    roads' windows; bump_*: peak |sprung acceleration| [m/s^2], max|x1|/z_max, max k_t|x2| over
    the static load, decay ratio; diverged: the first reason, or None; l2_gain: the largest
    over the point's runs (roads and bump, each from rest) of ||z1||_2 / ||w||_2, road
    velocity to sprung acceleration [(m/s^2)/(m/s)], as gamma1 bounds it (nan if diverged)."""

    rms_ratio: float
    random_suspension_limit_ratio: float
    random_tyre_load_ratio: float
    bump_peak_accel_m_per_s2: float
    bump_suspension_limit_ratio: float
    bump_tyre_load_ratio: float
    bump_decay_ratio: float
    max_applied_delay_s: float
    diverged: str | None
    l2_gain: float = math.nan

    @property
    def stable(self) -> bool:
        """Not diverged, and the bump response decays (decay ratio below UNSTABLE_DECAY_RATIO)."""
        return self.diverged is None and self.bump_decay_ratio < UNSTABLE_DECAY_RATIO

    @property
    def holds_bump_limits(self) -> bool:
        """The bump's |x1| < z_max and dynamic tyre load below the static load."""
        return self.bump_suspension_limit_ratio < 1.0 and self.bump_tyre_load_ratio < 1.0

    @property
    def failure(self) -> str | None:
        """None, or why the point fails: 'diverged', 'unstable' or 'hard limit'."""
        if self.diverged is not None:
            return "diverged"
        if not self.stable:
            return "unstable"
        if not self.holds_bump_limits:
            return "hard limit"
        return None

    def to_json_dict(self) -> dict:
        """Every field and the verdicts (nan as null by the JSON writer's convention)."""
        return {**vars(self), "stable": self.stable, "holds_bump_limits": self.holds_bump_limits,
                "failure": self.failure}


@dataclass(frozen=True)
class JitterPoint:
    """One (design, mass, kind, rate, amplitude) on both models; profile: the delay;
    certificate: the fast-varying-delay certificate of the design at this mass against the
    largest age of an applied command over its hold (validate.scenarios.loop_report; None for
    a controller that is not static gains)."""

    design: str
    sprung_mass_kg: float
    kind: str
    rate_hz: float | None
    amplitude_s: float
    profile: DelayProfile
    models: dict[str, ModelPoint]
    certificate: TimeVaryingCertificate | None = None

    @property
    def failure(self) -> str | None:
        """The first model's failure ('diverged', 'unstable', 'hard limit'), or None."""
        return next((p.failure for p in self.models.values() if p.failure), None)

    def to_json_dict(self) -> dict:
        """The point, its profile and both models."""
        return {"design": self.design, "sprung_mass_kg": self.sprung_mass_kg, "kind": self.kind,
                "rate_hz": self.rate_hz, "amplitude_s": self.amplitude_s,
                "min_delay_s": self.profile.lower_delay_s,
                "max_delay_s": self.profile.upper_delay_s,
                "profile": self.profile.to_json_dict(), "failure": self.failure,
                "certificate": None if self.certificate is None
                else self.certificate.to_json_dict(),
                "models": {m: p.to_json_dict() for m, p in self.models.items()}}


@dataclass(frozen=True)
class JitterResult:
    """Every point run (each series up to and including its first failure), the passive
    suspension's mean RMS per (mass, model), and each design's constant-delay margin per mass
    [s]. Each point is inside the time-varying certificate or outside it (its certificate);
    `outside_certificate` says how many are outside, and the bounds."""

    sweep: JitterSweep
    points: tuple[JitterPoint, ...]
    passive_rms_m_per_s2: dict[tuple[float, str], float]
    constant_delay_margin_s: dict[tuple[str, float], float]

    @property
    def certified_bounds_s(self) -> dict[tuple[str, float], float]:
        """The certified fast-varying bound [s] of each static design at each mass (frozen)."""
        return {(p.design, p.sprung_mass_kg): p.certificate.certified_bound_s
                for p in self.points if p.certificate is not None}

    @property
    def inside_points(self) -> tuple[JitterPoint, ...]:
        """The points inside the time-varying certificate."""
        return tuple(p for p in self.points if p.certificate is not None and p.certificate.inside)

    @property
    def outside_certificate(self) -> str:
        """The points outside the time-varying certificate, and the certified bounds."""
        n_in, n = len(self.inside_points), len(self.points)
        bounds = "; ".join(
            f"{d} " + "/".join(f"{1e3 * b:.1f}" for (dd, _), b in self.certified_bounds_s.items()
                               if dd == d)
            + " ms at " + "/".join(f"{m:g}" for (dd, m) in self.certified_bounds_s if dd == d)
            + " kg" for d in dict.fromkeys(d for d, _ in self.certified_bounds_s))
        return (f"time-varying delays: {n - n_in} of {n} points outside the time-varying "
                f"certificate (the largest age of an applied command over its hold above the "
                f"certified fast-varying bound at the frozen mass"
                + (f": {bounds}" if bounds else "; no static gains to certify")
                + f"), {n_in} inside it")

    def series(self, design: str, sprung_mass_kg: float, kind: str, rate_hz: float | None
               ) -> tuple[JitterPoint, ...]:
        """One series' points in increasing amplitude."""
        return tuple(p for p in self.points if (p.design, p.sprung_mass_kg, p.kind, p.rate_hz)
                     == (design, sprung_mass_kg, kind, rate_hz))

    def first_failure(self, design: str, sprung_mass_kg: float, kind: str,
                      rate_hz: float | None) -> JitterPoint | None:
        """The series' first failing point, or None if it held over every amplitude."""
        return next((p for p in self.series(design, sprung_mass_kg, kind, rate_hz) if p.failure),
                    None)

    def first_without_benefit(self, design: str, sprung_mass_kg: float, kind: str,
                              rate_hz: float | None) -> JitterPoint | None:
        """The series' first point whose RMS ratio to passive is 1 or more on either model (the
        active suspension no longer beats the passive one on the random road; a failed point
        counts), or None."""
        return next((p for p in self.series(design, sprung_mass_kg, kind, rate_hz)
                     if p.failure or any(not v.rms_ratio < 1.0 for v in p.models.values())), None)

    def to_json_dict(self) -> dict:
        """The sweep, the passive reference, the margins, every point and each series' first
        failure (amplitude, max delay applied, reason; None if it held) and first amplitude
        without benefit over passive."""
        failures = []
        for design, kind, rate, m in self.sweep.series_keys():
            f = self.first_failure(design, m, kind, rate)
            b = self.first_without_benefit(design, m, kind, rate)
            failures.append({"design": design, "sprung_mass_kg": m, "kind": kind, "rate_hz": rate,
                             "first_without_benefit_amplitude_s": None if b is None
                             else b.amplitude_s,
                             "first_failure_amplitude_s": None if f is None else f.amplitude_s,
                             "first_failure_max_delay_s": None if f is None
                             else f.profile.upper_delay_s,
                             "first_failure_max_applied_delay_s": None if f is None
                             else max(p.max_applied_delay_s for p in f.models.values()),
                             "reason": None if f is None else f.failure,
                             "constant_delay_margin_s": self.constant_delay_margin_s[(design, m)]})
        inside = self.inside_points
        gains = [v.l2_gain / p.certificate.gamma1 for p in inside for v in p.models.values()]
        certificate = {
            "variation": "fast", "bound_is": "per frozen mass",
            "certified_bounds_s": [{"design": d, "sprung_mass_kg": m, "bound_s": b}
                                   for (d, m), b in self.certified_bounds_s.items()],
            "inside_points": len(inside), "outside_points": len(self.points) - len(inside),
            "inside_all_stable": all(p.failure not in ("diverged", "unstable") for p in inside),
            "max_l2_gain_over_gamma1_inside": max(gains, default=None)}
        return {"sweep": self.sweep.to_json_dict(), "outside_certificate": self.outside_certificate,
                "time_varying_certificate": certificate,
                "passive_rms_m_per_s2": [{"controller": "passive", "sprung_mass_kg": m,
                                          "model": model, "rms": v}
                                         for (m, model), v in self.passive_rms_m_per_s2.items()],
                "constant_delay_margin_s": [{"design": d, "sprung_mass_kg": m, "margin_s": v}
                                            for (d, m), v in self.constant_delay_margin_s.items()],
                "first_failures": failures, "points": [p.to_json_dict() for p in self.points]}


def _l2_gain(z1_m_per_s2: np.ndarray, road: SampledRoad) -> float:
    """||z1||_2 / ||w||_2 over a run from rest: z1 on the grid (rectangle rule), w held per
    step (exact)."""
    z = np.sum(np.square(z1_m_per_s2[:-1])) * road.timestep_s
    return float(np.sqrt(z)) / road.energy_norm


def _decay_ratio(x1: np.ndarray, dt: float, bump_end_s: float) -> float:
    w = int(round(DECAY_WINDOW_S / dt))
    i0 = int(round(bump_end_s / dt))
    first = np.max(np.abs(x1[i0:i0 + w]))
    last = np.max(np.abs(x1[-w:]))
    return float(last / first) if first > 0 else 0.0


def run_jitter(sweep: JitterSweep, *, progress: Callable[[str], None] | None = None) -> JitterResult:
    """Run the sweep level by level (one amplitude for every series still holding), both models
    batched; returns the frozen result (module docstring)."""
    s, dt = sweep, sweep.timestep_s
    passive = run_random(RandomScenario(
        controllers=(), sprung_masses_kg=s.sprung_masses_kg, delays_s=(0.0,), car=s.car,
        road_class=s.road_class, speed_m_per_s=s.speed_m_per_s, n_roads=s.n_roads, seed=s.seed,
        timestep_s=dt))
    passive_rms = {(m, model): passive.case("passive", sprung_mass_kg=m, delay_s=0.0,
                                            model=model).mean_rms["sprung_accel_m_per_s2"]
                   for m in s.sprung_masses_kg for model in MODELS}
    by_name = {c.name: c for c in s.controllers}
    margins = {}
    for c in s.controllers:
        for m in s.sprung_masses_kg:
            # The exact constant-delay margin where the loop has one (static gains and
            # continuous linear controllers); nan for a Python or discrete controller.
            loop = delayed_loop(c.spec, s.car.with_sprung_mass(m), m)
            margins[(c.name, float(m))] = (math.nan if loop is None
                                           else delay_margin_s(loop.A, loop.A_d))
    cars = {float(m): s.car.with_sprung_mass(m) for m in s.sprung_masses_kg}
    models = {m: build_model(car, timestep_s=dt) for m, car in cars.items()}
    roads = RandomScenario(controllers=(), sprung_masses_kg=s.sprung_masses_kg, delays_s=(0.0,),
                           car=s.car, road_class=s.road_class, speed_m_per_s=s.speed_m_per_s,
                           n_roads=s.n_roads, seed=s.seed, timestep_s=dt).roads()
    window = roads[0].period_s
    i0, n_window = int(round(ACTIVE_LEAD_IN_S / dt)), int(round(window / dt))
    sampled = [sample(r, duration_s=ACTIVE_LEAD_IN_S + window, timestep_s=dt).starting_at_zero()
               for r in roads]
    bump_road = sample(s.bump, duration_s=s.bump.duration_s + s.settle_s, timestep_s=dt)

    holding = list(s.series_keys())
    points: list[JitterPoint] = []
    for amplitude in s.amplitudes_s:
        if not holding:
            break
        if progress:
            progress(f"jitter amplitude {amplitude * 1e3:g} ms: {len(holding)} series")
        profiles = [s.profile(series, amplitude) for series in holding]
        # Series that run the same loop here (at amplitude 0 every kind is the constant delay
        # base_delay_s) are simulated once: a simulation's numbers do not depend on its batch.
        keys = [(d, m, p) for (d, _, _, m), p in zip(holding, profiles, strict=True)]
        runs_of = {key: u for u, key in enumerate(dict.fromkeys(keys))}
        sim_of = [runs_of[key] for key in keys]
        each = [LoopExtensions(delay_profile=p) for _, _, p in runs_of]  # one per simulation
        controllers = [by_name[d] for d, _, _ in runs_of]
        masses = [m for _, m, _ in runs_of]
        # random roads: every series on every road
        r_ctrl = [c for c in controllers for _ in range(s.n_roads)]
        r_mass = [m for m in masses for _ in range(s.n_roads)]
        r_prof = [e for e in each for _ in range(s.n_roads)]
        r_road = [sampled[j] for _ in runs_of for j in range(s.n_roads)]
        zero = np.zeros(len(r_ctrl), dtype=int)
        runs = {}
        for model in MODELS:
            law_r = ControlLaw(r_ctrl, r_mass, timestep_s=dt)
            law_b = ControlLaw(controllers, masses, timestep_s=dt)
            if model == "mujoco":
                rr = rollout_mujoco_batch([models[m] for m in r_mass], law_r, r_road,
                                          delay_steps=zero, extensions=r_prof)
                bb = rollout_mujoco_batch([models[m] for m in masses], law_b,
                                          [bump_road] * len(runs_of),
                                          delay_steps=zero[:len(runs_of)], extensions=each)
            else:
                rr = rollout_linear_batch([cars[m] for m in r_mass], law_r, r_road,
                                          delay_steps=zero, extensions=r_prof)
                bb = rollout_linear_batch([cars[m] for m in masses], law_b,
                                          [bump_road] * len(runs_of),
                                          delay_steps=zero[:len(runs_of)], extensions=each)
            runs[model] = (rr, bb)
        still = []
        for series, profile, i in zip(holding, profiles, sim_of, strict=True):
            design, kind, rate, m = series
            car = cars[m]
            per_model = {}
            for model, (rr, bb) in runs.items():
                sims = range(i * s.n_roads, (i + 1) * s.n_roads)
                reason = next((rr.diverged[j] for j in sims if rr.diverged[j]), None) or bb.diverged[i]
                win = slice(i0, i0 + n_window)
                rms, susp, tyre = [], 0.0, 0.0
                for j in sims:
                    v = rms_over_window(rr.state[j, win], rr.sprung_accel_m_per_s2[j, win], car)
                    rms.append(v["sprung_accel_m_per_s2"])
                    x = rr.state[j, win]
                    susp = max(susp, float(np.max(np.abs(x[:, 0]))) / car.max_suspension_deflection_m)
                    tyre = max(tyre, float(np.max(np.abs(x[:, 1]))) * car.tyre_stiffness_n_per_m
                               / car.static_tyre_load_n)
                xb = bb.state[i]
                applied = np.concatenate([rr.loop.record(j).applied_delay_s for j in sims]
                                         + [bb.loop.record(i).applied_delay_s])
                per_model[model] = ModelPoint(
                    rms_ratio=float(np.mean(rms)) / passive_rms[(m, model)] if reason is None
                    else float("nan"),
                    random_suspension_limit_ratio=susp, random_tyre_load_ratio=tyre,
                    bump_peak_accel_m_per_s2=float(np.max(np.abs(bb.sprung_accel_m_per_s2[i]))),
                    bump_suspension_limit_ratio=float(np.max(np.abs(xb[:, 0])))
                    / car.max_suspension_deflection_m,
                    bump_tyre_load_ratio=float(np.max(np.abs(xb[:, 1]))) * car.tyre_stiffness_n_per_m
                    / car.static_tyre_load_n,
                    bump_decay_ratio=_decay_ratio(xb[:, 0], dt, s.bump.duration_s),
                    max_applied_delay_s=float(np.nanmax(applied)) if np.any(np.isfinite(applied))
                    else 0.0,
                    diverged=reason,
                    l2_gain=math.nan if reason is not None else max(
                        [_l2_gain(rr.sprung_accel_m_per_s2[j], r_road[j]) for j in sims]
                        + [_l2_gain(bb.sprung_accel_m_per_s2[i], bump_road)]))
            age = max(p.max_applied_delay_s for p in per_model.values()) + dt
            point = JitterPoint(design, m, kind, rate, amplitude, profile, per_model,
                                time_varying_certificate(by_name[design], car, m, age))
            points.append(point)
            if point.failure is None:
                still.append(series)
        holding = still
    return JitterResult(s, tuple(points), passive_rms, margins)
