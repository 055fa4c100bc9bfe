"""Roads for a whole car: a left and a right track, met by the front wheels and, a wheelbase
later, by the rear wheels.

A two-track road gives the height of each track at a distance x [m] along the road, the front
axle being at x = 0 at t = 0 and moving at `speed_m_per_s`; `sample_corners` samples it for
every corner of a car on the simulation grid t_k = k dt: a front wheel at x = v t_k, a rear
wheel at x = v t_k - (a + b). The rear wheels therefore see exactly the front wheels' road
delayed by wheelbase / speed (not rounded to a step: the profile is evaluated at the rear
wheel's own position); between samples each corner's road is piecewise linear, as the
quarter car's (`validate.sim.roads.sample`). The rear wheels are taken to run in the front
wheels' paths (the tracks of a car differ by a centimetre or two). A half car runs on the left
track.

Roads:
- `TwoTrackBump`: eq. (43) in distance, z = a/2 (1 - cos(2 pi x / l)) on 0 <= x <= l, on the
  left track, the right one or both (both: pitch only; one side: pitch and roll). At the front
  wheels it is the quarter car's `Bump` sample for sample.
- `Pothole`: the same shape downwards (depth d), on one track or both.
- `TwoTrackRandomRoad`: eqs. (44)-(45) per track with the left/right coherence of an isotropic
  road surface (Dodds & Robson 1973, "The description of road surface roughness", J. Sound
  Vib. 31(2) 175-183: typical roads are homogeneous and isotropic 2-D Gaussian surfaces;
  Kamash & Robson 1978, "The application of isotropy in road surface modelling", J. Sound
  Vib. 57, 89-100: coherences derived from isotropy agree with measured ones). `coherence=
  "in_phase"` makes both tracks the paper's road (the quarter car's, coherence 1).

Isotropic coherency (real, between two parallel lines B apart). With S(Omega) the one-sided
PSD along a line [m^2/(rad/m)], isotropy gives the 2-D spectrum by the inverse Abel transform
of S, and the cross-spectrum of the two lines is then
    S_LR(Omega) = -integral_Omega^inf S'(s) J_0(B sqrt(s^2 - Omega^2)) ds,
(insert the Abel inversion into integral Phi(sqrt(Omega^2 + u^2)) cos(u B) du and integrate
over u first: the inner integral is pi J_0), gamma = S_LR / S. For a single power law
S ~ Omega^-w it is the closed form gamma = 2^(1-nu) / Gamma(nu) (Omega B)^nu K_nu(Omega B),
nu = w / 2 (Omega B K_1(Omega B) for ISO 8608's w = 2). Eq. (44) is a broken power law
(n1 = 2 below Omega_0 = 1 rad/m, n2 = 1.5 above). The choice here is to use the exact
isotropic coherency of that broken law, not a per-branch or local-slope approximation:
above Omega_0 the integral sees only the upper branch, so gamma is exactly the closed form with
nu = n2 / 2 = 0.75; below it the integral splits at Omega_0 into two finite integrals of the
two branches plus the closed-form tail, evaluated numerically (`isotropic_coherency`). (The
per-branch approximation, nu = n1 / 2 = 1 below Omega_0, differs from it by up to 0.075 at
B = 1.5 m, near Omega_0.)

Generation per spectral line (a Cholesky factor of the 2 x 2 cross-spectral matrix
S [[1, gamma], [gamma, 1]]): with s_n, Omega_n, phi_n of eq. (45) (the left track is exactly
the quarter car's `RandomRoad` of the same seed) and independent phases theta_n drawn after
them from the same generator,
    z_L(x) = sum s_n sin(Omega_n x + phi_n),
    z_R(x) = sum s_n [gamma_n sin(Omega_n x + phi_n) + sqrt(1 - gamma_n^2) sin(Omega_n x + theta_n)],
so both tracks have the PSD of eq. (44) and their coherency is gamma_n on line n (the
magnitude-squared coherence that scipy.signal.coherence estimates is gamma^2). Blending phases
(psi_R = c psi_L + (1 - c) psi_independent) does not give coherency c and is not used.

Random roads start flat: every track is faded in by a raised cosine over `ramp_length_m` from
x = 0, so each wheel starts at height 0 on a car in static equilibrium, and the rear wheels
meet the same faded-in road a wheelbase later; a scenario's RMS window begins after the ramp.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np
from scipy import integrate, special

from designer.vehicles import ScenarioDefaults
from validate.errors import RoadError
from validate.sim.roads import (
    REFERENCE_SPATIAL_FREQ_RAD_PER_M,
    ROAD_CLASS_ROUGHNESS_M3,
    MeasuredRoad,
    RandomRoad,
    SampledRoad,
    kmh_to_m_per_s,
)

SIDES = ("left", "right", "both")
COHERENCES = ("isotropic", "in_phase")
# Random roads fade in over this distance [m] (0.5 s at 72 km/h): long against the 0.5 m
# shortest wavelength of eq. (45), so the ramp adds no sharp edge, and short against the
# lead-in a scenario waits before its RMS window.
DEFAULT_RAMP_LENGTH_M = 10.0
# The numerical coherency integrals below Omega_0: absolute error target (gamma is in [0, 1]).
_COHERENCY_QUAD_EPSABS = 1e-10
# Beyond this Omega B, K_nu underflows to 0 and (Omega B)^nu K_nu is 0 to 1e-300: gamma = 0.
_COHERENCY_UNDERFLOW_OMEGA_B = 700.0


class TwoTrackRoad(Protocol):
    """A road of two tracks: its name, the speed it is driven at [m/s] and the height of
    each track [m] at distances x [m] along it (any shape, same shape out)."""

    name: str
    speed_m_per_s: float

    def left_m(self, distance_m: np.ndarray) -> np.ndarray: ...

    def right_m(self, distance_m: np.ndarray) -> np.ndarray: ...


def _require(**values: float) -> None:
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(value) and value > 0):
            raise RoadError(f"{name} must be finite and > 0, got {value!r}")


def _require_side(side: str) -> None:
    if side not in SIDES:
        raise RoadError(f"side must be one of {', '.join(SIDES)}, got {side!r}")


def _cosine_event(distance_m: np.ndarray, height_m: float, length_m: float,
                  start_m: float) -> np.ndarray:
    """height/2 (1 - cos(2 pi (x - start) / length)) on [start, start + length], else 0
    (a negative height: a dip)."""
    x = np.asarray(distance_m, dtype=float) - start_m
    z = 0.5 * height_m * (1.0 - np.cos(2.0 * np.pi * x / length_m))
    return np.where((x >= 0.0) & (x <= length_m), z, 0.0)


class _CosineEventOnTracks:
    """What a bump and a pothole share: a cosine event of `_amplitude_m` (signed) and
    `length_m` under the track(s) named by `side`, starting `start_m` ahead of the front
    wheels, driven at `speed_m_per_s`."""

    length_m: float
    speed_m_per_s: float
    side: str
    start_m: float

    def _check_side_and_start(self) -> None:
        _require_side(self.side)
        if not (math.isfinite(self.start_m) and self.start_m >= 0):
            raise RoadError(f"start_m must be finite and >= 0, got {self.start_m!r}")

    @property
    def _amplitude_m(self) -> float:
        raise NotImplementedError

    @property
    def duration_s(self) -> float:
        """How long one wheel takes to cross the event, l / v0 [s]."""
        return self.length_m / self.speed_m_per_s

    def _track(self, distance_m: np.ndarray, on: bool) -> np.ndarray:
        z = _cosine_event(distance_m, self._amplitude_m, self.length_m, self.start_m)
        return z if on else np.zeros_like(z)

    def left_m(self, distance_m: np.ndarray) -> np.ndarray:
        """The left track's height [m] at distances x [m]."""
        return self._track(distance_m, self.side in ("left", "both"))

    def right_m(self, distance_m: np.ndarray) -> np.ndarray:
        """The right track's height [m] at distances x [m]."""
        return self._track(distance_m, self.side in ("right", "both"))


