"""The LMI certificate of Section 3: conditions (35), (36), (39) and (40) for fixed gains K_i.

For known gains K_i the matrix inequalities of the paper are LMIs in
(P_i, Q_i, R_i, S_i, T_i, U, V, W, gamma_1^2). `CertificateProblem` builds them once with
cvxpy, the gains as `cp.Parameter` (DPP: compiled once, re-solved for new gains), and
`CertificateProblem.evaluate(K)` returns a `Certificate`: the smallest gamma_1 the LMIs
certify (the inner problem of eq. (41)) or, for gains the LMIs cannot certify, the paper's
auxiliary beta (minimise beta subject to the LMIs shifted by beta I).

Conditioning. Written in SI units the LMIs have entries up to ~5e3 (k_t/m_u) and the gains
are ~1e3-1e4, and Clarabel answers "inaccurate" or fails (measured). The problem is solved
in scaled coordinates: time t~ = omega_0 t, state x = D x~, input u = sigma_u u~, disturbance
w = sigma_w w~, ride-comfort output z1 = sigma_z z1~. The LMIs of a scaled system are those of
the original under a congruence and a change of variables, so feasibility and the optimal
gamma_1 are unchanged (tests/test_certificate.py checks this numerically); gamma_1 maps back
as gamma_1 = gamma_1~ sigma_z / sigma_w and gamma_2 = gamma_2~ sqrt(omega_0) / sigma_w
(z2 is not scaled; gamma_2 is energy-to-peak, so it carries the time scale).
Measured on 300 random gains (published ones perturbed by 30 %, scaled 0.05-3x, uniform in
[-1e4, 1e4]; both feedbacks): 177 certified, 38 infeasible, 84 pre-screened unstable, one
"solver_failed" (2.05x the published state gains, gamma_1 ~ 114, near the edge of
feasibility, where every Clarabel setting tried stalls at "AlmostSolved").

Reformulations, all exact:
- (39)-(40) are written as P_i - (gamma_1^2/gamma_2^2) C_2i^T C_2i > 0 and
  P_i + P_j - (gamma_1^2/(2 gamma_2^2)) (C_2i + C_2j)^T (C_2i + C_2j) > 0 (Schur complement of
  the paper's 2x2 block forms), which are linear in (P_i, gamma_1^2).
- P_i > 0 is implied by (39) and Q_i > 0 by the (4,4) block -Q_i/tau_bar of (31), so the SDP
  does not carry them; the numpy re-check does.
- (40) is implied by (39): adding (39) for i and j gives P_i + P_j > (g/gamma_2^2)
  (C_2i^T C_2i + C_2j^T C_2j) >= (g/(2 gamma_2^2)) (C_2i + C_2j)^T (C_2i + C_2j), because
  (a + b)^T (a + b) <= 2 (a^T a + b^T b). The fast pass of the gamma_1 SDP leaves it out
  (fewer iterations); its retry, the auxiliary problem (where the beta shift breaks the
  implication) and the numpy re-check keep it.
- Strict inequalities are imposed with a margin `SDP_STRICTNESS` and re-checked in numpy with
  the smaller margin `NUMPY_MARGIN`.

Speed (numbers from `designer bench`, one process, medians).
The first pass of both SDPs runs designer.ipm, an interior-point method compiled with numba
(CVXOPT's algorithm, Clarabel's termination test at SOLVER_TOL) on cvxpy's own problem data,
with the Newton system reduced to a 185 x 185 Schur complement that is formed from the
structure of the 18 x 18 blocks (checked at construction): 10-15 iterations of ~0.8 ms, about
13 ms per feasible evaluation (~10.5 ms IPM, 1.3 ms pre-screen, 1.1 ms numpy re-check) and
24-31 ms per infeasible one (both SDPs), against 36-40 ms and 75-95 ms through cvxpy + Clarabel
measured side by side. On 62 fixed and 300 random gains it gives the same verdicts as Clarabel, gamma_1
within 9e-5 relative (Clarabel's own gamma_1 sits up to 1.3e-4 from the exact optimum of the
stated SDP, because both stop at tolerance 1e-5) and beta within 1.3e-3. Its gamma_1 pass stops
only where the point itself satisfies every block to within strictness - numpy_margin, so that
it passes the numpy re-check (all 362 did); one that fails anyway is retried by Clarabel as
before. Its 185 x 185 Cholesky factorisation runs with one BLAS thread (threadpoolctl): with
OpenBLAS's two threads the solve took 65 ms instead of 11 on a busy machine. The first import compiles
the kernels (~10 s), cached in designer/__pycache__ afterwards (~0.2 s). `solver="clarabel"`
restores the previous path, which is also the fallback when numba is missing or the structure
check fails (`CertificateProblem.ipm_error` says why).
Clarabel (the retry and the fallback) runs with one thread, no chordal decomposition, no presolve
and no equilibration, so that cvxpy's warm-start path `update()`s one solver in place (and
results do not depend on what was solved before), without iterative refinement, at tolerance
SOLVER_TOL = 1e-5, without the implied (40): 11-13 iterations for gains near the published
ones, ~3 ms of CPU per iteration: each factorisation of its KKT system eliminates three dense
171 x 171 Hessian blocks (the 18 x 18 PSD cones) coupled to 117-185 variables, some 25-40
Mflop; calling Clarabel directly with in-place data updates instead of through cvxpy saves only
~3 ms (34 ms). Tried and measured, not kept: the Schur complement of the z1 row (17 x 17 cones:
13 % cheaper iterations, 2-3 more of them), leaving gamma_1^2 > 0 out, leaving (40) out of the
retry too (some infeasible gains then end in solver errors instead of an infeasibility
certificate), Clarabel's chordal decomposition (its largest clique, x/x(t-tau)/x'/x'(theta), is
16 of the 18 rows), qdldl, two threads, other step/regularisation settings, other scalings;
CVXOPT (~100 ms), SDPA (~110 ms, "inaccurate") and SCS (no convergence in 20,000 iterations,
a solution that fails the re-check) through cvxpy. `CertificateProblem` pickles as its
constructor arguments and rebuilds in a worker, so one process per core scales throughput.
Exact pre-screen: gains whose delayed loop is unstable at a vertex for some tau <= tau_bar
cannot satisfy (35) (Pi_ii < 0 alone certifies vertex i for every tau in (0, tau_bar]), so
no SDP is solved for them (`designer.exact.delay_margin_s`, ~0.2 ms per vertex).
"""

