"""A measured road (validate.sim.profiles: CSV or OpenCRG) on both models: what a bump and a
random road report (peaks, RMS, hard limits, events, ISO 2631-1 comfort) over the profile.

One way through: `road_scenario` (the one factory of `validate road` and `road()`) reads and
checks the file -> the track under the wheel(s) -> a quarter car: every controller in one
batch per model (validate.sim.batch) -> `RoadResult`; a half or full car: a
`WholeCarBumpScenario` over the two tracks (validate.scenarios.whole_car, each corner against
its quarter car) -> `WholeCarBumpResult`. Presentation only reads the results.

Choices:
- **Where the wheels run.** A quarter car (and a half car) on the track at lateral offset
  `track_offset_m` (positive left); a full car's left and right wheels at `track_offset_m`
  +/- front track / 2 (the rear wheels in the front wheels' paths, as on every two-track road
  of validate.sim.two_track). Between the file's tracks the surface is linear across.
- **Start.** The front wheels start at the first sample, the road shifted to 0 there, the car
  at rest in static equilibrium: as if it arrived on a flat road at that height (a whole
  car's rear wheels start a wheelbase behind, on that flat road). The run ends when the front
  wheels reach the last sample.
- **Lead-in.** The first `lead_in_s` [s] (default `DEFAULT_LEAD_IN_S`) are the response to
  that assumed flat approach, not to the road: every number (peaks, RMS, hard limits, events,
  comfort) is taken over the rest, the window, the same stretch of road for every
  controller. The ISO 2631-1 filter runs over the whole record and is evaluated over the
  window. A profile not longer than the lead-in at the speed is refused.
- **Samples and steps.** Samples dx apart at speed v are dx / v apart in time; that must be
  a whole number (>= 1) of time steps, so that the front wheels meet every sample on a step
  and the road velocity of every step is the profile's own slope, as the suite's road
  convention holds it. Otherwise (or for unevenly spaced samples) the profile is refused
  unless `resample`: then it is evaluated linearly at the wheel's positions on the grid, so
  each step's road velocity is the mean slope of the profile over that step.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from designer.parameters import QuarterCar
from designer.vehicles import PAPER_VEHICLE_NAME, WholeCar
from mjcf.quarter_car import Effects, build_model, check_timestep
from suite import checks
from suite.errors import InputError
from validate.analysis.events import find_events
from validate.analysis.iri import DEFAULT_SEGMENT_M, IriResult, check_uniform_profile, iri_m_per_km
from validate.analysis.iso8608 import Iso8608Result, classify
from validate.analysis.metrics import ModelComparison, compare_models
from validate.errors import RoadError
from validate.scenarios import inputs
from validate.scenarios.bump import BumpResult, Outcome
from validate.scenarios.whole_car import (
    WholeCarBumpScenario,
    _whole_car_loop,
    after_lead_in,
    metrics_after,
)
from validate.sim import budget
from validate.sim.batch import rollout_linear_batch, rollout_mujoco_batch
from validate.sim.controllers import ControlLaw, Controller, check_controllers
from validate.sim.defaults import RANDOM_TIMESTEP_S
from validate.sim.profiles import (
    DEFAULT_LEAD_IN_S,
    FILLS,
    RoadProfile,
    check_grid,
    describe_nan,
    read_profile,
)
from validate.sim.roads import MeasuredRoad, sample
from validate.sim.timegrid import delay_steps, floor_to_grid_s, is_whole_steps
from validate.sim.trajectory import Trajectory
from validate.sim.two_track import MeasuredTwoTrack

# -- the road's own numbers: IRI and ISO 8608 class -----------------------------------------


@dataclass(frozen=True)
class TrackRoughness:
    """The roughness of one wheel track [m lateral offset] of a profile: its IRI
    (validate.analysis.iri, ASTM E1926) and ISO 8608 class (validate.analysis.iso8608, both
    fits), each None with the reason in its note when the profile does not allow it (too
    short, uneven spacing)."""

    offset_m: float
    iri: IriResult | None
    iri_segment_m: float | None
    iri_note: str | None
    iso8608: Iso8608Result | None
    iso8608_note: str | None

    def to_json_dict(self) -> dict[str, Any]:
        iri = None if self.iri is None else {
            "overall_m_per_km": self.iri.overall_m_per_km, "segment_m": self.iri_segment_m,
            "segments": [{"start_m": float(a), "iri_m_per_km": float(b)} for a, b in
                         zip(self.iri.segment_start_m, self.iri.segment_m_per_km, strict=True)]}
        return {"offset_m": self.offset_m, "iri": iri, "iri_note": self.iri_note,
                "iso8608": None if self.iso8608 is None else self.iso8608.to_json_dict(),
                "iso8608_note": self.iso8608_note}


def road_roughness(profile: RoadProfile, offsets_m: Sequence[float]) -> tuple[TrackRoughness, ...]:
    """IRI and ISO 8608 class of the profile on each distinct track of `offsets_m` [m]. The
    IRI in segments of DEFAULT_SEGMENT_M (100 m), or the whole number of samples nearest it
    where 100 m is not one."""
    out = []
    for y in dict.fromkeys(float(v) for v in offsets_m):
        z = profile.track(y)
        iri = iso = segment = None
        iri_note = iso_note = None
        try:
            dx = check_uniform_profile(profile.distance_m, z)
            segment = DEFAULT_SEGMENT_M
            if not is_whole_steps(segment, dx):
                segment = max(1, round(DEFAULT_SEGMENT_M / dx)) * dx
            iri = iri_m_per_km(profile.distance_m, z, segment_m=segment)
        except InputError as exc:
            iri_note, segment = f"IRI not defined here: {exc}", None
        try:
            iso = classify(profile.distance_m, z)
        except InputError as exc:
            iso_note = f"ISO 8608 class not defined here: {exc}"
        out.append(TrackRoughness(y, iri, segment, iri_note, iso, iso_note))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class RoadScenario:
    """A quarter car `car` on `road`, the track at `track_offset_m` [m] of `profile`, with
    every controller at delay `delay_s` on `timestep_s`; numbers after `lead_in_s` [s]
    (module docstring). resampled: the profile was evaluated off its samples (`resample`);
    roughness: the road's IRI and ISO 8608 class on the track (`road_roughness`)."""

    profile: RoadProfile
    road: MeasuredRoad
    track_offset_m: float
    car: QuarterCar
    delay_s: float
    timestep_s: float
    controllers: tuple[Controller, ...]
    effects: Effects = Effects()
    lead_in_s: float = DEFAULT_LEAD_IN_S
    resampled: bool = False
    fill_nan: str | None = None
    vehicle_name: str = PAPER_VEHICLE_NAME
    roughness: tuple[TrackRoughness, ...] = ()

    def __post_init__(self) -> None:
        check_timestep(self.timestep_s)
        delay_steps(self.delay_s, self.timestep_s)
        steps = budget.check_steps("the measured road", self.duration_s, self.timestep_s)
        budget.check_total("the measured road", 2 * len(self.controllers), steps)
        check_controllers(self.controllers, timestep_s=self.timestep_s,
                          sprung_mass_kg=self.car.sprung_mass_kg)

    @property
    def duration_s(self) -> float:
        """Until the wheel reaches the last sample (on the grid) [s]."""
        return floor_to_grid_s(self.road.duration_s, self.timestep_s)

    @property
    def scheduling_mass_kg(self) -> float:
        """The mass K(alpha) is scheduled on: the true one (the paper's loop)."""
        return self.car.sprung_mass_kg

    @property
    def first_step(self) -> int:
        """The first step of the window (after the lead-in)."""
        return int(round(self.lead_in_s / self.timestep_s))