@dataclass(frozen=True)
class TwoTrackBump(_CosineEventOnTracks):
    """Eq. (43) in distance on one track or both: height a [m], length l [m], driven at v0
    [m/s], starting `start_m` ahead of the front wheels. side "both" is the quarter car's bump
    under every wheel (in phase left/right)."""

    height_m: float = ScenarioDefaults.bump_height_m
    length_m: float = ScenarioDefaults.bump_length_m
    speed_m_per_s: float = kmh_to_m_per_s(ScenarioDefaults.bump_speed_kmh)
    side: str = "both"
    start_m: float = 0.0

    def __post_init__(self) -> None:
        _require(bump_height_m=self.height_m, bump_length_m=self.length_m,
                 speed_m_per_s=self.speed_m_per_s)
        self._check_side_and_start()

    @property
    def name(self) -> str:
        return f"bump-{self.side}"

    @property
    def _amplitude_m(self) -> float:
        return self.height_m


@dataclass(frozen=True)
class Pothole(_CosineEventOnTracks):
    """A cosine dip of depth d [m] and length l [m] on one track or both, driven at v0 [m/s],
    starting `start_m` ahead of the front wheels."""

    depth_m: float
    length_m: float
    speed_m_per_s: float
    side: str = "left"
    start_m: float = 0.0

    def __post_init__(self) -> None:
        _require(pothole_depth_m=self.depth_m, pothole_length_m=self.length_m,
                 speed_m_per_s=self.speed_m_per_s)
        self._check_side_and_start()

    @property
    def name(self) -> str:
        return f"pothole-{self.side}"

    @property
    def _amplitude_m(self) -> float:
        return -self.depth_m


