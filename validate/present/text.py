"""Terminal tables: what `validate bump`, `validate random`, `validate report`,
`validate envelope` and `validate compare` print. Pure functions of computed results (no I/O)."""

from __future__ import annotations

import math

from validate.analysis.comfort import CREST_FACTOR_LIMIT, MTVV_RATIO_LIMIT, VDV_RATIO_LIMIT
from validate.analysis.events import Events
from validate.analysis.metrics import PAPER_RELATIVE_TOLERANCE, Metrics, ModelComparison
from validate.analysis.paper_tables import QUANTITIES
from validate.present.formats import event_names, extension_descriptions, relative, wrap
from validate.scenarios.bump import BumpResult
from validate.scenarios.compare import CompareResult
from validate.scenarios.envelope import EnvelopeResult
from validate.scenarios.random import RandomResult
from validate.scenarios.report import ReportResult

_ROW_LABELS = {
    "sprung_accel_m_per_s2": "peak accel [m/s^2]",
    "suspension_deflection_m": "peak |x1| [m]",
    "tyre_deflection_m": "peak |x2| [m]",
    "actuator_force_n": "peak |u| [N]",
}


def _agreement(x: float | None) -> str:
    """A MuJoCo-linear relative difference, always in e-notation ('+2.8e-06', '0', '-'): a
    column of them reads as one (relative() switches to percent above 5e-6)."""
    if x is None or not math.isfinite(x):
        return "-"
    return "0" if x == 0.0 else f"{x:+.1e}"


def heading(controller) -> str:
    """'== state (paper-state-feedback)'; the gains' name only when it says more."""
    name, gains = controller.name, controller.spec_name
    return f"== {name}" if gains == name else f"== {name} ({gains})"


def outcome_heading(o) -> list[str]:
    """A bump-like outcome's first lines: a blank line, its heading, its note, and the
    divergence on one line when it diverged (nothing else of it is printed then)."""
    lines = ["", heading(o.controller)]
    if o.controller.note:
        lines += wrap(f"note: {o.controller.note}")
    if o.diverged:
        lines.append(f"DIVERGED: {o.diverged}")
    return lines


def _fmt(value: float | None, quantity: str) -> str:
    if value is None:
        return "-"
    return f"{value:.2f}" if quantity == "actuator_force_n" else f"{value:.5f}"


def _comparison_rows(c: ModelComparison) -> list[str]:
    """Peaks of both models beside the paper: 99 columns at most."""
    header = (f"{'':18s}{'paper':>8s}{'linear':>10s}{'MuJoCo':>10s}{'MJ/lin-1':>10s}"
              f"{'lin/paper-1':>12s}{'MJ/paper-1':>11s}{'max|MJ-lin|':>12s}")
    rows = [header]
    lin_ok, mj_ok = c.paper_agreement("linear"), c.paper_agreement("mujoco")
    for q in QUANTITIES:
        p = (c.paper or {}).get(q)
        lin, mj = c.linear.peaks[q], c.mujoco.peaks[q]
        if c.controller == "passive" and q == "actuator_force_n":
            continue
        lin_vs_p = mj_vs_p = None
        marks = ""
        if p is not None:
            lin_vs_p, mj_vs_p = (lin - p.value) / p.value, (mj - p.value) / p.value
            marks = "" if lin_ok[q] and mj_ok[q] else " DIFFERS"
        rows.append(f"{_ROW_LABELS[q]:18s}{p.text if p else '-':>8s}{_fmt(lin, q):>10s}"
                    f"{_fmt(mj, q):>10s}{_agreement(c.peak_relative_difference[q]):>10s}"
                    f"{relative(lin_vs_p):>12s}{relative(mj_vs_p):>11s}"
                    f"{c.max_abs_difference[q]:>12.2e}{marks}")
    return rows


