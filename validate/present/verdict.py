"""The verdict of each `validate` result, per controller (suite.verdict words and judges it):
the worst ratio of each hard limit over both models, the stability found, the worst relative
MuJoCo-linear difference. One function per result kind; `verdicts` picks it.

Hard limits are eq. (5), |x1| < z_max ("suspension travel"), and eq. (8), the dynamic tyre
load below the static load ("tyre load"), over both models; with a load event, with the mass
of every step (the LoopReports). Stability is exact (designer.exact: the delay margin of the
frozen loop at the run's true and scheduled mass exceeds the delay) where the controller is a
continuous linear one, the frozen-time check of the extended loop where it ran, else only the
simulation staying finite ("finite"). MuJoCo and the linear model are compared only without
the MuJoCo-only effects (with them they differ by design): the worst |MuJoCo/linear - 1| of
the bump's peaks, of the random roads' mean RMS (of every corner for a whole car, to its own
tolerance: suite.verdict).

The controllers under test are gated (--strict): every active one, or the passive suspension
when it runs alone (a passive one beside them is their reference).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import replace

import numpy as np

from suite.verdict import WHOLE_CAR_AGREEMENT_TOLERANCE, Verdict
from validate.analysis.paper_tables import QUANTITIES

_SUSPENSION, _TYRE = "suspension travel", "tyre load"


def _gated(controllers) -> set[str]:
    active = {c.name for c in controllers if not c.is_passive}
    return active or {c.name for c in controllers}


def _worst(values: Iterable[float]) -> float:
    """The largest value; nan (a diverged road) counts as broken (inf)."""
    values = [math.inf if math.isnan(v) else float(v) for v in values]
    return max(values) if values else math.nan


def _limits(metrics: Iterable) -> dict[str, float]:
    """The worst ratio to each hard limit over `metrics` (a model's bump metrics or a
    LoopReport: each has a suspension_limit_ratio and a tyre_load_ratio)."""
    metrics = list(metrics)
    return {_SUSPENSION: _worst(m.suspension_limit_ratio for m in metrics),
            _TYRE: _worst(m.tyre_load_ratio for m in metrics)}


def _relative(a: float, b: float) -> float:
    """|a / b - 1|, 0 when both are 0."""
    if b == 0:
        return 0.0 if a == 0 else math.inf
    return abs(a / b - 1.0)


def _exact_stability(controller, car, *, scheduling_mass_kg: float, delay_s: float
                     ) -> tuple[bool | None, str]:
    """(stable for every constant delay up to delay_s, the words when not) of the loop of `car`
    with the controller scheduled on scheduling_mass_kg; (None, "") where exact analysis does
    not apply (a discrete or Python controller)."""
    from designer.controllers import delayed_loop
    from designer.exact import delay_margin_s

    loop = delayed_loop(controller.spec, car, scheduling_mass_kg)
    if loop is None:
        return None, ""
    margin = delay_margin_s(loop.A, loop.A_d)
    if margin > delay_s:
        return True, ""
    if margin == 0.0:
        return False, "unstable without delay"
    return False, f"unstable (delay margin {margin * 1e3:.1f} ms <= {delay_s * 1e3:g} ms)"


def _frozen(checks) -> tuple[bool | None, str]:
    if not checks:
        return None, ""
    worst = min(checks, key=lambda c: c.delay_margin_s)
    if all(c.stable for c in checks):
        return True, ""
    return False, (f"unstable frozen-time (delay margin {worst.delay_margin_s * 1e3:.1f} ms <= "
                   f"{worst.max_applied_delay_s * 1e3:.1f} ms)")


def _bump_verdicts(result) -> list[Verdict]:
    """A quarter car's bump (validate.scenarios.bump.BumpResult)."""
    s = result.scenario
    gated = _gated(s.controllers)
    out = []
    for o in result.outcomes:
        name = o.controller.name
        if o.diverged:
            out.append(Verdict(name, diverged=o.diverged, gated=name in gated))
            continue
        c = o.comparison
        reports = [r for r in (o.loop_linear, o.loop_mujoco) if r is not None]
        limits = _limits(reports or [c.linear, c.mujoco])
        if reports:
            stable, why = _frozen(o.frozen_time) if not o.controller.is_passive else (None, "")
        else:
            stable, why = _exact_stability(o.controller, s.car, delay_s=s.delay_s,
                                           scheduling_mass_kg=s.scheduling_mass_kg)
        agreement = None if s.effects.any else _worst(
            abs(c.peak_relative_difference[q]) for q in QUANTITIES)
        out.append(Verdict(name, limits, stable, why or "unstable", agreement,
                           gated=name in gated))
    return out


