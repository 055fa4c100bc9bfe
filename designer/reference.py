"""The controllers people try first, designed by code for any vehicle: the yardsticks the
paper's design is compared with (`validate compare`).

- skyhook: a damper to the sky on the sprung mass, u = -c_sky dz_s/dt, with c_sky chosen so
  that the body mode of the nominal car (its passive damper included) has the damping ratio
  _SKYHOOK_DAMPING_RATIO: c_sky = 2 zeta sqrt(k_s m_s) - c_s (Karnopp's skyhook, the
  classic reference of active-suspension papers).
- lqr: full-state LQR on the nominal mass (python-control's `lqr`), minimising the integral of
  (a_s/A_REF)^2 + (x1/z_max)^2 + (x2/x2_static)^2 + (u/U_REF)^2, i.e. comfort, the two hard
  limits of eqs. (5) and (8) and the force, each in units of what it may reach; one gain for
  the whole mass range (not scheduled).
- hinf: an H-infinity dynamic output-feedback controller for the same weighted outputs from
  the road velocity (in units of W_REF), measuring what the paper's static output feedback
  measures (x1, x3), designed on the nominal mass without the delay; of the plant's order.
  It is synthesised by LMIs (cvxpy + Clarabel, `_hinf_synthesis`), not python-control's
  `hinfsyn`: on these plants hinfsyn (SLICOT SB10AD, python-control 0.10.2 with slycot
  0.7.1) returned controllers whose closed-loop norm was 10-400 times the gamma it reported,
  and unstable ones for the bus (measured with every state- and noise-scaling tried).
None of them knows the delay or the mass range: that is what the comparison shows.
"""

from __future__ import annotations

import math

import numpy as np

from designer.controllers import LTIController, StateSpace
from designer.errors import ParameterError
from designer.gains import Gains
from designer.model import plant
from designer.parameters import GRAVITY_M_PER_S2, N_STATES
from designer.vehicles import Vehicle

_SKYHOOK_DAMPING_RATIO = 0.7
# Weights of the LQR and H-inf outputs: what each may reach. 1 m/s^2 of sprung acceleration
# is "uncomfortable" territory for a car body (ISO 2631-1 annex C); the force reference is
# the sprung weight, the largest force an active suspension sensibly holds.
_A_REF_M_PER_S2 = 1.0
# The road velocity unit of the H-inf design: 1 m/s (the paper's bump peaks at 0.39 m/s).
_W_REF_M_PER_S = 1.0
# The H-inf controller is built at this multiple of the optimal gamma: an interior point of
# the LMIs (at the optimum I - X Y is nearly singular and the controller ill-conditioned).
_HINF_BACKOFF = 1.1
# Closed-loop poles within this multiple of the wheel-hop frequency: without the bound the
# optimum drives controller poles to 1e4-1e5 rad/s (measured on the four presets).
_HINF_POLE_RADIUS_FACTOR = 3.0
_HINF_STRICTNESS = 1e-6
# The closed loop's norm, recomputed exactly, may exceed the gamma it was built at only by
# the solver's tolerance.
_HINF_CHECK_RTOL = 1e-4


def _state_gains(vehicle: Vehicle, F: np.ndarray, *, name: str, design: dict) -> Gains:
    """One state-feedback gain F (4,) at both vertices of the vehicle's range."""
    vertices = (vehicle.mass_range.max_kg, vehicle.mass_range.min_kg)
    return Gains(C=np.eye(N_STATES), K=np.vstack([F, F]), vertex_sprung_mass_kg=vertices,
                 name=name, feedback="state",
                 extra={"vehicle": vehicle.record(), "design": design,
                        "provenance": {"computed by": f"designer.reference.{name}"}})


def skyhook(vehicle: Vehicle) -> Gains:
    """Karnopp's skyhook damper for the vehicle (module docstring), as static gains."""
    car = vehicle.car
    c_sky = (2 * _SKYHOOK_DAMPING_RATIO
             * math.sqrt(car.suspension_stiffness_n_per_m * car.sprung_mass_kg)
             - car.suspension_damping_n_s_per_m)
    if c_sky <= 0:
        raise ParameterError(f"vehicle {vehicle.name!r}: its passive damper already gives the "
                             f"body mode a damping ratio above {_SKYHOOK_DAMPING_RATIO}")
    F = np.array([0.0, 0.0, -c_sky, 0.0])
    return _state_gains(vehicle, F, name="skyhook", design={
        "c_sky_n_s_per_m": c_sky, "damping_ratio": _SKYHOOK_DAMPING_RATIO})