def _comfort_rows(lin: Metrics, mj: Metrics) -> list[str]:
    """ISO 2631-1 (Wk) rows beside the paper's RMS: a_w, VDV, MTVV, and the reaction."""
    rows = []
    for label, attr in (("ISO a_w Wk [m/s^2]", "a_w_m_per_s2"), ("VDV [m/s^1.75]", "vdv_m_per_s1_75"),
                        ("MTVV [m/s^2]", "mtvv_m_per_s2")):
        rows.append(f"{label:18s}{'':8s}{getattr(lin.comfort, attr):10.5f}"
                    f"{getattr(mj.comfort, attr):10.5f}")
    c = mj.comfort
    exceeded = [f"{name} {value:.2f} > {limit:g}" for name, value, limit, over in (
        ("crest factor", c.crest_factor, CREST_FACTOR_LIMIT, c.crest_factor_exceeds_limit),
        ("MTVV/a_w", c.mtvv_ratio, MTVV_RATIO_LIMIT, c.mtvv_ratio_exceeds_limit),
        ("VDV/(a_w T^1/4)", c.vdv_ratio, VDV_RATIO_LIMIT, c.vdv_ratio_exceeds_limit)) if over]
    method = ("" if not exceeded else
              f"; {', '.join(exceeded)}: a shock, judge by MTVV and VDV (ISO 2631-1 6.3)")
    rows += wrap(f"comfort (ISO 2631-1 Annex C, a_w MuJoCo): {' / '.join(c.comfort_reactions)}"
                 f"{method}")
    return rows


def _limits_line(lin: Metrics, mj: Metrics) -> str:
    verdict = "hold" if lin.holds_hard_limits and mj.holds_hard_limits else "BROKEN"
    return (f"hard limits {verdict}: |x1|/z_max {lin.suspension_limit_ratio:.3f} linear, "
            f"{mj.suspension_limit_ratio:.3f} MuJoCo; tyre load/static "
            f"{lin.tyre_load_ratio:.3f} linear, {mj.tyre_load_ratio:.3f} MuJoCo")


def _events_text(events: Events, model: str, effects) -> str:
    """The events of one model, each named for the physics that ran (formats.event_names):
    no bump-stop contact on a run without --bump-stops."""
    names = event_names(model, effects)

    def one(name: str, found: tuple) -> str:
        if not found:
            return f"{name}: none"
        spans = ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in found[:4])
        more = f" (+{len(found) - 4} more)" if len(found) > 4 else ""
        return f"{name}: {len(found)} ({spans}{more})"
    return "; ".join((one(names["lift_off"], events.lift_off),
                      one(names["bump_stop"], events.bump_stop),
                      one(names["saturation"], events.saturation)))


def event_lines(o, effects) -> list[str]:
    """An outcome's events on MuJoCo, and on the linear model where it has any or effects ran
    (where its physics stops holding)."""
    lines = wrap(f"events, MuJoCo: {_events_text(o.events_mujoco, 'mujoco', effects)}")
    if effects.any or not o.events_linear.none:
        lines += wrap(f"events, linear model (where its physics stops holding): "
                      f"{_events_text(o.events_linear, 'linear', effects)}")
    return lines


def _delay_text(s) -> str:
    """The delay of a scenario's first line: 'tau = 50 ms, ' or nothing (a profile has a line
    of its own)."""
    if s.extensions.delay_profile is None or s.extensions.delay_profile.is_constant:
        return f"tau = {s.delay_s * 1e3:g} ms, "
    return ""


def _extension_lines(s) -> list[str]:
    """What a scenario runs beyond the paper's loop (validate.sim.loop), and the label
    'outside the certificate: <reason>' whenever the scenario has one; [] for the paper's."""
    note = (f"the actuator applies the newest command that has arrived; the run is named by "
            f"{_naming_delay_ms(s)} ms")
    lines = [line for d in extension_descriptions(s.extensions, delay_profile_note=note,
                                                  constant_profile=False) for line in wrap(d)]
    if s.outside_certificate:
        lines += wrap(f"outside the certificate: {s.outside_certificate}")
    return lines