# -- coherence -------------------------------------------------------------------------------


def power_law_isotropic_coherency(spatial_freq_rad_per_m: np.ndarray | float,
                                  track_width_m: float, *, waviness: float) -> np.ndarray:
    """gamma(Omega) = 2^(1-nu) / Gamma(nu) (Omega B)^nu K_nu(Omega B), nu = w / 2: the real
    coherency of two lines B [m] apart on an isotropic surface whose line PSD is a power law
    Omega^-w (module doc). Omega [rad/m] > 0, any shape."""
    nu = waviness / 2.0
    x = np.asarray(spatial_freq_rad_per_m, dtype=float) * track_width_m
    with np.errstate(over="ignore", invalid="ignore"):
        gamma = 2.0 ** (1.0 - nu) / special.gamma(nu) * x ** nu * special.kv(nu, x)
    return np.where(x > _COHERENCY_UNDERFLOW_OMEGA_B, 0.0, gamma)


def isotropic_coherency_integral(spatial_freq_rad_per_m: float, track_width_m: float, *,
                                 psd_slope, low_m: float, high_m: float) -> float:
    """-integral_low^high S'(s) J_0(B sqrt(s^2 - Omega^2)) ds for one frequency Omega
    [rad/m] (low >= Omega): the part of the cross-spectrum S_LR (module doc) that a stretch
    of the line PSD contributes. `psd_slope(s)` is S'(s)."""
    omega, b = spatial_freq_rad_per_m, track_width_m

    def integrand(s: float) -> float:
        return -psd_slope(s) * special.j0(b * math.sqrt(max(s * s - omega * omega, 0.0)))

    value, _ = integrate.quad(integrand, low_m, high_m, epsabs=_COHERENCY_QUAD_EPSABS,
                              limit=200)
    return value


def isotropic_coherency(spatial_freq_rad_per_m: np.ndarray | float, track_width_m: float, *,
                        low_exponent: float = 2.0, high_exponent: float = 1.5) -> np.ndarray:
    """The exact real coherency gamma(Omega) of two lines B [m] apart on an isotropic surface
    whose line PSD is eq. (44) (n1 = `low_exponent` below Omega_0 = 1 rad/m, n2 above), at
    Omega [rad/m] > 0 (module doc: closed form above Omega_0, integrals below). Shape of
    Omega."""
    _require(track_width_m=track_width_m, low_exponent=low_exponent, high_exponent=high_exponent)
    given = np.asarray(spatial_freq_rad_per_m, dtype=float)
    omega = given.reshape(-1)
    if np.any(~np.isfinite(omega)) or np.any(omega <= 0):
        raise RoadError("spatial frequencies must be finite and > 0")
    o0, n1, n2 = REFERENCE_SPATIAL_FREQ_RAD_PER_M, low_exponent, high_exponent
    upper = power_law_isotropic_coherency(omega, track_width_m, waviness=n2)
    out = np.array(upper, dtype=float)

    def slope(n: float):
        return lambda s: -n / o0 * (s / o0) ** (-n - 1.0)  # S(s) = (s / o0)^-n, S(o0) = 1

    for idx in np.flatnonzero(omega < o0):
        w = float(omega[idx])
        s_line = (w / o0) ** -n1
        tail = (w / o0) ** -n2 * float(upper[idx])  # the n2 law extended down to Omega ...
        tail -= isotropic_coherency_integral(w, track_width_m, psd_slope=slope(n2), low_m=w,
                                             high_m=o0)  # ... minus its part below Omega_0
        low = isotropic_coherency_integral(w, track_width_m, psd_slope=slope(n1), low_m=w,
                                           high_m=o0)
        out[idx] = (low + tail) / s_line
    return out.reshape(given.shape)