def _weighted_outputs(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray, dict]:
    """C_z (4, 4), D_z (4, 1) of z = [a_s/A_REF, x1/z_max, x2/x2_static, u/U_REF]."""
    car = vehicle.car
    p = plant(car)
    x2_static = car.static_tyre_load_n / car.tyre_stiffness_n_per_m
    u_ref = car.sprung_mass_kg * GRAVITY_M_PER_S2
    Cz = np.vstack([p.C1 / _A_REF_M_PER_S2,
                    [[1 / car.max_suspension_deflection_m, 0, 0, 0]],
                    [[0, 1 / x2_static, 0, 0]],
                    np.zeros((1, N_STATES))])
    Dz = np.vstack([p.D12 / _A_REF_M_PER_S2, [[0.0]], [[0.0]], [[1 / u_ref]]])
    weights = {"a_ref_m_per_s2": _A_REF_M_PER_S2, "z_max_m": car.max_suspension_deflection_m,
               "x2_static_m": x2_static, "u_ref_n": u_ref}
    return Cz, Dz, weights


def lqr(vehicle: Vehicle) -> Gains:
    """Full-state LQR on the nominal car for the weighted outputs (module docstring)."""
    import control

    p = plant(vehicle.car)
    Cz, Dz, weights = _weighted_outputs(vehicle)
    K, _, _ = control.lqr(p.A, p.B2, Cz.T @ Cz, Dz.T @ Dz, Cz.T @ Dz)
    return _state_gains(vehicle, -np.asarray(K)[0], name="lqr", design={"weights": weights})


def _hinf_synthesis(A, B1, B2, C1, D12, C2, *, pole_radius: float):
    """Full-order H-inf output feedback by LMIs (Scherer, Gahinet and Chilali, "Multiobjective
    output-feedback control via LMI optimization", IEEE TAC 42(7), 1997): the change of
    variables (X, Y, A^, B^, C^, D^) makes the bounded-real inequality of the closed loop
    linear; the closed-loop poles are kept in the disk |s| < pole_radius (an LMI region of the
    same Lyapunov matrix) so the controller is not needlessly fast. First the smallest gamma,
    then a feasible point at gamma _HINF_BACKOFF times larger (an interior point: well
    conditioned, where the optimum would make I - X Y nearly singular), then the controller
    (A_K, B_K, C_K, D_K) from N = I - X Y, M = I. D11 = D21 = D22 = 0 here.
    Returns (A_K, B_K, C_K, D_K, gamma_opt)."""
    import cvxpy as cp

    n, m1 = B1.shape
    m2, p1, p2 = B2.shape[1], C1.shape[0], C2.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((n, n), symmetric=True)
    Ah, Bh = cp.Variable((n, n)), cp.Variable((n, p2))
    Ch, Dh = cp.Variable((m2, n)), cp.Variable((m2, p2))
    I = np.eye(n)
    Acl = cp.bmat([[A @ Y + B2 @ Ch, A + B2 @ Dh @ C2], [Ah, X @ A + Bh @ C2]])
    Bcl = cp.vstack([B1, X @ B1])
    Ccl = cp.hstack([C1 @ Y + D12 @ Ch, C1 + D12 @ Dh @ C2])
    P = cp.bmat([[Y, I], [I, X]])

    def constraints(gamma):
        bounded_real = cp.bmat([[Acl + Acl.T, Bcl, Ccl.T],
                                [Bcl.T, -gamma * np.eye(m1), np.zeros((m1, p1))],
                                [Ccl, np.zeros((p1, m1)), -gamma * np.eye(p1)]])
        disk = cp.bmat([[-pole_radius * P, Acl], [Acl.T, -pole_radius * P]])
        k = bounded_real.shape[0]
        return [0.5 * (bounded_real + bounded_real.T) << -_HINF_STRICTNESS * np.eye(k),
                0.5 * (P + P.T) >> _HINF_STRICTNESS * np.eye(2 * n),
                0.5 * (disk + disk.T) << -_HINF_STRICTNESS * np.eye(4 * n)]

    gamma = cp.Variable(nonneg=True)
    optimum = cp.Problem(cp.Minimize(gamma), constraints(gamma))
    optimum.solve(solver=cp.CLARABEL)
    if optimum.status != "optimal":
        raise ParameterError(f"H-inf synthesis: the LMIs were not solved ({optimum.status})")
    interior = cp.Problem(cp.Minimize(0), constraints(_HINF_BACKOFF * float(gamma.value)))
    interior.solve(solver=cp.CLARABEL)
    if interior.status not in ("optimal", "optimal_inaccurate"):
        raise ParameterError(f"H-inf synthesis: no interior point ({interior.status})")
    Xv, Yv, Ahv, Bhv, Chv, Dhv = (np.asarray(v.value) for v in (X, Y, Ah, Bh, Ch, Dh))
    N = I - Xv @ Yv
    Dk = Dhv
    Ck = Chv - Dk @ C2 @ Yv
    Bk = np.linalg.solve(N, Bhv - Xv @ B2 @ Dk)
    Ak = np.linalg.solve(N, Ahv - N @ Bk @ C2 @ Yv - Xv @ B2 @ Ck - Xv @ (A + B2 @ Dk @ C2) @ Yv)
    return Ak, Bk, Ck, Dk, float(gamma.value)