from __future__ import annotations

import math
import numbers
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from designer.errors import CertificateError, ParameterError
from designer.gains import Gains
from designer.model import Plant, polytope
from designer.parameters import (
    DEFAULT_GAMMA2,
    DELAY_BOUND_S,
    N_STATES,
    PAPER_CAR,
    PAPER_MASS_RANGE,
    MassRange,
    QuarterCar,
    tyre_hop_floor_gamma1,
)

# Strict LMIs "< 0" are imposed as "<= -SDP_STRICTNESS I" in the scaled problem, whose
# entries are O(1) and whose z1 entry is -1. It costs gamma_1 about 2e-4 relative against the
# non-strict infimum (measured: 11.8570 at 1e-6, 11.8592 at 1e-5, 11.880 at 1e-4 for the
# published state gains), and leaves the solver room to land strictly inside.
SDP_STRICTNESS = 1e-5
# A solution is accepted only if every block, rebuilt in numpy, is definite by this much
# (scaled units): a tenth of the imposed strictness leaves room for the solver's residuals
# at SOLVER_TOL, and it is ~1e6 times the float64 eigenvalue error of these 18x18 blocks
# (norms below ~1e3).
NUMPY_MARGIN = 1e-6
# Clarabel tolerances for the fast pass: the numpy re-check, not the solver's word, decides
# acceptance, so the fast pass only needs to land inside the strictness margin. A pass that
# is inaccurate or fails the re-check is repeated once at ACCURATE_TOL, by a fresh solver with
# iterative refinement and equilibration on (tighter tolerances stall at "AlmostSolved" on gains
# near the feasibility boundary, e.g. twice the published state gains).
SOLVER_TOL = 1e-5
ACCURATE_TOL = 1e-6
SOLVER_MAX_ITER = 100
# Pre-screened gains (delayed loop unstable at a vertex for some tau <= tau_bar) get
# beta = PRESCREEN_BETA_BASE + instability (see `Certificate.beta`). The base is above every
# beta the auxiliary SDP returns (it is bounded by the beta of the zero point,
# `zero_point_beta`, whose maximum over 200 random gains in the paper's search space
# [-1e4, 1e4] is 24), so a GA ranks every stable-but-uncertified gain ahead of every unstable
# one, and unstable ones by how far their vertices' delay margins fall short of tau_bar.
PRESCREEN_BETA_BASE = 1.0e3
# When the gamma_1 SDP fails (numerically) instead of proving infeasibility, the gains count
# as infeasible only if the auxiliary beta exceeds this, ten times the solver tolerance
# (measured: such gains have beta ~ 0.05).
BETA_DECISIVE = 1e-4

STATUS_OPTIMAL = "optimal"
STATUS_INFEASIBLE = "infeasible"
STATUS_UNSTABLE = "prescreened_unstable"
STATUS_NUMPY_FAILED = "numpy_check_failed"
STATUS_SOLVER_FAILED = "solver_failed"