def _naming_delay_ms(s) -> str:
    """The delay that names a scenario [ms] (a bump's delay_s, a random run's first delay)."""
    delay_s = s.delay_s if hasattr(s, "delay_s") else s.delays_s[0]
    return f"{delay_s * 1e3:g}"


def _ms(value_s: float) -> str:
    return "inf" if math.isinf(value_s) else f"{value_s * 1e3:.1f}"


def _seconds(value_s: float | None) -> str:
    return "never" if value_s is None else f"{value_s:.3f} s"


def estimation_text(reports: dict) -> str | None:
    """The estimator's convergence on each model ({model: LoopReport}), or None without one:
    the time to within the band of the first mass, the final error, and after the last load
    change its own convergence."""
    summaries = {m: r.estimation for m, r in reports.items() if r is not None}
    if not summaries or any(e is None for e in summaries.values()):
        return None
    first = next(iter(summaries.values()))
    band = f"{100 * first.band_fraction:g} %"
    parts = [f"{_seconds(e.convergence_time_s)} {m}" for m, e in summaries.items()]
    text = (f"estimate: time to stay within {band} of {first.segments[0].true_mass_kg:g} kg "
            f"{', '.join(parts)}; final error "
            + ", ".join(f"{relative(e.final_error_fraction)} {m}" for m, e in summaries.items()))
    if len(first.segments) > 1:
        last = first.segments[-1]
        after = ", ".join(f"{_seconds(e.segments[-1].converged_after_s)} {m}"
                          for m, e in summaries.items())
        text += (f"; after the last load change ({last.true_mass_kg:g} kg from "
                 f"{last.start_s:g} s): {after}")
    return text


def frozen_time_text(checks) -> str | None:
    """The frozen-time exact stability verdict of K(alpha(m_hat)) on the true plant: stable or
    not, and the worst delay margin against the largest delay applied; None without checks."""
    if not checks:
        return None
    worst = min(checks, key=lambda c: c.delay_margin_s)
    stable = all(c.stable for c in checks)
    pairs = f"{len(checks)} (true, scheduled) mass pair{'s' if len(checks) > 1 else ''}"
    return (f"frozen-time check of K(alpha) on the true plant at the {pairs} visited: "
            f"{'stable' if stable else 'UNSTABLE'}; worst delay margin "
            f"{_ms(worst.delay_margin_s)} ms (scheduled {worst.scheduling_mass_kg:g} kg, true "
            f"{worst.true_sprung_mass_kg:g} kg) {'>' if worst.stable else '<='} max applied delay "
            f"{_ms(worst.max_applied_delay_s)} ms (necessary for stability, not sufficient)")


def _loop_lines(o, s) -> list[str]:
    """An extended-loop outcome: the delay applied, the estimate, the mass-aware hard limits,
    the frozen-time check (the paper's hard-limit line is replaced: same numbers at a constant
    mass)."""
    lin, mj = o.loop_linear, o.loop_mujoco
    lines = []
    if (s.extensions.delay_profile is not None and not s.extensions.delay_profile.is_constant
            and not o.controller.is_passive):
        lines.append(f"applied delay: max {_ms(lin.max_applied_delay_s)} ms linear, "
                     f"{_ms(mj.max_applied_delay_s)} ms MuJoCo")
    estimate = estimation_text({"linear": lin, "MuJoCo": mj})
    if estimate:
        lines += wrap(estimate)
    holds = lin.holds_hard_limits and mj.holds_hard_limits
    lines += wrap(f"hard limits {'hold' if holds else 'BROKEN'} (with the mass of every step): "
                  f"|x1|/z_max {lin.suspension_limit_ratio:.3f} linear, "
                  f"{mj.suspension_limit_ratio:.3f} MuJoCo; tyre load/static "
                  f"{lin.tyre_load_ratio:.3f} linear, {mj.tyre_load_ratio:.3f} MuJoCo")
    frozen = frozen_time_text(o.frozen_time)
    if frozen:
        lines += wrap(frozen)
    certificate = next((c.certificate for c in o.frozen_time if c.certificate), None)
    if certificate is not None:
        lines += wrap(certificate.text)
    return lines


