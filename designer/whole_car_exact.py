"""Exact, LMI-free analysis of a whole car's delayed loop (designer.whole_car_lmi's loops):
H-inf of the road velocities at every wheel to the strut-top accelerations, spectral
abscissa and delay margin, per loop (a load case as the suite simulates it, or the sprung
body scaled so that the corners span their design range) and delay, with designer.exact's
machinery (characteristic roots, delay margin by the pencil sweep, the H-inf sweep band and
its peak refinement); and the frequency response from the road velocities to each corner's
performance outputs (`corner_frequency_response`, what `validate frf` measures on a whole car).

A full car's road warp is an integrator of the road velocities that no force reaches (a
rigid body cannot follow a twisted road; designer.whole_car_lmi): its characteristic
function is s times that of the loop on ker l' (l the warp direction), so stability and the
delay margin are those of the reduced loop V' (A + A_d e^{-s tau}) V, and the transfer
function w -> z1 is finite at s = 0 (the warp's static equilibrium has no acceleration), so
its H-inf norm is swept over omega > 0 on the loop's own matrices.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from designer.errors import CertificateError, ParameterError
from designer.exact import (
    CERT_RTOL,
    PEAK_XTOL,
    PEAKS_REFINED,
    SWEEP_POINTS_PER_DECADE,
    delay_margin_s,
    frequency_response_matrix,
    spectral_abscissa,
    sweep_band_rad_per_s,
)
from designer.whole_car_lmi import Vertex, warp_direction


@dataclass(frozen=True)
class WholeCarExact:
    """Per loop (L,) and delay (D,): hinf (L, D) [(m/s^2)/(m/s)], peak_rad_per_s (L, D),
    spectral_abscissa (L, D) [1/s]; delay_margin_s (L,) [s] (inf: stable at every delay)."""

    labels: tuple[str, ...]
    delay_s: np.ndarray
    hinf: np.ndarray
    peak_rad_per_s: np.ndarray
    spectral_abscissa: np.ndarray
    delay_margin_s: np.ndarray

    @property
    def max_hinf(self) -> float:
        return float(np.max(self.hinf))

    @property
    def is_stable(self) -> bool:
        return bool(np.all(self.spectral_abscissa < 0))

    def to_json_dict(self) -> dict:
        return {"loops": list(self.labels), "delay_s": self.delay_s, "hinf": self.hinf,
                "peak_rad_per_s": self.peak_rad_per_s,
                "spectral_abscissa_per_s": self.spectral_abscissa,
                "delay_margin_s": self.delay_margin_s, "max_hinf": self.max_hinf}


def homogeneous(v: Vertex) -> tuple[np.ndarray, np.ndarray]:
    """(A, A_d) of the loop's characteristic function without the warp root at s = 0."""
    A, A_d = v.plant.A, v.plant.B2 @ v.F
    ell = warp_direction(A, v.plant.B2)
    if ell is None:
        return A, A_d
    n = A.shape[0]
    V = np.linalg.svd(np.eye(n) - np.outer(ell, ell))[0][:, :n - 1]
    return V.T @ A @ V, V.T @ A_d @ V


def hinf(v: Vertex, delay_s: float) -> tuple[float, float]:
    """(H-inf, peak [rad/s]) of w -> z1 of a stable loop at `delay_s` [s], swept over
    omega > 0 (module doc) and refined at the largest local peaks as designer.exact."""
    p = v.plant
    A, A_d, C_d = p.A, p.B2 @ v.F, p.D12 @ v.F
    lo, hi = sweep_band_rad_per_s(*homogeneous(v), delay_s)
    omega = np.geomspace(lo, hi, max(2, int(math.ceil(SWEEP_POINTS_PER_DECADE
                                                      * math.log10(hi / lo))) + 1))

    def sigma(w: np.ndarray) -> np.ndarray:
        G = frequency_response_matrix(A, p.B1, p.C1, A_d, C_d, delay_s, w)
        return np.linalg.svd(G, compute_uv=False)[:, 0]

    mag = sigma(omega)
    k = int(np.argmax(mag))
    best = (float(mag[k]), float(omega[k]))
    interior = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
    for k in interior[np.argsort(-mag[interior])][:PEAKS_REFINED]:
        res = minimize_scalar(lambda w: -float(sigma(np.array([w]))[0]),
                              bounds=(omega[k - 1], omega[k + 1]), method="bounded",
                              options={"xatol": PEAK_XTOL * omega[k + 1]})
        if -res.fun > best[0]:
            best = (float(-res.fun), float(res.x))
    return best


# Each corner's performance outputs of `corner_frequency_response`, in order: the strut-top
# vertical acceleration z1 [(m/s^2)/(m/s)], the strut deflection x1 and the tyre deflection x2
# [m/(m/s)] (the quarter car's, validate.scenarios.frf.OUTPUTS).
CORNER_OUTPUTS = ("sprung_accel", "suspension_deflection", "tyre_deflection")