@dataclass(frozen=True)
class Certificate:
    """The result of one evaluation of LMIs (35), (36), (39), (40) for gains K (N, n).

    is_feasible   True only if the SDP solved to "optimal" AND the numpy re-check passed.
    gamma1        certified bound on ||T_z1w||_inf over the mass range and tau in (0, tau_bar]
                  [(m/s^2)/(m/s)]; inf unless is_feasible.
    gamma2        the prescribed GH2 level of (39)-(40): ||z2||_inf < gamma2 ||w||_2 with z2
                  normalised by its hard limits (eq. (9)) and w in m/s [sqrt(s)/m].
    beta          < 0 if feasible: minus `numpy_margin`, a beta at which the certificate's
                  own matrices satisfy the shifted LMIs (an upper bound on the auxiliary
                  problem's minimum, which the SDP does not compute for feasible gains);
                  > 0 if not: the auxiliary problem's minimum (scaled units), or, for
                  status "prescreened_unstable", PRESCREEN_BETA_BASE + instability, the sum
                  over vertices of 0 (delay margin > tau_bar), 1 - margin/tau_bar (stable at
                  tau = 0, not up to tau_bar) or 1 + a/(a + 1/tau_bar) (unstable at tau = 0,
                  spectral abscissa a > 0): in (0, 2N), growing with the instability;
                  nan if the solver failed.
    status        "optimal", "infeasible" (the gamma_1 SDP proved infeasibility and beta > 0,
                  or it failed numerically and beta > BETA_DECISIVE), "prescreened_unstable",
                  "numpy_check_failed", "solver_failed" (the last two are failures, never
                  numbers: gamma1 inf, beta nan).
    numpy_margin  smallest definiteness margin of the numpy re-check (scaled units); nan if
                  nothing was re-checked.
    solve_time_s  wall time of `evaluate`, pre-screen included [s].
    """

    is_feasible: bool
    gamma1: float
    gamma2: float
    beta: float
    status: str
    numpy_margin: float
    solve_time_s: float
    solver_status: str = ""
    iterations: int = 0
    delay_margin_s: tuple[float, ...] = ()
    detail: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def to_json_dict(self) -> dict[str, Any]:
        def num(x: float) -> float | str | None:
            if math.isnan(x):
                return None
            return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")

        return {"certified": bool(self.is_feasible), "gamma1": num(self.gamma1),
                "gamma2": num(self.gamma2), "beta": num(self.beta), "status": self.status,
                "numpy_margin": num(self.numpy_margin), "solver_status": self.solver_status,
                "iterations": self.iterations, "solve_time_s": self.solve_time_s,
                "delay_margin_s": [num(d) for d in self.delay_margin_s]}


@dataclass(frozen=True)
class Scaling:
    """Units of the scaled problem: t = t~/omega_0, x = D x~, u = sigma_u u~, w = sigma_w w~,
    z1 = sigma_z z1~ (module docstring)."""

    time_rad_per_s: float
    state: np.ndarray
    input_n: float
    disturbance: float
    output: float


def default_scaling(car: QuarterCar, vertex_sprung_mass_kg: Sequence[float], *,
                    delay_bound_s: float) -> Scaling:
    """Physical units for the scaled problem: time in units of the delay bound (omega_0 =
    1/tau_bar, so tau~ = 1, capped to the wheel-hop frequency for tiny bounds), deflections in
    units that make the spring rows O(1), the input as force per unit of B2, and sigma_z
    such that gamma_1~ = gamma_1 / (physical floor)."""
    m_s = float(np.mean(vertex_sprung_mass_kg))
    m_u = car.unsprung_mass_kg
    omega_tyre = math.sqrt(car.tyre_stiffness_n_per_m / m_u)
    omega_0 = min(1.0 / delay_bound_s, omega_tyre) if delay_bound_s > 0 else omega_tyre
    omega_body = math.sqrt(car.suspension_stiffness_n_per_m / m_s)
    # x1 in units of 1/omega_body, x2 in units of 1/omega_tyre (per 1 m/s of velocity), so
    # that the spring/kinematic pairs of A~ = D^-1 A D / omega_0 become +-omega/omega_0.
    state = np.array([1.0 / omega_body, 1.0 / omega_tyre, 1.0, 1.0])
    input_n = m_u * omega_0  # B2~ = D^-1 B2 sigma_u / omega_0: the unsprung entry is -1
    disturbance = omega_0 / omega_tyre  # B1~ = D^-1 B1 sigma_w / omega_0: the x2 entry is -1
    floor = max(tyre_hop_floor_gamma1(car, MassRange(min(vertex_sprung_mass_kg),
                                                     max(vertex_sprung_mass_kg))), 1.0)
    output = disturbance * floor
    return Scaling(omega_0, state, input_n, disturbance, output)


def scale_plant(p: Plant, s: Scaling) -> Plant:
    """Vertex matrices of eq. (12) in the scaled coordinates (module docstring): the same
    plant, its matrices in dimensionless units."""
    D = np.diag(s.state)
    Dinv = np.diag(1.0 / s.state)
    w0 = s.time_rad_per_s
    return Plant(A=Dinv @ p.A @ D / w0, B1=Dinv @ p.B1 * s.disturbance / w0,
                 B2=Dinv @ p.B2 * s.input_n / w0, C1=p.C1 @ D / s.output,
                 D12=p.D12 * s.input_n / s.output, C2=p.C2 @ D)