REFERENCE_LABELS = {"sprung_accel_m_per_s2": "accel", "suspension_deflection_m": "|x1|",
                    "tyre_deflection_m": "|x2|", "actuator_force_n": "|u|",
                    "rms_sprung_accel_m_per_s2": "rms accel"}


def _against_references(mj, lin, labels: dict[str, str], *, lead: str = "",
                        indent: str = "") -> list[str]:
    """One line per mass reference: each quantity of `labels` relative to the reference, on
    MuJoCo / linear (mj, lin: the results' relative_to_references)."""
    lin = dict(lin)
    lines = []
    for label, change in mj:
        cells = ", ".join(f"{name} {relative(change[q])} / {relative(lin[label][q])}"
                          for q, name in labels.items() if q in change)
        lines += wrap(f"{lead}against the {label} (MuJoCo / linear): {cells}", indent=indent)
    return lines


def _reference_lines(result: BumpResult, controller: str) -> list[str]:
    """This run's peaks and RMS against the same bump with the mass known (MuJoCo / linear)."""
    labels = {q: name for q, name in REFERENCE_LABELS.items()
              if not (q == "actuator_force_n" and controller == "passive")}
    return _against_references(result.relative_to_references(controller, "mujoco"),
                               result.relative_to_references(controller, "linear"), labels)


def bump_table(result: BumpResult) -> str:
    """What `validate bump` prints: per controller the peaks of both models beside the paper."""
    s = result.scenario
    lines = wrap(f"Vehicle {s.vehicle_name}: m_s = {s.car.sprung_mass_kg:g} kg, c_t = "
                 f"{s.car.tyre_damping_n_s_per_m:g} N s/m | {_delay_text(s)}"
                 f"dt = {s.timestep_s:g} s")
    lines.append(f"Bump a = {s.bump.height_m:g} m, l = {s.bump.length_m:g} m, "
                 f"v0 = {s.bump.speed_m_per_s * 3.6:g} km/h | MuJoCo effects: {s.effects.describe()}")
    if s.estimated_mass_kg is not None:
        lines.append(f"controllers schedule on an estimated m_s = {s.estimated_mass_kg:g} kg "
                     f"({100 * (s.estimated_mass_kg / s.car.sprung_mass_kg - 1):+.1f} % error)")
    lines += _extension_lines(s)
    if not s.is_paper_case:
        lines.append("(outside the paper's Tables 2/4 setting: no paper values to compare)"
                     if s.outside_certificate else
                     "(not the paper's bump and car: no paper values to compare)")
    for o in result.outcomes:
        lines += outcome_heading(o)
        if o.diverged:
            continue
        c = o.comparison
        lines += _comparison_rows(c)
        lines.append(f"{'rms accel [m/s^2]':18s}{'':8s}"
                     f"{c.linear.rms['sprung_accel_m_per_s2']:10.5f}"
                     f"{c.mujoco.rms['sprung_accel_m_per_s2']:10.5f}")
        lines += _comfort_rows(c.linear, c.mujoco)
        if o.loop_linear is not None and o.loop_mujoco is not None:
            lines += _loop_lines(o, s)
        else:
            lines.append(_limits_line(c.linear, c.mujoco))
        if result.mass_references and not o.controller.is_passive:
            lines += _reference_lines(result, o.controller.name)
        lines += event_lines(o, s.effects)
        if c.paper:
            agree = all(c.paper_agreement("linear").values()) and all(c.paper_agreement("mujoco").values())
            lines += wrap(f"paper ({next(p.source for p in c.paper.values() if p)}): "
                          f"{'both models agree' if agree else 'DISAGREES'} within "
                          f"{PAPER_RELATIVE_TOLERANCE:.0%} or the printed rounding")
    return "\n".join(lines)