def _random_verdicts(result) -> list[Verdict]:
    """A quarter car's random roads (validate.scenarios.random.RandomResult): the hard limits
    over every road's whole record, the agreement of the mean RMS, per controller over its
    masses and delays."""
    s = result.scenario
    gated = _gated(s.controllers)
    out = []
    for controller in s.controllers:
        name = controller.name
        cases = [c for c in result.cases if c.controller == name]
        diverged = next((d for c in cases for d in c.diverged if d), None)
        if diverged:
            out.append(Verdict(name, diverged=diverged, gated=name in gated))
            continue
        loops = [r for c in cases for r in c.loop if r is not None]
        if loops:
            limits = _limits(loops)
        else:
            limits = {_SUSPENSION: _worst(v for c in cases for v in c.peak_suspension_limit_ratio),
                      _TYRE: _worst(v for c in cases for v in c.peak_tyre_load_ratio)}
        if loops:
            stable, why = _frozen([f for c in cases for f in c.frozen_time]) \
                if not controller.is_passive else (None, "")
        else:
            found = [_exact_stability(controller, s.car.with_sprung_mass(c.sprung_mass_kg),
                                      scheduling_mass_kg=s.estimated_mass_kg or c.sprung_mass_kg,
                                      delay_s=c.delay_s) for c in cases if c.model == "linear"]
            stable = None if any(f[0] is None for f in found) else all(f[0] for f in found)
            why = next((w for ok, w in found if ok is False), "")
        agreement = None
        if not s.effects.any:
            pairs = [(c, result.case(name, sprung_mass_kg=c.sprung_mass_kg, delay_s=c.delay_s,
                                     model="linear")) for c in cases if c.model == "mujoco"]
            agreement = _worst(_relative(mj.mean_rms[q], lin.mean_rms[q])
                               for mj, lin in pairs for q in mj.mean_rms)
        out.append(Verdict(name, limits, stable, why or "unstable", agreement,
                           gated=name in gated))
    return out


def _whole_car_bump_verdicts(result) -> list[Verdict]:
    """A half or full car's bump (validate.scenarios.whole_car.WholeCarBumpResult): the limits
    of every corner, the agreement of every corner's peaks."""
    s = result.scenario
    gated = _gated(s.controllers)
    out = []
    for o in result.outcomes:
        name = o.controller.name
        if o.diverged:
            out.append(Verdict(name, diverged=o.diverged, gated=name in gated))
            continue
        limits = _limits(m for c in o.corners for m in (c.linear, c.mujoco))
        agreement = None if s.effects.any else _worst(
            abs(c.peak_relative_difference[q]) for c in o.corners for q in QUANTITIES)
        out.append(Verdict(name, limits, None, agreement=agreement, gated=name in gated,
                           tolerance=WHOLE_CAR_AGREEMENT_TOLERANCE))
    return out


def _whole_car_random_verdicts(result) -> list[Verdict]:
    """A half or full car's random roads (WholeCarRandomResult): every corner's peaks over the
    RMS window against its own quarter car's limits, the agreement of every corner's RMS."""
    s = result.scenario
    loaded = s.car.loaded(s.load_case)
    gated = _gated(s.controllers)
    out = []
    for controller in s.controllers:
        name = controller.name
        cases = {m: result.case(name, m) for m in ("linear", "mujoco")}
        diverged = next((d for c in cases.values() for d in c.diverged if d), None)
        if diverged:
            out.append(Verdict(name, diverged=diverged, gated=name in gated))
            continue
        suspension, tyre = [], []
        for case in cases.values():
            for corner in case.corners:
                qc = loaded.corner_quarter_car(corner.corner)
                suspension += list(corner.peaks["suspension_deflection_m"]
                                   / qc.max_suspension_deflection_m)
                tyre += list(qc.tyre_stiffness_n_per_m * corner.peaks["tyre_deflection_m"]
                             / qc.static_tyre_load_n)
        agreement = None if s.effects.any else _worst(
            _relative(mj.mean_rms[q], lin.mean_rms[q])
            for mj, lin in zip(cases["mujoco"].corners, cases["linear"].corners, strict=True)
            for q in mj.mean_rms)
        out.append(Verdict(name, {_SUSPENSION: _worst(suspension), _TYRE: _worst(tyre)}, None,
                           agreement=agreement, gated=name in gated,
                           tolerance=WHOLE_CAR_AGREEMENT_TOLERANCE))
    return out


def _compare_verdicts(result) -> list[Verdict]:
    """`validate compare` (CompareResult): per controller over every mass and delay up to the
    bound, the bump's limits on both models, exact stability up to the bound over the mass
    range, the agreement of the bump's peaks and the roads' RMS ratios, and its certificate
    (a static controller that is not certified breaks)."""
    cfg = result.config
    out = []
    for s in result.standings:
        cells = s.within_bound
        diverged = next((c.diverged for c in cells if c.diverged), None)
        if diverged:
            out.append(Verdict(s.name, diverged=diverged))
            continue
        limits = _limits(c.bump[m] for c in cells for m in ("linear", "mujoco"))
        margin = s.delay_margin_s
        why = ("unstable without delay" if margin == 0.0 else
               f"unstable from {margin * 1e3:.1f} ms" if margin is not None else "unstable")
        agreement = None
        if not cfg.effects.any:
            agreement = _worst([*(_relative(c.bump["mujoco"].peaks[q], c.bump["linear"].peaks[q])
                                  for c in cells for q in QUANTITIES),
                                *(_relative(c.rms_ratio["mujoco"], c.rms_ratio["linear"])
                                  for c in cells)])
        certified = None if s.gamma1 is None else bool(np.isfinite(s.gamma1))
        out.append(Verdict(s.name, limits, s.stable_to_bound, why, agreement,
                           certified=certified))
    return out


