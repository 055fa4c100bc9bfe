"""What a whole-car run prints and writes: terminal tables (at most 100 columns), the JSON
documents (moved here from validate.scenarios.whole_car: the scenarios compute frozen results,
this module formats them) and the default recording names. Pure functions of computed results
(no I/O).

Bump table, per controller and corner: the peaks of Tables 2/4 on both models, the hard-limit
ratios (|x1| / z_max, eq. (5); dynamic / static tyre load of that corner, eq. (8)), MuJoCo
against the linear twin, and the whole car against the corner's quarter car (same corner
mass, road at that wheel, controller, delay and effects) on each model; then the body's
heave, pitch, roll and seat accelerations. Random table: the mean RMS per corner, the ratio
to passive and to the quarter car, and the body's RMS.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from designer.vehicles import LoadCase, WholeCar
from validate.analysis.comfort import comfort_reactions
from validate.analysis.events import Events
from validate.analysis.metrics import Metrics
from validate.present.formats import relative, wrap
from validate.present.text import heading
from validate.scenarios.random import RMS_QUANTITIES
from validate.scenarios.whole_car import (
    MODELS,
    CornerComparison,
    WholeCarBumpResult,
    WholeCarBumpScenario,
    WholeCarRandomResult,
    WholeCarRandomScenario,
)
from validate.sim.controllers import Controller
from validate.sim.whole_car import BODY_QUANTITIES

_MODEL_LABELS = {"linear": "linear", "mujoco": "MuJoCo"}
# Column formats of the peaks: (header, width, format, SI-to-shown factor).
_PEAK_COLUMNS = {
    "sprung_accel_m_per_s2": ("accel m/s2", 11, "{:11.4f}", 1.0),
    "suspension_deflection_m": ("|x1| mm", 10, "{:10.3f}", 1e3),
    "tyre_deflection_m": ("|x2| mm", 10, "{:10.3f}", 1e3),
    "actuator_force_n": ("|u| N", 10, "{:10.2f}", 1.0),
}
_BODY_COLUMNS = {
    "heave_accel_m_per_s2": "heave m/s2",
    "pitch_accel_rad_per_s2": "pitch rad/s2",
    "roll_accel_rad_per_s2": "roll rad/s2",
    "seat_accel_m_per_s2": "seat m/s2",
}


def _ratio_cell(value: float | None, width: int, *, flat: bool = False) -> str:
    """A ratio whole / quarter as a relative difference; 'flat' where the wheel's road is
    flat (the quarter car does not move), '-' where there is none."""
    if flat:
        return f"{'flat':>{width}s}"
    if value is None or not math.isfinite(value):
        return f"{'-':>{width}s}"
    return f"{relative(value - 1.0):>{width}s}"


def _events_cell(events: Events) -> str:
    counts = events.counts()
    found = [f"{name} {counts[key]}" for key, name in
             (("lift_off", "lift"), ("bump_stop", "stop"), ("saturation", "sat"))
             if counts[key]]
    return " " + ", ".join(found) if found else ""


def _header(scenario: WholeCarBumpScenario | WholeCarRandomScenario) -> list[str]:
    s = scenario
    car = s.car
    loaded = car.loaded(s.load_case)
    masses = ", ".join(f"{c} {m:.1f}" for c, m in zip(car.corners, loaded.corner_sprung_mass_kg,
                                                      strict=True))
    lines = wrap(f"Vehicle {car.name} ({car.kind} car), load case {s.load_case.name} "
                 f"(+{s.load_case.added_mass_kg:g} kg): m_s = {loaded.sprung_mass_kg:.1f} kg; "
                 f"corner masses [kg] {masses}")
    lines += wrap(f"tau = {s.delay_s * 1e3:g} ms, dt = {s.timestep_s:g} s, struts "
                  f"{s.suspension}; MuJoCo effects: {s.effects.describe()}")
    for w in s.warnings:
        lines += wrap(f"WARNING {w}")
    return lines


def bump_table(result: WholeCarBumpResult) -> str:
    """What a whole-car `validate bump` prints (at most 100 columns)."""
    s = result.scenario
    road = s.road
    size = (f"a = {road.height_m:g} m" if hasattr(road, "height_m") else
            f"depth {road.depth_m:g} m" if hasattr(road, "depth_m") else "(measured)")
    track = {"both": "both tracks", "left": "the left track", "right": "the right track"}[road.side]
    lines = _header(s)
    lines += wrap(f"Road: {road.name} {size}, l = {road.length_m:g} m, v0 = "
                  f"{road.speed_m_per_s * 3.6:g} km/h on {track}; the rear wheels meet it "
                  f"{s.car.wheelbase_m / road.speed_m_per_s:.3f} s later")
    head = f"{'corner':12s}{'':8s}" + "".join(f"{h:>{w}s}" for h, w, _, _ in _PEAK_COLUMNS.values())
    head += f"{'x1/zmax':>8s}{'load/st':>8s}"
    for o in result.outcomes:
        lines += ["", heading(o.controller)]
        if o.controller.note:
            lines += wrap(f"note: {o.controller.note}")
        if o.diverged:
            lines += wrap(f"DIVERGED: {o.diverged}")
            continue
        lines.append(head)
        for cc in o.corners:
            for k, model in enumerate(MODELS):
                m = cc.metrics_of(model)
                row = f"{cc.corner if k == 0 else '':12s}{_MODEL_LABELS[model]:8s}"
                for q, (_, _, fmt, scale) in _PEAK_COLUMNS.items():
                    row += fmt.format(m.peaks[q] * scale)
                row += f"{m.suspension_limit_ratio:8.3f}{m.tyre_load_ratio:8.3f}"
                lines.append(row + _events_cell(cc.events_of(model)))
            lines.append(f"{'':12s}{'MJ/lin-1':8s}" + "".join(
                f"{relative(cc.peak_relative_difference[q]):>{w}s}"
                for q, (_, w, _, _) in _PEAK_COLUMNS.items()))
            for model in MODELS:
                if cc.quarter_car.get(model) is None:
                    continue
                label = "lin/QC-1" if model == "linear" else "MJ/QC-1"
                lines.append(f"{'':12s}{label:8s}" + "".join(
                    _ratio_cell(cc.peak_ratio[model][q], w, flat=cc.flat_road)
                    for q, (_, w, _, _) in _PEAK_COLUMNS.items()))
        lines.append(f"{'body':12s}{'':8s}" + "".join(f"{h:>13s}" for h in _BODY_COLUMNS.values()))
        for model in MODELS:
            b = o.body_of(model)
            lines.append(f"{'':12s}{_MODEL_LABELS[model]:8s}" + "".join(
                f"{b.peaks[q]:13.4f}" for q in BODY_QUANTITIES))
        lines.append(f"{'':12s}{'MJ/lin-1':8s}" + "".join(
            f"{relative(o.body_peak_relative_difference[q]):>13s}" for q in BODY_QUANTITIES))
        seat = {m: o.body_of(m).seat_comfort for m in MODELS}
        lines += wrap("seat (ISO 2631-1 Wk): " + "; ".join(
            f"{_MODEL_LABELS[m]} a_w {c.a_w_m_per_s2:.4f} m/s^2, VDV {c.vdv_m_per_s1_75:.4f} "
            f"m/s^1.75, MTVV {c.mtvv_m_per_s2:.4f} m/s^2" for m, c in seat.items())
            + f" ({' / '.join(seat['mujoco'].comfort_reactions)})")
        held = [cc.corner for cc in o.corners if cc.holds_hard_limits]
        broken = [cc.corner for cc in o.corners if not cc.holds_hard_limits]
        lines += wrap(f"hard limits hold at {', '.join(held) or 'no corner'}"
                      + (f"; BROKEN at {', '.join(broken)}" if broken else ""))
    lines += [""] + wrap("(peaks of |value|; events: intervals of lift-off (lift), bump-stop "
                         "contact (stop) and saturation (sat); x1/zmax = peak |x1| / z_max, "
                         "eq. (5); load/st = peak dynamic tyre load / the corner's static load, "
                         "eq. (8); lin/QC-1, MJ/QC-1 = whole car / the corner's quarter car - 1 "
                         "on that model; 'flat': the road under that wheel is flat)")
    return "\n".join(lines)


def random_table(result: WholeCarRandomResult) -> str:
    """What a whole-car `validate random` prints (at most 100 columns)."""
    s = result.scenario
    lines = _header(s)
    lines += wrap(f"Random road class {s.road_class}, v0 = {s.speed_m_per_s * 3.6:g} km/h, "
                  f"left/right coherence {s.coherence} (track {s.track_width_m:g} m), "
                  f"{s.n_roads} roads (seed {s.seed}); RMS over one road period "
                  f"({s.window_s:g} s) after a lead-in")
    head = (f"{'corner':12s}{'model':8s}{'rms accel':>11s}{'rms x1 mm':>11s}{'rms x2 mm':>11s}"
            f"{'tyre load':>11s}{'/passive':>10s}{'/QC-1':>10s}{'peak x1/z':>10s}")
    for controller in s.controllers:
        lines += ["", heading(controller)]
        if controller.note:
            lines += wrap(f"note: {controller.note}")
        lines.append(head)
        for model in MODELS:
            case = result.case(controller.name, model)
            if case.any_diverged:
                lines += wrap(f"{_MODEL_LABELS[model]}: DIVERGED: "
                              f"{next(d for d in case.diverged if d)}")
                continue
            for cc in case.corners:
                m = cc.mean_rms
                ratio = ("" if controller.is_passive else
                         f"{result.ratio_to_passive(controller.name, model, cc.corner):10.4f}")
                to_qc = cc.rms_ratio_to_quarter_car
                z_max = s.car.axle(cc.corner).max_suspension_deflection_m
                lines.append(
                    f"{cc.corner:12s}{_MODEL_LABELS[model]:8s}{m['sprung_accel_m_per_s2']:11.5f}"
                    f"{1e3 * m['suspension_deflection_m']:11.4f}{1e3 * m['tyre_deflection_m']:11.4f}"
                    f"{m['tyre_load_ratio']:11.5f}{ratio:>10s}"
                    f"{_ratio_cell(None if to_qc is None else to_qc['sprung_accel_m_per_s2'], 10)}"
                    f"{cc.max_peaks['suspension_deflection_m'] / z_max:10.3f}")
            body = {q: float(sum(v) / len(v)) for q, v in case.body_rms.items()}
            lines.append(f"{'':12s}{'body':8s}" + ", ".join(
                f"{_BODY_COLUMNS[q].split()[0]} {body[q]:.4f}" for q in BODY_QUANTITIES)
                + " (rms)")
            if case.seat_a_w_m_per_s2 is not None:
                a_w = float(np.mean(case.seat_a_w_m_per_s2))
                lines.append(f"{'':12s}{'seat':8s}ISO 2631-1 a_w (Wk) {a_w:.4f} m/s^2 ("
                             f"{' / '.join(comfort_reactions(a_w))})")
    lines += [""] + wrap("(means over the roads; tyre load = RMS dynamic tyre load / the corner's "
                         "static load; /passive = RMS accel over the passive suspension's; /QC-1 = "
                         "whole car / the corner's quarter car - 1 in RMS accel; peak x1/z = the "
                         "largest |x1| / z_max over the roads)")
    return "\n".join(lines)


def bump_json(result: WholeCarBumpResult) -> dict[str, Any]:
    """The JSON document of a whole-car `validate bump --json` (suite.files convention)."""
    s = result.scenario
    results: list[dict[str, Any]] = []
    comparisons: list[dict[str, Any]] = []
    for o in result.outcomes:
        base = _controller_json(o.controller)
        if o.diverged:
            results += [{**base, "model": m, "corner": c, "diverged": o.diverged}
                        for m in MODELS for c in s.car.corners]
            continue
        for model in MODELS:
            body = o.body_of(model)
            for cc in o.corners:
                results.append({**base, "model": model, **_corner_json(cc, model),
                                "body": body.to_json_dict()})
        comparisons.append({**base, "corners": [
            {"corner": cc.corner,
             "peak_relative_difference_mujoco_vs_linear": cc.peak_relative_difference,
             "max_abs_difference_mujoco_vs_linear": cc.max_abs_difference}
            for cc in o.corners],
            "body_peak_relative_difference_mujoco_vs_linear":
                o.body_peak_relative_difference})
    road = s.road
    return {**_car_json(s.car, s.load_case, s.schedule), "delay_s": s.delay_s,
            "timestep_s": s.timestep_s, "duration_s": s.duration_s, "effects": s.effects,
            "suspension": s.suspension,
            "road": {"kind": type(road).__name__, "name": road.name, "side": road.side,
                     "height_m": getattr(road, "height_m", None),
                     "depth_m": getattr(road, "depth_m", None), "length_m": road.length_m,
                     "speed_m_per_s": road.speed_m_per_s,
                     "rear_delay_s": s.car.wheelbase_m / road.speed_m_per_s},
            "warnings": list(s.warnings), "diverged": result.any_diverged,
            "results": results, "comparisons": comparisons, "timings_s": result.timings_s}


def random_json(result: WholeCarRandomResult) -> dict[str, Any]:
    """The JSON document of a whole-car `validate random --json` (suite.files convention)."""
    s = result.scenario
    results = []
    for case in result.cases:
        base = {**_controller_json(case.controller), "model": case.model,
                "lead_in_s": case.lead_in_s}
        if case.any_diverged:
            results += [{**base, "corner": c, "diverged": [d for d in case.diverged if d]}
                        for c in s.car.corners]
            continue
        body = {"peaks": {q: float(np.max(v)) for q, v in case.body_peaks.items()},
                "rms": {q: float(np.mean(v)) for q, v in case.body_rms.items()},
                "rms_per_road": case.body_rms,
                "seat_a_w_wk_m_per_s2": None if case.seat_a_w_m_per_s2 is None
                else float(np.mean(case.seat_a_w_m_per_s2)),
                "seat_a_w_wk_per_road": case.seat_a_w_m_per_s2}
        for cc, sched in zip(case.corners, s.schedule, strict=True):
            entry = {**base, "corner": cc.corner, "corner_sprung_mass_kg": sched.corner_mass_kg,
                     "scheduled_mass_kg": sched.scheduled_mass_kg,
                     "peaks": cc.max_peaks, "rms": cc.mean_rms, "rms_per_road": cc.rms,
                     "events": {"roads_with": {e: cc.roads_with(e) for e in
                                               ("lift_off", "bump_stop", "saturation")}},
                     "quarter_car": None if cc.quarter_rms is None else {
                         "rms": {q: float(np.mean(v)) for q, v in cc.quarter_rms.items()},
                         "rms_ratio": cc.rms_ratio_to_quarter_car},
                     "body": body}
            if not case.controller.is_passive:
                entry["rms_ratio_to_passive"] = {
                    q: result.ratio_to_passive(case.controller.name, case.model, cc.corner, q)
                    for q in RMS_QUANTITIES}
            results.append(entry)
    return {**_car_json(s.car, s.load_case, s.schedule), "delay_s": s.delay_s,
            "timestep_s": s.timestep_s, "road_class": s.road_class,
            "speed_m_per_s": s.speed_m_per_s, "coherence": s.coherence,
            "track_width_m": s.track_width_m, "n_roads": s.n_roads, "seed": s.seed,
            "window_s": s.window_s, "effects": s.effects, "suspension": s.suspension,
            "warnings": list(s.warnings), "diverged": result.any_diverged,
            "results": results, "timings_s": result.timings_s}


def _controller_json(c: Controller) -> dict[str, Any]:
    return {"controller": c.name, "spec_name": c.spec_name, "kind": c.kind, "note": c.note}


def _metrics_json(m: Metrics) -> dict[str, Any]:
    return {"peaks": m.peaks, "rms": m.rms,
            "hard_limits": {"suspension_limit_ratio": m.suspension_limit_ratio,
                            "tyre_load_ratio": m.tyre_load_ratio, "hold": m.holds_hard_limits}}


def _corner_json(cc: CornerComparison, model: str) -> dict[str, Any]:
    qc = cc.quarter_car.get(model)
    return {"corner": cc.corner, "flat_road": cc.flat_road,
            "corner_sprung_mass_kg": cc.schedule.corner_mass_kg,
            "scheduled_mass_kg": cc.schedule.scheduled_mass_kg,
            **_metrics_json(cc.metrics_of(model)), "events": cc.events_of(model),
            "quarter_car": None if qc is None else {
                **_metrics_json(qc), "peak_ratio": cc.peak_ratio[model],
                "rms_ratio": cc.rms_ratio[model]}}


def _car_json(car: WholeCar, load_case: LoadCase, schedule) -> dict[str, Any]:
    loaded = car.loaded(load_case)
    return {"vehicle": car.name, "kind": car.kind, "corners": list(car.corners),
            "load_case": load_case.to_json_dict(), "sprung_mass_kg": loaded.sprung_mass_kg,
            "corner_sprung_mass_kg": loaded.corner_sprung_mass_kg.tolist(),
            "inertia_kg_m2": loaded.inertia_kg_m2.tolist(),
            "wheelbase_m": car.wheelbase_m, "scheduling": list(schedule)}


def _controllers(scenario) -> str:
    return "-".join(c.spec_name for c in scenario.controllers)


def bump_recording_name(s: WholeCarBumpScenario) -> str:
    """recordings/NAME for a whole-car bump: car, load case, delay, event and controllers."""
    size = getattr(s.road, "height_m", None)
    size = f"{size:g}m" if size is not None else f"pothole{s.road.depth_m:g}m"
    extras = "_effects" if s.effects.any else ""
    return (f"whole_car_bump_{s.car.name}_{s.load_case.name}_{s.delay_s * 1e3:g}ms_{size}_"
            f"{s.road.side}_{s.road.speed_m_per_s * 3.6:g}kmh{extras}_{_controllers(s)}.rrd")


def random_recording_name(s: WholeCarRandomScenario) -> str:
    """recordings/NAME for whole-car random roads."""
    extras = "_effects" if s.effects.any else ""
    return (f"whole_car_random_{s.car.name}_{s.load_case.name}_{s.road_class}_{s.coherence}_"
            f"{s.delay_s * 1e3:g}ms_{s.speed_m_per_s * 3.6:g}kmh_{s.n_roads}roads_seed{s.seed}"
            f"{extras}_{_controllers(s)}.rrd")