def random_table(result: RandomResult) -> str:
    """What `validate random` prints: the mean RMS of both models and the ratio to passive."""
    s = result.scenario
    delay = (f"tau = {s.delays_s[0] * 1e3:g} ms, " if s.extensions.delay_profile is None
             or s.extensions.delay_profile.is_constant else "")
    lines = wrap(f"Vehicle {s.vehicle_name}: m_s = {s.sprung_masses_kg[0]:g} kg | {delay}"
                 f"dt = {s.timestep_s:g} s")
    lines += [f"Random road class {s.road_class}, v0 = {s.speed_m_per_s * 3.6:g} km/h, "
              f"{s.n_roads} roads (seed {s.seed})",
              f"RMS over one road period ({s.window_s:g} s) after a lead-in; MuJoCo effects: "
              f"{s.effects.describe()}"]
    if s.estimated_mass_kg is not None:
        lines.append(f"controllers schedule on an estimated m_s = {s.estimated_mass_kg:g} kg")
    lines += _extension_lines(s)
    comfort = any(c.a_w_m_per_s2 is not None for c in result.cases)
    w = max(len("controller"), *(len(c.name) for c in s.controllers)) + 2
    lines.append(f"RMS over the window, mean of {s.n_roads} road{'s' if s.n_roads > 1 else ''}"
                 f" (MJ/lin-1: of the accel):")
    lines.append(f"{'':{w}s}{'':7s}{'accel':>10s}{'x1':>10s}{'x2':>10s}{'tyre load':>11s}"
                 f"{'ratio accel':>12s}{'MJ/lin-1':>10s}{'a_w Wk' if comfort else '':>10s}".rstrip())
    lines.append(f"{'controller':{w}s}{'model':7s}{'[m/s^2]':>10s}{'[m]':>10s}{'[m]':>10s}"
                 f"{'/static':>11s}{'/passive':>12s}{'':10s}{'[m/s^2]' if comfort else '':>10s}"
                 .rstrip())
    event_lines = []
    for c in s.controllers:
        for model in ("mujoco", "linear"):
            for case in (x for x in result.cases if x.controller == c.name and x.model == model):
                m = case.mean_rms
                if case.any_diverged:
                    lines.append(f"{c.name:{w}s}{model:7s}DIVERGED: "
                                 f"{next(d for d in case.diverged if d)}")
                    continue
                ratio = ("" if c.is_passive else
                         f"{result.ratio_to_passive(c.name, sprung_mass_kg=case.sprung_mass_kg, delay_s=case.delay_s, model=model):12.4f}")  # noqa: E501
                other = result.case(c.name, sprung_mass_kg=case.sprung_mass_kg,
                                    delay_s=case.delay_s, model="linear").mean_rms
                diff = (m["sprung_accel_m_per_s2"] / other["sprung_accel_m_per_s2"] - 1
                        if model == "mujoco" else None)
                a_w = "" if case.a_w_m_per_s2 is None else f"{case.mean_a_w_m_per_s2:10.5f}"
                lines.append(f"{c.name:{w}s}{model:7s}{m['sprung_accel_m_per_s2']:10.5f}"
                             f"{m['suspension_deflection_m']:10.6f}{m['tyre_deflection_m']:10.6f}"
                             f"{m['tyre_load_ratio']:11.5f}{ratio:>12s}"
                             f"{'' if diff is None else _agreement(diff):>10s}{a_w}".rstrip())
                counts = {e: case.roads_with(e) for e in ("lift_off", "bump_stop", "saturation")}
                if s.effects.any or any(counts.values()):
                    where = "" if model == "mujoco" else " (where the linear physics stops holding)"
                    names = event_names(model, s.effects)
                    event_lines += wrap(
                        f"events, {c.name}, {model}{where}: {names['lift_off']} on "
                        f"{counts['lift_off']}, {names['bump_stop']} on {counts['bump_stop']}, "
                        f"{names['saturation']} on {counts['saturation']} of {s.n_roads} roads")
    lines += wrap("(tyre load = RMS dynamic tyre load / static load, eq. (8); ratio accel = "
                  "mean RMS active / mean RMS passive"
                  + ("; a_w Wk = ISO 2631-1 frequency-weighted RMS sprung acceleration, the "
                     "whole record filtered, the window evaluated)" if comfort else ")"))
    for c in s.controllers:
        if c.note:
            lines += wrap(f"note, {c.name}: {c.note}")
    if not s.extensions.is_paper_loop:
        lines += _random_loop_lines(result)
    return "\n".join(lines + event_lines)