def hinf(vehicle: Vehicle) -> LTIController:
    """H-inf dynamic output feedback from the paper's measurements y = [x1, x3] (suspension
    deflection, body velocity) on the nominal car, for the weighted outputs of `lqr`
    (module docstring): a continuous controller of the plant's order. Checked: the closed loop
    without delay is stable and its weighted H-inf norm is at most the gamma it was built at."""
    from designer.exact import hinf_norm, lti_closed_loop

    car = vehicle.car
    p = plant(car)
    Cz, Dz, weights = _weighted_outputs(vehicle)
    u_ref = weights["u_ref_n"]
    # Solve in units where every state, the force and the outputs are O(1).
    T = np.diag([car.max_suspension_deflection_m, weights["x2_static_m"], 1.0, 1.0])
    Ti = np.linalg.inv(T)
    C_y = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    omega_hop = math.sqrt(car.tyre_stiffness_n_per_m / car.unsprung_mass_kg)
    Ak, Bk, Ck, Dk, gamma = _hinf_synthesis(
        Ti @ p.A @ T, Ti @ p.B1 * _W_REF_M_PER_S, Ti @ p.B2 * u_ref, Cz @ T, Dz * u_ref, C_y @ T,
        pole_radius=_HINF_POLE_RADIUS_FACTOR * omega_hop)
    ss = StateSpace(Ak, Bk, u_ref * Ck, u_ref * Dk)  # y is the same in both units; u = u_ref u~
    A0, A_d, B, C, C_d, D = lti_closed_loop(p.A, p.B1 * _W_REF_M_PER_S, p.B2, Cz, Dz, C_y,
                                            ss.A, ss.B, ss.C, ss.D)
    achieved = hinf_norm(A0 + A_d, B, C + C_d, np.zeros_like(A_d), np.zeros_like(C_d), 0.0, D=D)
    if not achieved.norm <= _HINF_BACKOFF * gamma * (1 + _HINF_CHECK_RTOL):
        raise ParameterError(f"H-inf synthesis for {vehicle.name!r}: the closed loop has norm "
                             f"{achieved.norm:.4g} above the {_HINF_BACKOFF * gamma:.4g} it was "
                             f"built at")
    return LTIController("hinf", C_y, (ss,), None, None, None, {
        "vehicle": vehicle.record(),
        "design": {"weights": weights, "gamma_opt": gamma, "gamma_built": _HINF_BACKOFF * gamma,
                   "gamma_achieved": achieved.norm, "w_ref_m_per_s": _W_REF_M_PER_S,
                   "pole_radius_rad_per_s": _HINF_POLE_RADIUS_FACTOR * omega_hop},
        "provenance": {"computed by": "designer.reference.hinf (LMI synthesis, cvxpy + "
                                      "Clarabel)"}})


REFERENCE_DESIGNS = {"skyhook": skyhook, "lqr": lqr, "hinf": hinf}