@dataclass(frozen=True)
class TwoTrackRandomRoad:
    """Eqs. (44)-(45) on two tracks `track_width_m` apart with the isotropic coherency (or
    "in_phase": both tracks the same), faded in over `ramp_length_m` (module doc).

    The left track is `RandomRoad(roughness_m3, speed_m_per_s, seed, ...)` exactly; the right
    track's extra phases theta_n are drawn after phi_n from the same generator. Fields as
    `RandomRoad` (roughness per Table 3, n1, n2, L, N_f), plus the track width [m].
    """

    roughness_m3: float
    speed_m_per_s: float
    track_width_m: float
    seed: int | np.random.Generator = 0
    coherence: str = "isotropic"
    low_exponent: float = 2.0
    high_exponent: float = 1.5
    segment_length_m: float = 100.0
    n_terms: int = 200
    ramp_length_m: float = DEFAULT_RAMP_LENGTH_M
    name: str = "random"
    left: RandomRoad = field(init=False, repr=False, compare=False)
    right_phases_rad: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _require(track_width_m=self.track_width_m, ramp_length_m=self.ramp_length_m)
        if self.coherence not in COHERENCES:
            raise RoadError(f"coherence must be one of {', '.join(COHERENCES)}, "
                            f"got {self.coherence!r}")
        rng = (self.seed if isinstance(self.seed, np.random.Generator)
               else np.random.default_rng(self.seed) if isinstance(self.seed, int)
               and not isinstance(self.seed, bool) and self.seed >= 0 else None)
        if rng is None:
            raise RoadError(f"seed must be an integer >= 0 or a numpy Generator, got {self.seed!r}")
        left = RandomRoad(self.roughness_m3, self.speed_m_per_s, rng,
                          low_exponent=self.low_exponent, high_exponent=self.high_exponent,
                          segment_length_m=self.segment_length_m, n_terms=self.n_terms,
                          name=self.name)
        theta = rng.uniform(0.0, 2.0 * np.pi, size=int(self.n_terms))
        theta.setflags(write=False)
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "right_phases_rad", theta)

    @classmethod
    def iso_class(cls, road_class: str, *, speed_m_per_s: float, track_width_m: float,
                  seed: int | np.random.Generator = 0, **kwargs) -> TwoTrackRandomRoad:
        """A two-track road of paper Table 3's class "B", "C" or "D"."""
        key = road_class.strip().upper() if isinstance(road_class, str) else road_class
        if key not in ROAD_CLASS_ROUGHNESS_M3:
            raise RoadError(f"unknown road class {road_class!r}; valid classes: "
                            f"{', '.join(ROAD_CLASS_ROUGHNESS_M3)}")
        return cls(ROAD_CLASS_ROUGHNESS_M3[key], speed_m_per_s, track_width_m, seed,
                   name=f"random-{key}", **kwargs)

    @cached_property
    def coherency(self) -> np.ndarray:
        """gamma_n on each line n = 1..N_f, shape (N_f,) (ones when in phase)."""
        if self.coherence == "in_phase":
            return np.ones(self.n_terms)
        return isotropic_coherency(self.left.spatial_freqs_rad_per_m, self.track_width_m,
                                   low_exponent=self.low_exponent,
                                   high_exponent=self.high_exponent)

    @property
    def period_s(self) -> float:
        """L / v0 [s]."""
        return self.left.period_s

    def ramp(self, distance_m: np.ndarray) -> np.ndarray:
        """The fade-in factor at distances x [m]: 0 for x <= 0, raised cosine to 1 at the
        ramp length."""
        x = np.clip(np.asarray(distance_m, dtype=float) / self.ramp_length_m, 0.0, 1.0)
        return 0.5 * (1.0 - np.cos(np.pi * x))

    def _right_unramped(self, distance_m: np.ndarray) -> np.ndarray:
        x = np.asarray(distance_m, dtype=float)
        flat = x.reshape(-1)
        k = self.left.spatial_freqs_rad_per_m
        s = self.left.amplitudes_m
        g = self.coherency
        own = s * g
        other = s * np.sqrt(np.clip(1.0 - g * g, 0.0, 1.0))
        out = np.empty_like(flat)
        chunk = 8192
        for start in range(0, flat.size, chunk):
            xs = flat[start:start + chunk, None] * k[None, :]
            out[start:start + chunk] = (np.sin(xs + self.left.phases_rad[None, :]) @ own
                                        + np.sin(xs + self.right_phases_rad[None, :]) @ other)
        return out.reshape(x.shape)

    def left_m(self, distance_m: np.ndarray) -> np.ndarray:
        """The left track's height [m] at distances x [m] (faded in)."""
        return self.ramp(distance_m) * self.left.elevation_m(distance_m)

    def right_m(self, distance_m: np.ndarray) -> np.ndarray:
        """The right track's height [m] at distances x [m] (faded in)."""
        if self.coherence == "in_phase":
            return self.left_m(distance_m)
        return self.ramp(distance_m) * self._right_unramped(distance_m)