def _random_loop_lines(result: RandomResult) -> list[str]:
    """Per controller of an extended random-road run, worst over the roads: the largest delay
    applied, the estimate's convergence (the slowest road; times from the start of the RMS
    window, as --load-event counts them), the hard limits with the mass of every step over the
    whole run, the frozen-time check. One line per controller when MuJoCo and the linear model
    give the same text, else one each."""
    s = result.scenario
    lines = wrap(f"beyond the paper's loop, worst of {s.n_roads} roads (hard limits over the whole "
                 f"run with the mass of every step; times from the start of the RMS window):")
    for c in s.controllers:
        for case in (x for x in result.cases if x.controller == c.name and x.model == "mujoco"):
            other = result.case(c.name, sprung_mass_kg=case.sprung_mass_kg, delay_s=case.delay_s,
                                model="linear")
            texts = {}
            for model, x in (("MuJoCo", case), ("linear", other)):
                reports = [r for r in x.loop if r is not None]
                if reports:
                    texts[model] = _roads_text(reports, c, s, lead_in_s=x.lead_in_s)
            if not texts:
                continue
            if len(set(texts.values())) == 1:
                lines += wrap(f"{c.name} (MuJoCo = linear): {next(iter(texts.values()))}",
                              indent="  ")
            else:
                for model, text in texts.items():
                    lines += wrap(f"{c.name} ({model}): {text}", indent="  ")
            frozen = frozen_time_text(case.frozen_time)
            if frozen:
                lines += wrap(f"{c.name}: {frozen}", indent="  ")
            if result.mass_references and not c.is_passive:
                lines += _random_reference_lines(result, c.name, case, indent="  ")
    return lines


_RANDOM_REFERENCE_LABELS = {"sprung_accel_m_per_s2": "rms accel", "suspension_deflection_m": "x1",
                            "tyre_deflection_m": "x2", "tyre_load_ratio": "tyre load"}


def _random_reference_lines(result: RandomResult, controller: str, case, *,
                            indent: str) -> list[str]:
    """This run's mean RMS against the same roads with the mass known (MuJoCo / linear)."""
    where = dict(sprung_mass_kg=case.sprung_mass_kg, delay_s=case.delay_s)
    return _against_references(result.relative_to_references(controller, "mujoco", **where),
                               result.relative_to_references(controller, "linear", **where),
                               _RANDOM_REFERENCE_LABELS, lead=f"{controller} ", indent=indent)