def corner_frequency_response(v: Vertex, delay_s: float, omega_rad_per_s,
                              road_weights: Sequence[float] | None = None) -> np.ndarray:
    """G(j omega) of the loop `v` at `delay_s` [s] from the road velocity at every wheel to
    each corner's CORNER_OUTPUTS, by designer.exact.frequency_response_matrix: shape
    (k, n_c, 3, n_c) for omega (k,) [rad/s]; with `road_weights` (n_c,) (each wheel's share of
    one road velocity, a four-post rig's pattern) (k, n_c, 3). Finite at every omega > 0, a
    full car's warp integrator included (module doc)."""
    p = v.plant
    n_c, n = p.n_corners, p.A.shape[0]
    C = np.concatenate([p.C1, p.Cx[:, 0], p.Cx[:, 1]])
    C_d = np.concatenate([p.D12 @ v.F, np.zeros((2 * n_c, n))])
    G = frequency_response_matrix(p.A, p.B1, C, p.B2 @ v.F, C_d, delay_s,
                                  np.atleast_1d(np.asarray(omega_rad_per_s, dtype=float)))
    G = G.reshape(G.shape[0], len(CORNER_OUTPUTS), n_c, n_c).transpose(0, 2, 1, 3)
    if road_weights is None:
        return G
    weights = np.asarray(road_weights, dtype=float)
    if weights.shape != (n_c,):
        raise ParameterError(f"road_weights must have one weight per corner ({n_c}), got "
                             f"shape {weights.shape}")
    return G @ weights


def exact_whole_car(vertices: Sequence[Vertex], delay_s: Sequence[float]) -> WholeCarExact:
    """H-inf, spectral abscissa and delay margin of every loop at every delay [s]."""
    delays = np.asarray(delay_s, dtype=float)
    shape = (len(vertices), len(delays))
    h, peak, sa = np.empty(shape), np.empty(shape), np.empty(shape)
    margins = np.empty(len(vertices))
    for a, v in enumerate(vertices):
        A, A_d = homogeneous(v)
        margins[a] = delay_margin_s(A, A_d)
        for b, tau in enumerate(delays):
            sa[a, b] = spectral_abscissa(A, A_d, float(tau))
            h[a, b], peak[a, b] = hinf(v, float(tau)) if sa[a, b] < 0 else (math.inf, math.nan)
    return WholeCarExact(tuple(v.label for v in vertices), delays, h, peak, sa, margins)


def _check_certificate(gamma1: float, grid: WholeCarExact, *, what: str) -> None:
    """CertificateError if a certified gamma_1 lies below the exact H-inf norm of a loop it
    covers, or a covered loop is unstable at a delay of the grid."""
    if not math.isfinite(gamma1):
        return
    if not grid.is_stable:
        raise CertificateError(f"{what}: certified (gamma1 = {gamma1:.6g}) but a loop is "
                               f"unstable on the delay grid")
    if grid.max_hinf > gamma1 * (1 + CERT_RTOL):
        raise CertificateError(f"{what}: certified gamma1 = {gamma1:.8g} is below the exact "
                               f"H-inf norm {grid.max_hinf:.8g}")


@dataclass(frozen=True)
class WholeCarResult:
    """`certify_whole_car`: one certificate per load case (designer.whole_car_lmi: each loop
    as the suite simulates it, every constant delay in [0, tau_bar]), the car's gamma_1 (the
    largest: every load case is covered), and the exact analysis of the same loops."""

    vehicle: str
    certificates: tuple
    exact: WholeCarExact | None

    @property
    def is_feasible(self) -> bool:
        return all(c.is_feasible for c in self.certificates)

    @property
    def gamma1(self) -> float:
        return max(c.gamma1 for c in self.certificates) if self.is_feasible else math.inf

    @property
    def solve_time_s(self) -> float:
        return sum(c.solve_time_s for c in self.certificates)

    def to_json_dict(self) -> dict:
        return {"vehicle": self.vehicle, "certified": self.is_feasible,
                "gamma1": self.gamma1 if math.isfinite(self.gamma1) else "inf",
                "load_cases": [c.to_json_dict() for c in self.certificates],
                "exact": None if self.exact is None else self.exact.to_json_dict()}


def certify_whole_car(car, gains, *, delay_bound_s: float | None = None,
                      gamma2: float | None = None, load_cases: Sequence[str] | None = None,
                      exact_delays: int = 6, extrapolate: bool = False) -> WholeCarResult:
    """Certify static corner `gains` (designer.gains.Gains) on whole car `car` at each of its
    load cases (default all, "empty" first) for the delay bound (default the car's), and run
    the exact analysis of the same loops at `exact_delays` delays in [0, tau_bar] (0: none).
    A certified gamma_1 below an exact H-inf norm raises CertificateError."""
    from designer.parameters import DEFAULT_GAMMA2
    from designer.whole_car_lmi import certify_vertices, load_case_vertex

    tau = car.design.delay_bound_s if delay_bound_s is None else float(delay_bound_s)
    names = car.load_case_names if load_cases is None else tuple(load_cases)
    loops = [load_case_vertex(car, gains, car.load_case(n), extrapolate=extrapolate)
             for n in names]
    certs = tuple(certify_vertices([v], delay_bound_s=tau,
                                   gamma2=DEFAULT_GAMMA2 if gamma2 is None else gamma2)
                  for v in loops)
    exact = exact_whole_car(loops, np.linspace(0.0, tau, exact_delays)) if exact_delays else None
    for c, a in zip(certs, range(len(loops)), strict=True):
        if exact is not None and c.is_feasible:
            _check_certificate(c.gamma1, WholeCarExact(
                exact.labels[a:a + 1], exact.delay_s, exact.hinf[a:a + 1],
                exact.peak_rad_per_s[a:a + 1], exact.spectral_abscissa[a:a + 1],
                exact.delay_margin_s[a:a + 1]), what=f"{car.name} {c.labels[0]}")
    return WholeCarResult(car.name, certs, exact)
