"""Whole-body vibration comfort of ISO 2631-1:1997: frequency weighting and the comfort metrics.

A pure analysis module: samples of an acceleration [m/s^2] in, weighted acceleration and
numbers out. Nothing here knows about the quarter car; the bump and random-road outputs call
`comfort_metrics` on the sprung acceleration.

What is computed, and where each constant comes from
----------------------------------------------------
The text of ISO 2631-1:1997 itself was not available when this was written. Every constant
below was taken from public reprints of ISO 2631-1 / ISO 8041 and cross-checked between them:

* Filter constants f1..f6, Q1..Q6, K (ISO 2631-1 Table A.2 = ISO 8041-1:2017 Table 3): Larson
  Davis HVM200 Reference Manual, Table 3.1 "Parameters and transfer functions of the
  frequency weightings (source: ISO 8041)"; Svantek SV/SLA-PA201 manual, Appendix 3, Table 1;
  jmrplens/phonometry `src/phonometry/vibration/human/exposure.py` (ISO 8041-1:2017 Table 3);
  Project Chrono `src/chrono/utils/ChFilters.cpp`, class `ChISO2631_1_Wk`. All four agree on
  every value of Wk, Wd, Wc, We, Wj and Wf. Q1 = Q2 = 1/sqrt(2) (Butterworth band limiting).
* Transfer functions (ISO 2631-1 Annex A, ISO 8041-1 Formulae (1)-(5)), same sources, with
  s = j 2 pi f and omega_i = 2 pi f_i:
      band limiting, high-pass  H_h = 1 / (1 + omega1/(Q1 s) + (omega1/s)^2)
      band limiting, low-pass   H_l = 1 / (1 + s/(Q2 omega2) + (s/omega2)^2)
      a-v transition            H_t = K (1 + s/omega3) / (1 + s/(Q4 omega4) + (s/omega4)^2)
      upward step               H_s = (1 + s/(Q5 omega5) + (s/omega5)^2)
                                      / (1 + s/(Q6 omega6) + (s/omega6)^2) * (omega5/omega6)^2
      weighting                 H = H_h H_l H_t H_s,  weighting factor W(f) = |H(j 2 pi f)|.
  The factor (omega5/omega6)^2 ~ 0.50 is the upward step's gain at low frequency (it rises
  to 1 at high frequency): without it Wk comes out twice too large at every frequency (0.96
  instead of 0.48 at 1 Hz, 2.1 instead of 1.05 at 6.3 Hz). An infinite f_i
  removes its factor (f3 = f4 = inf: H_t = K; f3 = inf alone, as in Wf: H_t is a second-order
  low-pass; f5 = f6 = inf: H_s = 1).
* Checks of the filters (in tests/test_comfort.py): ISO 2631-1 Table 3 (weighting factors at
  the one-third-octave centres 0.1-400 Hz, as transcribed in public code: the print itself was
  not read), the ISO 8041-1:2017 Annex B design-goal factors and the Table 4/5 tolerances
  (+12/-11 % in 0.631-63.1 Hz, +26/-21 % in 0.251-0.631 and 63.1-158.5 Hz), and the ISO
  8041-1:2017 Table 8 signal-burst indications (all as transcribed in jmrplens/phonometry
  `tests/reference_data/vibration.py` and `src/phonometry/vibration/human/signal_burst.py`).
* Metrics (ISO 2631-1 eqs. (1)-(5), clause 6; as reprinted in phonometry `exposure.py` and
  in the Svantek SVAN 106 manual, Appendix D):
      a_w   = [ (1/T) int_0^T a_w(t)^2 dt ]^(1/2)                          eq. (1)   [m/s^2]
      running r.m.s., linear, integration time tau = 1 s:
      a_w(t0) = [ (1/tau) int_{t0-tau}^{t0} a_w(t)^2 dt ]^(1/2)              eq. (2)   [m/s^2]
      MTVV  = max_t0 a_w(t0)                                                eq. (4)   [m/s^2]
      VDV   = [ int_0^T a_w(t)^4 dt ]^(1/4)  (no division by T)             eq. (5)   [m/s^1.75]
      crest factor = max |a_w(t)| / a_w; the basic (r.m.s.) method is normally sufficient for
      crest factors <= 9 (clause 6.2.1).
  Clause 6.3.3: the additional methods (MTVV, VDV) matter when MTVV / a_w > 1.5 or
  VDV / (a_w T^(1/4)) > 1.75. These three thresholds agree across several independent public
  implementations; they are not confirmed against the ISO print.
* Annex C (C.2.3), likely reactions to vibration in public transport, applied here to a_w
  of one axis (the standard applies it to the vibration total value a_v, eq. (10), which for
  a single measured axis with k = 1 is a_w). The ranges overlap in the standard itself:
      < 0.315 not uncomfortable; 0.315-0.63 a little uncomfortable; 0.5-1 fairly
      uncomfortable; 0.8-1.6 uncomfortable; 1.25-2.5 very uncomfortable; > 2 extremely
      uncomfortable  [m/s^2].
  Confirmed in secondary public code only, not against the ISO print.

Time-domain weighting
---------------------
`weight` simulates the analog filter H exactly for the input that is linear between samples
(first-order hold): the filter is written in modal form (partial fractions over the poles of
the stages, which are known in closed form), each mode z' = p z + u is discretised exactly for
a linear input (phi-functions from the matrix exponential, as `scipy.signal.lsim` does for
the whole state) and run by `scipy.signal.lfilter`. Should the modal form be ill-conditioned
(nearly repeated poles in a user-built `Weighting`), `scipy.signal.lsim` on a cascade
state-space realisation is used instead, which is the same mathematics, slower. Both start at
rest at t_0. A bilinear transform is not used: at 1 kHz sampling its error reaches 3 % at
80 Hz. Note what "exact" means: a sampled sine, read as piecewise linear, carries its
fundamental at amplitude sinc^2(f dt) times the sine's (-0.08 % at 16 Hz, dt = 1e-3 s).
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import linalg

from suite.errors import InputError
from suite.files import json_value

# -- constants of the standard ----------------------------------------------------------------

#: Integration time of the running r.m.s. whose maximum is the MTVV (ISO 2631-1 6.3.1, "slow").
MTVV_INTEGRATION_TIME_S = 1.0
#: Crest factor up to which the basic r.m.s. method is normally sufficient (ISO 2631-1 6.2.1).
CREST_FACTOR_LIMIT = 9.0
#: MTVV / a_w above which the additional methods are advised (ISO 2631-1 6.3.3, eq. (6)).
MTVV_RATIO_LIMIT = 1.5
#: VDV / (a_w T^(1/4)) above which the additional methods are advised (ISO 2631-1 6.3.3, eq. (7)).
VDV_RATIO_LIMIT = 1.75

#: ISO 2631-1 Annex C.2.3, (label, lower, upper) in m/s^2. The ranges overlap on purpose (the
#: standard's own table); the end classes are open ("less than 0.315", "greater than 2"), the
#: others closed.
COMFORT_REACTIONS: tuple[tuple[str, float, float], ...] = (
    ("not uncomfortable", 0.0, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, math.inf),
)

_BUTTERWORTH_Q = 1.0 / math.sqrt(2.0)

# -- numerical tolerances -----------------------------------------------------------------------

#: The modal (partial-fraction) form is used only if its frequency response equals the
#: factored H to this fraction of the peak gain on 0.01 Hz - 3 kHz (for a sine, an error of
#: this fraction of its amplitude in a_w). The six weightings of the standard reach ~2e-15;
#: repeated poles give inf/nan residues, nearly repeated ones a large error.
_MODAL_CHECK_REL = 1e-10
#: A discard_s that is a whole number of steps up to round-off (0.3 / 1e-3 = 299.99999999999994)
#: counts as that whole number.
_WHOLE_STEPS_REL = 1e-9


def _is_number(value: Any) -> bool:
    """A real number (int, float, numpy scalar), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class Weighting:
    """A frequency weighting of ISO 2631-1 Annex A (ISO 8041-1 Table 3): corner frequencies
    [Hz] and quality factors of the four stages H_h (f1, Q1), H_l (f2, Q2), H_t (zero f3,
    poles f4, Q4, gain K) and H_s (zeros f5, Q5, poles f6, Q6). There is no Q3: f3 is a real
    zero. An infinite frequency removes its factor (module docstring); its Q is then None."""

    name: str
    f1_hz: float
    f2_hz: float
    f3_hz: float
    f4_hz: float
    q4: float | None
    f5_hz: float
    q5: float | None
    f6_hz: float
    q6: float | None
    k: float = 1.0
    q1: float = _BUTTERWORTH_Q
    q2: float = _BUTTERWORTH_Q

    def __post_init__(self) -> None:
        def finite_positive(field: str, value: Any) -> None:
            if not _is_number(value) or not math.isfinite(value) or value <= 0:
                raise InputError(f"weighting {self.name!r}: {field} must be finite and > 0, "
                                 f"got {value!r}")

        def positive_or_inf(field: str, value: Any) -> None:
            if not _is_number(value) or math.isnan(value) or value <= 0:
                raise InputError(f"weighting {self.name!r}: {field} must be > 0 or inf, "
                                 f"got {value!r}")

        for field in ("f1_hz", "f2_hz", "k", "q1", "q2"):
            finite_positive(field, getattr(self, field))
        for field in ("f3_hz", "f4_hz", "f5_hz", "f6_hz"):
            positive_or_inf(field, getattr(self, field))
        if math.isfinite(self.f3_hz) and not math.isfinite(self.f4_hz):
            raise InputError(f"weighting {self.name!r}: a finite f3_hz = {self.f3_hz!r} needs a "
                             f"finite f4_hz (H_t would not be proper), got {self.f4_hz!r}")
        if math.isfinite(self.f5_hz) != math.isfinite(self.f6_hz):
            raise InputError(f"weighting {self.name!r}: f5_hz and f6_hz must both be finite or "
                             f"both inf, got {self.f5_hz!r} and {self.f6_hz!r}")
        for f_field, q_field in (("f4_hz", "q4"), ("f5_hz", "q5"), ("f6_hz", "q6")):
            if math.isfinite(getattr(self, f_field)):
                finite_positive(q_field, getattr(self, q_field))