@dataclass(frozen=True)
class RoadResult(BumpResult):
    """The scenario and one bump `Outcome` per controller in its order (the whole
    trajectories; over the window the comparison: peaks, RMS, hard limits, comfort of each
    model, MuJoCo against linear, and the events), and what the rollouts cost (CPU seconds per
    model, the steps simulated per model). It is a bump's result in shape, and read as one
    where a bump's is (the verdicts); the paper's loop only, so no mass references."""

    costs: dict[str, float] = field(default_factory=dict)


def run_road(scenario: RoadScenario, *, progress: Callable[[str], None] | None = None
             ) -> RoadResult:
    """Every controller over the measured road, each model as one batch; numbers over the
    window after the lead-in. A diverged rollout is an outcome with `diverged` set."""
    s, dt = scenario, scenario.timestep_s
    road = sample(s.road, duration_s=s.duration_s, timestep_s=dt)
    n = len(s.controllers)
    if progress:
        progress(f"{', '.join(c.name for c in s.controllers)}: {road.velocity_m_per_s.size} "
                 f"steps on both models")
    d = np.full(n, delay_steps(s.delay_s, dt))
    law = lambda: ControlLaw(s.controllers, [s.car.sprung_mass_kg] * n, timestep_s=dt)  # noqa: E731
    t0 = time.process_time()
    lin = rollout_linear_batch([s.car] * n, law(), [road] * n, delay_steps=d)
    t1 = time.process_time()
    model = build_model(s.car, timestep_s=dt, effects=s.effects)
    mj = rollout_mujoco_batch([model] * n, law(), [road] * n, delay_steps=d, nthread=1)
    costs = {"linear_cpu_s": t1 - t0, "mujoco_cpu_s": time.process_time() - t1,
             "steps_per_model": float(n * road.velocity_m_per_s.size)}
    first, limit = s.first_step, s.effects.actuator_force_limit_n
    outcomes = []
    for j, c in enumerate(s.controllers):
        failed = [b.divergences[j].named(c.name) for b in (lin, mj) if b.divergences[j]]
        if failed:
            outcomes.append(Outcome(c, None, None, None, "; ".join(failed)))
            continue
        t_lin, t_mj = lin.trajectory(j, controller=c.name), mj.trajectory(j, controller=c.name)
        w_lin, w_mj = after_lead_in(t_lin, first), after_lead_in(t_mj, first)
        comparison = compare_models(w_lin, w_mj, s.car, spec_name=c.spec_name, paper=None)
        comparison = _with_comfort(comparison, t_lin, t_mj, s.car, first)
        outcomes.append(Outcome(
            c, t_lin, t_mj, comparison, None,
            events_linear=find_events(w_lin, s.car, delay_steps=int(d[j]),
                                      actuator_force_limit_n=limit),
            events_mujoco=find_events(w_mj, s.car, delay_steps=int(d[j]),
                                      actuator_force_limit_n=limit)))
    return RoadResult(s, tuple(outcomes), costs=costs)


