"""Default names of recordings, from the scenario alone: known before any simulation, so the
path can be checked before the work. They hold names from files (controllers, vehicles, load
cases): `validate.cli.options.recording_path` makes them safe (`suite.files.path_in`) before
any path is built from them."""

from __future__ import annotations

from validate.scenarios.bump import BumpScenario
from validate.scenarios.random import RandomScenario


def _ms(value_s: float) -> str:
    return f"{value_s * 1e3:g}"


def _delay_profile_tag(profile) -> str:
    """A delay profile in a file name: '' for a constant delay (the delay is already in the
    name), e.g. '_sinusoidal10-50ms2Hz', '_random0-100ms-hold50pct-seed0',
    '_packet-loss20pct-seed3'."""
    if profile is None or profile.is_constant:
        return ""
    if profile.kind in ("constant", "packet_loss"):
        tag = "_packet-loss"
    elif profile.kind == "random":
        tag = f"_random{_ms(profile.min_delay_s)}-{_ms(profile.max_delay_s)}ms"
        if profile.hold_probability:
            tag += f"-hold{100 * profile.hold_probability:g}pct"
    else:
        tag = (f"_{profile.kind}{_ms(profile.min_delay_s)}-{_ms(profile.max_delay_s)}ms"
               f"{profile.rate_hz:g}Hz")
    if profile.loss_probability:
        tag += f"{'' if tag == '_packet-loss' else '-loss'}{100 * profile.loss_probability:g}pct"
    if profile.control_period_s is not None:
        tag += f"-per{_ms(profile.control_period_s)}ms"
    if profile.kind == "random" or profile.loss_probability:
        tag += f"-seed{profile.seed}"
    return tag


def _load_events_tag(events) -> str:
    """Load events in a file name, e.g. '_load+64kg@1s' or '_load+64kg@1-3s' (a ramp)."""
    parts = []
    for e in events:
        when = f"{e.time_s:g}" if not e.ramp_duration_s else f"{e.time_s:g}-{e.end_s:g}"
        parts.append(f"{e.mass_change_kg:+g}kg@{when}s")
    return "_load" + "_".join(parts) if parts else ""


def _extras(scenario: BumpScenario | RandomScenario) -> str:
    extras = "_effects" if scenario.effects.any else ""
    if scenario.estimated_mass_kg is not None:
        extras += f"_est{scenario.estimated_mass_kg:g}kg"
    extras += _delay_profile_tag(scenario.extensions.delay_profile)
    if scenario.extensions.mass_estimator is not None:
        extras += f"_est-{scenario.extensions.mass_estimator.name}"
    return extras + _load_events_tag(scenario.extensions.load_events)


def bump_recording_name(s: BumpScenario) -> str:
    """recordings/NAME for a bump: mass, delay, bump, effects and controllers in the name."""
    names = "-".join(c.spec_name for c in s.controllers)
    return (f"bump_{s.car.sprung_mass_kg:g}kg_{s.delay_s * 1e3:g}ms_{s.bump.height_m:g}m_"
            f"{s.bump.speed_m_per_s * 3.6:g}kmh{_extras(s)}_{names}.rrd")


def random_recording_name(s: RandomScenario) -> str:
    """recordings/NAME for random roads: class, mass, delay, speed, roads, seed, controllers."""
    names = "-".join(c.spec_name for c in s.controllers)
    return (f"random_{s.road_class}_{s.sprung_masses_kg[0]:g}kg_{s.delays_s[0] * 1e3:g}ms_"
            f"{s.speed_m_per_s * 3.6:g}kmh_{s.n_roads}roads_seed{s.seed}{_extras(s)}_{names}.rrd")