# ISO 2631-1 Table A.2 (module docstring for the sources).
#: Vertical (z) seated, standing, recumbent (except head): the weighting of the sprung
#: acceleration of a car.
WK = Weighting("Wk", f1_hz=0.4, f2_hz=100.0, f3_hz=12.5, f4_hz=12.5, q4=0.63,
               f5_hz=2.37, q5=0.91, f6_hz=3.35, q6=0.91)
#: Horizontal (x, y) seated, standing, recumbent.
WD = Weighting("Wd", f1_hz=0.4, f2_hz=100.0, f3_hz=2.0, f4_hz=2.0, q4=0.63,
               f5_hz=math.inf, q5=None, f6_hz=math.inf, q6=None)
#: Seat back, x.
WC = Weighting("Wc", f1_hz=0.4, f2_hz=100.0, f3_hz=8.0, f4_hz=8.0, q4=0.63,
               f5_hz=math.inf, q5=None, f6_hz=math.inf, q6=None)
#: Rotational vibration.
WE = Weighting("We", f1_hz=0.4, f2_hz=100.0, f3_hz=1.0, f4_hz=1.0, q4=0.63,
               f5_hz=math.inf, q5=None, f6_hz=math.inf, q6=None)
#: Vertical, recumbent, under the head.
WJ = Weighting("Wj", f1_hz=0.4, f2_hz=100.0, f3_hz=math.inf, f4_hz=math.inf, q4=None,
               f5_hz=3.75, q5=0.91, f6_hz=5.32, q6=0.91)
