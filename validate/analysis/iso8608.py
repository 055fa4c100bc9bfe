"""The ISO 8608 roughness class of a longitudinal road profile: the displacement PSD G_d(n)
(one-sided, per cycle/m [m^3]) estimated by Welch's method, the fit

    G_d(n) = G_d(n0) (n / n0)^-w,     n0 = 0.1 cycle/m,

and the class A-H that G_d(n0) falls in. The fit is made twice, with the waviness w free and
with w fixed at 2 (ISO 8608's simplified description): the same road can be class B one way
and class A the other, so both are reported.

Settings (stated in every result): Welch with a Hann window of `_WELCH_SEGMENT_M` (100 m; half
the profile when it is shorter than 200 m), 50 % overlap, a linear trend removed from each
segment (the grade is not roughness), density scaling. The fit is a least-squares line in
log G_d against log n over the band ISO 8608 classifies on, 0.011-2.83 cycle/m, narrowed to
what the estimate resolves: from 2 / segment (the lowest bins carry the window's and the
detrending's leakage) up to half the Nyquist frequency 1 / (4 dx) (profilers low-pass
their signal towards Nyquist). Each bin is weighted by its width in log n (1/n for Welch's
evenly spaced bins), so every octave counts alike as in ISO 8608's octave-band fit; without
it the top octave, which holds half the bins, would decide the fit.

Class limits of G_d(n0) [1e-6 m^3] (ISO 8608:2016 Annex C Table C.1, the 1995 edition's
Table 1; as transcribed in public code, e.g. wanglongqi/RoadProfile's `iso_Gdn0`, the upper
limits of A-F, and in validate/sim/roads.py): A < 32, B 32-128, C 128-512, D 512-2048,
E 2048-8192, F 8192-32768, G 32768-131072, H >= 131072 (each class a factor of 4; geometric
means 16, 64, ..., 262144).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from suite.errors import InputError
from validate.analysis.iri import check_uniform_profile

REFERENCE_SPATIAL_FREQ_CYCLE_PER_M = 0.1
_ISO_BAND_CYCLE_PER_M = (0.011, 2.83)
_WELCH_SEGMENT_M = 100.0
_WELCH_OVERLAP = 0.5
_FIXED_WAVINESS = 2.0
# The fit needs this many PSD bins in its band to say anything.
_MIN_FIT_BINS = 8
# (class, lower limit of G_d(n0) [m^3]); the upper limit is the next class's lower limit.
_CLASS_LOWER_LIMITS_M3 = (("A", 0.0), ("B", 32e-6), ("C", 128e-6), ("D", 512e-6),
                          ("E", 2048e-6), ("F", 8192e-6), ("G", 32768e-6), ("H", 131072e-6))


def road_class(g_d_n0_m3: float) -> str:
    """The ISO 8608 class letter of G_d(n0) [m^3] (module docstring)."""
    letter = "A"
    for name, lower in _CLASS_LOWER_LIMITS_M3:
        if g_d_n0_m3 >= lower:
            letter = name
    return letter


@dataclass(frozen=True)
class Iso8608Fit:
    """One fit: G_d(n0) [m^3] at n0 = 0.1 cycle/m, the waviness w (fitted or fixed) and the
    class of G_d(n0)."""

    g_d_n0_m3: float
    waviness: float
    road_class: str
    waviness_fixed: bool

    def to_json_dict(self) -> dict:
        return {"g_d_n0_m3": self.g_d_n0_m3, "waviness": self.waviness,
                "class": self.road_class, "waviness_fixed": self.waviness_fixed}


@dataclass(frozen=True)
class Iso8608Result:
    """The PSD (spatial_freq_cycle_per_m (n_bins,), psd_m3 (n_bins,), Welch's one-sided
    density), the band the fits use [cycle/m], the Welch segment [m], and both fits."""

    spatial_freq_cycle_per_m: np.ndarray
    psd_m3: np.ndarray
    band_cycle_per_m: tuple[float, float]
    welch_segment_m: float
    free: Iso8608Fit
    fixed: Iso8608Fit

    def settings(self) -> str:
        """The PSD and fit settings, in one line."""
        lo, hi = self.band_cycle_per_m
        return (f"Welch, Hann window {self.welch_segment_m:g} m, {_WELCH_OVERLAP:.0%} overlap, "
                f"linear detrend; log-log least squares over {lo:.3g}-{hi:.3g} cycle/m, "
                f"bins weighted by 1/n")

    def to_json_dict(self) -> dict:
        return {"n0_cycle_per_m": REFERENCE_SPATIAL_FREQ_CYCLE_PER_M,
                "band_cycle_per_m": list(self.band_cycle_per_m),
                "welch_segment_m": self.welch_segment_m, "welch_overlap": _WELCH_OVERLAP,
                "welch_window": "hann", "detrend": "linear", "settings": self.settings(),
                "waviness_free": self.free.to_json_dict(),
                "waviness_fixed": self.fixed.to_json_dict()}


def classify(distance_m: np.ndarray, elevation_m: np.ndarray) -> Iso8608Result:
    """The ISO 8608 PSD, fits and classes of a profile (module docstring): distance_m (n,)
    [m] uniformly spaced, elevation_m (n,) [m]. InputError for a profile that is not uniform
    or finite, or too short for _MIN_FIT_BINS bins in the band."""
    dx = check_uniform_profile(distance_m, elevation_m)
    y = np.asarray(elevation_m, dtype=float)
    nperseg = min(round(_WELCH_SEGMENT_M / dx), y.size // 2)
    segment_m = nperseg * dx
    n_lo = max(_ISO_BAND_CYCLE_PER_M[0], 2.0 / segment_m)
    n_hi = min(_ISO_BAND_CYCLE_PER_M[1], 0.25 / dx)
    from scipy.signal import welch  # here, not at import: scipy.signal costs ~0.8 s to import

    n, psd = welch(y, fs=1.0 / dx, window="hann", nperseg=max(nperseg, 1),
                   noverlap=int(nperseg * _WELCH_OVERLAP), detrend="linear", scaling="density")
    band = (n >= n_lo) & (n <= n_hi) & (psd > 0)
    if np.count_nonzero(band) < _MIN_FIT_BINS:
        raise InputError(f"the profile is {(y.size - 1) * dx:g} m long at {dx:g} m: too short "
                         f"for an ISO 8608 PSD fit ({np.count_nonzero(band)} PSD bins in "
                         f"{n_lo:.3g}-{n_hi:.3g} cycle/m, {_MIN_FIT_BINS} needed)")
    log_n = np.log(n[band] / REFERENCE_SPATIAL_FREQ_CYCLE_PER_M)
    log_g = np.log(psd[band])
    weight = 1.0 / n[band]
    slope, intercept = np.polynomial.polynomial.polyfit(log_n, log_g, 1, w=np.sqrt(weight))[::-1]
    free_g = math.exp(intercept)
    fixed_g = math.exp(float(np.sum(weight * (log_g + _FIXED_WAVINESS * log_n)) / np.sum(weight)))
    return Iso8608Result(
        n, psd, (float(n_lo), float(n_hi)), float(segment_m),
        Iso8608Fit(free_g, float(-slope), road_class(free_g), False),
        Iso8608Fit(fixed_g, _FIXED_WAVINESS, road_class(fixed_g), True))