def _roads_text(reports, controller, s, *, lead_in_s: float) -> str:
    """One model's LoopReports over the roads, worst case, as one sentence."""
    parts = []
    profile = s.extensions.delay_profile
    if not controller.is_passive and profile is not None and not profile.is_constant:
        parts.append(f"max applied delay {_ms(max(r.max_applied_delay_s for r in reports))} ms")
    slowest = max(reports, key=_slowest)
    if slowest.estimation is not None:
        e = slowest.estimation
        text = (f"estimate within {100 * e.band_fraction:g} % of {e.segments[0].true_mass_kg:g} "
                f"kg after {_seconds(e.convergence_time_s)}, final error "
                f"{relative(max((r.estimation.final_error_fraction for r in reports), key=abs))}")
        if len(e.segments) > 1:
            last = max((r.estimation.segments[-1] for r in reports),
                       key=lambda g: math.inf if g.converged_after_s is None
                       else g.converged_after_s)
            text += (f", after the last load change ({last.true_mass_kg:g} kg at "
                     f"{last.start_s - lead_in_s:g} s) {_seconds(last.converged_after_s)}")
        parts.append(text)
    held = sum(r.holds_hard_limits for r in reports)
    parts.append(f"hard limits hold on {held} of {len(reports)} roads (|x1|/z_max "
                 f"{max(r.suspension_limit_ratio for r in reports):.3f}, tyre load/static "
                 f"{max(r.tyre_load_ratio for r in reports):.3f})")
    return "; ".join(parts)


def _slowest(report) -> float:
    """How slowly a road's estimate converged [s] (inf: never; 0 without an estimator)."""
    if report.estimation is None:
        return 0.0
    t = report.estimation.convergence_time_s
    return math.inf if t is None else t


def summary_lines(result: ReportResult) -> str:
    """What `validate report` prints: what agrees with the paper and what does not."""
    from validate.present.markdown import bump_tables_markdown, random_markdown

    _, good, bad, notes = random_markdown(result)
    _, misses, compared = bump_tables_markdown(result)
    if compared:  # the paper's vehicle: its printed Tables 2 and 4
        lines = ["Tables 2/4: " + (f"all {compared} printed entries compared reproduced by both "
                                   f"models" if not misses
                                   else f"{len(misses)} of {compared} entries differ")]
    else:  # another vehicle: no printed table to reproduce, only what may have diverged
        lines = ["bump peaks: " + ("every run finished" if not misses
                                   else f"{len(misses)} runs diverged")]
    for prefix, items in (("agrees", good), ("DOES NOT AGREE", bad), ("note", notes)):
        for item in items:
            lines += wrap(f"{prefix}: {item}")
    return "\n".join(lines)


def envelope_summary(result: EnvelopeResult) -> str:
    """What `validate envelope` prints: the findings in a few lines (envelope.md has the rest)."""
    lines = [f"Hard-limit envelope (gamma2 = {result.gamma2:g}, delay {result.delay_s * 1e3:g} ms, "
             f"force limit {result.force_limit_n:g} N):"]
    points = result.points
    confirmed = sum(p.mujoco_confirms for p in points)
    lines.append(f"  bumps: MuJoCo's first event where the linear model predicts it at "
                 f"{confirmed} of {len(points)} points")
    for controller in dict.fromkeys(p.controller for p in points):
        rows = [p for p in points if p.controller == controller and p.guaranteed_height_m]
        if not rows:
            continue
        ratios = [p.guaranteed_height_m / p.first_limit_height_m for p in rows]
        holds = all(p.guarantee_holds for p in rows)
        cert = {True: "certified", False: "NOT certified", None: "no certificate"}[
            result.certified.get(controller)]
        lines.append(f"  {controller} ({cert}): guarantee {'holds' if holds else 'BROKEN'}, "
                     f"guaranteed / measured height {min(ratios):.2f}-{max(ratios):.2f}")
    rp = result.random_points
    if rp:
        lowest = min(rp, key=lambda p: p.limit_roughness_m3)
        lines += wrap(f"random roads: MuJoCo confirms {sum(p.mujoco_confirms for p in rp)} of "
                      f"{len(rp)}; lowest limit S_g = {lowest.limit_roughness_m3:.2e} m^3 (class "
                      f"{lowest.limit_class}, {lowest.controller}, {lowest.sprung_mass_kg:g} kg, "
                      f"{lowest.speed_m_per_s * 3.6:g} km/h)", indent="  ")
    ok = [r for r in result.mass_rows if not r.diverged
          and max(r.suspension_ratio_mujoco, r.tyre_ratio_mujoco) < 1.0]
    lines.append(f"  mass-estimate error: hard limits hold in {len(ok)} of "
                 f"{len(result.mass_rows)} runs")
    finite = [d for d in result.margins.values() if math.isfinite(d)]
    if finite:
        lines.append(f"  exact delay margins: {1e3 * min(finite):.1f}-{1e3 * max(finite):.1f} ms")
    return "\n".join(lines)


