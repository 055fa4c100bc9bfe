"""What `validate road` prints and writes: the bump's and the random road's numbers over a
measured profile (validate.scenarios.road), for a quarter car and a whole car. Pure
functions of computed results; the quarter car's rows are the bump table's
(validate.present.text), the whole car's the whole-car bump table's."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from validate.present import text
from validate.present import whole_car as whole
from validate.present.formats import wrap
from validate.present.json_doc import outcome_rows
from validate.present.timeseries import MODEL_ORDER, _quarter_csv, whole_car_bump_csv
from validate.scenarios.road import RoadResult, RoadScenario
from validate.scenarios.whole_car import WholeCarBumpResult


def _profile_lines(profile, *, speed_m_per_s: float, offsets: str, lead_in_s: float,
                   timestep_s: float, resampled: bool, fill_nan: str | None) -> list[str]:
    dx = profile.sample_interval_m
    spacing = f"samples every {dx:g} m" if dx is not None else "unevenly spaced samples"
    how = ("resampled at the wheel's positions" if resampled else
           f"every sample on a step ({dx / speed_m_per_s / timestep_s:.0f} steps apart)")
    lines = wrap(f"Road {profile.source} ({profile.format}: {profile.units}): "
                 f"{profile.length_m:g} m, {spacing}, {how}; wheels at lateral offset {offsets}"
                 f"{'; NaN filled ' + fill_nan if fill_nan else ''}")
    lines += wrap(f"v0 = {speed_m_per_s * 3.6:g} km/h, {profile.length_m / speed_m_per_s:.4g} s; "
                  f"every number over the window after the lead-in of {lead_in_s:g} s (the car "
                  f"starts at rest as if from a flat road)")
    return lines


def _roughness_lines(roughness) -> list[str]:
    """The road's IRI and ISO 8608 class on each wheel track, or why not."""
    lines = []
    for r in roughness:
        if r.iri is not None:
            segments = ", ".join(f"{v:.2f}" for v in r.iri.segment_m_per_km[:8])
            more = " ..." if r.iri.segment_m_per_km.size > 8 else ""
            iri = (f"IRI {r.iri.overall_m_per_km:.3f} m/km (ASTM E1926)"
                   + (f", per {r.iri_segment_m:g} m: {segments}{more}" if segments else ""))
        else:
            iri = r.iri_note
        if r.iso8608 is not None:
            free, fixed = r.iso8608.free, r.iso8608.fixed
            iso = (f"ISO 8608 class {free.road_class} with w fitted ({free.waviness:.2f}, "
                   f"G_d(n0) {free.g_d_n0_m3 * 1e6:.3g}e-6 m^3), {fixed.road_class} with w = 2 "
                   f"({fixed.g_d_n0_m3 * 1e6:.3g}e-6 m^3)")
        else:
            iso = r.iso8608_note
        lines += wrap(f"road at {r.offset_m:g} m: {iri}; {iso}")
    return lines


def road_table(result: RoadResult | WholeCarBumpResult) -> str:
    """What `validate road` prints (a quarter car: the bump's rows per controller; a whole car:
    the whole-car bump table's)."""
    if isinstance(result, WholeCarBumpResult):
        return _whole_car_table(result)
    s = result.scenario
    lines = wrap(f"Vehicle {s.vehicle_name}: m_s = {s.car.sprung_mass_kg:g} kg, c_t = "
                 f"{s.car.tyre_damping_n_s_per_m:g} N s/m | tau = {s.delay_s * 1e3:g} ms, "
                 f"dt = {s.timestep_s:g} s | MuJoCo effects: {s.effects.describe()}")
    lines += _profile_lines(s.profile, speed_m_per_s=s.road.speed_m_per_s,
                            offsets=f"{s.track_offset_m:g} m", lead_in_s=s.lead_in_s,
                            timestep_s=s.timestep_s, resampled=s.resampled, fill_nan=s.fill_nan)
    lines += _roughness_lines(s.roughness)
    for o in result.outcomes:
        lines += text.outcome_heading(o)
        if o.diverged:
            continue
        c = o.comparison
        lines += text._comparison_rows(c)
        for q, label in (("sprung_accel_m_per_s2", "rms accel [m/s^2]"),
                         ("suspension_deflection_m", "rms |x1| [m]"),
                         ("tyre_deflection_m", "rms |x2| [m]")):
            lines.append(f"{label:18s}{'':8s}{c.linear.rms[q]:10.5f}{c.mujoco.rms[q]:10.5f}")
        lines += text._comfort_rows(c.linear, c.mujoco)
        lines.append(text._limits_line(c.linear, c.mujoco))
        lines += text.event_lines(o, s.effects)
    return "\n".join(lines)