#: Motion sickness (vertical, 0.1-0.5 Hz).
WF = Weighting("Wf", f1_hz=0.08, f2_hz=0.63, f3_hz=math.inf, f4_hz=0.25, q4=0.86,
               f5_hz=0.0625, q5=0.80, f6_hz=0.10, q6=0.80)

WEIGHTINGS: dict[str, Weighting] = {w.name: w for w in (WK, WD, WC, WE, WJ, WF)}


# -- analog filter ---------------------------------------------------------------------------------


def _stages(w: Weighting) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """The four stages H_h, H_l, H_t, H_s as (numerator, denominator) in s, highest power
    first, each denominator monic (so that its roots are the poles with no scaling)."""
    w1, w2 = 2 * math.pi * w.f1_hz, 2 * math.pi * w.f2_hz
    high = (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / w.q1, w1 * w1]))
    low = (np.array([w2 * w2]), np.array([1.0, w2 / w.q2, w2 * w2]))
    if math.isfinite(w.f4_hz):
        w4 = 2 * math.pi * w.f4_hz
        den4 = np.array([1.0, w4 / w.q4, w4 * w4])
        if math.isfinite(w.f3_hz):
            # K (1 + s/w3) w4^2 / (s^2 + w4 s/Q4 + w4^2) = K w4^2/w3 (s + w3) / (...)
            w3 = 2 * math.pi * w.f3_hz
            transition = (w.k * w4 * w4 / w3 * np.array([1.0, w3]), den4)
        else:
            transition = (np.array([w.k * w4 * w4]), den4)
    else:
        transition = (np.array([w.k]), np.array([1.0]))
    if math.isfinite(w.f5_hz):
        w5, w6 = 2 * math.pi * w.f5_hz, 2 * math.pi * w.f6_hz
        # (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2) (w5/w6)^2
        #   = (s^2 + w5 s/Q5 + w5^2) / (s^2 + w6 s/Q6 + w6^2): the (w5/w6)^2 is kept here.
        step = (np.array([1.0, w5 / w.q5, w5 * w5]), np.array([1.0, w6 / w.q6, w6 * w6]))
    else:
        step = (np.array([1.0]), np.array([1.0]))
    return high, low, transition, step


