"""The LMI certificate of a whole car (half or full) with one delayed actuator per corner.

The plant. `whole_car_plant` is the linear whole car of designer/whole_car_model.py (the one
validate simulates: heave, pitch, roll, one wheel per corner, the anti-roll bars) written on
its minimal state. That model carries the road heights z_r as states, whose rigid
displacements (body, wheels and road lifted or tilted together) are zero eigenvalues no L2
gain exists for; every force depends only on the deflections, so the state here is

    xi = [x1_1..x1_n (strut deflections), x2_1..x2_n (tyre deflections), q' (body, wheels)],

n = 2 n_c + n_q states (8 for the half car, 15 for the full car), xi = T X of the model's
X = [q, q', z_r]; A maps the kernel of T (those rigid displacements) into itself, so the
matrices on xi are T (.) Ti for any right inverse Ti of T (tests/test_whole_car_certificate.py:
T A = A_xi T).

The loop, as the suite simulates it. Corner i's controller sees corner i's x of eq. (2) only
(x1_i, x2_i, the body's vertical velocity at its strut top, its wheel's velocity) and drives
its own actuator: u = blockdiag(K(alpha_i)) C x(t - tau), each K(alpha_i) the corner's gains
scheduled on its static sprung mass in the load case (designer.vehicles.WholeCar.schedule,
clipped into the design range unless extrapolated). The disturbance is the road velocity at
every wheel (n_c inputs), the performance output z1 the vertical acceleration at every strut
top (the paper's z1 per corner), z2 per corner the paper's (the deflection over its limit, the
dynamic tyre load over the corner's static load).

The certificate. The paper's LMIs (31)-(36) and (39), built by designer.lmi.pi_hat (one
builder for the quarter and the whole car) with vector w and z1: a weight matrix G on w
where the quarter car has gamma_1^2, and -2 I on z1; polytopic over a list of vertex loops;
(39) per corner (each corner's z2 peak within gamma_2 ||w||_2), (40) implied by (39) as in
designer.lmi. What varies, and why the vertices are what they are: in the suite a whole car
is simulated at its load cases, each one fixed plant with fixed scheduled gains.
`certify_whole_car` certifies each load case for every constant delay in [0, tau_bar] (one
vertex each: what is simulated is exactly covered, nothing else is claimed), and the car's
gamma_1 is the largest over its load cases. A polytope over the load cases' convex hull is
not what varies (a load moves the CoM, the inertia and the split together, not affinely),
and 2^4 corner-mass vertices would describe corner masses a rigid body cannot have.
`body_scale_vertices` gives the whole-car analogue of the paper's polytope instead: the
sprung body's mass and inertia scaled together (a uniform payload) so that the corners span
their design range, each corner's K(alpha) affine in 1/scale exactly as the paper's K(alpha)
in 1/m_s.

The full car's warp. A rigid body cannot follow a twisted road: eta = l' xi, the road's warp
height, is an integrator of the road velocities (eta' = b' w, b = B1' l) that no force
reaches. `_remove_warp` writes the loop about its own warp equilibrium xi0 (A_cl xi0 = 0,
l' xi0 = 1): e = xi - xi0 eta = V zeta on ker l' (14 states) obeys the delayed loop driven by
[w; w2], w2 = (eta(t - tau) - eta(t)) / tau_bar, and z1 gains the feedthrough D12 F xi0
tau_bar w2. Since ||w2||_2 <= ||b' w||_2 (Jensen, tau <= tau_bar), the LMIs with weight
blockdiag(G, mu) on [w; w2], G = g I - mu b b', certify
    ||z1||^2 < int w' G w + mu ||w2||^2 <= int w' (G + mu b b') w = g ||w||^2:
the price of w2 is paid from the warp component of w itself, and gamma_1^2 = g (scaled).
An energy-to-peak bound on the deflections does not exist (a slow twist of little velocity
energy ends in a large static deflection), so the full car has no (39). A full car takes one
vertex at a time (xi0 depends on the gains).

Why the decoupled full car certifies at the quarter car's gamma_1. On `paper-full-car`
(every corner the paper's, dynamic indices 1, no bar) the corner patterns h_heave, h_pitch,
h_roll, h_warp (orthonormal +-1/2 vectors) decouple the loop: in the coordinates
[h_k' x1, h_k' x2, h_k' v, h_k' z_u'] (v the strut-top velocities) the heave, pitch and roll
modes are each the paper's quarter car at 320 kg (same A, B1, B2, C1, D12, F), driven by
h_k' w, seen by h_k' z1; the warp mode (a wheel under a still body, two states on ker l')
is driven by h_warp' w and w2, and z1 does not see it (h_warp' E = 0). b is along h_warp,
so G = g I on the body modes' inputs. Hence the quarter car's solution (P, Q, R, S, T, U, V,
W at g_qc), repeated on the three body modes, plus any solution of the warp mode's own
small LMIs at weights (g_qc - mu |b|^2, mu), transformed by the congruence Psi' (.) Psi of
that change of coordinates (Psi: zeta -> modal), satisfies the full car's LMIs at the
quarter car's g: tests/test_whole_car_certificate.py builds exactly this candidate and checks
the full car's blocks' eigenvalues. The previous formulation (G = g I, bound g + mu |b|^2)
charged mu |b|^2 to every direction of w, and the strictness margin forces mu > 0 on the
warp mode (its Lyapunov terms must decrease by the margin, so its input w2 needs weight):
9.25032 against 9.24381 on the empty car, a structural 7e-4.

Conditioning as designer/lmi.py: time in units of tau_bar, deflections in units of each
corner's body and tyre frequencies, the body's rotation rates by the corner lever arms, each
force by m_u omega_0; one scalar sigma_w, sigma_z (a per-channel scaling of w or z1 would
change the gain). Solved by Clarabel through cvxpy; accepted only if every block rebuilt in
numpy is definite by NUMPY_MARGIN (designer.lmi's margins). Verdicts: "infeasible" is
Clarabel's infeasibility certificate; a solver failure or a failed re-check becomes
"infeasible" only if designer.lmi's auxiliary problem (`auxiliary_beta`) misses by more than
BETA_DECISIVE, else it stays a failure, never a number. The BMW's empty and driver cases are
infeasible by beta = 0.95 and 0.74 (scaled units, strictness 1e-5): no strictness or
tolerance an independent code might choose would certify them (the driver case was a
Clarabel failure under the earlier warp weight).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from designer.errors import ParameterError
from designer.gains import Gains
from designer.lmi import BETA_DECISIVE, NUMPY_MARGIN, SDP_STRICTNESS, pi_hat
from designer.parameters import (
    DEFAULT_GAMMA2,
    GRAVITY_M_PER_S2,
    SUSPENSION_DEFLECTION,
    TYRE_DEFLECTION,
)
from designer.vehicles import LoadCase, LoadedCar, WholeCar
from designer.whole_car_model import linear_model

# Clarabel on the whole-car LMIs (65 x 65 blocks, ~1,400 variables for the full car): its own
# tolerance; the numpy re-check decides acceptance.
_SOLVER_TOL = 1e-7
_SOLVER_MAX_ITER = 200


@dataclass(frozen=True)
class WholeCarPlant:
    """The linear whole car on its minimal state xi (module doc), one load case or body scale.

    A (n, n), B1 (n, n_c) road velocities [m/s], B2 (n, n_c) actuator forces [N], C1 (n_c, n)
    and D12 (n_c, n_c) the strut-top vertical accelerations [m/s^2]; Cx (n_c, 4, n) maps xi to
    each corner's x of eq. (2); C2 (n_c, 2, n) each corner's z2; T (n, n_X) maps the model's
    X = [q, q', z_r] to xi; corner_sprung_mass_kg (n_c,) the static split.
    """

    loaded: LoadedCar
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D12: np.ndarray
    Cx: np.ndarray
    C2: np.ndarray
    T: np.ndarray
    corner_sprung_mass_kg: np.ndarray

    @property
    def n_corners(self) -> int:
        return self.B2.shape[1]

    def state_gain(self, corner_gains: np.ndarray) -> np.ndarray:
        """F (n_c, n): u_i = F_i x_i of each corner (corner_gains (n_c, 4)) as a gain on xi."""
        g = np.asarray(corner_gains, dtype=float)
        return np.einsum("ik,ikn->in", g, self.Cx)


def whole_car_plant(loaded: LoadedCar, *, body_scale: float = 1.0) -> WholeCarPlant:
    """The linear whole car of `loaded` on xi (module doc); `body_scale` multiplies the sprung
    body's mass and inertia (a uniform payload: the corner loads scale with it)."""
    if not (math.isfinite(body_scale) and body_scale > 0):
        raise ParameterError(f"body_scale must be finite and > 0, got {body_scale!r}")
    if body_scale != 1.0:
        loaded = dataclasses.replace(
            loaded, sprung_mass_kg=body_scale * loaded.sprung_mass_kg,
            inertia_kg_m2=body_scale * loaded.inertia_kg_m2,
            corner_sprung_mass_kg=body_scale * loaded.corner_sprung_mass_kg)
    twin = linear_model(loaded)
    n_c, n_b, n_q = twin.n_corners, twin.n_body, twin.n_q
    n = 2 * n_c + n_q
    T = np.zeros((n, twin.A.shape[0]))
    T[:n_c] = twin.C_x[:, SUSPENSION_DEFLECTION]
    T[n_c:2 * n_c] = twin.C_x[:, TYRE_DEFLECTION]
    T[2 * n_c:, n_q:2 * n_q] = np.eye(n_q)
    # A right inverse (T Ti = I): the X with the body at rest, z_u = -x1, z_r = -x1 - x2.
    Ti = np.zeros(T.T.shape)
    Ti[n_b:n_q, :n_c] = -np.eye(n_c)
    Ti[2 * n_q:, :n_c] = Ti[2 * n_q:, n_c:2 * n_c] = -np.eye(n_c)
    Ti[n_q:2 * n_q, 2 * n_c:] = np.eye(n_q)
    body_accel = slice(n_q, n_q + n_b)  # the rows of A giving the body's accelerations
    C1 = twin.E @ twin.A[body_accel] @ Ti
    # The body carries no tyre damping (M is block-diagonal): z1 does not see w directly.
    assert np.abs(twin.E @ twin.B_w[body_accel]).max() < 1e-12 * np.abs(twin.B_w).max()
    C2 = np.zeros((n_c, 2, n))
    masses = loaded.corner_sprung_mass_kg
    for i, corner in enumerate(loaded.corners):
        a = loaded.axle(corner)
        C2[i, 0, i] = 1.0 / a.max_suspension_deflection_m
        C2[i, 1, n_c + i] = a.tyre_stiffness_n_per_m / (GRAVITY_M_PER_S2
                                                        * (masses[i] + a.unsprung_mass_kg))
    return WholeCarPlant(loaded, T @ twin.A @ Ti, T @ twin.B_w, T @ twin.B_u_x, C1,
                         twin.E @ twin.B_u_x[body_accel], twin.C_x @ Ti, C2, T,
                         np.asarray(masses, dtype=float))


# -- the loops certified --------------------------------------------------------------------

@dataclass(frozen=True)
class Vertex:
    """One loop of the polytope: a plant and the corners' state gains F (n_c, n) on xi, with
    what it is (`label`) and each corner's scheduled mass [kg]."""

    plant: WholeCarPlant
    F: np.ndarray
    label: str
    scheduled_mass_kg: tuple[float, ...]


def _corner_gains(gains: Gains, masses_kg: Sequence[float]) -> np.ndarray:
    """(n_c, 4): K(alpha(m_i)) C of every corner, scheduled on its mass m_i."""
    return np.array([gains.state_gain_at(float(m)) for m in masses_kg])


def load_case_vertex(car: WholeCar, gains: Gains, load_case: LoadCase, *,
                     extrapolate: bool = False) -> Vertex:
    """The loop of `load_case` as the suite simulates it: each corner scheduled on its static
    mass (WholeCar.schedule)."""
    plant = whole_car_plant(car.loaded(load_case))
    scheduled = [s.scheduled_mass_kg for s in car.schedule(load_case, extrapolate=extrapolate)]
    return Vertex(plant, plant.state_gain(_corner_gains(gains, scheduled)), load_case.name,
                  tuple(scheduled))


def _body_scale_range(car: WholeCar, load_case: LoadCase | None = None) -> tuple[float, float]:
    """The body scales (smallest, largest) over which every corner's mass stays within its
    axle's design range; ParameterError if there is none (the corners' masses are not in the
    ratio of their ranges)."""
    loaded = car.loaded(load_case or car.load_case(None))
    lo, hi = 0.0, math.inf
    for c, m in zip(car.corners, loaded.corner_sprung_mass_kg, strict=True):
        r = car.design.mass_range(c.split("_")[0])
        lo, hi = max(lo, r.min_kg / m), min(hi, r.max_kg / m)
    if not lo < hi:
        raise ParameterError(f"vehicle {car.name!r}: no body scale puts every corner in its design "
                             f"range (corner masses {loaded.corner_sprung_mass_kg.round(1).tolist()} kg)")
    return lo, hi


def body_scale_vertices(car: WholeCar, gains: Gains) -> list[Vertex]:
    """The two vertices (largest, smallest body scale of `_body_scale_range`, the paper's vertex
    order) of the uniform-payload polytope: A, B2, C1, D12 and every corner's K(alpha) affine
    in 1/scale (module doc)."""
    out = []
    lo, hi = _body_scale_range(car)
    loaded = car.loaded(car.load_case(None))
    for s in (hi, lo):
        plant = whole_car_plant(loaded, body_scale=s)
        m = plant.corner_sprung_mass_kg
        out.append(Vertex(plant, plant.state_gain(_corner_gains(gains, m)), f"body x {s:.4g}",
                          tuple(float(x) for x in m)))
    return out


# -- the LMIs -------------------------------------------------------------------------------

@dataclass(frozen=True)
class ScaledLoop:
    """One vertex loop in the LMIs' units (and, for a full car, on ker l'): the matrices
    designer.lmi.pi_hat reads, the corners' gains F (n_c, n), z2 rows C2 (n_c, 2, n) and the
    feedthrough D11 (n_z, n_w) of the warp input."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D12: np.ndarray
    C2: np.ndarray
    F: np.ndarray
    D11: np.ndarray


@dataclass(frozen=True)
class Scaling:
    """t = t~/omega_0, xi = D xi~, u = diag(input_n) u~, w = sigma_w w~, z1 = sigma_z z1~."""

    time_rad_per_s: float
    state: np.ndarray
    input_n: np.ndarray
    disturbance: float
    output: float


def _default_scaling(vertices: Sequence[Vertex], delay_bound_s: float) -> Scaling:
    """Units of the scaled LMIs (module doc), from the first vertex's car."""
    p = vertices[0].plant
    loaded = p.loaded
    axles = [loaded.axle(c) for c in loaded.corners]
    n_c = p.n_corners
    masses = np.mean([v.plant.corner_sprung_mass_kg for v in vertices], axis=0)
    k_s = np.array([a.suspension_stiffness_n_per_m for a in axles])
    k_t = np.array([a.tyre_stiffness_n_per_m for a in axles])
    m_u = np.array([a.unsprung_mass_kg for a in axles])
    omega_tyre = np.sqrt(k_t / m_u)
    omega_0 = min(1.0 / delay_bound_s, float(np.min(omega_tyre)))
    arms = [np.max(np.abs(loaded.corner_x_m))]
    if loaded.is_full:
        arms.append(np.max(np.abs(loaded.corner_y_m)))
    state = np.concatenate([1.0 / np.sqrt(k_s / masses), 1.0 / omega_tyre, [1.0],
                            1.0 / np.array(arms), np.ones(n_c)])
    disturbance = omega_0 / float(np.mean(omega_tyre))
    floor = max(1.0, float(np.max(np.sqrt(k_t * m_u) / masses)))
    return Scaling(omega_0, state, m_u * omega_0, disturbance, disturbance * floor)


def _scale(v: Vertex, s: Scaling) -> ScaledLoop:
    D, Di = np.diag(s.state), np.diag(1.0 / s.state)
    Su = np.diag(s.input_n)
    w0, p = s.time_rad_per_s, v.plant
    return ScaledLoop(A=Di @ p.A @ D / w0, B1=Di @ p.B1 * s.disturbance / w0,
                      B2=Di @ p.B2 @ Su / w0, C1=p.C1 @ D / s.output,
                      D12=p.D12 @ Su / s.output, C2=p.C2 @ D, F=np.linalg.inv(Su) @ v.F @ D,
                      D11=np.zeros((p.C1.shape[0], p.B1.shape[1])))


def warp_direction(A: np.ndarray, B2: np.ndarray) -> np.ndarray | None:
    """The left null vector l of A (l' A = 0, l' B2 = 0) of a full car: l' xi is the road's
    warp height, an integrator of the road velocities no force reaches (module doc); None if
    A is nonsingular (a half car)."""
    u, sv, vt = np.linalg.svd(A.T)
    null = u[:, sv < 1e-9 * sv[0]]
    if null.shape[1] == 0:
        return None
    if null.shape[1] > 1 or np.abs(null[:, 0] @ B2).max() > 1e-9 * np.abs(B2).max():
        raise ParameterError(f"the whole car has {null.shape[1]} rigid modes, expected one warp")
    return null[:, 0]


def _remove_warp(v: ScaledLoop, ell: np.ndarray, tau_bar: float
                 ) -> tuple[ScaledLoop, np.ndarray]:
    """The loop on zeta (n - 1 states) with the warp integrator taken out (module doc): with
    xi0 the closed loop's equilibrium under a unit warp, e = xi - xi0 l'xi = V zeta obeys the
    delayed loop driven by [w; w2], w2 = (eta(t - tau) - eta(t)) / tau_bar, and z1 gains the
    feedthrough D12 F xi0 tau_bar w2. Returns the loop and V (n, n - 1), orthonormal."""
    n = v.A.shape[0]
    Acl = v.A + v.B2 @ v.F
    u, sv, vt = np.linalg.svd(Acl)
    xi0 = vt[-1]
    if sv[-1] > 1e-9 * sv[0] or abs(ell @ xi0) < 1e-9:
        raise ParameterError("the closed loop has no equilibrium under a road warp (unstable?)")
    xi0 = xi0 / (ell @ xi0)
    V = np.linalg.svd(np.eye(n) - np.outer(ell, ell))[0][:, :n - 1]  # orthonormal, ker l'
    B1e = v.B1 - np.outer(xi0, ell @ v.B1)
    w2 = (v.B2 @ v.F @ xi0 * tau_bar)[:, None]
    d11 = (v.D12 @ v.F @ xi0 * tau_bar)[:, None]
    reduced = ScaledLoop(A=V.T @ v.A @ V, B1=V.T @ np.hstack([B1e, w2]), B2=V.T @ v.B2,
                         C1=v.C1 @ V, D12=v.D12, C2=v.C2 @ V, F=v.F @ V,
                         D11=np.hstack([v.D11, d11]))
    return reduced, V


@dataclass(frozen=True)
class WholeCarLMIs:
    """What the LMIs of `certify_vertices` are written for: the scaled loops (a full car's on
    ker l', `basis` V (n, n - 1) mapping its zeta to the scaled xi; None for a half car), the
    scaled delay bound and gamma_2, and b = B1' l, the road velocities' share of the warp
    rate (scaled units; zero for a half car)."""

    scaling: Scaling
    tau_bar: float
    gamma2: float
    loops: tuple[ScaledLoop, ...]
    warp_rate: np.ndarray
    basis: np.ndarray | None

    @property
    def has_warp(self) -> bool:
        return self.basis is not None

    @property
    def pairs(self) -> list[tuple[int, int]]:
        return [(i, j) for i in range(len(self.loops)) for j in range(i, len(self.loops))]

    def weight(self, g, mu):
        """The weight on [w; w2]: blockdiag(g I - mu b b', mu) (module doc), numpy or cvxpy
        (g, mu scalars of either); g I for a half car."""
        n_c, n_w = len(self.warp_rate), self.loops[0].B1.shape[1]
        sel_w = np.diag([1.0] * n_c + [0.0] * (n_w - n_c))
        if not self.has_warp:
            return g * sel_w
        warp = np.zeros((n_w, n_w))
        warp[:n_c, :n_c] = -np.outer(self.warp_rate, self.warp_rate)
        warp[n_c:, n_c:] = 1.0
        return g * sel_w + mu * warp

    def blocks(self, X: dict[str, Any], bmat) -> tuple[list, list]:
        """(Pi-hat_ij for every pair, which must be < 0; (39) per vertex and corner, > 0):
        designer.lmi's formulas on numpy values or cvxpy variables X (P..T per vertex, U, V, W,
        g11 the weight, g the scaled gamma_1^2)."""
        F = [v.F for v in self.loops]
        D11 = [v.D11 for v in self.loops]
        pis = [pi_hat(i, j, X, self.loops, F, tau_bar=self.tau_bar, bmat=bmat, D11=D11)
               for i, j in self.pairs]
        gh2 = [] if self.has_warp else [
            X["P"][i] - (X["g"] / self.gamma2 ** 2) * (C2.T @ C2)
            for i, v in enumerate(self.loops) for C2 in v.C2]
        return pis, gh2

    def margin(self, vals: dict[str, Any]) -> float:
        """The smallest definiteness margin of every block, Q_i > 0 included, rebuilt in numpy
        from values `vals` (scaled units): > 0 means every strict inequality holds."""
        pis, gh2 = self.blocks(vals, np.block)
        margins = [-np.linalg.eigvalsh((M + M.T) / 2)[-1] for M in pis]
        margins += [np.linalg.eigvalsh(G)[0] for G in gh2]
        margins += [np.linalg.eigvalsh(Q)[0] for Q in vals["Q"]]
        return float(min(margins))

    def gamma1(self, g_scaled: float) -> float:
        """gamma_1 [(m/s^2)/(m/s)] of the scaled g = gamma_1^2."""
        return math.sqrt(g_scaled) * self.scaling.output / self.scaling.disturbance


def whole_car_lmis(vertices: Sequence[Vertex], *, delay_bound_s: float,
                   gamma2: float = DEFAULT_GAMMA2) -> WholeCarLMIs:
    """The scaled loops of `vertices` the LMIs are written for (module doc)."""
    if not (math.isfinite(delay_bound_s) and delay_bound_s > 0):
        raise ParameterError(f"delay_bound_s must be finite and > 0, got {delay_bound_s!r}")
    s = _default_scaling(vertices, delay_bound_s)
    tau = delay_bound_s * s.time_rad_per_s
    loops = [_scale(v, s) for v in vertices]
    ell = warp_direction(loops[0].A, loops[0].B2)
    n_c = vertices[0].plant.n_corners
    basis, warp_rate = None, np.zeros(n_c)
    if ell is not None:
        if len(loops) != 1:
            raise ParameterError("a full car's certificate takes one loop at a time (its warp "
                                 "equilibrium depends on the gains: module doc)")
        warp_rate = ell @ loops[0].B1
        loops, basis = _remove_warp(loops[0], ell, tau)
        loops = [loops]
    return WholeCarLMIs(s, tau, gamma2 * s.disturbance / math.sqrt(s.time_rad_per_s),
                        tuple(loops), warp_rate, basis)


@dataclass(frozen=True)
class WholeCarCertificate:
    """The L2 gain certified for the loops `labels` (each, or their polytope) for every
    constant delay in [0, tau_bar]: ||z1||_2 < gamma1 ||w||_2, w the road velocities at all
    wheels [m/s], z1 the strut-top accelerations [m/s^2]; inf unless certified."""

    is_feasible: bool
    gamma1: float
    status: str
    numpy_margin: float
    solve_time_s: float
    labels: tuple[str, ...]
    delay_bound_s: float
    gamma2: float
    n_states: int
    lmi_size: int
    n_variables: int
    delay_margin_s: tuple[float, ...] = ()
    beta: float = math.nan
    detail: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def to_json_dict(self) -> dict[str, Any]:
        def num(x: float):
            return x if math.isfinite(x) else (None if math.isnan(x) else "inf")

        return {"certified": self.is_feasible, "gamma1": num(self.gamma1), "status": self.status,
                "numpy_margin": num(self.numpy_margin), "solve_time_s": self.solve_time_s,
                "loops": list(self.labels), "delay_bound_s": self.delay_bound_s,
                "gamma2": self.gamma2, "n_states": self.n_states, "lmi_size": self.lmi_size,
                "n_variables": self.n_variables, "beta": num(self.beta),
                "delay_margin_s": [num(d) for d in self.delay_margin_s]}


def _variables(lmis: WholeCarLMIs) -> dict[str, Any]:
    """The LMIs' cvxpy variables: P..T per vertex, U, V, W, g (gamma_1^2, scaled), mu (the
    weight of w2, full car) and the weight g11 built from them."""
    import cvxpy as cp

    n = lmis.loops[0].A.shape[0]
    X: dict[str, Any] = {k: [cp.Variable((n, n), symmetric=k in "PQ") for _ in lmis.loops]
                         for k in "PQRST"}
    X.update({k: cp.Variable((n, n)) for k in "UVW"})
    X.update(g=cp.Variable(nonneg=True), mu=cp.Variable(nonneg=True) if lmis.has_warp else 0.0)
    X["g11"] = lmis.weight(X["g"], X["mu"])
    return X


def _solve(problem) -> str:
    """Clarabel at _SOLVER_TOL: cvxpy's status, or "solver_failed"."""
    import cvxpy as cp

    tols = ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_infeas_abs", "tol_infeas_rel")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        try:
            problem.solve(solver=cp.CLARABEL, max_iter=_SOLVER_MAX_ITER,
                          **dict.fromkeys(tols, _SOLVER_TOL))
        except cp.error.SolverError:
            return "solver_failed"
    return str(problem.status)


def auxiliary_beta(lmis: WholeCarLMIs) -> float:
    """designer.lmi's auxiliary problem on the whole car: the smallest beta with every
    Pi-hat below beta I and every (39) block above -beta I, gamma_1 free; > 0 means the LMIs
    are infeasible by that much (scaled units); nan if the solver fails."""
    import cvxpy as cp

    X = _variables(lmis)
    beta = cp.Variable()
    pis, gh2 = lmis.blocks(X, cp.bmat)
    cons = [beta * np.eye(M.shape[0]) - (M + M.T) / 2 >> 0 for M in pis]
    cons += [G + beta * np.eye(G.shape[0]) >> 0 for G in gh2]
    status = _solve(cp.Problem(cp.Minimize(beta), cons))
    return float(beta.value) if status in ("optimal", "optimal_inaccurate") else math.nan


def certify_vertices(vertices: Sequence[Vertex], *, delay_bound_s: float,
                     gamma2: float = DEFAULT_GAMMA2, prescreen: bool = True,
                     keep_matrices: bool = False) -> WholeCarCertificate:
    """The smallest gamma_1 LMIs (31)-(36) (and (39) per corner where the car has no warp)
    certify for the polytope of `vertices` (one vertex: that loop alone) and every constant
    delay in [0, delay_bound_s]. A full car (its warp mode, module doc) takes one vertex.
    With `keep_matrices`, detail["lmis"] and detail["values"] hold the scaled problem and
    its solution."""
    import cvxpy as cp

    from designer.exact import delay_margin_s

    t0 = time.perf_counter()
    lmis = whole_car_lmis(vertices, delay_bound_s=delay_bound_s, gamma2=gamma2)
    vx, s = lmis.loops, lmis.scaling
    labels = tuple(v.label for v in vertices)
    n, n_w, n_z = vx[0].A.shape[0], vx[0].B1.shape[1], vx[0].C1.shape[0]
    size = 4 * n + n_w + n_z
    margins = tuple(float(delay_margin_s(v.A, v.B2 @ v.F)) / s.time_rad_per_s for v in vx)

    def result(**kw) -> WholeCarCertificate:
        kw.setdefault("gamma1", math.inf)
        kw.setdefault("numpy_margin", math.nan)
        kw.setdefault("n_variables", 0)
        return WholeCarCertificate(solve_time_s=time.perf_counter() - t0, labels=labels,
                                   delay_bound_s=delay_bound_s, gamma2=gamma2, n_states=n,
                                   lmi_size=size, delay_margin_s=margins, **kw)

    if prescreen and min(margins) <= delay_bound_s:
        # Unstable at an admissible constant delay: no certificate can exist (designer.lmi).
        return result(is_feasible=False, status="prescreened_unstable")
    X = _variables(lmis)
    g, mu = X["g"], X["mu"]
    eps = SDP_STRICTNESS
    pis, gh2 = lmis.blocks(X, cp.bmat)
    cons = [-(M + M.T) / 2 - eps * np.eye(size) >> 0 for M in pis]
    cons += [G - eps * np.eye(n) >> 0 for G in gh2]
    problem = cp.Problem(cp.Minimize(g), cons)
    n_variables = sum(v.shape[0] * (v.shape[0] + 1) // 2 if v.attributes["symmetric"] else v.size
                      for v in problem.variables())  # free scalars
    status = _solve(problem)

    def not_certified(failure: str, **kw) -> WholeCarCertificate:
        # Clarabel's infeasibility certificate stands; a failure is decided by the auxiliary
        # beta where it is decisively positive (designer.lmi), else it stays a failure.
        if failure == "infeasible":
            return result(is_feasible=False, status=failure, n_variables=n_variables, **kw)
        beta = auxiliary_beta(lmis)
        return result(is_feasible=False, n_variables=n_variables, beta=beta,
                      status="infeasible" if beta > BETA_DECISIVE else failure, **kw)

    # An inaccurate solution may still be a certificate: the numpy re-check decides.
    if status not in ("optimal", "optimal_inaccurate"):
        return not_certified("infeasible" if status.startswith("infeasible")
                             else "solver_failed")
    vals: dict[str, Any] = {k: [np.asarray(x.value) for x in X[k]] for k in "PQRST"}
    g_val = max(float(g.value), 0.0)
    mu_val = max(float(mu.value), 0.0) if lmis.has_warp else 0.0
    vals.update({k: np.asarray(X[k].value) for k in "UVW"}, g=g_val,
                g11=lmis.weight(g_val, mu_val))
    margin = lmis.margin(vals)
    detail = {"lmis": lmis, "values": vals} if keep_matrices else {}
    if margin < NUMPY_MARGIN:
        return not_certified("numpy_check_failed", numpy_margin=margin, detail=detail)
    return result(is_feasible=True, gamma1=lmis.gamma1(g_val), status="optimal",
                  numpy_margin=margin, n_variables=n_variables, detail=detail)
