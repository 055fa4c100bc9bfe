"""Certificates for a time-varying actuator delay tau(t) in [0, tau_bar], polytopic over the
sprung mass as the paper's LMIs are.

The loop is (14) with u(t - tau(t)): at a constant mass (alpha of eq. (42) fixed in time),

    x' = A(alpha) x + B2(alpha) F(alpha) x(t - tau(t)) + B1(alpha) w,
    z1 = C1(alpha) x + D12(alpha) F(alpha) x(t - tau(t)),      F(alpha) = K(alpha) C,

with K(alpha) of eq. (13), w = road velocity [m/s], z1 = sprung-mass acceleration [m/s^2], and
tau(t) piecewise continuous with values in [0, tau_bar] (jumps allowed: a newer command that
overtakes an older one makes the age of the applied command drop). Two delay classes:

- "rate:MU": tau_dot(t) <= MU < 1 wherever tau is differentiable (so |tau_dot| <= MU too);
- "fast": no bound on tau_dot.

What is certified (both classes, and the paper's constant delay): for zero initial function on
[-tau_bar, 0], every mass in the range and every admissible tau(t), the loop is asymptotically
stable (w = 0) and ||z1||_2 < gamma1 ||w||_2 for every non-zero w in L2 (an L2 / "H-inf" gain
from road velocity to sprung-mass acceleration, in (m/s^2)/(m/s); for a time-varying delay
there is no transfer function, the energy gain is what is bounded), and
||z2||_inf < gamma2 ||w||_2 with z2 of eq. (9) (GH2, eq. (38)), because V >= x^T P(alpha) x.
A constant delay is one admissible tau(t), so gamma1 >= the exact constant-delay H-inf norm at
every mass and every delay in [0, tau_bar] (`certify` checks this against designer.exact).

Do LMIs (31)-(40) as printed already certify a fast-varying delay? Yes, once the functional
(15) is read with the bound in its outer limit, V = x^T P x + int_{-tau_bar}^0 int_{t+s}^t
x'(theta)^T Q x'(theta) dtheta ds (for a constant delay the two readings give the same LMIs).
Proof. V does not contain tau(t), so
    V' = 2 x^T P x' + tau_bar x'^T Q x' - int_{t-tau_bar}^t x'^T Q x'
       <= 2 x^T P x' + tau_bar x'^T Q x' - int_{t-tau(t)}^t x'^T Q x'        (Q > 0),
which is the second line of (17) with tau = tau(t): tau_dot never appears (it would only if
the functional's limit were tau(t), or with a term int_{t-tau(t)}^t x^T Q1 x, which (15) has
not). Eqs. (18), (20) and (21) are identities at each t for the current value tau(t) (Newton-
Leibniz over [t - tau(t), t] and the closed loop with x(t - tau(t))). So (22) and (27) hold at
each t with Pi-bar(tau(t)). With zeta = tau x'(theta), (27)'s integrand is negative for every
non-zero (x, x(t-tau), x', zeta, w) iff Pi-hat(tau) < 0, Pi-hat(tau) being (29) with
-tau^{-1} Q in the (4,4) block; -tau^{-1} Q <= -tau_bar^{-1} Q for 0 < tau <= tau_bar, so
(29) at tau_bar, i.e. (35)-(36), gives Pi-hat(tau(t)) < 0 at every t. At instants with
tau(t) = 0 the integrals vanish, x(t - tau) = x(t), the R and S terms cancel, and what remains
is the compression of (29) without its 4th block row, negative as a principal submatrix. Then
(26) gives ||z1||_2 < gamma1 ||w||_2 and x^T P x <= V < gamma1^2 ||w||_2^2, so (37)-(40) give
(38) unchanged. Nothing uses tau_dot: (31)-(40) certify tau(t) in [0, tau_bar] with no rate
bound (alpha constant in time; a time-varying mass would add a P(alpha_dot) term). The paper's
certified gamma1 (designer.lmi) is therefore already a fast-varying bound, at the cost of the
constant-delay certificate on the structured solver (designer.ipm).

The standard route, implemented here (Fridman, "Introduction to Time-Delay Systems", 2014,
Sections 3.5 and 6.1, descriptor method with Jensen's inequality and the reciprocally convex
bound of Park, Ko & Jeong 2011): with
    V = x^T P x + int_{t-h}^t x^T S x + int_{t-tau(t)}^t x^T Q x + h int_{-h}^0 int_{t+s}^t x'^T R x',
the descriptor identity 0 = 2 [x^T P2^T + x'^T P3^T] [A x + A_d x(t-tau) + B1 w - x'] and
    -h int_{t-h}^t x'^T R x' <= -[x - x_tau; x_tau - x_h]^T [[R, S12], [*, R]] [...]   (if >= 0)
give, on eta = [x, x', x(t-h), x(t-tau(t)), w] and the z1 row (Schur complement), the LMI
`_theta` below; Q = 0 for "fast" (no tau_dot), Q >= 0 with -(1 - mu) Q for "rate:mu". For the
polytope P, S, Q, R, S12 are affine in alpha (one per vertex) and P2, P3 common, so the LMI
is quadratic in alpha exactly as (30) is; it is imposed on the same vertex pairs as
designer.lmi.pi_hat ((35) for i = j at half weight, (36) for i < j with B2_i F_j + B2_j F_i,
D12_i F_j + D12_j F_i, -2 gamma^2, -2 I), [[R_i, S12_i], [*, R_i]] > 0, S_i > 0, Q_i >= 0
(so that Q = 0, the fast LMI, stays admissible) and (39)-(40) at each vertex (V >= x^T P x).
The constant-delay form (tau = h, eta = [x, x', x(t-h), w]) is `_theta_constant`; it is what
the benchmark's 4.47 is. [[R, S12], [*, R]] >= 0 is a hypothesis of the reciprocally convex
bound: without it the published state gains would "certify" 11.262 instead of 11.453 at
256 kg and 50 ms (a frozen mass), which is not a proof.

Numerics follow designer.lmi: the scaled coordinates of `default_scaling` (time in units of
tau_bar), strict LMIs imposed with margin SDP_STRICTNESS and re-checked in numpy at the
solution with NUMPY_MARGIN (the numpy check, not the solver, decides), cvxpy parameters for
the gains (compiled once), Clarabel single-threaded; a pass that fails is retried once with
accurate settings. designer.ipm is specific to the 18 x 18 blocks of (31)-(36), so these LMIs
run on Clarabel (measured in benchmarks/varying_delay_cost.py).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from designer.errors import CertificateError, ParameterError
from designer.gains import Gains
from designer.lmi import (
    ACCURATE_TOL,
    FLOOR_RTOL,
    NUMPY_MARGIN,
    PRESCREEN_BETA_BASE,
    SDP_STRICTNESS,
    SOLVER_MAX_ITER,
    SOLVER_TOL,
    STATUS_INFEASIBLE,
    STATUS_NUMPY_FAILED,
    STATUS_OPTIMAL,
    STATUS_SOLVER_FAILED,
    STATUS_UNSTABLE,
    Certificate,
    Scaling,
    default_scaling,
    gh2_block,
    scale_plant,
    vertex_delay_margins_s,
)
from designer.model import Plant, polytope
from designer.parameters import (
    DEFAULT_GAMMA2,
    DELAY_BOUND_S,
    N_STATES,
    PAPER_CAR,
    MassRange,
    QuarterCar,
    tyre_hop_floor_gamma1,
)

CONSTANT, FAST, RATE = "constant", "fast", "rate"


@dataclass(frozen=True)
class DelayVariation:
    """The delay class: "constant" (the paper's, certified by designer.lmi), "fast" (no
    bound on tau_dot) or "rate" (tau_dot <= rate_bound < 1)."""

    kind: str = CONSTANT
    rate_bound: float = math.nan

    @property
    def label(self) -> str:
        return f"rate:{self.rate_bound:g}" if self.kind == RATE else self.kind

    @property
    def description(self) -> str:
        return {CONSTANT: "constant delay tau in [0, tau_bar]",
                FAST: "time-varying delay tau(t) in [0, tau_bar], no bound on its rate",
                RATE: f"time-varying delay tau(t) in [0, tau_bar], |tau_dot| <= "
                      f"{self.rate_bound:g}"}[self.kind]


def delay_variation_of(value: Any, *, name: str = "delay_variation",
                       error: type[Exception] = ParameterError) -> DelayVariation:
    """A DelayVariation from None or "constant", "fast", "rate:MU" (0 <= MU < 1), or a
    DelayVariation; `error` naming `name` and the value otherwise (nothing is clamped)."""
    if isinstance(value, DelayVariation):
        text = value.label
    elif value is None:
        return DelayVariation()
    elif isinstance(value, str):
        text = value
    else:
        raise error(f"{name} must be 'constant', 'fast' or 'rate:MU' with 0 <= MU < 1, "
                    f"got {value!r}")
    if text in (CONSTANT, FAST):
        return DelayVariation(text)
    head, sep, tail = text.partition(":")
    mu = math.nan
    if head == RATE and sep:
        try:
            mu = float(tail)
        except ValueError:
            mu = math.nan
    if not (math.isfinite(mu) and 0.0 <= mu < 1.0):
        raise error(f"{name} must be 'constant', 'fast' or 'rate:MU' with 0 <= MU < 1 "
                    f"(MU >= 1: use 'fast'), got {text!r}")
    return DelayVariation(RATE, mu)


# -- the LMIs ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class _PairData:
    """Sums over a vertex pair (i, j) of the loop's matrices: A_i + A_j, B2_i F_j + B2_j F_i,
    B1_i + B1_j, C1_i + C1_j, D12_i F_j + D12_j F_i (numpy arrays or cvxpy expressions)."""

    A: Any
    A_d: Any
    B1: Any
    C1: Any
    C_d: Any


def _pair_data(a: Plant, b: Plant, Fa: Any, Fb: Any) -> _PairData:
    """The sums of `_PairData` for vertices a, b with state gains Fa, Fb (1, 4)."""
    return _PairData(a.A + b.A, a.B2 @ Fb + b.B2 @ Fa, a.B1 + b.B1, a.C1 + b.C1,
                     a.D12 @ Fb + b.D12 @ Fa)


def _theta(i: int, j: int, X: dict[str, Any], d: _PairData, *, h_sq: Any, rate_bound: float,
           bmat) -> Any:
    """The time-varying-delay LMI of the pair (i, j) (module docstring), to be < 0; for
    i == j half of the pair formula. Works on numpy and cvxpy alike (`bmat`). X holds lists
    P, S, R, S12 (and Q unless fast: rate_bound = inf) per vertex, P2, P3 and g11 (1, 1);
    h_sq is the bound squared (a number, or a cvxpy parameter: the bound enters nowhere else)."""
    P, S, R, S12 = (X[k][i] + X[k][j] for k in ("P", "S", "R", "S12"))
    P2, P3 = X["P2"], X["P3"]
    n, m, p = d.A.shape[0], d.B1.shape[1], d.C1.shape[0]
    Z = np.zeros((n, n))
    f11 = d.A.T @ P2 + P2.T @ d.A + S - R
    f44 = -2 * R + S12 + S12.T
    if math.isfinite(rate_bound):
        Q = X["Q"][i] + X["Q"][j]
        f11 = f11 + Q
        f44 = f44 - (1.0 - rate_bound) * Q
    f12 = P - 2 * P2.T + d.A.T @ P3
    f22 = -2 * (P3 + P3.T) + h_sq * R
    f14 = R - S12 + P2.T @ d.A_d
    f24 = P3.T @ d.A_d
    f34 = R - S12.T
    wcol = [P2.T @ d.B1, P3.T @ d.B1, np.zeros((n, m)), np.zeros((n, m))]
    zcol = [d.C1.T, np.zeros((n, p)), np.zeros((n, p)), d.C_d.T]
    rows = [[f11, f12, S12, f14, wcol[0], zcol[0]],
            [f12.T, f22, Z, f24, wcol[1], zcol[1]],
            [S12.T, Z, -(S + R), f34, wcol[2], zcol[2]],
            [f14.T, f24.T, f34.T, f44, wcol[3], zcol[3]],
            [w.T for w in wcol] + [-2 * X["g11"][0, 0] * np.eye(m), np.zeros((m, p))],
            [z.T for z in zcol] + [np.zeros((p, m)), -2 * np.eye(p)]]
    M = bmat(rows)
    return 0.5 * M if i == j else M


def _theta_constant(i: int, j: int, X: dict[str, Any], d: _PairData, *, h_sq: Any, bmat) -> Any:
    """The constant-delay LMI (tau = h) of Fridman's descriptor method with Jensen's
    inequality, eta = [x, x', x(t-h), w] and the z1 row; to be < 0 (same pair convention)."""
    P, S, R = (X[k][i] + X[k][j] for k in ("P", "S", "R"))
    P2, P3 = X["P2"], X["P3"]
    n, m, p = d.A.shape[0], d.B1.shape[1], d.C1.shape[0]
    f12 = P - 2 * P2.T + d.A.T @ P3
    f13 = R + P2.T @ d.A_d
    f23 = P3.T @ d.A_d
    wcol = [P2.T @ d.B1, P3.T @ d.B1, np.zeros((n, m))]
    zcol = [d.C1.T, np.zeros((n, p)), d.C_d.T]
    rows = [[d.A.T @ P2 + P2.T @ d.A + S - R, f12, f13, wcol[0], zcol[0]],
            [f12.T, -2 * (P3 + P3.T) + h_sq * R, f23, wcol[1], zcol[1]],
            [f13.T, f23.T, -(S + R), wcol[2], zcol[2]],
            [w.T for w in wcol] + [-2 * X["g11"][0, 0] * np.eye(m), np.zeros((m, p))],
            [z.T for z in zcol] + [np.zeros((p, m)), -2 * np.eye(p)]]
    M = bmat(rows)
    return 0.5 * M if i == j else M


def _reciprocal_block(X: dict[str, Any], i: int, bmat) -> Any:
    """[[R_i, S12_i], [S12_i^T, R_i]], to be > 0 (the reciprocally convex bound)."""
    return bmat([[X["R"][i], X["S12"][i]], [X["S12"][i].T, X["R"][i]]])


# Signs of the blocks of `_LMISet.blocks`: "< 0", "> 0" and ">= 0" (Q of the rate term: Q = 0
# must stay admissible, so that the rate certificate contains the fast one).
_NEG, _POS, _PSD = -1, 1, 2


class _LMISet:
    """The variables and LMIs of one problem: `blocks(X, bmat)` lists (matrix, sign), sign
    _NEG, _POS or _PSD; the same function builds the SDP and its numpy check."""

    def __init__(self, n_vertices: int, *, constant: bool, rate_bound: float) -> None:
        self.n_vertices = n_vertices
        self.constant = constant
        self.rate_bound = rate_bound
        self.pairs = [(i, j) for i in range(n_vertices) for j in range(i, n_vertices)]
        keys = ["P", "S", "R"] + ([] if constant else ["S12"])
        if not constant and math.isfinite(rate_bound):
            keys.append("Q")
        self.keys = keys

    def variables(self, n: int) -> dict[str, Any]:
        import cvxpy as cp

        X: dict[str, Any] = {}
        for k in self.keys:
            sym = k != "S12"
            X[k] = [cp.Variable((n, n), symmetric=sym, name=f"{k}{i}")
                    for i in range(self.n_vertices)]
        X["P2"] = cp.Variable((n, n), name="P2")
        X["P3"] = cp.Variable((n, n), name="P3")
        return X

    def blocks(self, X: dict[str, Any], data: dict[tuple[int, int], _PairData], *, h_sq: Any,
               vertices: Sequence[Plant] | None, gamma2: float | None, bmat
               ) -> list[tuple[Any, int]]:
        out = []
        for i, j in self.pairs:
            if self.constant:
                M = _theta_constant(i, j, X, data[i, j], h_sq=h_sq, bmat=bmat)
            else:
                M = _theta(i, j, X, data[i, j], h_sq=h_sq, rate_bound=self.rate_bound, bmat=bmat)
            out.append((M, _NEG))
            if gamma2 is not None:
                out.append((gh2_block(i, j, X, vertices, gamma2=gamma2), _POS))
        for i in range(self.n_vertices):
            if not self.constant:
                out.append((_reciprocal_block(X, i, bmat), _POS))
            out.append((X["S"][i], _POS))
            out.append((X["R"][i], _POS))
            if "Q" in X:
                out.append((X["Q"][i], _PSD))
            if gamma2 is None:
                out.append((X["P"][i], _POS))
        return out


def _solver_settings(accurate: bool) -> dict[str, Any]:
    """designer.lmi's Clarabel settings: one thread, no chordal decomposition or presolve;
    the accurate retry with equilibration and iterative refinement at ACCURATE_TOL."""
    tols = ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_infeas_abs", "tol_infeas_rel")
    tol = ACCURATE_TOL if accurate else SOLVER_TOL
    return dict(max_threads=1, chordal_decomposition_enable=False, presolve_enable=False,
                equilibrate_enable=accurate, iterative_refinement_enable=accurate,
                max_iter=SOLVER_MAX_ITER, **dict.fromkeys(tols, tol))


def _solve(problem, *, accurate: bool) -> tuple[str, int]:
    import cvxpy as cp

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        try:
            problem.solve(solver=cp.CLARABEL, warm_start=not accurate,
                          **_solver_settings(accurate))
        except cp.error.SolverError as exc:
            return f"error: {str(exc).splitlines()[0]}", 0
    stats = problem.solver_stats
    return str(problem.status), int(stats.num_iters or 0) if stats else 0


def _psd_part(M: np.ndarray) -> np.ndarray:
    """The nearest positive semidefinite matrix (eigenvalues clipped at 0): the numpy check
    certifies with it, so a solver's -1e-10 eigenvalue of a ">= 0" block is no hole."""
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return (V * np.maximum(w, 0.0)) @ V.T


def _numpy_margin(blocks: list[tuple[np.ndarray, int]]) -> float:
    """Smallest definiteness margin of numpy blocks (_NEG: < 0, _POS: > 0; _PSD blocks are
    positive semidefinite by construction, `_psd_part`)."""
    margins = []
    for M, sign in blocks:
        if sign == _PSD:
            continue
        M = np.asarray(M, dtype=float)
        M = 0.5 * (M + M.T)
        ev = np.linalg.eigvalsh(M)
        margins.append(-ev[-1] if sign < 0 else ev[0])
    return float(min(margins))


def _scaling(car: QuarterCar, masses: Sequence[float], delay_bound_s: float) -> Scaling:
    """designer.lmi.default_scaling; for one frozen mass its floor is that mass's."""
    if len(masses) >= 2:
        return default_scaling(car, masses, delay_bound_s=delay_bound_s)
    m = float(masses[0])
    s = default_scaling(car, (m, 1.2 * m), delay_bound_s=delay_bound_s)
    floor = max(math.sqrt(car.tyre_stiffness_n_per_m * car.unsprung_mass_kg) / m, 1.0)
    return dataclasses.replace(s, output=s.disturbance * floor)


class VaryingDelayProblem:
    """The time-varying-delay certificate for one car, vertex masses (one mass: a frozen
    mass), measurement matrix C, delay bound tau_bar, gamma_2 and delay class; compiled once,
    `evaluate(K)` certifies gains K (N, n) as designer.lmi.CertificateProblem does.

    `variation` "fast" or "rate:MU" (DelayVariation); "constant" gives Fridman's
    constant-delay LMI (Jensen), which is not the paper's certificate (designer.lmi)."""

    def __init__(self, car: QuarterCar = PAPER_CAR, vertex_sprung_mass_kg: Sequence[float] = (),
                 C: np.ndarray | None = None, *, delay_bound_s: float = DELAY_BOUND_S,
                 gamma2: float | None = DEFAULT_GAMMA2, variation: DelayVariation | str = FAST,
                 prescreen: bool = True) -> None:
        import cvxpy as cp

        self.variation = delay_variation_of(variation)
        masses = tuple(float(m) for m in vertex_sprung_mass_kg)
        if not masses or not all(math.isfinite(m) and m > 0 for m in masses):
            raise ParameterError(f"vertex masses must be >= 1 positive numbers, got {list(masses)}")
        if not (math.isfinite(delay_bound_s) and delay_bound_s > 0):
            raise ParameterError(f"delay_bound_s must be finite and > 0, got {delay_bound_s!r}")
        if gamma2 is not None and not (math.isfinite(gamma2) and gamma2 > 0):
            raise ParameterError(f"gamma2 must be finite and > 0 (or None), got {gamma2!r}")
        self.car, self.vertex_sprung_mass_kg = car, masses
        self.C = np.eye(N_STATES) if C is None else np.asarray(C, dtype=float)
        # gamma2 None: no GH2 condition (39)-(40), only P > 0 (stability and the L2 gain).
        self.delay_bound_s, self.prescreen = float(delay_bound_s), prescreen
        self.gamma2 = math.inf if gamma2 is None else float(gamma2)
        self.plants = polytope(car, masses)
        self.scaling = _scaling(car, masses, self.delay_bound_s)
        self.vertices = [scale_plant(p, self.scaling) for p in self.plants]
        self.floor_gamma1 = (tyre_hop_floor_gamma1(car, MassRange(min(masses), max(masses)))
                             if len(set(masses)) > 1 else
                             (0.0 if car.tyre_damping_n_s_per_m else
                              math.sqrt(car.tyre_stiffness_n_per_m * car.unsprung_mass_kg) / masses[0]))
        s = self.scaling
        self._h = self.delay_bound_s * s.time_rad_per_s
        # The bound enters the LMIs as h^2 R only: a parameter, so that one compiled problem
        # serves every bound (`set_delay_bound`; the scaling stays the construction's).
        self._h_sq = cp.Parameter(nonneg=True, name="h_sq", value=self._h**2)
        self._gamma2 = (None if gamma2 is None else
                        self.gamma2 * s.disturbance / math.sqrt(s.time_rad_per_s))
        mu = {FAST: math.inf, RATE: self.variation.rate_bound, CONSTANT: 0.0}[self.variation.kind]
        self.lmis = _LMISet(len(masses), constant=self.variation.kind == CONSTANT, rate_bound=mu)
        N, n = len(masses), N_STATES
        self._F = [cp.Parameter((1, n), name=f"F{i}") for i in range(N)]
        X = self.lmis.variables(n)
        self._g = cp.Variable(nonneg=True, name="gamma1_sq_scaled")
        X["g11"] = cp.reshape(self._g, (1, 1), order="C")
        self._X = X
        vx = self.vertices
        data = {(i, j): _pair_data(vx[i], vx[j], self._F[i], self._F[j]) for i, j in self.lmis.pairs}
        blocks = self.lmis.blocks(X, data, h_sq=self._h_sq, vertices=vx, gamma2=self._gamma2,
                                  bmat=cp.bmat)
        eps = SDP_STRICTNESS
        self._beta = cp.Variable(name="beta")

        def psd(M, sign, shift):
            M = M if sign > 0 else -M
            return M + shift * np.eye(M.shape[0]) >> 0

        self.problem = cp.Problem(cp.Minimize(self._g),
                                  [psd(M, sg, 0 if sg == _PSD else -eps) for M, sg in blocks])
        # The paper's auxiliary problem: the LMIs shifted by beta I (beta > 0: not certified).
        self.aux_problem = cp.Problem(cp.Minimize(self._beta),
                                      [psd(M, sg, self._beta) for M, sg in blocks])
        assert self.problem.is_dpp() and self.aux_problem.is_dpp(), "LMIs must be DPP"
        self._retry = {id(self.problem): cp.Problem(self.problem.objective, self.problem.constraints),
                       id(self.aux_problem): cp.Problem(self.aux_problem.objective,
                                                        self.aux_problem.constraints)}

    def __reduce__(self):
        """Pickled as its recipe (the compiled cvxpy problem is not picklable): a process
        worker or a Dask task rebuilds it."""
        gamma2 = None if math.isinf(self.gamma2) else self.gamma2
        return (_rebuild, (self.car, self.vertex_sprung_mass_kg, self.C, self.delay_bound_s,
                           gamma2, self.variation.label, self.prescreen))

    def set_delay_bound(self, delay_bound_s: float) -> None:
        """Certify for another tau_bar [s] without recompiling (the scaling of the bound the
        problem was made for is kept: it only conditions the numbers)."""
        if not (math.isfinite(delay_bound_s) and delay_bound_s > 0):
            raise ParameterError(f"delay_bound_s must be finite and > 0, got {delay_bound_s!r}")
        self.delay_bound_s = float(delay_bound_s)
        self._h = self.delay_bound_s * self.scaling.time_rad_per_s
        self._h_sq.value = self._h**2

    def state_gains(self, K: np.ndarray) -> np.ndarray:
        K = np.asarray(K, dtype=float)
        N, n = len(self.vertices), self.C.shape[0]
        if K.shape != (N, n) or not np.all(np.isfinite(K)):
            raise ParameterError(f"K must be finite with shape ({N}, {n}), got {K.tolist()}")
        return K @ self.C

    def _values(self) -> dict[str, Any] | None:
        try:
            vals: dict[str, Any] = {k: [np.array(v.value, dtype=float) for v in self._X[k]]
                                    for k in self.lmis.keys}
            vals.update(P2=np.array(self._X["P2"].value, dtype=float),
                        P3=np.array(self._X["P3"].value, dtype=float),
                        g11=np.array([[float(self._g.value)]]))
        except (TypeError, ValueError):
            return None
        flat = [a for v in vals.values() for a in (v if isinstance(v, list) else [v])]
        return vals if all(np.all(np.isfinite(a)) for a in flat) else None

    def numpy_check(self, vals: dict[str, Any], F_scaled: np.ndarray) -> float:
        """Smallest definiteness margin of every LMI rebuilt in numpy (scaled units)."""
        vx = self.vertices
        Fs = [F_scaled[i:i + 1, :] for i in range(len(vx))]
        data = {(i, j): _pair_data(vx[i], vx[j], Fs[i], Fs[j]) for i, j in self.lmis.pairs}
        if "Q" in vals:
            vals = {**vals, "Q": [_psd_part(Q) for Q in vals["Q"]]}
        return _numpy_margin(self.lmis.blocks(vals, data, h_sq=self._h**2, vertices=vx,
                                              gamma2=self._gamma2, bmat=np.block))

    def evaluate(self, K: np.ndarray) -> Certificate:
        """Certify gains K (N, n): the smallest gamma1 for which the LMIs hold (see
        designer.lmi.Certificate; gamma1 bounds the L2 gain w -> z1 over every admissible
        tau(t) and mass). Pre-screen: a vertex loop unstable at a constant delay <= tau_bar
        (an admissible tau(t)) cannot be certified."""
        t0 = time.perf_counter()
        F = self.state_gains(K)
        margins = vertex_delay_margins_s(self.plants, F)

        def result(**kw) -> Certificate:
            kw.setdefault("gamma1", math.inf)
            kw.setdefault("numpy_margin", math.nan)
            detail = {"delay_variation": self.variation.label, "method": self.method}
            return Certificate(gamma2=self.gamma2, delay_margin_s=margins,
                               solve_time_s=time.perf_counter() - t0, detail=detail, **kw)

        if self.prescreen and min(margins) <= self.delay_bound_s:
            return result(is_feasible=False, beta=PRESCREEN_BETA_BASE, status=STATUS_UNSTABLE)
        F_scaled = F @ np.diag(self.scaling.state) / self.scaling.input_n
        for i, par in enumerate(self._F):
            par.value = F_scaled[i:i + 1, :]
        iterations, statuses = 0, []
        margin, vals = math.nan, None
        for accurate in (False, True):
            problem = self._retry[id(self.problem)] if accurate else self.problem
            status, its = _solve(problem, accurate=accurate)
            iterations += its
            statuses.append(status)
            if status.startswith("infeasible"):
                break
            if status == "optimal":
                vals = self._values()
                margin = math.nan if vals is None else self.numpy_check(vals, F_scaled)
                if margin >= NUMPY_MARGIN:
                    break
            vals = None
        if vals is not None:
            s = self.scaling
            gamma1 = math.sqrt(vals["g11"][0, 0]) * s.output / s.disturbance
            if gamma1 < self.floor_gamma1 * (1 - FLOOR_RTOL):
                raise CertificateError(f"certified gamma1 = {gamma1:.6g} is below the physical "
                                       f"floor {self.floor_gamma1:.6g} for K = {K.tolist()}")
            return result(is_feasible=True, gamma1=gamma1, beta=-margin, status=STATUS_OPTIMAL,
                          numpy_margin=margin, solver_status="; ".join(statuses),
                          iterations=iterations)
        proven = statuses[-1].startswith("infeasible")
        for accurate in (False, True):
            problem = self._retry[id(self.aux_problem)] if accurate else self.aux_problem
            aux_status, its = _solve(problem, accurate=accurate)
            iterations += its
            statuses.append(f"aux {aux_status}")
            if aux_status == "optimal":
                break
        beta = float(self._beta.value) if aux_status == "optimal" else math.nan
        if math.isfinite(beta) and beta > (0.0 if proven else 1e-4):
            return result(is_feasible=False, beta=beta, status=STATUS_INFEASIBLE,
                          solver_status="; ".join(statuses), iterations=iterations)
        failed = STATUS_NUMPY_FAILED if "optimal" in statuses[:2] else STATUS_SOLVER_FAILED
        return result(is_feasible=False, beta=math.nan, status=failed, numpy_margin=margin,
                      solver_status="; ".join(statuses) + f" (beta = {beta:.3g})",
                      iterations=iterations)

    def is_certifiable(self, K: np.ndarray) -> bool:
        """Whether the LMIs hold for K with some gamma1 (no pre-screen): the auxiliary
        problem's point, re-checked in numpy, satisfies every block by NUMPY_MARGIN. Near
        the largest certifiable bound gamma1 grows without limit and the gamma1 SDP gets
        ill-conditioned; the auxiliary problem, whose beta is bounded, stays well posed."""
        F_scaled = self.state_gains(K) @ np.diag(self.scaling.state) / self.scaling.input_n
        for i, par in enumerate(self._F):
            par.value = F_scaled[i:i + 1, :]
        for accurate in (False, True):
            problem = self._retry[id(self.aux_problem)] if accurate else self.aux_problem
            status, _ = _solve(problem, accurate=accurate)
            if status.startswith("infeasible") or self._beta.value is None:
                continue
            if float(self._beta.value) >= 0:
                return False
            vals = self._values()
            if vals is not None and self.numpy_check(vals, F_scaled) >= NUMPY_MARGIN:
                return True
        return False

    @property
    def method(self) -> str:
        if self.variation.kind == CONSTANT:
            return "Fridman descriptor + Jensen, constant delay"
        return ("Fridman descriptor + Jensen + reciprocal convexity, "
                + ("no rate bound" if self.variation.kind == FAST
                   else f"tau_dot <= {self.variation.rate_bound:g}"))


def _rebuild(car, masses, C, delay_bound_s, gamma2, variation, prescreen) -> VaryingDelayProblem:
    return VaryingDelayProblem(car, masses, C, delay_bound_s=delay_bound_s, gamma2=gamma2,
                               variation=variation, prescreen=prescreen)


# -- one-off certificates and the bound search -------------------------------------------------

def certify(gains: Gains, *, variation: DelayVariation | str = FAST,
            gamma2: float = DEFAULT_GAMMA2, delay_bound_s: float = DELAY_BOUND_S,
            car: QuarterCar = PAPER_CAR, exact_check: bool = True) -> Certificate:
    """The time-varying-delay certificate of `gains` over their vertices (polytopic), beside
    exact analysis as designer.lmi.certify: with `exact_check` the exact constant-delay grid
    is kept in detail["exact_grid"] and a certified gamma1 below an exact H-inf value (a
    constant delay is an admissible tau(t)) raises CertificateError."""
    from designer.exact import check_certificate, default_grid, exact_grid

    problem = VaryingDelayProblem(car, gains.vertex_sprung_mass_kg, gains.C,
                                  delay_bound_s=delay_bound_s, gamma2=gamma2,
                                  variation=variation)
    cert = problem.evaluate(gains.K)
    if not exact_check:
        return cert
    vm = gains.vertex_sprung_mass_kg
    masses, delays = default_grid(MassRange(min(vm), max(vm)), delay_bound_s)
    grid = exact_grid(gains.K, gains.C, vm, car=car, sprung_mass_kg=masses, delay_s=delays)
    if cert.is_feasible:
        check_certificate(cert.gamma1, grid, what=f"{gains.name} ({problem.variation.label})")
    cert.detail["exact_grid"] = grid
    return cert


def frozen_mass_problem(gains: Gains, sprung_mass_kg: float, **kwargs) -> tuple[
        VaryingDelayProblem, np.ndarray]:
    """The certificate at one frozen mass: the problem (one vertex) and its gain row
    K(alpha(m_s)) (1, n) of eq. (13)."""
    from designer.model import vertex_weights

    K = vertex_weights(gains.vertex_sprung_mass_kg, sprung_mass_kg) @ gains.K
    kwargs.setdefault("car", PAPER_CAR)
    car = kwargs.pop("car")
    return VaryingDelayProblem(car, (sprung_mass_kg,), gains.C, **kwargs), K.reshape(1, -1)


# Bisection of the largest certified bound stops at this width [s] (0.1 ms: the grid of the
# suite's delay sweeps is 1 ms) or after _BISECTION_STEPS steps.
_BOUND_TOL_S = 1e-4
_BISECTION_STEPS = 40


def largest_certified_delay_s(gains: Gains, *, variation: DelayVariation | str = FAST,
                              car: QuarterCar = PAPER_CAR, gamma2: float | None = None,
                              sprung_mass_kg: float | None = None, upper_s: float | None = None,
                              tol_s: float = _BOUND_TOL_S) -> float:
    """The largest tau_bar [s] the certificate holds for (bisection; 0 if none in the
    bracket): polytopic over the gains' vertices, or at one frozen mass. Default gamma2 None:
    stability and a finite L2 gain only (no GH2 condition, which binds near the bound). The bracket's top is
    the exact constant-delay margin (`upper_s`, default the smallest vertex / frozen margin),
    which no certificate can exceed (a constant delay is admissible)."""
    from designer.model import vertex_weights

    masses = gains.vertex_sprung_mass_kg if sprung_mass_kg is None else (sprung_mass_kg,)
    K = (gains.K if sprung_mass_kg is None else
         (vertex_weights(gains.vertex_sprung_mass_kg, sprung_mass_kg) @ gains.K).reshape(1, -1))
    F = K @ gains.C
    plants = polytope(car, tuple(masses))
    if upper_s is None:
        upper_s = min(vertex_delay_margins_s(plants, F))
    if not (math.isfinite(upper_s) and upper_s > 0):
        raise ParameterError(f"the bracket's top must be finite and > 0, got {upper_s!r} s")

    # One problem compiled at the bracket's top (time in its units), the bound a parameter.
    problem = VaryingDelayProblem(car, masses, gains.C, delay_bound_s=float(upper_s),
                                  gamma2=gamma2, variation=variation, prescreen=False)

    def ok(h: float) -> bool:
        problem.set_delay_bound(h)
        return problem.is_certifiable(K)

    lo, hi = 0.0, float(upper_s)
    for _ in range(_BISECTION_STEPS):
        if hi - lo <= tol_s:
            break
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


# -- the benchmark x' = A x + A_d x(t - tau(t)) ------------------------------------------------

def delay_system_feasible(A: np.ndarray, A_d: np.ndarray, h: float, *,
                          variation: DelayVariation | str = FAST) -> bool:
    """Whether the LMIs (stability only: B1 = 0, C1 = 0) hold for x' = A x + A_d x(t - tau)
    at bound h (units of the system's time), checked in numpy at the solution."""
    import cvxpy as cp

    var = delay_variation_of(variation)
    A, A_d = np.asarray(A, dtype=float), np.asarray(A_d, dtype=float)
    n = A.shape[0]
    mu = {FAST: math.inf, RATE: var.rate_bound, CONSTANT: 0.0}[var.kind]
    lmis = _LMISet(1, constant=var.kind == CONSTANT, rate_bound=mu)
    d = _PairData(2 * A, 2 * A_d, np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, n)))
    X = lmis.variables(n)
    X["g11"] = np.ones((1, 1))  # no input: the w row is a fixed negative definite corner
    blocks = lmis.blocks(X, {(0, 0): d}, h_sq=h**2, vertices=None, gamma2=None, bmat=cp.bmat)
    eps = SDP_STRICTNESS
    cons = [(M if sg > 0 else -M) - (0 if sg == _PSD else eps) * np.eye(M.shape[0]) >> 0
            for M, sg in blocks]
    problem = cp.Problem(cp.Minimize(0), cons)
    status, _ = _solve(problem, accurate=True)
    if status != "optimal":
        return False
    vals = {k: [np.array(v.value, dtype=float) for v in X[k]] for k in lmis.keys}
    vals.update(P2=np.array(X["P2"].value), P3=np.array(X["P3"].value), g11=np.ones((1, 1)))
    if "Q" in vals:
        vals["Q"] = [_psd_part(Q) for Q in vals["Q"]]
    num = lmis.blocks(vals, {(0, 0): d}, h_sq=h**2, vertices=None, gamma2=None, bmat=np.block)
    return _numpy_margin(num) >= NUMPY_MARGIN


def delay_system_bound(A: np.ndarray, A_d: np.ndarray, *, variation: DelayVariation | str = FAST,
                       upper: float = 100.0, tol: float = 1e-4) -> float:
    """The largest h for which `delay_system_feasible` holds (bisection on (0, upper]).
    Public API for any linear delay system, not only a suspension: the literature's benchmark
    values of these LMIs are reproduced with it (tests/test_varying_delay.py)."""
    lo, hi = 0.0, float(upper)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if delay_system_feasible(A, A_d, mid, variation=variation) else (lo, mid)
    return lo