def transfer_function(weighting: Weighting) -> tuple[np.ndarray, np.ndarray]:
    """H(s) = H_h H_l H_t H_s of `weighting` as (numerator, denominator) polynomial
    coefficients in s [s = rad/s], highest power first (the `scipy.signal` convention, e.g.
    `scipy.signal.freqs(*transfer_function(WK), worN=omega)`); shapes (m + 1,), (n + 1,) with
    n the filter order (8 for Wk, 6 for Wd), the denominator monic."""
    num, den = np.array([1.0]), np.array([1.0])
    for b, a in _stages(weighting):
        num, den = np.polymul(num, b), np.polymul(den, a)
    return num, den


def _response(weighting: Weighting, s: np.ndarray) -> np.ndarray:
    """H(s) evaluated stage by stage (better conditioned than the product polynomial)."""
    h = np.ones_like(s, dtype=complex)
    for b, a in _stages(weighting):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return h


def magnitude(weighting: Weighting, frequency_hz: float | np.ndarray) -> float | np.ndarray:
    """Weighting factor W(f) = |H(j 2 pi f)| [dimensionless] at `frequency_hz` [Hz], a scalar
    or an array (any shape; the result has the same shape); frequencies finite and >= 0."""
    f = np.asarray(frequency_hz, dtype=float)
    bad = ~np.isfinite(f) | (f < 0)
    if bad.any():
        raise InputError(f"frequency_hz must be finite and >= 0, got {float(f[bad].ravel()[0])!r}")
    out = np.abs(_response(weighting, 2j * np.pi * f))
    return float(out) if out.ndim == 0 else out


# -- time-domain weighting -------------------------------------------------------------------------


@dataclass(frozen=True)
class _Modal:
    """H(s) = direct + sum_i residues_i / (s - poles_i), shapes (n,)."""

    poles: np.ndarray
    residues: np.ndarray
    direct: float


@functools.lru_cache(maxsize=32)
def _modal(weighting: Weighting) -> _Modal | None:
    """The partial-fraction form of H, or None where it does not reproduce H (repeated poles)."""
    stages = _stages(weighting)
    poles = np.concatenate([np.roots(a).astype(complex) for _, a in stages if a.size > 1])
    num_degree = sum(b.size - 1 for b, _ in stages)
    direct = float(np.prod([b[0] for b, _ in stages])) if num_degree == poles.size else 0.0
    residues = np.empty_like(poles)
    with np.errstate(all="ignore"):
        for i, p in enumerate(poles):
            numerator = np.prod([np.polyval(b, p) for b, _ in stages])
            residues[i] = numerator / np.prod(np.delete(p - poles, i))
        modal = _Modal(poles, residues, direct)
        s = 2j * np.pi * np.logspace(-2, 3.5, 400)
        exact = _response(weighting, s)
        approx = direct + (residues[None, :] / (s[:, None] - poles[None, :])).sum(axis=1)
        error = np.max(np.abs(approx - exact))
    if not np.isfinite(error) or error > _MODAL_CHECK_REL * np.max(np.abs(exact)):
        return None
    return modal


