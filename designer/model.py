"""The linear quarter-car of eqs. (3) and (10) and its sprung-mass polytope, eqs. (12) and (42).

Vertex convention (written once, tested against Tables 2 and 4): a polytope vertex is the
plant at one sprung mass, listed in `vertex_sprung_mass_kg`; the weight of each vertex at a
mass m_s is affine in 1/m_s. Eq. (42) as printed gives alpha_1 = 1 at m_s,min, but the
published gains reproduce Tables 2 and 4 only with K1 at m_s,max = 384 kg and K2 at
m_s,min = 256 kg (tests/test_bump.py checks every table entry). So the paper's vertices
are ordered (384, 256) kg: alpha_1 is the weight of the 384 kg vertex.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.errors import ParameterError
from designer.parameters import GRAVITY_M_PER_S2, STATE_NAMES, QuarterCar

# The signals of eq. (10) by name, in its order: inputs [w, u], outputs [z1, z2] (z2 = C2 x, the
# suspension deflection over z_max and the dynamic tyre load over the static load, signed).
INPUT_NAMES = ("road_velocity_m_per_s", "actuator_force_n")
OUTPUT_NAMES = ("sprung_accel_m_per_s2", "suspension_limit_ratio", "tyre_load_ratio")


@dataclass(frozen=True)
class Plant:
    """Matrices of eq. (10) at one sprung mass. Shapes: A (4,4), B1 (4,1), B2 (4,1),
    C1 (1,4), D12 (1,1), C2 (2,4). Input w = dz_r/dt [m/s], u = actuator force [N]."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D12: np.ndarray
    C2: np.ndarray

    def state_space(self, name: str = "quarter_car"):
        """Eq. (10) as one python-control StateSpace, the same matrices stacked: B = [B1 B2],
        C = [C1; C2], D = [0 D12; 0 0], with the states, inputs and outputs named
        (STATE_NAMES, INPUT_NAMES, OUTPUT_NAMES), so `sys[:, "actuator_force_n"]` is the
        plant from the force alone."""
        import control  # heavy: only for those who ask for a python-control system

        D = np.zeros((len(OUTPUT_NAMES), len(INPUT_NAMES)))
        D[:1, 1:] = self.D12
        return control.ss(self.A, np.hstack([self.B1, self.B2]), np.vstack([self.C1, self.C2]),
                          D, states=list(STATE_NAMES), inputs=list(INPUT_NAMES),
                          outputs=list(OUTPUT_NAMES), name=name)


def plant(car: QuarterCar) -> Plant:
    """Eqs. (3) and (10) for the car's sprung mass."""
    ms, mu = car.sprung_mass_kg, car.unsprung_mass_kg
    ks, cs = car.suspension_stiffness_n_per_m, car.suspension_damping_n_s_per_m
    kt, ct = car.tyre_stiffness_n_per_m, car.tyre_damping_n_s_per_m
    A = np.array([
        [0.0, 0.0, 1.0, -1.0],
        [0.0, 0.0, 0.0, 1.0],
        [-ks / ms, 0.0, -cs / ms, cs / ms],
        [ks / mu, -kt / mu, cs / mu, -(cs + ct) / mu],
    ])
    B1 = np.array([[0.0], [-1.0], [0.0], [ct / mu]])
    B2 = np.array([[0.0], [0.0], [1.0 / ms], [-1.0 / mu]])
    C1 = A[2:3, :].copy()
    D12 = np.array([[1.0 / ms]])
    C2 = np.array([
        [1.0 / car.max_suspension_deflection_m, 0.0, 0.0, 0.0],
        [0.0, kt / (GRAVITY_M_PER_S2 * (ms + mu)), 0.0, 0.0],
    ])
    return Plant(A, B1, B2, C1, D12, C2)


def vertex_weights(vertex_sprung_mass_kg: tuple[float, ...] | np.ndarray,
                   sprung_mass_kg: float) -> np.ndarray:
    """Eq. (42): the weights alpha_i of the two vertices at sprung mass m_s, affine in 1/m_s.

    alpha_i = 1 at vertex i. Outside the vertices' range a weight is negative
    (extrapolation); the caller decides whether that is allowed.
    """
    masses = np.asarray(vertex_sprung_mass_kg, dtype=float)
    if masses.shape != (2,) or not np.all(np.isfinite(masses)) or np.any(masses <= 0):
        raise ParameterError(f"a one-parameter polytope needs two positive vertex masses, "
                             f"got {masses.tolist()}")
    if masses[0] == masses[1]:
        raise ParameterError(f"the two vertex masses must differ, got {masses.tolist()}")
    if not (math.isfinite(sprung_mass_kg) and sprung_mass_kg > 0):
        raise ParameterError(f"sprung mass must be finite and > 0, got {sprung_mass_kg!r}")
    inv = 1.0 / masses
    alpha_1 = (1.0 / sprung_mass_kg - inv[1]) / (inv[0] - inv[1])
    return np.array([alpha_1, 1.0 - alpha_1])


def polytope(car: QuarterCar, vertex_sprung_mass_kg: tuple[float, ...]) -> list[Plant]:
    """Eq. (12): the plant at each vertex mass, in the given order."""
    return [plant(car.with_sprung_mass(m)) for m in vertex_sprung_mass_kg]