def _with_comfort(c: ModelComparison, linear: Trajectory, mujoco: Trajectory, car: QuarterCar,
                  first: int) -> ModelComparison:
    """The comparison with each model's ISO 2631-1 comfort of the whole record filtered and
    the window evaluated (`metrics_after`)."""
    return replace(c, linear=metrics_after(linear, car, first),
                   mujoco=metrics_after(mujoco, car, first))


# -- the factory of the command line and the API ----------------------------------------------


def _profile(names: inputs.Names, path: Any, fill_nan: Any) -> RoadProfile:
    if fill_nan is not None:
        checks.string(names("fill_nan"), fill_nan, choices=FILLS)
    if isinstance(path, RoadProfile):
        path = _checked(names, path)
        if fill_nan == "linear":
            return path.filled("linear")
        if fill_nan is not None:
            raise InputError(f"{names('fill_nan')} {fill_nan}: a profile already read takes "
                             f"linear only")
        return path
    if not isinstance(path, str | Path):
        raise InputError(f"{names('path')} must be a file path or a RoadProfile, got "
                         f"{checks.show(path)}")
    return read_profile(path, fill_nan=fill_nan)


def _checked(names: inputs.Names, profile: RoadProfile) -> RoadProfile:
    """A RoadProfile built by the caller held to what read_profile guarantees: float arrays
    of matching shapes, increasing distance, tracks sorted, every number within the caps."""
    try:
        x, v, z = (np.asarray(a, dtype=float) for a in
                   (profile.distance_m, profile.offsets_m, profile.elevation_m))
    except (TypeError, ValueError) as exc:
        raise InputError(f"{names('path')}: a RoadProfile's arrays must be numbers ({exc})") \
            from None
    if x.ndim != 1 or v.ndim != 1 or z.shape != (v.size, x.size) or v.size < 1:
        raise InputError(f"{names('path')}: a RoadProfile needs distance_m (n,), offsets_m (k,) "
                         f"and elevation_m (k, n); got {x.shape}, {v.shape}, {z.shape}")
    if np.any(np.diff(v) <= 0):
        raise InputError(f"{names('path')}: a RoadProfile's offsets_m must increase, got "
                         f"{v.tolist()}")
    check_grid(str(profile.source), x, z, v)
    return replace(profile, distance_m=x, offsets_m=v, elevation_m=z)