def pi_hat(i: int, j: int, X: dict[str, Any], vx: Sequence[Plant], F: Sequence[Any], *,
           tau_bar: float, bmat, D11: Sequence[np.ndarray] | None = None) -> Any:
    """Pi-hat_ij of eqs. (33)-(34) for i != j, or Pi-hat_ii of eqs. (31)-(32) for i == j.

    Works on numpy arrays and cvxpy expressions alike (`bmat` is np.block or cp.bmat), so the
    SDP and its numpy re-check are built by the same formulas; the formulas themselves are
    tested against eq. (29) built directly at alpha (eq. (30)) and against the exact H-inf norm.
    X holds lists P, Q, R, S, T (one (n, n) per vertex), U, V, W (n, n) and g11, the weight
    gamma_1^2 on w as an (n_w, n_w) block; F[i] = K_i C is the state gain (n_u, n) of vertex
    i; vx the vertices (A, B1, B2, C1, D12). The quarter car has n = 4, n_w = n_z = 1; the
    whole car (designer.whole_car_lmi) vector w and z1, a weight matrix g11, and a feedthrough
    D11[i] (n_z, n_w) from w to z1 (None: none). Pi-hat_ii is half of the pair formula at
    j = i. The lower triangle is the transpose of the upper one, so the result is exactly
    symmetric. Shape (4 n + n_w + n_z)^2: (18, 18) for the quarter car.
    """
    P, Q, R, S, T = (X[k] for k in "PQRST")
    U, V, W, g11 = X["U"], X["V"], X["W"], X["g11"]
    a, b = vx[i], vx[j]
    n, n_w, n_z = a.A.shape[0], a.B1.shape[1], a.C1.shape[0]
    Rs, Ss, Ts = R[i] + R[j], S[i] + S[j], T[i] + T[j]
    Ps, Qs = P[i] + P[j], Q[i] + Q[j]
    As = a.A + b.A
    B1s = a.B1 + b.B1
    BK = a.B2 @ F[j] + b.B2 @ F[i]  # B_2i K_j C + B_2j K_i C, (n, n)
    C1s = (a.C1 + b.C1).T  # (C_1i + C_1j)^T, (n, n_z)
    DK = (a.D12 @ F[j] + b.D12 @ F[i]).T  # (D_12i K_j C + D_12j K_i C)^T, (n, n_z)
    p11 = Rs + Rs.T - U @ As - As.T @ U.T
    p12 = -Rs + Ss.T - U @ BK - As.T @ V.T
    p13 = Ps + 2 * U + Ts.T - As.T @ W.T
    p22 = -Ss - Ss.T - V @ BK - BK.T @ V.T
    p23 = 2 * V - Ts.T - BK.T @ W.T
    p33 = tau_bar * Qs + 2 * W + 2 * W.T
    p14, p24, p34 = -Rs, -Ss, -Ts
    p15, p25, p35 = -U @ B1s, -V @ B1s, -W @ B1s
    p44 = -Qs / tau_bar
    p55 = -2 * g11
    z41, z4z = np.zeros((n, n_w)), np.zeros((n, n_z))
    p56 = np.zeros((n_w, n_z)) if D11 is None else (D11[i] + D11[j]).T
    rows = [
        [p11, p12, p13, p14, p15],
        [p12.T, p22, p23, p24, p25],
        [p13.T, p23.T, p33, p34, p35],
        [p14.T, p24.T, p34.T, p44, z41],
        [p15.T, p25.T, p35.T, z41.T, p55],
    ]
    for row, c in zip(rows, (C1s, DK, z4z, z4z, p56), strict=True):
        row.append(c)
    rows.append([C1s.T, DK.T, z4z.T, z4z.T, p56.T, -2 * np.eye(n_z)])  # the z1 row, -I (-2I)
    M = bmat(rows)
    return 0.5 * M if i == j else M


def gh2_block(i: int, j: int, X: dict[str, Any], vx: Sequence[Plant], *,
              gamma2: float) -> Any:
    """Eq. (39) (i == j) or eq. (40) (i != j) as the Schur complement linear in
    (P, gamma_1^2): P_i - (g/gamma_2^2) C_2i^T C_2i, or P_i + P_j - (g/(2 gamma_2^2))
    (C_2i + C_2j)^T (C_2i + C_2j); must be > 0. Shape (4, 4)."""
    g = X["g11"][0, 0] if isinstance(X["g11"], np.ndarray) else X["g11"]
    if i == j:
        C2 = vx[i].C2
        return X["P"][i] - (g / gamma2**2) * (C2.T @ C2)
    C2 = vx[i].C2 + vx[j].C2
    return X["P"][i] + X["P"][j] - (g / (2 * gamma2**2)) * (C2.T @ C2)


