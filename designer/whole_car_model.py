"""The linear whole car (half or full): the small-angle model that validate simulates as the
linear twin (validate/sim/whole_car.py) and designer.whole_car_lmi certifies.

Generalised coordinates q = [z, theta, (phi), z_u,1 .. z_u,n] (heave of the CoM, pitch, roll
for a full car, one wheel per corner of designer.vehicles.LoadedCar), deviations from static
equilibrium, with
    M q'' + C q' + K q = K_r z_r + C_r w + B_u u,
M = blockdiag(M_b, diag(m_u)), M_b = [[m_s, 0, 0], [0, I_yy, Sxy], [0, Sxy, I_xx]] about the
laden CoM (Sxy = sum m x y: a load off both axes couples pitch and roll); corner i's strut
deflection x1_i = e_i q_b - z_u,i with e_i = [1, x_i, y_i]; K and C sum k_s s_i s_i^T and
k_t t_i t_i^T (s_i = d x1_i / d q, t_i = d z_u,i / d q) and, per axle, the anti-roll bar
k_bar / t^2 (s_L - s_R)(s_L - s_R)^T; u_i acts along s_i (+u on the body, -u on the wheel).
With the road heights as states, X = [q, q', z_r] and X' = A X + B_w w + B_u u, w = dz_r/dt;
`discretise` is the exact zero-order hold, so a road that is piecewise linear between
samples (w held over each step) and a held force are exact, as in validate/sim/batch.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from designer.parameters import (
    N_STATES,
    SPRUNG_VELOCITY,
    SUSPENSION_DEFLECTION,
    TYRE_DEFLECTION,
    UNSPRUNG_VELOCITY,
)
from designer.vehicles import LoadedCar

# Body coordinates of q, in order (a half car has no roll).
HEAVE, PITCH, ROLL = 0, 1, 2


@dataclass(frozen=True)
class LinearWholeCar:
    """The linear twin of one loaded car (module doc). n_b body coordinates (2 half, 3 full),
    n_c corners, n_q = n_b + n_c, n_x = 2 n_q + n_c.

    M, C, K (n_q, n_q); K_r, C_r, B_u (n_q, n_c); E (n_c, n_b) rows e_i = [1, x_i, (y_i)];
    seat (n_b,) = [1, x_seat, (y_seat)]; A (n_x, n_x), B_w and B_u_x (n_x, n_c) of the state
    X = [q, q', z_r]; C_x (n_c, 4, n_x) maps X to each corner's x of eq. (2).
    """

    loaded: LoadedCar
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    K_r: np.ndarray
    C_r: np.ndarray
    B_u: np.ndarray
    E: np.ndarray
    seat: np.ndarray
    A: np.ndarray
    B_w: np.ndarray
    B_u_x: np.ndarray
    C_x: np.ndarray

    @property
    def n_body(self) -> int:
        return self.E.shape[1]

    @property
    def n_corners(self) -> int:
        return self.E.shape[0]

    @property
    def n_q(self) -> int:
        return self.M.shape[0]

    def discretise(self, timestep_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact ZOH of X' = A X + B_w w + B_u u at `timestep_s`: (Ad, Bwd, Bud)."""
        n, c = self.A.shape[0], self.n_corners
        big = np.zeros((n + 2 * c, n + 2 * c))
        big[:n, :n] = self.A
        big[:n, n:n + c] = self.B_w
        big[:n, n + c:] = self.B_u_x
        E = expm(big * timestep_s)
        return E[:n, :n], E[:n, n:n + c], E[:n, n + c:]

    def accelerations(self, X: np.ndarray, w: np.ndarray, u: np.ndarray) -> np.ndarray:
        """q'' [m/s^2, rad/s^2] for states X (..., n_x), road velocities w and forces u
        (..., n_c); shape (..., n_q)."""
        n_q = self.n_q
        q, v, z_r = X[..., :n_q], X[..., n_q:2 * n_q], X[..., 2 * n_q:]
        rhs = -q @ self.K.T - v @ self.C.T + z_r @ self.K_r.T + w @ self.C_r.T + u @ self.B_u.T
        return rhs @ np.linalg.inv(self.M).T


def linear_model(loaded: LoadedCar) -> LinearWholeCar:
    """The linear twin of `loaded` (module doc)."""
    n_c = len(loaded.corners)
    full = loaded.is_full
    n_b = 3 if full else 2
    n_q = n_b + n_c
    E = np.column_stack([np.ones(n_c), loaded.corner_x_m] + ([loaded.corner_y_m] if full else []))
    M = np.zeros((n_q, n_q))
    M[HEAVE, HEAVE] = loaded.sprung_mass_kg
    M[PITCH, PITCH] = loaded.pitch_inertia_kg_m2
    if full:
        M[ROLL, ROLL] = loaded.roll_inertia_kg_m2
        M[PITCH, ROLL] = M[ROLL, PITCH] = loaded.pitch_roll_product_kg_m2
    K, C = np.zeros((n_q, n_q)), np.zeros((n_q, n_q))
    K_r, C_r, B_u = np.zeros((n_q, n_c)), np.zeros((n_q, n_c)), np.zeros((n_q, n_c))
    strut = np.zeros((n_c, n_q))
    for i, corner in enumerate(loaded.corners):
        axle = loaded.axle(corner)
        M[n_b + i, n_b + i] = axle.unsprung_mass_kg
        s = strut[i]
        s[:n_b], s[n_b + i] = E[i], -1.0
        K += axle.suspension_stiffness_n_per_m * np.outer(s, s)
        C += axle.suspension_damping_n_s_per_m * np.outer(s, s)
        K[n_b + i, n_b + i] += axle.tyre_stiffness_n_per_m
        C[n_b + i, n_b + i] += axle.tyre_damping_n_s_per_m
        K_r[n_b + i, i] = axle.tyre_stiffness_n_per_m
        C_r[n_b + i, i] = axle.tyre_damping_n_s_per_m
        B_u[:, i] = s
    if full:
        for axle_name, (left, right) in (("front", (0, 1)), ("rear", (2, 3))):
            track = loaded.corner_y_m[left] - loaded.corner_y_m[right]
            d = strut[left] - strut[right]
            K += loaded.car.axle(axle_name).anti_roll_bar_n_m_per_rad / track ** 2 * np.outer(d, d)
    M_inv = np.linalg.inv(M)
    n_x = 2 * n_q + n_c
    A = np.zeros((n_x, n_x))
    A[:n_q, n_q:2 * n_q] = np.eye(n_q)
    A[n_q:2 * n_q, :n_q] = -M_inv @ K
    A[n_q:2 * n_q, n_q:2 * n_q] = -M_inv @ C
    A[n_q:2 * n_q, 2 * n_q:] = M_inv @ K_r
    B_w = np.zeros((n_x, n_c))
    B_w[n_q:2 * n_q] = M_inv @ C_r
    B_w[2 * n_q:] = np.eye(n_c)
    B_u_x = np.zeros((n_x, n_c))
    B_u_x[n_q:2 * n_q] = M_inv @ B_u
    C_x = np.zeros((n_c, N_STATES, n_x))
    for i in range(n_c):
        C_x[i, SUSPENSION_DEFLECTION, :n_q] = strut[i]
        C_x[i, TYRE_DEFLECTION, n_b + i] = 1.0
        C_x[i, TYRE_DEFLECTION, 2 * n_q + i] = -1.0
        C_x[i, SPRUNG_VELOCITY, n_q:n_q + n_b] = E[i]
        C_x[i, UNSPRUNG_VELOCITY, n_q + n_b + i] = 1.0
    seat = np.concatenate([[1.0], loaded.seat_m[:n_b - 1]])
    return LinearWholeCar(loaded, M, C, K, K_r, C_r, B_u, E, seat, A, B_w, B_u_x, C_x)