def compare_table(result: CompareResult) -> str:
    """What `validate compare` prints: the leaderboard (MuJoCo, worst over masses and delays)
    and the findings; compare.md has the linear model beside it and every cell."""
    from validate.present.markdown import compare_headline

    cfg = result.config
    v = cfg.vehicle

    def num(x: float | None, fmt: str, unbounded: str = "diverged") -> str:
        if x is None:
            return "n/a"
        return unbounded if math.isinf(x) else ("-" if math.isnan(x) else format(x, fmt))

    lines = wrap(f"Leaderboard on {v.name}: masses {', '.join(f'{m:g}' for m in cfg.masses_kg)} "
                 f"kg, delays {', '.join(f'{d * 1e3:g}' for d in cfg.delays_s)} ms, bound "
                 f"{v.delay_bound_s * 1e3:g} ms (MuJoCo, worst case up to the bound)")
    w = max(16, *(len(s.name) + 2 for s in result.standings))
    header = (f"{'#':>2}  {'controller':<{w}}{'kind':<8}{'RMS ratio':>10}{'peak acc':>10}"
              f"{'|x1|/zmax':>10}{'tyre/st':>9}{'margin ms':>11}{'H-inf':>9}{'gamma1':>9}")
    lines += [header, "-" * len(header)]
    for rank, s in enumerate(result.standings, 1):
        margin = s.delay_margin_s
        g1 = ("n/a" if s.gamma1 is None else "no cert" if math.isinf(s.gamma1)
              else f"{s.gamma1:.4f}")
        lines.append(f"{rank:>2}  {s.name:<{w}}{s.controller.kind:<8}"
                     f"{num(s.worst_rms_ratio(), '.3f'):>10}"
                     f"{num(s.peak_accel('mujoco'), '.3f'):>10}"
                     f"{num(s.limit_ratio('mujoco', 'suspension_limit_ratio'), '.3f'):>10}"
                     f"{num(s.limit_ratio('mujoco', 'tyre_load_ratio'), '.3f'):>9}"
                     f"{num(None if margin is None else 1e3 * margin, '.1f', 'inf'):>11}"
                     f"{num(s.max_hinf, '.2f', 'unstable'):>9}{g1:>9}")
    lines.append("")
    for s in result.standings:
        lines += wrap(f"{s.name}: {s.verdict}", indent="  ")
    for line in compare_headline(result):
        lines += wrap(line)
    for name, note in cfg.notes.items():
        lines += wrap(f"note, {name}: {note}")
    return "\n".join(lines)


def jitter_summary(result, *, vehicle_name: str, note: str | None = None) -> str:
    """What `validate jitter` prints: the label and one finding per design (jitter.md has the
    tables)."""
    from validate.present.markdown import jitter_headline

    s = result.sweep
    lines = wrap(f"Delay jitter on {vehicle_name}: {len(result.points)} points, amplitudes "
                 f"{1e3 * s.amplitudes_s[0]:g}-{1e3 * s.amplitudes_s[-1]:g} ms, "
                 f"{len(s.series_keys())} series")
    lines += wrap(f"certificate: {result.outside_certificate}")
    if note:
        lines += wrap(f"note: {note}")
    for line in jitter_headline(result, vehicle_name=vehicle_name):
        lines += wrap(line, indent="  ")
    return "\n".join(lines)