def _vertex_masses_of(mass_range: MassRange | Sequence[float]) -> tuple[float, ...]:
    """The paper's vertex order (m_s,max, m_s,min) for a MassRange (designer/model.py)."""
    if isinstance(mass_range, MassRange):
        return (mass_range.max_kg, mass_range.min_kg)
    masses = tuple(float(m) for m in mass_range)
    if len(masses) < 2 or not all(math.isfinite(m) and m > 0 for m in masses):
        raise ParameterError(f"vertex masses must be >= 2 positive numbers, got {list(masses)}")
    return masses


def vertex_delay_margins_s(plants: Sequence[Plant], F: np.ndarray) -> tuple[float, ...]:
    """The exact delay margin [s] of each vertex loop u = F_i x (F: one row per vertex): the
    pre-screen of every certificate (a loop unstable at a constant delay <= tau_bar, one
    admissible delay, cannot be certified)."""
    from designer.exact import delay_margin_s

    return tuple(float(delay_margin_s(p.A, p.B2 @ F[i:i + 1, :])) for i, p in enumerate(plants))


class CertificateProblem:
    """LMIs (35), (36), (39), (40) for one car, polytope, measurement matrix C, delay bound
    and gamma_2, compiled once; `evaluate(K)` certifies gains K (N, n) [N per unit of y].

    Picklable: the pickle holds only the constructor arguments; unpickling (e.g. in a worker
    process) rebuilds and recompiles the cvxpy problems there.
    """

    def __init__(self, car: QuarterCar = PAPER_CAR,
                 mass_range: MassRange | Sequence[float] = PAPER_MASS_RANGE,
                 C: np.ndarray | None = None, *, delay_bound_s: float = DELAY_BOUND_S,
                 gamma2: float = DEFAULT_GAMMA2, prescreen: bool = True, keep_matrices: bool = False,
                 solver_tol: float = SOLVER_TOL,
                 strictness: float = SDP_STRICTNESS, numpy_margin: float = NUMPY_MARGIN,
                 scaling: Scaling | None = None, solver: str = "ipm") -> None:
        import cvxpy as cp

        self._args = dict(car=car, mass_range=mass_range, C=C, delay_bound_s=delay_bound_s,
                          gamma2=gamma2, prescreen=prescreen, keep_matrices=keep_matrices,
                          solver_tol=solver_tol, strictness=strictness,
                          numpy_margin=numpy_margin, scaling=scaling, solver=solver)
        if solver not in ("ipm", "clarabel"):
            raise ParameterError(f"solver must be 'ipm' or 'clarabel', got {solver!r}")
        if not (isinstance(gamma2, numbers.Real) and math.isfinite(gamma2) and gamma2 > 0):
            raise ParameterError(f"gamma2 must be finite and > 0, got {gamma2!r}")
        if not (math.isfinite(delay_bound_s) and delay_bound_s > 0):
            raise ParameterError(f"delay_bound_s must be finite and > 0, got {delay_bound_s!r}")
        self.car = car
        self.vertex_sprung_mass_kg = _vertex_masses_of(mass_range)
        self.mass_range = MassRange(min(self.vertex_sprung_mass_kg),
                                    max(self.vertex_sprung_mass_kg))
        self.C = np.eye(N_STATES) if C is None else np.asarray(C, dtype=float)
        if self.C.ndim != 2 or self.C.shape[1] != N_STATES:
            raise ParameterError(f"C must be n x {N_STATES}, got shape {self.C.shape}")
        self.delay_bound_s = float(delay_bound_s)
        self.gamma2 = float(gamma2)
        self.prescreen = prescreen
        self.keep_matrices = keep_matrices
        self.strictness, self.numpy_margin = float(strictness), float(numpy_margin)
        self.plants = polytope(car, self.vertex_sprung_mass_kg)
        self.scaling = scaling or default_scaling(car, self.vertex_sprung_mass_kg,
                                                  delay_bound_s=self.delay_bound_s)
        self.vertices = [scale_plant(p, self.scaling) for p in self.plants]
        self.floor_gamma1 = tyre_hop_floor_gamma1(car, self.mass_range)
        s = self.scaling
        self._tau_bar = self.delay_bound_s * s.time_rad_per_s
        self._gamma2 = self.gamma2 * s.disturbance / math.sqrt(s.time_rad_per_s)
        N, n = len(self.vertices), N_STATES
        self.pairs = [(i, j) for i in range(N) for j in range(i, N)]

        self._F = [cp.Parameter((1, n), name=f"F{i}") for i in range(N)]
        X = {"P": [cp.Variable((n, n), symmetric=True, name=f"P{i}") for i in range(N)],
             "Q": [cp.Variable((n, n), symmetric=True, name=f"Q{i}") for i in range(N)],
             "R": [cp.Variable((n, n), name=f"R{i}") for i in range(N)],
             "S": [cp.Variable((n, n), name=f"S{i}") for i in range(N)],
             "T": [cp.Variable((n, n), name=f"T{i}") for i in range(N)],
             "U": cp.Variable((n, n), name="U"), "V": cp.Variable((n, n), name="V"),
             "W": cp.Variable((n, n), name="W")}
        self._g = cp.Variable(nonneg=True, name="gamma1_sq_scaled")
        X["g11"] = cp.reshape(self._g, (1, 1), order="C")
        self._X = X
        self._beta = cp.Variable(name="beta")
        pis = [pi_hat(i, j, X, self.vertices, self._F, tau_bar=self._tau_bar, bmat=cp.bmat)
               for i, j in self.pairs]
        gh2 = [gh2_block(i, j, X, self.vertices, gamma2=self._gamma2) for i, j in self.pairs]
        self._pi_expressions = pis
        eps = self.strictness
        I18, I4 = np.eye(pis[0].shape[0]), np.eye(n)
        main = [-M - eps * I18 >> 0 for M in pis]
        gh2_strict = [G - eps * I4 >> 0 for G in gh2]
        # (40) is implied by (39) (module docstring): the fast pass leaves it out (12.7 instead
        # of 14.1 iterations for the state gains, 11.5 instead of 13.5 for the output ones);
        # the retry, and the numpy re-check, keep it.
        self.problem = cp.Problem(cp.Minimize(self._g), main + [
            c for (i, j), c in zip(self.pairs, gh2_strict, strict=True) if i == j])
        full_problem = cp.Problem(cp.Minimize(self._g), main + gh2_strict)
        aux = ([self._beta * I18 - M >> 0 for M in pis]
               + [G + self._beta * I4 >> 0 for G in gh2])
        self.aux_problem = cp.Problem(cp.Minimize(self._beta), aux)
        assert self.problem.is_dpp() and self.aux_problem.is_dpp(), "LMIs must be DPP"
        # Equilibration off: our scaling already conditions the data, and Clarabel's update()
        # path keeps the equilibration of the first data it saw, which made a certificate
        # depend (in the 6th digit) on what the problem had evaluated before. Without it the
        # same K gives the same bits whatever came before (tested).
        common = dict(max_threads=1, chordal_decomposition_enable=False, presolve_enable=False,
                      equilibrate_enable=False, max_iter=SOLVER_MAX_ITER)
        tols = ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_infeas_abs", "tol_infeas_rel")
        self._settings = dict(common, iterative_refinement_enable=False,
                              **dict.fromkeys(tols, solver_tol))
        # The accurate retry runs on copies of the two problems (own compile cache, a fresh
        # solver each time, equilibration on), so it never touches the fast pass's solver.
        self._accurate_settings = dict(common, iterative_refinement_enable=True,
                                       equilibrate_enable=True,
                                       **dict.fromkeys(tols, ACCURATE_TOL))
        self._retry = {id(self.problem): full_problem,
                       id(self.aux_problem): cp.Problem(self.aux_problem.objective,
                                                        self.aux_problem.constraints)}
        # The first pass of both SDPs runs designer.ipm (module docstring, "Speed"); the
        # accurate retry stays with Clarabel. Without numba, or if the LMIs no longer have the
        # structure designer.ipm exploits (it checks at construction), every pass is Clarabel.
        self.solver_tol = float(solver_tol)
        self.ipm_error = ""
        self._ipm: dict[int, Any] = {}
        self._ipm_values: dict[int, np.ndarray] | None = None
        if solver == "ipm":
            try:
                from designer.ipm import SDP

                self._ipm = {id(pr): SDP(self, pr, partial(pr.get_problem_data, cp.CLARABEL))
                             for pr in (self.problem, self.aux_problem)}
            except (ImportError, ValueError) as exc:
                self.ipm_error = f"{type(exc).__name__}: {exc}"
        self.solver = "ipm" if self._ipm else "clarabel"

    def __getstate__(self) -> dict[str, Any]:
        return dict(self._args)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state)

    # -- gains ------------------------------------------------------------------------------
    def state_gains(self, K: np.ndarray) -> np.ndarray:
        """F_i = K_i C, shape (N, 4), after checking K (N, n)."""
        K = np.asarray(K, dtype=float)
        N, n = len(self.vertices), self.C.shape[0]
        if K.shape != (N, n):
            raise ParameterError(f"K must have shape ({N}, {n}) (one row per vertex), "
                                 f"got {K.shape}")
        if not np.all(np.isfinite(K)):
            raise ParameterError(f"K must be finite, got {K.tolist()}")
        return K @ self.C

    def _solve(self, problem, *, accurate: bool = False) -> tuple[str, int]:
        """Solve one of the two SDPs; returns (cvxpy status or "error: ...", iterations).
        The import sits here so that `--help` and pickling never import cvxpy eagerly."""
        import cvxpy as cp

        self._ipm_values = None
        if not accurate and id(problem) in self._ipm:
            # The gamma_1 pass stops only where its point can pass the numpy re-check (its
            # slack at least -(strictness - numpy_margin)); the auxiliary beta has no such test.
            slack_tol = (max(self.strictness - self.numpy_margin, 0.0)
                         if problem is self.problem else math.inf)
            res = self._ipm[id(problem)].solve(self._F_scaled, tol=self.solver_tol,
                                               max_iter=SOLVER_MAX_ITER, slack_tol=slack_tol)
            self._ipm_values = res.values
            return res.text, res.iterations
        settings = self._accurate_settings if accurate else self._settings
        if accurate:
            problem = self._retry[id(problem)]
        with warnings.catch_warnings():
            # "Solution may be inaccurate" is handled by the status, not by a warning.
            warnings.simplefilter("ignore", UserWarning)
            try:
                problem.solve(solver=cp.CLARABEL, warm_start=not accurate, **settings)
            except cp.error.SolverError as exc:
                return f"error: {str(exc).splitlines()[0]}", 0
        stats = problem.solver_stats
        return str(problem.status), int(stats.num_iters or 0) if stats else 0

    def _value(self, var) -> Any:
        """A variable's value after the last solve (IPM or Clarabel)."""
        if self._ipm_values is not None:
            return self._ipm_values[var.id]
        return var.value

    def _values(self) -> dict[str, Any] | None:
        X = self._X
        try:
            vals = {k: [np.array(self._value(v), dtype=float) for v in X[k]] for k in "PQRST"}
            vals.update({k: np.array(self._value(X[k]), dtype=float) for k in "UVW"})
            vals["g11"] = np.array([[float(self._value(self._g))]])
        except (TypeError, ValueError):
            return None
        if not all(np.all(np.isfinite(a)) for a in _flatten(vals)):
            return None
        return vals

    def numpy_check(self, vals: dict[str, Any], F_scaled: np.ndarray, *,
                    shift: float = 0.0) -> float:
        """Smallest definiteness margin of every block of (35), (36), (39), (40), P_i > 0,
        Q_i > 0, rebuilt in numpy from the returned matrices (scaled units). Positive means
        every strict inequality holds by that much."""
        Fs = [F_scaled[i:i + 1, :] for i in range(len(self.vertices))]
        margins = []
        for i, j in self.pairs:
            M = pi_hat(i, j, vals, self.vertices, Fs, tau_bar=self._tau_bar, bmat=np.block)
            margins.append(-np.linalg.eigvalsh(M)[-1])
            G = gh2_block(i, j, vals, self.vertices, gamma2=self._gamma2)
            margins.append(np.linalg.eigvalsh(G)[0])
        for k in "PQ":
            margins.extend(np.linalg.eigvalsh(M)[0] for M in vals[k])
        return float(min(margins)) - shift

    def _instability(self, p: Plant, F: np.ndarray, margin_s: float) -> float:
        """One vertex's share of the pre-screen beta: 0 if its delay margin exceeds tau_bar,
        1 - margin/tau_bar in (0, 1] if the loop loses stability for some tau <= tau_bar,
        and 1 + a/(a + 1/tau_bar) in (1, 2) if it is unstable already at tau = 0, with a > 0
        the spectral abscissa of A + B2 K C [1/s]: monotone in how unstable, for ranking."""
        if margin_s > self.delay_bound_s:
            return 0.0
        if margin_s > 0:
            return 1.0 - margin_s / self.delay_bound_s
        a = max(0.0, float(np.max(np.linalg.eigvals(p.A + p.B2 @ F).real)))
        return 1.0 + a / (a + 1.0 / self.delay_bound_s)

    def zero_point_beta(self, K: np.ndarray) -> float:
        """beta of the auxiliary problem at the zero point (all matrices and gamma_1 zero):
        an upper bound on its minimum, > 0 for any gains (the z1 column of (31) is non-zero).
        Only the constant parts of (31)/(33) remain, so this is a function of K alone."""
        F_scaled = self.state_gains(K) @ np.diag(self.scaling.state) / self.scaling.input_n
        Fs = [F_scaled[i:i + 1, :] for i in range(len(self.vertices))]
        n = N_STATES
        zeros = {k: [np.zeros((n, n))] * len(self.vertices) for k in "PQRST"}
        zeros.update({k: np.zeros((n, n)) for k in "UVW"}, g11=np.zeros((1, 1)))
        return max(0.0, *(np.linalg.eigvalsh(pi_hat(i, j, zeros, self.vertices, Fs,
                                                    tau_bar=self._tau_bar, bmat=np.block))[-1]
                          for i, j in self.pairs))

    # -- the certificate --------------------------------------------------------------------
    def evaluate(self, K: np.ndarray) -> Certificate:
        """Certify gains K (N, n): the smallest gamma_1 for which (35), (36), (39), (40) hold.

        Order: exact pre-screen (delay margin of each vertex loop); the gamma_1 SDP with fast
        settings; if its status is not "optimal" or the numpy re-check fails, once more with
        accurate settings; if infeasible, the auxiliary beta SDP. See `Certificate`.
        """
        t0 = time.perf_counter()
        F = self.state_gains(K)
        margins = vertex_delay_margins_s(self.plants, F)

        def result(**kw) -> Certificate:
            kw.setdefault("gamma1", math.inf)
            kw.setdefault("numpy_margin", math.nan)
            return Certificate(gamma2=self.gamma2, delay_margin_s=margins,
                               solve_time_s=time.perf_counter() - t0, **kw)

        if self.prescreen and min(margins) <= self.delay_bound_s:
            deficit = sum(self._instability(p, F[i:i + 1, :], d)
                          for i, (p, d) in enumerate(zip(self.plants, margins, strict=True)))
            return result(is_feasible=False, beta=PRESCREEN_BETA_BASE + deficit,
                          status=STATUS_UNSTABLE)
        F_scaled = F @ np.diag(self.scaling.state) / self.scaling.input_n
        self._F_scaled = F_scaled
        Fs = [F_scaled[i:i + 1, :] for i in range(len(self.vertices))]
        for par, value in zip(self._F, Fs, strict=True):
            par.value = value

        iterations, statuses = 0, []
        margin, vals = math.nan, None
        for accurate in (False, True):
            status, its = self._solve(self.problem, accurate=accurate)
            iterations += its
            statuses.append(status)
            if status.startswith("infeasible"):
                break
            if status == "optimal":
                vals = self._values()
                margin = math.nan if vals is None else self.numpy_check(vals, F_scaled)
                if margin >= self.numpy_margin:
                    break
            vals = None
        if vals is not None:
            s = self.scaling
            gamma1 = math.sqrt(vals["g11"][0, 0]) * s.output / s.disturbance
            if gamma1 < self.floor_gamma1 * (1 - FLOOR_RTOL):
                raise CertificateError(
                    f"certified gamma1 = {gamma1:.6g} is below the physical floor "
                    f"sqrt(k_t m_u)/m_s,min = {self.floor_gamma1:.6g} for K = {K.tolist()}")
            detail = {"matrices_scaled": vals} if self.keep_matrices else {}
            return result(is_feasible=True, gamma1=gamma1, beta=-margin, status=STATUS_OPTIMAL,
                          numpy_margin=margin, solver_status="; ".join(statuses),
                          iterations=iterations, detail=detail)
        # Not certified. The auxiliary problem's beta ranks the gains; it also decides gains
        # whose gamma_1 SDP failed (numerical error, inaccurate, numpy re-check), if its beta
        # is decisively positive.
        proven = statuses[-1].startswith("infeasible")
        for accurate in (False, True):
            aux_status, its = self._solve(self.aux_problem, accurate=accurate)
            iterations += its
            statuses.append(f"aux {aux_status}")
            if aux_status == "optimal":
                break
        beta = float(self._value(self._beta)) if aux_status == "optimal" else math.nan
        if math.isfinite(beta) and beta > (0.0 if proven else BETA_DECISIVE):
            return result(is_feasible=False, beta=beta, status=STATUS_INFEASIBLE,
                          solver_status="; ".join(statuses), iterations=iterations)
        # Neither an accepted certificate nor infeasibility: a failure, never a number.
        failed = STATUS_NUMPY_FAILED if "optimal" in statuses[:2] else STATUS_SOLVER_FAILED
        return result(is_feasible=False, beta=math.nan, status=failed, numpy_margin=margin,
                      solver_status="; ".join(statuses) + f" (beta = {beta:.3g})",
                      iterations=iterations)