@functools.lru_cache(maxsize=64)
def _modal_steps(weighting: Weighting, timestep_s: float):
    """Per mode the exact first-order-hold step z_{k+1} = E z_k + b0 u_k + b1 u_{k+1} of
    z' = p z + u: E = exp(p h), b0 = h (phi1 - phi2), b1 = h phi2, with phi1(x) = (e^x - 1)/x
    and phi2(x) = (e^x - 1 - x)/x^2 read from the exponential of [[x, 1, 0], [0, 0, 1],
    [0, 0, 0]] (accurate also for |x| << 1, where the closed forms cancel)."""
    modal = _modal(weighting)
    h = timestep_s
    steps = []
    for p in modal.poles:
        m = np.array([[p * h, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]], dtype=complex)
        e = linalg.expm(m)
        phi1, phi2 = e[0, 1], e[0, 2]
        steps.append((e[0, 0], h * (phi1 - phi2), h * phi2))
    return modal, tuple(steps)


def _state_space(weighting: Weighting) -> Any:
    """A cascade (series) state-space realisation of H, stage by stage (a
    scipy.signal.StateSpace)."""
    from scipy import signal
    a = np.zeros((0, 0))
    b = np.zeros((0, 1))
    c = np.zeros((1, 0))
    d = np.ones((1, 1))
    for num, den in _stages(weighting):
        a2, b2, c2, d2 = signal.tf2ss(num, den) if den.size > 1 else (
            np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[num[0]]]))
        n1, n2 = a.shape[0], a2.shape[0]
        a = np.block([[a, np.zeros((n1, n2))], [b2 @ c, a2]])
        b = np.vstack([b, b2 @ d])
        c = np.hstack([d2 @ c, c2])
        d = d2 @ d
    return signal.StateSpace(a, b, c, d)


def _check_record(acceleration_m_per_s2: Any, timestep_s: Any) -> tuple[np.ndarray, float]:
    if not _is_number(timestep_s):
        raise InputError(f"timestep_s must be a number, got {timestep_s!r}")
    dt = float(timestep_s)
    if not math.isfinite(dt) or dt <= 0:
        raise InputError(f"timestep_s must be finite and > 0, got {timestep_s!r}")
    try:
        a = np.asarray(acceleration_m_per_s2, dtype=float)
    except (TypeError, ValueError):
        raise InputError("acceleration_m_per_s2 must be a 1-D array of numbers, got "
                         f"{type(acceleration_m_per_s2).__name__}") from None
    if a.ndim != 1:
        raise InputError(f"acceleration_m_per_s2 must be 1-D (samples on t_k = k dt), got shape "
                         f"{a.shape}")
    if a.size < 2:
        raise InputError(f"acceleration_m_per_s2 needs at least 2 samples, got {a.size}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise InputError(f"acceleration_m_per_s2[{bad[0]}] = {float(a[bad[0]])!r} is not finite "
                         f"({bad.size} non-finite sample(s))")
    return a, dt


def weight(acceleration_m_per_s2: np.ndarray, timestep_s: float,
           weighting: Weighting = WK) -> np.ndarray:
    """The frequency-weighted acceleration a_w(t_k) [m/s^2], shape (n,), of the acceleration
    samples `acceleration_m_per_s2` [m/s^2], shape (n,), n >= 2, on t_k = k `timestep_s` [s].

    The analog filter H of `weighting` is simulated exactly for the input that is linear
    between samples, starting at rest at t_0 (module docstring). Non-finite samples, fewer
    than 2 samples or a time step that is not finite and > 0 are an InputError."""
    # scipy.signal is imported here, where it runs: importing it costs ~0.75 s of CPU (its
    # docstrings are parsed), which every process that never weights a record would pay.
    from scipy import signal

    a, dt = _check_record(acceleration_m_per_s2, timestep_s)
    if _modal(weighting) is None:
        t = np.arange(a.size) * dt
        _, y, _ = signal.lsim(_state_space(weighting), a, t, interp=True)
        return np.asarray(y, dtype=float).reshape(a.size)
    modal, steps = _modal_steps(weighting, dt)
    u = a.astype(complex)
    y = modal.direct * a
    for p, r, (e, b0, b1) in zip(modal.poles, modal.residues, steps, strict=True):
        if p.imag < 0:
            continue  # the conjugate of a pole with p.imag > 0: counted twice there
        # z_k = e z_{k-1} + b0 u_{k-1} + b1 u_k, z_0 = 0: lfilter's state set so y_0 = 0.
        z, _ = signal.lfilter([b1, b0], [1.0, -e], u, zi=[-b1 * a[0]])
        y = y + (2.0 if p.imag > 0 else 1.0) * (r * z).real
    return y