def _merged(found: Iterable[Verdict]) -> list[Verdict]:
    """One verdict per controller of several runs (in first-seen order): the worst of each
    limit and agreement, unstable if any run is, stable if every run is, the first
    divergence."""
    by_name: dict[str, list[Verdict]] = {}
    for v in found:
        by_name.setdefault(v.controller, []).append(v)
    out = []
    for name, vs in by_name.items():
        limits: dict[str, float] = {}
        for v in vs:
            for key, ratio in v.limits.items():
                limits[key] = _worst([limits.get(key, -math.inf), ratio])
        stables = [v.stable for v in vs if not v.diverged]
        stable = False if False in stables else (None if None in stables or not stables
                                                 else True)
        agreements = [v.agreement for v in vs if v.agreement is not None]
        out.append(Verdict(
            name, limits, stable, next((v.instability for v in vs if v.stable is False),
                                       "unstable"),
            _worst(agreements) if agreements else None,
            next((v.diverged for v in vs if v.diverged), None),
            gated=any(v.gated for v in vs), tolerance=min(v.tolerance for v in vs)))
    return out


def _report_verdicts(result) -> list[Verdict]:
    """`validate report` (ReportResult): every bump and the random roads of each controller
    merged, and the LMI certificate of its gains where the report computed one."""
    found = [v for b in result.bumps.values() for v in _bump_verdicts(b)]
    out = _merged([*found, *_random_verdicts(result.random)])
    gains = {c.name: c.spec_name for c in result.config.chosen}
    for i, v in enumerate(out):
        cert = result.certificates.get(gains.get(v.controller, v.controller))
        if cert and cert.get("available", True) and "certified" in cert:
            out[i] = replace(v, certified=bool(cert["certified"]))
    return out


def _envelope_verdicts(result) -> list[Verdict]:
    """`validate envelope` (EnvelopeResult): per controller the bump height its gamma2
    guarantees against the height where the linear model first breaks a hard limit (the
    guarantee holds below 1), and its LMI certificate."""
    names = [c.name for c in result.controllers] or list(
        dict.fromkeys(p.controller for p in result.points))
    gated = _gated(result.controllers) if result.controllers else set(names)
    out = []
    for name in names:
        ratios = [p.guaranteed_height_m / p.first_limit_height_m for p in result.points
                  if p.controller == name and p.guaranteed_height_m]
        limits = {"guaranteed bump height": _worst(ratios)} if ratios else {}
        out.append(Verdict(name, limits, certified=result.certified.get(name),
                           gated=name in gated))
    return out


def _jitter_verdicts(result) -> list[Verdict]:
    """`validate jitter` (JitterResult): per design, over the points inside its time-varying
    certificate (the sweep runs each series on to its first failure, beyond what is promised;
    all points for a design with no certificate), the bump's and the roads' hard limits on
    both models and the stability found (no divergence, a decaying bump response)."""
    out = []
    for design in result.sweep.designs:
        points = [p for p in result.points if p.design == design]
        inside = [p for p in points if p.certificate is not None and p.certificate.inside]
        judged = inside or [p for p in points if p.certificate is None]
        models = [m for p in judged for m in p.models.values()]
        diverged = next((m.diverged for m in models if m.diverged), None)
        if diverged:
            out.append(Verdict(design, diverged=diverged))
            continue
        limits = {_SUSPENSION: _worst(max(m.bump_suspension_limit_ratio,
                                          m.random_suspension_limit_ratio) for m in models),
                  _TYRE: _worst(max(m.bump_tyre_load_ratio, m.random_tyre_load_ratio)
                                for m in models)}
        stable = all(m.stable for m in models) if models else None
        out.append(Verdict(design, limits if models else {}, stable,
                           "unstable (a bump response that does not decay)"))
    return out


def verdicts(result) -> list[Verdict]:
    """The verdicts of any result a `validate` command prints."""
    from validate.scenarios.bump import BumpResult
    from validate.scenarios.compare import CompareResult
    from validate.scenarios.envelope import EnvelopeResult
    from validate.scenarios.jitter import JitterResult
    from validate.scenarios.random import RandomResult
    from validate.scenarios.report import ReportResult
    from validate.scenarios.whole_car import WholeCarBumpResult, WholeCarRandomResult

    for kind, judge in ((BumpResult, _bump_verdicts), (RandomResult, _random_verdicts),
                        (WholeCarBumpResult, _whole_car_bump_verdicts),
                        (WholeCarRandomResult, _whole_car_random_verdicts),
                        (CompareResult, _compare_verdicts), (ReportResult, _report_verdicts),
                        (EnvelopeResult, _envelope_verdicts), (JitterResult, _jitter_verdicts)):
        if isinstance(result, kind):
            return judge(result)
    raise TypeError(f"no verdict for a {type(result).__name__}")