# A certified gamma_1 may sit on the floor only up to solver rounding (6 digits, SOLVER_TOL).
FLOOR_RTOL = 1e-6


def _flatten(vals: dict[str, Any]):
    for v in vals.values():
        if isinstance(v, list):
            yield from v
        else:
            yield v


def certify(gains: Gains, *, gamma2: float = DEFAULT_GAMMA2, delay_bound_s: float = DELAY_BOUND_S,
            car: QuarterCar = PAPER_CAR, exact_check: bool = True) -> Certificate:
    """Certify published or designed gains over their own vertices (one-off; a search
    should build one `CertificateProblem` and call `evaluate` many times).

    With `exact_check` (default) the exact analysis of designer.exact runs on its default grid
    (9 masses across the range x 6 delays in [0, tau_bar]) and is kept in
    `detail["exact_grid"]`; a certified gamma_1 below the exact H-inf norm anywhere, below the
    physical floor, or a loop unstable on the grid raises CertificateError.
    """
    from designer.exact import check_certificate, default_grid, exact_grid

    problem = CertificateProblem(car, gains.vertex_sprung_mass_kg, gains.C,
                                 delay_bound_s=delay_bound_s, gamma2=gamma2)
    cert = problem.evaluate(gains.K)
    if not exact_check:
        return cert
    masses, delays = default_grid(problem.mass_range, delay_bound_s)
    grid = exact_grid(gains.K, gains.C, gains.vertex_sprung_mass_kg, car=car,
                      sprung_mass_kg=masses, delay_s=delays)
    if cert.is_feasible:
        check_certificate(cert.gamma1, grid, what=gains.name)
    cert.detail["exact_grid"] = grid
    return cert