def _track(profile: RoadProfile, offset_m: float) -> np.ndarray:
    """The track at `offset_m` from 0 at its first sample, every sample valid (RoadError)."""
    z = profile.track(offset_m)
    why = describe_nan(profile, z, offset_m)
    if why:
        raise RoadError(why)
    return z - z[0]


def _check_sampling(profile: RoadProfile, names: inputs.Names, *, speed_m_per_s: float,
                    timestep_s: float, resample: bool, lead_in_s: float) -> None:
    """Samples on whole steps (or `resample`), and a profile longer than the lead-in."""
    source, kmh = profile.source, speed_m_per_s * 3.6
    dx = profile.sample_interval_m
    if not resample:
        if dx is None:
            raise RoadError(f"road {source}: the samples are not evenly spaced; give "
                            f"{names.flag('resample')} to evaluate the profile at the wheel's "
                            f"positions on the time grid")
        gap_s = dx / speed_m_per_s
        if not (gap_s >= timestep_s * (1 - 1e-9) and is_whole_steps(gap_s, timestep_s)):
            raise RoadError(f"road {source}: samples {dx:g} m apart at {names('speed_m_per_s')} "
                            f"{names.shown('speed_m_per_s', speed_m_per_s)} are "
                            f"{gap_s:.6g} s apart, not a whole number (>= 1) of time steps of "
                            f"{timestep_s:g} s; give a speed or {names('timestep_s')} that makes "
                            f"it whole, or {names.flag('resample')}")
    duration_s = profile.length_m / speed_m_per_s
    if not duration_s - lead_in_s >= 2 * timestep_s:
        raise RoadError(f"road {source}: {profile.length_m:g} m at {kmh:g} km/h lasts "
                        f"{duration_s:.6g} s, too short for the lead-in of {lead_in_s:g} s "
                        f"({names('lead_in_s')}) and a window after it")


def _common(names: inputs.Names, *, path: Any, speed_m_per_s: Any, track_offset_m: Any,
            lead_in_s: Any, resample: Any, fill_nan: Any, timestep_s: float
            ) -> tuple[RoadProfile, float, float, float, bool]:
    if speed_m_per_s is None:
        raise InputError(f"{names('speed_m_per_s')} is required: the speed over the profile")
    speed = names.number("speed_m_per_s", speed_m_per_s, positive=True)
    names.bounded("speed_m_per_s", speed, "random_speed_kmh", key_per_si=3.6)
    offset = names.number("track_offset_m", track_offset_m)
    lead = names.number("lead_in_s", lead_in_s, nonnegative=True)
    if not is_whole_steps(lead, timestep_s):
        raise InputError(f"{names('lead_in_s')} {names.given('lead_in_s', lead)} is not a whole "
                         f"number of time steps of {timestep_s!r} s")
    resample = checks.boolean(names("resample"), resample)
    profile = _profile(names, path, fill_nan)
    names.prefixed("track_offset_m", lambda: profile.track(offset))
    _check_sampling(profile, names, speed_m_per_s=speed, timestep_s=timestep_s,
                    resample=resample, lead_in_s=lead)
    return profile, speed, offset, lead, resample


