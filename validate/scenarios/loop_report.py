"""What a run of the extended loop (validate.sim.loop: delay profiles, online mass estimation,
load events) reports beside the usual comparison, for the presentation to print.

- `LoopReport` (one controller on one model): the `LoopRecord` (applied command index and delay
  per step, true mass, estimate, scheduling mass), the estimator's convergence
  (`EstimationSummary`), and the hard limits with the mass of every step (eq. (5): |x1| < z_max
  about the current equilibrium; eq. (8): k_t |x2| below the static load 9.8 (m(t) + m_u)).
- `FrozenTimeCheck` (one controller): the exact stability of the delayed loop (14) with the
  gains scheduled on a mass the run visited, K(alpha(m_hat)), on the true plant, frozen in
  time: its delay margin (designer.exact.delay_margin_s) against the largest delay the run
  applied, and its spectral abscissa at that delay. One check per distinct pair (true mass,
  scheduling mass rounded to _FROZEN_TIME_MASS_STEP_KG) on either model. Frozen-time stability
  is necessary, not sufficient: a time-varying delay or gain can destabilise a loop that is
  stable at every frozen instant.
- `TimeVaryingCertificate` (one static-gains controller at one constant mass, scheduled on
  it): the sufficient check beside it. Every run of the suite applies, over step k, the command
  of step index_k held over [t_k, t_k+1), so the loop sees the time-varying delay
  tau(t) = t - t_index_k, below (k - index_k + 1) dt: the "largest age of an applied command
  over its hold" (the age at the start of the step plus the step it is held). A delay
  profile, a jitter, a lost command and the sample-and-hold itself are all such a tau(t) in
  [0, largest age]. designer.varying_delay certifies any tau(t) in [0, tau_bar] without a rate
  bound ("fast"), at the frozen mass (one vertex, K(alpha(m_s)); no GH2 condition): the run is
  inside when its largest age is at most the largest certified tau_bar of that controller at
  that mass (computed once per controller, mass and car, and cached), and then the L2 gain
  from road velocity to sprung acceleration of any such run from rest is below the gamma1
  certified at tau_bar = the largest age.
- `loop_events`: lift-off, bump-stop and saturation intervals with the applied command of the
  delay profile and the static load of the current mass.
- `known_mass_references`: the same run with the mass known, beside one with an estimator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from designer.controllers import delayed_loop
from designer.exact import delay_margin_s, spectral_abscissa
from designer.parameters import GRAVITY_M_PER_S2, QuarterCar
from validate.analysis.events import Events, intervals
from validate.sim import budget
from validate.sim.controllers import Controller
from validate.sim.estimation import KnownMass
from validate.sim.loop import LoopRecord
from validate.sim.trajectory import Trajectory

# An estimate has converged once it enters and stays within this fraction of the true mass
# (2 %: the accuracy that moves a bump peak by well under 1 %, see the README's +/-20 % map).
ESTIMATE_BAND_FRACTION = 0.02
# Distinct masses for the frozen-time checks: the estimate (and, under a ramp, the true mass)
# rounded to this step [kg]. Across 256-384 kg the published gains' delay margin moves by
# ~0.3 ms per kg, so a 1 kg step resolves it to well under a millisecond.
_FROZEN_TIME_MASS_STEP_KG = 1.0
# At most this many checks per controller (each ~2 ms: a delay margin and a spectral
# abscissa, so about half a second): beyond it the rounding step doubles until the pairs
# fit. A count, a power of two, not a mass.
_FROZEN_TIME_MAX_CHECKS = 2**8


@dataclass(frozen=True)
class EstimateSegment:
    """The estimate over one stretch of constant true mass: start_s / end_s [s], true mass
    [kg]; converged_after_s: from start_s until the estimate enters and stays within
    ESTIMATE_BAND_FRACTION of the truth (None: it never does within the stretch);
    final_error_fraction: (m_hat - m)/m at end_s; max_error_after_convergence_fraction: the
    largest |m_hat - m|/m from convergence on (None if never converged)."""

    start_s: float
    end_s: float
    true_mass_kg: float
    converged_after_s: float | None
    final_error_fraction: float
    max_error_after_convergence_fraction: float | None

    def to_json_dict(self) -> dict:
        """Every field (None as null)."""
        return dict(vars(self))


@dataclass(frozen=True)
class EstimationSummary:
    """The estimator's convergence, one `EstimateSegment` per stretch of constant true mass
    (one without load events; a ramp's staircase steps each start a stretch)."""

    segments: tuple[EstimateSegment, ...]
    band_fraction: float = ESTIMATE_BAND_FRACTION

    @property
    def convergence_time_s(self) -> float | None:
        """Time from the start until the estimate stays within the band of the first mass."""
        return self.segments[0].converged_after_s

    @property
    def final_error_fraction(self) -> float:
        """(m_hat - m)/m at the end of the run."""
        return self.segments[-1].final_error_fraction

    def to_json_dict(self) -> dict:
        """The segments and the two headline numbers (None as null)."""
        return {"band_fraction": self.band_fraction,
                "convergence_time_s": self.convergence_time_s,
                "final_error_fraction": self.final_error_fraction,
                "segments": [s.to_json_dict() for s in self.segments]}


def estimation_summary(record: LoopRecord, time_s: np.ndarray, *,
                       band_fraction: float = ESTIMATE_BAND_FRACTION) -> EstimationSummary | None:
    """The convergence of record's estimate against its true mass (None without an estimator);
    time_s (n+1,) the trajectory's times [s]."""
    if record.estimate_kg is None:
        return None
    m, est = record.sprung_mass_kg, record.estimate_kg
    cuts = [0, *(np.flatnonzero(np.diff(m)) + 1).tolist(), m.size]
    segments = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        err = (est[a:b] - m[a]) / m[a]
        outside = np.flatnonzero(np.abs(err) > band_fraction)
        if outside.size == 0:
            first = 0
        elif outside[-1] == b - a - 1:
            first = None
        else:
            first = int(outside[-1]) + 1
        segments.append(EstimateSegment(
            start_s=float(time_s[a]), end_s=float(time_s[b - 1]), true_mass_kg=float(m[a]),
            converged_after_s=None if first is None else float(time_s[a + first] - time_s[a]),
            final_error_fraction=float(err[-1]),
            max_error_after_convergence_fraction=None if first is None
            else float(np.max(np.abs(err[first:])))))
    return EstimationSummary(tuple(segments), band_fraction)


@dataclass(frozen=True)
class LoopReport:
    """One controller on one model in the extended loop: its record, the estimator's
    convergence (None without one), the hard-limit ratios with the mass of every step
    (max |x1| / z_max and max k_t |x2| / (9.8 (m(t) + m_u)): both must stay below 1) and the
    largest delay applied [s]."""

    record: LoopRecord
    estimation: EstimationSummary | None
    suspension_limit_ratio: float
    tyre_load_ratio: float
    max_applied_delay_s: float

    @property
    def holds_hard_limits(self) -> bool:
        """Both hard-limit ratios below 1 (eqs. (5) and (8) with the mass of every step)."""
        return self.suspension_limit_ratio < 1.0 and self.tyre_load_ratio < 1.0

    def to_json_dict(self, *, series: bool = False) -> dict:
        """The summary; with `series` also the per-step arrays (estimate, scheduling mass,
        true mass, applied delay; nan before the first command as null)."""
        out = {"estimation": None if self.estimation is None else self.estimation.to_json_dict(),
               "suspension_limit_ratio": self.suspension_limit_ratio,
               "tyre_load_ratio": self.tyre_load_ratio,
               "holds_hard_limits": self.holds_hard_limits,
               "max_applied_delay_s": self.max_applied_delay_s}
        if series:
            r = self.record
            out["series"] = {
                "sprung_mass_kg": r.sprung_mass_kg,
                "estimate_kg": r.estimate_kg,
                "scheduling_mass_kg": r.scheduling_mass_kg,
                "applied_delay_s": [None if math.isnan(v) else float(v) for v in r.applied_delay_s]}
        return out


def _static_load_n(car: QuarterCar, sprung_mass_kg: np.ndarray) -> np.ndarray:
    """Eq. (8)'s static tyre load 9.8 (m_s + m_u) [N] at each sprung mass (any shape)."""
    return GRAVITY_M_PER_S2 * (np.asarray(sprung_mass_kg) + car.unsprung_mass_kg)


def loop_report(trajectory: Trajectory, record: LoopRecord, car: QuarterCar) -> LoopReport:
    """The LoopReport of one trajectory of the extended loop of `car` (z_max, k_t, m_u)."""
    x1, x2 = trajectory.suspension_deflection_m, trajectory.tyre_deflection_m
    load = _static_load_n(car, record.sprung_mass_kg)
    return LoopReport(
        record=record, estimation=estimation_summary(record, trajectory.time_s),
        suspension_limit_ratio=float(np.max(np.abs(x1))) / car.max_suspension_deflection_m,
        tyre_load_ratio=float(np.max(car.tyre_stiffness_n_per_m * np.abs(x2) / load)),
        max_applied_delay_s=record.max_applied_delay_s)


def _applied_command_n(trajectory: Trajectory, record: LoopRecord) -> np.ndarray:
    """The command the buffer served at each step [N] (0 before the first arrives)."""
    index = record.applied_index
    return np.where(index >= 0, trajectory.commanded_force_n[np.maximum(index, 0)], 0.0)


def loop_events(trajectory: Trajectory, record: LoopRecord, car: QuarterCar, *,
                actuator_force_limit_n: float | None) -> Events:
    """validate.analysis.events.find_events for the extended loop: saturation on the command
    the buffer applied, lift-off against the static compression of the current mass."""
    t = trajectory.time_s
    lift = trajectory.tyre_deflection_m > _static_load_n(car, record.sprung_mass_kg) \
        / car.tyre_stiffness_n_per_m
    stop = np.abs(trajectory.suspension_deflection_m) >= car.max_suspension_deflection_m
    saturated = np.zeros(t.size, dtype=bool)
    if actuator_force_limit_n is not None:
        saturated = np.abs(_applied_command_n(trajectory, record)) > actuator_force_limit_n
    return Events(intervals(lift, t), intervals(stop, t), intervals(saturated, t))


# The time-varying certificate's delay class: no bound on the delay's rate (a newer command
# overtaking an older one makes the age drop at once).
_CERTIFICATE_VARIATION = "fast"


@dataclass(frozen=True)
class TimeVaryingCertificate:
    """The fast-varying-delay certificate of one static-gains controller at a constant mass
    (module docstring): largest_age_s the largest age of an applied command over its hold
    [s]; certified_bound_s the largest tau_bar certified at this frozen mass [s] (0: none);
    gamma1 the certified L2 gain road velocity -> sprung acceleration [(m/s^2)/(m/s)] for
    tau(t) in [0, largest_age_s] (inf when not certified there)."""

    controller: str
    sprung_mass_kg: float
    largest_age_s: float
    certified_bound_s: float
    gamma1: float

    @property
    def inside(self) -> bool:
        """The largest age is within the certified bound and gamma1 is certified there."""
        return self.largest_age_s <= self.certified_bound_s and math.isfinite(self.gamma1)

    @property
    def text(self) -> str:
        """One line: 'inside the time-varying certificate ...' or 'outside ... (largest age X
        ms > certified Y ms)'."""
        age, bound = 1e3 * self.largest_age_s, 1e3 * self.certified_bound_s
        where = (f"fast-varying delay, {self.controller} at the frozen mass "
                 f"{self.sprung_mass_kg:g} kg")
        if self.inside:
            return (f"inside the time-varying certificate (largest age of an applied command "
                    f"{age:.1f} ms <= certified {bound:.1f} ms, {where}): L2 gain road velocity "
                    f"-> sprung acceleration < gamma1 = {self.gamma1:.4g}")
        return (f"outside the time-varying certificate (largest age {age:.1f} ms > certified "
                f"{bound:.1f} ms, {where})")

    def to_json_dict(self) -> dict:
        """Every field, `inside` and the line (gamma1 inf as the JSON writer's "inf")."""
        return {**vars(self), "inside": self.inside, "variation": _CERTIFICATE_VARIATION,
                "bound_is": "per frozen mass", "text": self.text}


_BOUNDS: dict[tuple, float] = {}
_GAMMAS: dict[tuple, float] = {}
_PROBLEMS: dict[tuple, Any] = {}


def _gains_key(gains, car: QuarterCar, sprung_mass_kg: float) -> tuple:
    return (gains.K.tobytes(), gains.C.tobytes(), gains.vertex_sprung_mass_kg, car,
            float(sprung_mass_kg))


def _certified_fast_bound_s(gains, car: QuarterCar, sprung_mass_kg: float) -> float:
    """The largest tau_bar [s] for which designer.varying_delay certifies `gains` at the frozen
    mass [kg] of `car` for a fast-varying delay (no GH2 condition); computed once per gains,
    car and mass (cached: a bisection of ~1 s)."""
    from designer.varying_delay import largest_certified_delay_s

    key = _gains_key(gains, car, sprung_mass_kg)
    if key not in _BOUNDS:
        # The bracket's top: the exact constant-delay margin (a constant delay is admissible),
        # at most the largest delay the suite simulates.
        loop = delayed_loop(gains, car.with_sprung_mass(sprung_mass_kg), sprung_mass_kg)
        top = min(delay_margin_s(loop.A, loop.A_d), budget.MAX_DELAY_S)
        _BOUNDS[key] = 0.0 if top <= 0 else largest_certified_delay_s(
            gains, variation=_CERTIFICATE_VARIATION, car=car, sprung_mass_kg=sprung_mass_kg,
            upper_s=top)
    return _BOUNDS[key]


def _certified_fast_gamma1(gains, car: QuarterCar, sprung_mass_kg: float, delay_bound_s: float
                           ) -> float:
    """gamma1 certified at the frozen mass for tau(t) in [0, delay_bound_s] with no rate bound
    (inf if the LMIs fail there); cached per gains, car, mass and bound."""
    from designer.varying_delay import frozen_mass_problem

    base = _gains_key(gains, car, sprung_mass_kg)
    key = (*base, round(float(delay_bound_s), 12))
    if key not in _GAMMAS:
        if base not in _PROBLEMS:  # compiled once per gains, car and mass
            _PROBLEMS[base] = frozen_mass_problem(gains, sprung_mass_kg, car=car, gamma2=None,
                                                  delay_bound_s=delay_bound_s,
                                                  variation=_CERTIFICATE_VARIATION)
        problem, K = _PROBLEMS[base]
        problem.set_delay_bound(delay_bound_s)
        _GAMMAS[key] = problem.evaluate(K).gamma1
    return _GAMMAS[key]


def largest_age_s(records: Sequence[LoopRecord]) -> float:
    """The largest age of an applied command over its hold [s]: max (k - index_k + 1) dt."""
    return max(r.max_applied_delay_s + r.timestep_s for r in records)


def time_varying_certificate(controller: Controller, car: QuarterCar, sprung_mass_kg: float,
                             age_s: float) -> TimeVaryingCertificate | None:
    """The certificate of a run of `controller` at the constant mass [kg] it is scheduled on,
    whose largest age of an applied command over its hold is age_s [s]; None for a
    controller that is not static gains (passive included: no loop to certify)."""
    gains = controller.gains
    if gains is None:
        return None
    bound = _certified_fast_bound_s(gains, car, sprung_mass_kg)
    gamma1 = (_certified_fast_gamma1(gains, car, sprung_mass_kg, age_s) if age_s <= bound
              else math.inf)
    return TimeVaryingCertificate(controller.name, float(sprung_mass_kg), float(age_s),
                                  float(bound), float(gamma1))


@dataclass(frozen=True)
class FrozenTimeCheck:
    """Loop (14) of the true car at true_sprung_mass_kg with the controller scheduled on
    scheduling_mass_kg, frozen: delay_margin_s (inf: stable for every delay, 0: unstable
    without delay), the largest delay the run applied [s], the spectral abscissa there [1/s];
    stable: the margin exceeds every delay applied (frozen-time stability on [0, max]);
    certificate: the time-varying-delay certificate of the pair when the run's mass is constant
    and the gains are scheduled on it (static gains only), else None."""

    true_sprung_mass_kg: float
    scheduling_mass_kg: float
    delay_margin_s: float
    max_applied_delay_s: float
    spectral_abscissa_per_s: float
    certificate: TimeVaryingCertificate | None = None

    @property
    def stable(self) -> bool:
        """The frozen loop is stable for every constant delay in [0, max_applied_delay_s]."""
        return self.delay_margin_s > self.max_applied_delay_s

    def to_json_dict(self) -> dict:
        """Every field and `stable`; an unbounded margin as inf (the JSON writer's "inf")."""
        out = {**vars(self), "stable": self.stable}
        if self.certificate is not None:
            out["certificate"] = self.certificate.to_json_dict()
        return out


def _visited_pairs(records: Sequence[LoopRecord], scheduling_mass_kg: float | None, step_kg: float
                   ) -> set[tuple[float, float]]:
    """Distinct (true, scheduling) masses [kg] the records visit, both rounded to step_kg but
    for the first and last true mass and the extremes of the scheduling mass, kept exact."""
    pairs: set[tuple[float, float]] = set()
    rnd = lambda v: np.round(np.asarray(v) / step_kg) * step_kg  # noqa: E731
    for r in records:
        truth = r.sprung_mass_kg
        sched = (np.full(truth.shape, scheduling_mass_kg) if r.scheduling_mass_kg is None
                 else r.scheduling_mass_kg)
        ok = np.isfinite(sched)
        truth, sched = truth[ok], sched[ok]
        if truth.size == 0:
            continue
        pairs.update(zip(rnd(truth).tolist(), rnd(sched).tolist(), strict=True))
        for m in {float(truth[0]), float(truth[-1])}:
            s = sched[truth == m]
            pairs.update({(m, float(s.min())), (m, float(s.max()))})
    return pairs


def frozen_time_checks(controller: Controller, car: QuarterCar, records: Sequence[LoopRecord], *,
                       scheduling_mass_kg: float | None = None) -> tuple[FrozenTimeCheck, ...]:
    """One FrozenTimeCheck per distinct (true mass, scheduling mass) the records visit (rounded
    to _FROZEN_TIME_MASS_STEP_KG, doubled until at most _FROZEN_TIME_MAX_CHECKS remain; the
    extremes of the scheduling mass are checked exactly), at the largest delay applied;
    records without an estimate were scheduled on `scheduling_mass_kg`. () for a controller
    without a continuous-time loop (discrete or Python)."""
    spec = controller.spec
    if delayed_loop(spec, car, car.sprung_mass_kg) is None or not records:
        return ()
    max_delay = max(r.max_applied_delay_s for r in records)
    step = _FROZEN_TIME_MASS_STEP_KG
    pairs = _visited_pairs(records, scheduling_mass_kg, step)
    while len(pairs) > _FROZEN_TIME_MAX_CHECKS:
        step *= 2.0
        pairs = _visited_pairs(records, scheduling_mass_kg, step)
    checks = tuple(_check(spec, car, m, s, max_delay) for m, s in sorted(pairs))
    # The certificate covers a constant mass with the gains scheduled on it: one pair (m, m).
    constant = (len(checks) == 1 and scheduling_mass_kg is not None
                and checks[0].true_sprung_mass_kg == scheduling_mass_kg
                and all(r.scheduling_mass_kg is None for r in records))
    if constant:
        cert = time_varying_certificate(controller, car, scheduling_mass_kg,
                                        largest_age_s(records))
        checks = (replace(checks[0], certificate=cert),)
    return checks


def frozen_time_checks_at(controller: Controller, car: QuarterCar, *, scheduling_mass_kg: float,
                          records: Sequence[LoopRecord]) -> tuple[FrozenTimeCheck, ...]:
    """The checks of runs scheduled on one constant mass [kg]: one per true mass the records
    visit (load events; rounded as in `frozen_time_checks`), at the largest delay applied."""
    return frozen_time_checks(controller, car, records, scheduling_mass_kg=scheduling_mass_kg)


def _check(spec, car: QuarterCar, true_mass_kg: float, scheduling_mass_kg: float,
           max_delay_s: float) -> FrozenTimeCheck:
    loop = delayed_loop(spec, car.with_sprung_mass(true_mass_kg), scheduling_mass_kg)
    return FrozenTimeCheck(true_mass_kg, scheduling_mass_kg, delay_margin_s(loop.A, loop.A_d),
                           max_delay_s, spectral_abscissa(loop.A, loop.A_d, max_delay_s))


def known_mass_references(scenario, *, mass_kg: float, n_steps: int) -> tuple[tuple[str, Any], ...]:
    """(label, scenario) of the references of a run with an estimator (a bump or random-road
    scenario): the same run, delay profile and load events with the mass known, its active
    controllers only ("true mass known": K(alpha) on the true mass, switched when a load event
    changes it, replayed over n_steps from mass_kg); with load events also "schedule left at
    M kg" (no estimator). () without an estimator or without an active controller."""
    active = tuple(c for c in scenario.controllers if not c.is_passive)
    ext = scenario.extensions
    if ext.mass_estimator is None or not active:
        return ()
    stale = replace(scenario, controllers=active,
                    extensions=replace(ext, mass_estimator=None))
    if not ext.load_events:
        return (("true mass known", stale),)
    known = replace(stale, extensions=replace(ext, mass_estimator=KnownMass.of(
        ext.load_events, mass_kg, n_steps=n_steps, timestep_s=scenario.timestep_s,
        fallback_range=ext.mass_estimator.fallback_range)))
    return (("true mass known", known), (f"schedule left at {mass_kg:g} kg", stale))
