"""JSON documents of computed results, in the convention of `suite.files` (numbers, "inf"
for unbounded, null for no number). Pure functions (no I/O)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from validate.analysis.metrics import Metrics
from validate.scenarios.bump import BumpResult
from validate.scenarios.compare import CompareResult
from validate.scenarios.envelope import EnvelopeResult, RobustnessRow
from validate.scenarios.random import RMS_QUANTITIES, RandomResult
from validate.scenarios.report import ReportResult

# A loop report's per-step series (estimate, scheduling mass, true mass, applied delay) go into
# the JSON only when this short (1 s at 1 kHz); longer runs keep them in the recording, so a
# --json of the 3 s bump at 1e-4 s stays a few hundred kB instead of several MB.
_JSON_SERIES_MAX_SAMPLES = 1001


def _loop_json(report, *, lead_in_s: float = 0.0) -> dict[str, Any] | None:
    """A LoopReport as JSON (None for the paper's loop); its series when short. The
    estimate's segment times count from `lead_in_s` [s] into the run: on random roads the
    start of the RMS window, as --load-event and the table count them (each controller has
    its own lead-in)."""
    if report is None:
        return None
    small = report.record.applied_index.size <= _JSON_SERIES_MAX_SAMPLES
    out = report.to_json_dict(series=small)
    if out["estimation"] is not None and lead_in_s:
        for segment in out["estimation"]["segments"]:
            segment["start_s"] -= lead_in_s
            segment["end_s"] -= lead_in_s
    return out


def _frozen_json(checks) -> dict[str, Any]:
    return {"frozen_time_checks": [c.to_json_dict() for c in checks],
            "frozen_time_stable": all(c.stable for c in checks) if checks else None}


def _metrics_json(m: Metrics) -> dict[str, Any]:
    return {"peaks": m.peaks, "rms": m.rms,
            "hard_limits": {"suspension_limit_ratio": m.suspension_limit_ratio,
                            "tyre_load_ratio": m.tyre_load_ratio, "hold": m.holds_hard_limits},
            "comfort_iso2631": None if m.comfort is None else m.comfort.to_json_dict()}


def outcome_rows(result: BumpResult, *, extended: bool = False
                 ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(results, comparisons) of a bump-like result (a bump, a measured road): one result row
    per controller and model, one comparison per controller; `extended`: a loop beyond the
    paper's, whose rows carry the loop, the mass references and the frozen-time checks."""
    results: list[dict[str, Any]] = []
    comparisons: list[dict[str, Any]] = []
    for o in result.outcomes:
        base = {"controller": o.controller.name, "spec_name": o.controller.spec_name,
                "kind": o.controller.kind, "note": o.controller.note}
        if o.diverged:
            results += [{**base, "model": m, "diverged": o.diverged} for m in ("linear", "mujoco")]
            continue
        c = o.comparison
        paper = {q: (p.value if p else None) for q, p in c.paper.items()} if c.paper else None
        for model, m, events, loop in (("linear", c.linear, o.events_linear, o.loop_linear),
                                       ("mujoco", c.mujoco, o.events_mujoco, o.loop_mujoco)):
            entry = {**base, "model": model, **_metrics_json(m), "paper_peaks": paper,
                     "events": events}
            if extended:
                entry["loop"] = _loop_json(loop)
                entry["relative_to_mass_references"] = [
                    {"reference": label, "relative_change": change}
                    for label, change in result.relative_to_references(o.controller.name, model)]
            results.append(entry)
        comparison = {**base, "peak_relative_difference_mujoco_vs_linear":
                      c.peak_relative_difference,
                      "max_abs_difference_mujoco_vs_linear": c.max_abs_difference,
                      "paper_source": next((p.source for p in c.paper.values() if p), None)
                      if c.paper else None}
        if extended:
            comparison.update(_frozen_json(o.frozen_time))
        comparisons.append(comparison)
    return results, comparisons


def bump_json(result: BumpResult) -> dict[str, Any]:
    """The JSON document of `validate bump --json`."""
    s = result.scenario
    results, comparisons = outcome_rows(result, extended=not s.extensions.is_paper_loop)
    return {"vehicle": s.vehicle_name, "car": asdict(s.car),
            "mass_kg": s.car.sprung_mass_kg, "delay_s": s.delay_s, "timestep_s": s.timestep_s,
            "tyre_damping_n_s_per_m": s.car.tyre_damping_n_s_per_m,
            "estimated_mass_kg": s.scheduling_mass_kg,
            "effects": s.effects,
            "bump": {"height_m": s.bump.height_m, "length_m": s.bump.length_m,
                     "speed_m_per_s": s.bump.speed_m_per_s},
            **s.extensions.to_json_dict(), "outside_certificate": s.outside_certificate,
            "mass_references": [r.label for r in result.mass_references],
            "diverged": result.any_diverged, "results": results, "comparisons": comparisons}


def random_json(result: RandomResult) -> dict[str, Any]:
    """The JSON document of `validate random --json`."""
    s = result.scenario
    notes = {c.name: c.note for c in s.controllers}
    results = []
    for case in result.cases:
        entry: dict[str, Any] = {
            "controller": case.controller, "spec_name": case.spec_name, "model": case.model,
            "note": notes.get(case.controller),
            "sprung_mass_kg": case.sprung_mass_kg, "delay_s": case.delay_s,
            "lead_in_s": case.lead_in_s,
            "rms": case.mean_rms,
            "rms_per_road": case.rms,
            "comfort_iso2631": case.comfort_json(),
            "diverged": [d for d in case.diverged if d] or None,
            "events": {"roads_with": {e: case.roads_with(e)
                                      for e in ("lift_off", "bump_stop", "saturation")},
                       "per_road": [None if e is None else e.to_json_dict() for e in case.events]},
        }
        if case.controller != "passive":
            entry["rms_ratio_to_passive"] = {
                q: result.ratio_to_passive(case.controller, sprung_mass_kg=case.sprung_mass_kg,
                                           delay_s=case.delay_s, model=case.model, quantity=q)
                for q in RMS_QUANTITIES}
        if not s.extensions.is_paper_loop:
            entry["loop_per_road"] = [_loop_json(r, lead_in_s=case.lead_in_s) for r in case.loop]
            entry["loop_times_from"] = "the start of the RMS window"
            entry.update(_frozen_json(case.frozen_time))
            if case.controller != "passive":
                entry["relative_to_mass_references"] = [
                    {"reference": label, "relative_change_of_rms": change}
                    for label, change in result.relative_to_references(
                        case.controller, case.model, sprung_mass_kg=case.sprung_mass_kg,
                        delay_s=case.delay_s)]
        if case.psd_freq_hz is not None:
            entry["psd_sprung_accel"] = {
                "frequency_hz": case.psd_freq_hz.tolist(),
                "psd_m2_per_s4_per_hz": case.psd_accel_m2_per_s4_per_hz.tolist()}
        results.append(entry)
    return {"vehicle": s.vehicle_name, "car": asdict(s.car),
            "road_class": s.road_class, "speed_m_per_s": s.speed_m_per_s, "n_roads": s.n_roads,
            "seed": s.seed, "timestep_s": s.timestep_s, "window_s": s.window_s,
            "mass_kg": s.sprung_masses_kg[0] if len(s.sprung_masses_kg) == 1 else None,
            "delay_s": s.delays_s[0] if len(s.delays_s) == 1 else None,
            "sprung_masses_kg": list(s.sprung_masses_kg), "delays_s": list(s.delays_s),
            "road_rms_m": result.road_rms_m.tolist(), "diverged": result.any_diverged,
            "effects": s.effects,
            "estimated_mass_kg": s.estimated_mass_kg,
            **s.extensions.to_json_dict(), "outside_certificate": s.outside_certificate,
            "mass_references": [r.label for r in result.mass_references],
            "results": results}


def report_json(result: ReportResult) -> dict[str, Any]:
    """report.json: every bump, the random roads, the certificates, the robustness maps."""
    return {"smoke": result.config.smoke, "bumps": [bump_json(b) for b in result.bumps.values()],
            "random": random_json(result.random), "certificates": result.certificates,
            "robustness": _robustness_json(*result.robustness),
            "timings_s": result.timings_s, "costs": result.costs}


def _robustness_json(mass_rows: Sequence[RobustnessRow], delay_rows: Sequence[RobustnessRow],
                     margins: dict) -> dict:

    """The robustness maps and exact delay margins as JSON."""
    def rows(rs):
        return [asdict(r) for r in rs]

    return {"mass_estimate": rows(mass_rows), "delay": rows(delay_rows),
            "delay_margin_s": [{"controller": c, "sprung_mass_kg": m, "delay_margin_s": float(d)}
                               for (c, m), d in margins.items()]}


def envelope_json(result: EnvelopeResult) -> dict[str, Any]:
    """envelope.json: the bump and random-road envelopes and the robustness maps."""
    env = [{"controller": p.controller, "sprung_mass_kg": p.sprung_mass_kg,
            "speed_m_per_s": p.speed_m_per_s,
            "linear_suspension_height_m": p.linear_suspension_height_m,
            "linear_tyre_height_m": p.linear_tyre_height_m,
            "linear_saturation_height_m": p.linear_saturation_height_m,
            "first_limit_height_m": p.first_limit_height_m,
            "first_event_height_m": p.first_event_height_m,
            "guaranteed_height_m": p.guaranteed_height_m,
            "guarantee_holds": p.guarantee_holds, "mujoco_confirms": p.mujoco_confirms,
            "mujoco_events_below": p.mujoco_below.counts(),
            "mujoco_events_above": p.mujoco_above.counts()} for p in result.points]
    random_env = [{"controller": p.controller, "sprung_mass_kg": p.sprung_mass_kg,
                   "speed_m_per_s": p.speed_m_per_s, "limit_roughness_m3": p.limit_roughness_m3,
                   "limit_class": p.limit_class, "guaranteed_roughness_m3": p.guaranteed_roughness_m3,
                   "mujoco_confirms": p.mujoco_confirms,
                   "mujoco_events_below": p.mujoco_below.counts(),
                   "mujoco_events_above": p.mujoco_above.counts()} for p in result.random_points]
    # Results are named by role ("state"); which file holds each role is said here.
    controllers = [{"controller": c.name, "spec_name": c.spec_name, "kind": c.kind}
                   for c in result.controllers]
    return {"smoke": result.smoke, "controllers": controllers,
            "gamma2": result.gamma2, "certified": result.certified,
            "actuator_force_limit_n": result.force_limit_n, "delay_s": result.delay_s,
            "envelope": env, "random_envelope": random_env,
            **_robustness_json(result.mass_rows, result.delay_rows, result.margins)}


def compare_json(result: CompareResult) -> dict[str, Any]:
    """compare.json: the settings, the leaderboard (ranked), every cell, the exact grids."""
    cfg = result.config

    def cell(c) -> dict[str, Any]:
        return {"sprung_mass_kg": c.sprung_mass_kg, "delay_s": c.delay_s,
                "bump": {m: None if x is None else _metrics_json(x) for m, x in c.bump.items()},
                "rms_ratio_to_passive": c.rms_ratio, "diverged": c.diverged}

    board = []
    for rank, s in enumerate(result.standings, 1):
        board.append({
            "rank": rank, "controller": s.name, "kind": s.controller.kind,
            "note": s.controller.note, "keeps_to_delay_bound": s.keeps, "verdict": s.verdict,
            "losses": s.losses, "stable_to_delay_bound_exact": s.stable_to_bound,
            "delay_margin_s": s.delay_margin_s, "max_hinf_exact": s.max_hinf,
            "gamma1_certified": s.gamma1, "certificate_note": s.certificate_note,
            "mean_rms_ratio": {m: s.mean_rms_ratio(m) for m in ("mujoco", "linear")},
            "worst_rms_ratio_to_delay_bound": {m: s.worst_rms_ratio(m)
                                               for m in ("mujoco", "linear")},
            "peak_accel_m_per_s2": {m: s.peak_accel(m) for m in ("mujoco", "linear")},
            "bump_vdv_wk_m_per_s1_75": {m: s.bump_vdv(m) for m in ("mujoco", "linear")},
            "suspension_limit_ratio": {m: s.limit_ratio(m, "suspension_limit_ratio")
                                       for m in ("mujoco", "linear")},
            "tyre_load_ratio": {m: s.limit_ratio(m, "tyre_load_ratio")
                                for m in ("mujoco", "linear")},
            "exact_grid": None if s.exact is None else s.exact.to_json_dict(s.gamma1),
            "cells": [cell(c) for c in s.cells]})
    return {"vehicle": cfg.vehicle.record(), "masses_kg": list(cfg.masses_kg),
            "delays_s": list(cfg.delays_s), "effects": asdict(cfg.effects),
            "n_roads": cfg.n_roads, "seed": cfg.seed, "gamma2": cfg.gamma2,
            "bump_timestep_s": cfg.bump_timestep_s, "random_timestep_s": cfg.random_timestep_s,
            "leaderboard": board, "lost_where_paper_keeps": result.lost_where_paper_keeps(),
            "timings_s": result.timings_s}


def jitter_json(result, *, vehicle_name: str, note: str | None = None) -> dict[str, Any]:
    """jitter.json: the vehicle, the sweep, every point and each series' first failure."""
    return {"vehicle": vehicle_name, "note": note, **result.to_json_dict()}