def road_scenario(vehicle, controllers: Sequence[Controller], path: Any, *,
                  speed_m_per_s: float | None, mass_kg: float | None = None,
                  delay_s: float | None = None, timestep_s: float = RANDOM_TIMESTEP_S,
                  track_offset_m: float = 0.0, lead_in_s: float = DEFAULT_LEAD_IN_S,
                  resample: bool = False, fill_nan: str | None = None,
                  load_case: str | None = None,
                  tyre_damping_n_s_per_m: float | None = None, effects: Effects | None = None,
                  allow_mass_outside_range: bool = False, names: inputs.Names = inputs.API,
                  warn: Callable[[str], None] = lambda _: None
                  ) -> RoadScenario | WholeCarBumpScenario:
    """The one factory of `validate road` and `road()`: the profile at `path` (a .crg or CSV
    file, validate.sim.profiles, or a RoadProfile) at speed_m_per_s [m/s] under `vehicle` (a
    designer.vehicles.Vehicle at mass_kg [kg], or a WholeCar carrying `load_case`), the
    wheels at `track_offset_m` [m] (module docstring), numbers after `lead_in_s` [s];
    `resample` and `fill_nan` ("linear"; "crg" for OpenCRG) as validate.sim.profiles and the
    module docstring say. Every keyword is checked once and named by `names`."""
    if isinstance(vehicle, WholeCar):
        if mass_kg is not None:
            raise InputError(f"{names('mass_kg')} does not apply to a whole car: the load case "
                             f"({names('load_case')}) sets every corner's mass")
        return _whole_car_scenario(vehicle, controllers, path, speed_m_per_s=speed_m_per_s,
                                   delay_s=delay_s, timestep_s=timestep_s,
                                   track_offset_m=track_offset_m, lead_in_s=lead_in_s,
                                   resample=resample, fill_nan=fill_nan, load_case=load_case,
                                   tyre_damping_n_s_per_m=tyre_damping_n_s_per_m,
                                   effects=effects,
                                   allow_mass_outside_range=allow_mass_outside_range,
                                   names=names)
    if load_case is not None:
        raise InputError(f"{names('load_case')} applies to a whole car only (vehicle "
                         f"{vehicle.name!r} is a quarter car)")
    car = inputs.quarter_car(vehicle, names, mass_kg=mass_kg,
                             tyre_damping_n_s_per_m=tyre_damping_n_s_per_m,
                             allow_mass_outside_range=allow_mass_outside_range, warn=warn)
    timestep_s = inputs.time_step(names, timestep_s)
    delay_s, _ = inputs.delay(names, delay_s, timestep_s, None)
    effects = inputs.effects_of(vehicle, names, effects,
                                tyre_damping_n_s_per_m=car.tyre_damping_n_s_per_m)
    profile, speed, offset, lead, resample = _common(
        names, path=path, speed_m_per_s=speed_m_per_s, track_offset_m=track_offset_m,
        lead_in_s=lead_in_s, resample=resample, fill_nan=fill_nan, timestep_s=timestep_s)
    z = _track(profile, offset)
    road = MeasuredRoad(profile.distance_m - profile.distance_m[0], z, speed,
                        name=Path(profile.source).name)
    return RoadScenario(profile=profile, road=road, track_offset_m=offset, car=car,
                        delay_s=delay_s, timestep_s=timestep_s, controllers=tuple(controllers),
                        effects=effects, lead_in_s=lead, resampled=resample, fill_nan=fill_nan,
                        vehicle_name=vehicle.name, roughness=road_roughness(profile, [offset]))


def _wheel_offsets_m(car: WholeCar, track_offset_m: float) -> tuple[float, float]:
    """(left, right) lateral offsets [m] of a whole car's wheels: +/- front track / 2 about
    `track_offset_m` for a full car, both at it for a half car (one track)."""
    half = car.front_track_m / 2.0 if car.is_full else 0.0
    return track_offset_m + half, track_offset_m - half


def _whole_car_scenario(car: WholeCar, controllers: Sequence[Controller], path: Any, *,
                        speed_m_per_s: Any, delay_s: Any, timestep_s: Any, track_offset_m: Any,
                        lead_in_s: Any, resample: Any, fill_nan: Any, load_case: Any,
                        tyre_damping_n_s_per_m: Any, effects: Any,
                        allow_mass_outside_range: Any, names: inputs.Names
                        ) -> WholeCarBumpScenario:
    car, case, timestep_s, delay_s, effects, extrapolate = _whole_car_loop(
        car, names, quarter_car_only={}, load_case=load_case, delay_s=delay_s,
        timestep_s=timestep_s, tyre_damping_n_s_per_m=tyre_damping_n_s_per_m, effects=effects,
        allow_mass_outside_range=allow_mass_outside_range)
    profile, speed, offset, lead, resample = _common(
        names, path=path, speed_m_per_s=speed_m_per_s, track_offset_m=track_offset_m,
        lead_in_s=lead_in_s, resample=resample, fill_nan=fill_nan, timestep_s=timestep_s)
    left_y, right_y = _wheel_offsets_m(car, offset)
    x = profile.distance_m - profile.distance_m[0]
    name = Path(profile.source).name
    road = MeasuredTwoTrack(MeasuredRoad(x, _track(profile, left_y), speed, name=name),
                            MeasuredRoad(x, _track(profile, right_y), speed, name=name),
                            left_y, right_y, name=name, profile=profile, resampled=resample,
                            roughness=road_roughness(profile, [left_y, right_y]),
                            fill_nan=fill_nan)
    return WholeCarBumpScenario(car=car, road=road, delay_s=delay_s, timestep_s=timestep_s,
                                controllers=tuple(controllers), load_case=case, effects=effects,
                                extrapolate=extrapolate, lead_in_s=lead)