def _whole_car_table(result: WholeCarBumpResult) -> str:
    s = result.scenario
    road = s.road
    lines = whole.bump_table(result).split("\n")
    profile = _profile_lines(road.profile, speed_m_per_s=road.speed_m_per_s,
                             offsets=f"{road.left_offset_m:g} m (left), "
                                     f"{road.right_offset_m:g} m (right)",
                             lead_in_s=s.lead_in_s, timestep_s=s.timestep_s,
                             resampled=road.resampled, fill_nan=road.fill_nan)
    # the whole-car table's "Road:" line (and its wrapped rest) becomes the profile's lines
    at = next(i for i, line in enumerate(lines) if line.startswith("Road:"))
    end = next(i for i in range(at + 1, len(lines)) if not lines[i].startswith("  "))
    profile += wrap(f"the rear wheels, a wheelbase behind, start on the flat approach and meet "
                    f"the profile {s.car.wheelbase_m / road.speed_m_per_s:.3f} s later")
    profile += _roughness_lines(road.roughness)
    return "\n".join(lines[:at] + profile + lines[end:])


def road_json(result: RoadResult | WholeCarBumpResult) -> dict[str, Any]:
    """The JSON document of `validate road --json` (suite.files convention)."""
    if isinstance(result, WholeCarBumpResult):
        s = result.scenario
        doc = whole.bump_json(result)
        doc["road"] = {**doc["road"], **_road_json(s.road.profile, s.road.speed_m_per_s,
                                                   s.lead_in_s, s.road.resampled),
                       "left_offset_m": s.road.left_offset_m,
                       "right_offset_m": s.road.right_offset_m, "fill_nan": s.road.fill_nan,
                       "roughness": [r.to_json_dict() for r in s.road.roughness]}
        return doc
    s = result.scenario
    results, comparisons = outcome_rows(result)
    return {"vehicle": s.vehicle_name, "car": asdict(s.car), "mass_kg": s.car.sprung_mass_kg,
            "delay_s": s.delay_s, "timestep_s": s.timestep_s, "effects": s.effects,
            "road": {**_road_json(s.profile, s.road.speed_m_per_s, s.lead_in_s, s.resampled),
                     "track_offset_m": s.track_offset_m, "fill_nan": s.fill_nan,
                     "roughness": [r.to_json_dict() for r in s.roughness]},
            "diverged": result.any_diverged, "results": results, "comparisons": comparisons,
            "costs": result.costs}


def _road_json(profile, speed_m_per_s: float, lead_in_s: float, resampled: bool
               ) -> dict[str, Any]:
    return {"source": profile.source, "format": profile.format, "units": profile.units,
            "length_m": profile.length_m, "sample_interval_m": profile.sample_interval_m,
            "track_offsets_in_file_m": [float(v) for v in profile.offsets_m],
            "speed_m_per_s": speed_m_per_s, "lead_in_s": lead_in_s, "resampled": resampled}


def road_csv(result: RoadResult | WholeCarBumpResult) -> bytes:
    """The CSV of `validate road --csv`: one row per step, every run's series."""
    if isinstance(result, WholeCarBumpResult):
        return whole_car_bump_csv(result)
    return _quarter_csv([(o.controller.name, model, getattr(o, model), None)
                         for o in result.outcomes if not o.diverged for model in MODEL_ORDER])


def recording_name(scenario) -> str:
    """recordings/NAME of a `validate road` run: file, vehicle, speed, delay, controllers."""
    if isinstance(scenario, RoadScenario):
        road, car = scenario.road, f"{scenario.vehicle_name}_{scenario.car.sprung_mass_kg:g}kg"
    else:
        road, car = scenario.road, f"{scenario.car.name}_{scenario.load_case.name}"
    names = "-".join(c.spec_name for c in scenario.controllers)
    return (f"road_{road.name}_{car}_{road.speed_m_per_s * 3.6:g}kmh_"
            f"{scenario.delay_s * 1e3:g}ms_{names}.rrd")