# -- metrics --------------------------------------------------------------------------------------


def running_rms(weighted_m_per_s2: np.ndarray, timestep_s: float,
                integration_time_s: float = MTVV_INTEGRATION_TIME_S) -> np.ndarray:
    """Linear running r.m.s. of ISO 2631-1 eq. (2) [m/s^2] of the weighted acceleration
    `weighted_m_per_s2` [m/s^2], shape (n,): one value per window of m = round(tau / dt)
    samples lying wholly inside the record, shape (n - m + 1,), the j-th ending at t_{j+m-1}.
    The window is tau rounded to whole steps (exact when dt divides tau, e.g. 1e-3 s).
    Empty when the record is shorter than the window."""
    y, dt = _check_record(weighted_m_per_s2, timestep_s)
    if not _is_number(integration_time_s) or not math.isfinite(integration_time_s) \
            or integration_time_s <= 0:
        raise InputError(f"integration_time_s must be finite and > 0, got {integration_time_s!r}")
    m = max(1, round(integration_time_s / dt))
    if y.size < m:
        return np.zeros(0)
    c = np.concatenate([[0.0], np.cumsum(y * y)])
    return np.sqrt(np.maximum(c[m:] - c[:-m], 0.0) / m)


def comfort_reactions(a_w_m_per_s2: float) -> tuple[str, ...]:
    """Every ISO 2631-1 Annex C reaction whose range holds `a_w_m_per_s2` [m/s^2] (finite, >= 0):
    one label or, where the standard's ranges overlap, two (0.55 -> "a little uncomfortable",
    "fairly uncomfortable")."""
    x = float(a_w_m_per_s2)
    if not math.isfinite(x) or x < 0:
        raise InputError(f"a_w_m_per_s2 must be finite and >= 0, got {a_w_m_per_s2!r}")
    first, *middle, last = COMFORT_REACTIONS
    labels = [first[0]] if x < first[2] else []
    labels += [name for name, low, high in middle if low <= x <= high]
    labels += [last[0]] if x > last[1] else []
    return tuple(labels)


@dataclass(frozen=True)
class ComfortMetrics:
    """ISO 2631-1 evaluation of one weighted record of duration T = (kept samples) x dt [s].

    a_w_m_per_s2: weighted r.m.s., eq. (1); peak_m_per_s2: max |a_w(t)|; crest_factor: peak /
    a_w; mtvv_m_per_s2: the largest 1 s linear running r.m.s., eqs. (2), (4) (nan for a record
    shorter than 1 s: no whole window, see `notes`); vdv_m_per_s1_75: eq. (5); the ratios of
    clause 6.3.3 and whether each exceeds its limit (None where the ratio is undefined); the
    Annex C reaction(s) to a_w. `notes` says why a value is nan."""

    weighting: str
    timestep_s: float
    discard_s: float
    duration_s: float
    a_w_m_per_s2: float
    peak_m_per_s2: float
    crest_factor: float
    mtvv_m_per_s2: float
    vdv_m_per_s1_75: float
    mtvv_ratio: float
    vdv_ratio: float
    crest_factor_exceeds_limit: bool | None
    mtvv_ratio_exceeds_limit: bool | None
    vdv_ratio_exceeds_limit: bool | None
    comfort_reactions: tuple[str, ...]
    notes: tuple[str, ...] = ()

    @property
    def basic_method_sufficient(self) -> bool | None:
        """False if any of crest factor, MTVV/a_w, VDV/(a_w T^1/4) exceeds its limit (ISO
        2631-1 6.2.1, 6.3.3); True if all are defined and within; None otherwise."""
        flags = (self.crest_factor_exceeds_limit, self.mtvv_ratio_exceeds_limit,
                 self.vdv_ratio_exceeds_limit)
        if any(f is True for f in flags):
            return False
        return None if any(f is None for f in flags) else True

    def to_json_dict(self) -> dict[str, Any]:
        """The metrics in the suite's JSON convention (`suite.files.json_value`: nan -> null)."""
        return json_value({
            "weighting": self.weighting, "timestep_s": self.timestep_s,
            "discard_s": self.discard_s, "duration_s": self.duration_s,
            "a_w_m_per_s2": self.a_w_m_per_s2, "peak_m_per_s2": self.peak_m_per_s2,
            "crest_factor": self.crest_factor, "mtvv_m_per_s2": self.mtvv_m_per_s2,
            "mtvv_integration_time_s": MTVV_INTEGRATION_TIME_S,
            "vdv_m_per_s1_75": self.vdv_m_per_s1_75,
            "mtvv_ratio": self.mtvv_ratio, "mtvv_ratio_limit": MTVV_RATIO_LIMIT,
            "vdv_ratio": self.vdv_ratio, "vdv_ratio_limit": VDV_RATIO_LIMIT,
            "crest_factor_limit": CREST_FACTOR_LIMIT,
            "crest_factor_exceeds_limit": self.crest_factor_exceeds_limit,
            "mtvv_ratio_exceeds_limit": self.mtvv_ratio_exceeds_limit,
            "vdv_ratio_exceeds_limit": self.vdv_ratio_exceeds_limit,
            "basic_method_sufficient": self.basic_method_sufficient,
            "comfort_reactions": list(self.comfort_reactions), "notes": list(self.notes),
        })