# -- sampling for a car ----------------------------------------------------------------------


@dataclass(frozen=True)
class SampledTwoTrack:
    """A two-track road as each corner of a car meets it, on t_k = k dt, k = 0..n_steps.

    corners (n_c,); displacement_m (n_c, n_steps+1) z_r of each corner's wheel [m];
    velocity_m_per_s (n_c, n_steps) its velocity held over each step [m/s]; distance_m
    (n_c, n_steps+1) where each wheel is along the road [m].
    """

    corners: tuple[str, ...]
    time_s: np.ndarray
    displacement_m: np.ndarray
    velocity_m_per_s: np.ndarray
    distance_m: np.ndarray
    timestep_s: float
    name: str = "road"

    @property
    def n_steps(self) -> int:
        return self.velocity_m_per_s.shape[1]

    def road(self, corner: str) -> SampledRoad:
        """The quarter-car `SampledRoad` under `corner`'s wheel (what its quarter car runs on)."""
        i = self.corners.index(corner)
        return SampledRoad(self.time_s, self.displacement_m[i], self.velocity_m_per_s[i],
                           self.timestep_s)


def wheel_side(corner: str) -> str:
    """"left" or "right": the track a corner's wheel runs on (a half car's on the left)."""
    return "right" if corner.endswith("_right") else "left"


def sample_corners(road: TwoTrackRoad, corners: Sequence[str], *, wheelbase_m: float,
                   duration_s: float, timestep_s: float) -> SampledTwoTrack:
    """`road` under each of `corners` on t_k = k dt over `duration_s`: front wheels at
    x = v t_k, rear wheels at v t_k - wheelbase (module doc)."""
    _require(wheelbase_m=wheelbase_m, duration_s=duration_s, timestep_s=timestep_s)
    n_steps = int(round(duration_s / timestep_s))
    t = np.arange(n_steps + 1) * timestep_s
    x_front = road.speed_m_per_s * t
    distance = np.stack([x_front - (wheelbase_m if c.startswith("rear") else 0.0)
                         for c in corners])
    z = np.stack([(road.right_m if wheel_side(c) == "right" else road.left_m)(distance[i])
                  for i, c in enumerate(corners)])
    return SampledTwoTrack(tuple(corners), t, z, np.diff(z, axis=1) / timestep_s, distance,
                           timestep_s, name=getattr(road, "name", "road"))


# -- a measured profile ----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MeasuredTwoTrack:
    """Two tracks of a measured profile (validate.sim.profiles) at lateral offsets
    `left_offset_m` and `right_offset_m` [m], driven at `speed_m_per_s`: each a
    `validate.sim.roads.MeasuredRoad` from 0 at its first sample (a car in static equilibrium
    starts on it; a per-track constant is a rigid heave and roll, the same front and rear),
    flat at 0 before the start (where the rear wheels begin, a wheelbase behind) and held at
    its last value after the end. A run lasts until the front wheels reach the end
    (`duration_s`). profile: the validate.sim.profiles.RoadProfile it came from; resampled:
    evaluated off its samples; fill_nan: how its NaN were filled; roughness: the IRI and
    ISO 8608 class of each track (validate.scenarios.road.road_roughness)."""

    left: MeasuredRoad
    right: MeasuredRoad
    left_offset_m: float
    right_offset_m: float
    name: str = "measured"
    profile: object = None
    resampled: bool = False
    roughness: tuple = ()
    fill_nan: str | None = None
    side: str = "both"
    start_m: float = 0.0

    @property
    def speed_m_per_s(self) -> float:
        return self.left.speed_m_per_s

    @property
    def length_m(self) -> float:
        return self.left.length_m

    @property
    def duration_s(self) -> float:
        return self.left.duration_s

    def left_m(self, distance_m: np.ndarray) -> np.ndarray:
        return self.left.elevation_at(distance_m)

    def right_m(self, distance_m: np.ndarray) -> np.ndarray:
        return self.right.elevation_at(distance_m)