def _exceeds(value: float, limit: float) -> bool | None:
    return None if math.isnan(value) else bool(value > limit)


def comfort_metrics(acceleration_m_per_s2: np.ndarray, timestep_s: float,
                    weighting: Weighting = WK, *, discard_s: float = 0.0) -> ComfortMetrics:
    """ISO 2631-1 comfort metrics of the acceleration samples `acceleration_m_per_s2`
    [m/s^2], shape (n,), on t_k = k `timestep_s` [s], weighted by `weighting` (Wk, vertical,
    by default). The whole record is filtered; the samples with t_k < `discard_s` [s] (a
    lead-in, e.g. the start transient of a random-road run) are then left out of every
    metric, and the duration T is the number of samples kept times dt."""
    a, dt = _check_record(acceleration_m_per_s2, timestep_s)
    if not _is_number(discard_s) or not math.isfinite(discard_s) or discard_s < 0:
        raise InputError(f"discard_s must be finite and >= 0, got {discard_s!r}")
    first = math.ceil(discard_s / dt - _WHOLE_STEPS_REL * max(1.0, discard_s / dt))
    if a.size - first < 2:
        raise InputError(f"discard_s = {discard_s!r} leaves {max(a.size - first, 0)} of the "
                         f"{a.size} samples (dt = {dt!r} s); at least 2 are needed")
    y = weight(a, dt, weighting)[first:]
    duration_s = y.size * dt
    notes = []
    a_w = float(np.sqrt(np.mean(y * y)))
    peak = float(np.max(np.abs(y)))
    vdv = float(np.sum(y ** 4) * dt) ** 0.25
    window = running_rms(y, dt)
    if window.size:
        mtvv = float(np.max(window))
    else:
        mtvv = math.nan
        notes.append(f"MTVV undefined: the record ({duration_s:g} s) is shorter than the "
                     f"{MTVV_INTEGRATION_TIME_S:g} s integration time")
    if a_w > 0:
        crest, mtvv_ratio = peak / a_w, mtvv / a_w
        vdv_ratio = vdv / (a_w * duration_s ** 0.25)
    else:
        crest = mtvv_ratio = vdv_ratio = math.nan
        notes.append("a_w = 0: crest factor and ratios undefined")
    return ComfortMetrics(
        weighting=weighting.name, timestep_s=dt, discard_s=float(discard_s),
        duration_s=duration_s, a_w_m_per_s2=a_w, peak_m_per_s2=peak, crest_factor=crest,
        mtvv_m_per_s2=mtvv, vdv_m_per_s1_75=vdv, mtvv_ratio=mtvv_ratio, vdv_ratio=vdv_ratio,
        crest_factor_exceeds_limit=_exceeds(crest, CREST_FACTOR_LIMIT),
        mtvv_ratio_exceeds_limit=_exceeds(mtvv_ratio, MTVV_RATIO_LIMIT),
        vdv_ratio_exceeds_limit=_exceeds(vdv_ratio, VDV_RATIO_LIMIT),
        comfort_reactions=comfort_reactions(a_w), notes=tuple(notes))
