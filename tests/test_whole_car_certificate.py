"""The whole-car certificate (designer/whole_car_lmi.py) and exact analysis
(designer/whole_car_exact.py): the plant is the suite's linear whole car, the decoupled
paper-derived cars reproduce the quarter car's certificate and exact H-inf (the full car's
LMIs admit the quarter car's solution), the BMW's corners are rougher together than alone."""

import dataclasses

import cvxpy as cp
import numpy as np
import pytest

import designer
from designer import lmi
from designer.exact import closed_loop, exact_grid, hinf_norm
from designer.gains import paper_gains
from designer.lmi import CertificateProblem
from designer.model import plant
from designer.parameters import PAPER_CAR
from designer.vehicles import load_whole_car
from designer.whole_car_exact import exact_whole_car, hinf
from designer.whole_car_lmi import (
    auxiliary_beta,
    body_scale_vertices,
    certify_vertices,
    load_case_vertex,
    whole_car_lmis,
    whole_car_plant,
)
from designer.whole_car_model import linear_model
from tests.cli_run import refused

TAU = 0.05
GAINS = paper_gains("state")


@pytest.mark.parametrize("name", ["paper-half-car", "paper-full-car", "commonroad-bmw-320i"])
def test_the_plant_is_the_suites_linear_whole_car(name):
    car = load_whole_car(name)
    for lc in (car.load_case(None), *car.load_cases):
        twin, p = linear_model(car.loaded(lc)), whole_car_plant(car.loaded(lc))
        scale = np.abs(twin.A).max()
        assert np.abs(p.T @ twin.A - p.A @ p.T).max() < 1e-12 * scale
        assert np.abs(p.T @ twin.B_w - p.B1).max() < 1e-12 * scale
        assert np.abs(p.T @ twin.B_u_x - p.B2).max() < 1e-15
        assert np.abs(np.einsum("ikn,nm->ikm", p.Cx, p.T) - twin.C_x).max() < 1e-15


def _quarter_car_gamma1(mass_kg: float) -> float:
    """The quarter car's certificate at one corner mass (a 2 g wide polytope around it), at a
    tolerance that resolves 1e-5 (at designer.lmi's 1e-5 Clarabel stops 3e-5 low)."""
    vm = (mass_kg + 1e-3, mass_kg - 1e-3)
    problem = CertificateProblem(PAPER_CAR, vm, GAINS.C, delay_bound_s=TAU, solver="clarabel",
                                 solver_tol=1e-8)
    return problem.evaluate(np.vstack([GAINS.gain_at(m) for m in vm])).gamma1


def test_the_half_car_certifies_at_the_quarter_cars_gamma1():
    """Through the API (designer.certify with a whole car), the empty car alone: the decoupled
    half car's heave and pitch modes are the paper's corner at 320 kg."""
    car = dataclasses.replace(load_whole_car("paper-half-car"), load_cases=())
    result = designer.certify(GAINS, vehicle=car)
    (cert,) = result.certificates
    assert result.is_feasible and cert.numpy_margin > 0 and cert.n_states == 8
    assert result.gamma1 == pytest.approx(_quarter_car_gamma1(320.0), rel=1e-4)
    assert cert.delay_margin_s[0] == pytest.approx(0.1584166, rel=1e-5)
    assert result.exact.delay_s.tolist() == pytest.approx(np.linspace(0, TAU, 6).tolist())
    assert result.gamma1 > result.exact.max_hinf == pytest.approx(8.85236, rel=1e-5)


def test_the_half_cars_body_scale_polytope_certifies_at_the_quarter_cars_gamma1():
    """The paper's polytope on the whole car: the body scaled so that both corners span
    256-384 kg, each corner's K(alpha) affine in 1/scale, decouples into the quarter car's own
    two-vertex LMIs (11.8579 for the published state gains)."""
    car = load_whole_car("paper-half-car")
    vertices = body_scale_vertices(car, GAINS)
    assert [v.scheduled_mass_kg for v in vertices] == [(384.0, 384.0), (256.0, 256.0)]
    cert = certify_vertices(vertices, delay_bound_s=TAU)
    qc = CertificateProblem(PAPER_CAR, GAINS.vertex_sprung_mass_kg, GAINS.C, delay_bound_s=TAU,
                            solver="clarabel").evaluate(GAINS.K)
    assert cert.is_feasible and qc.is_feasible
    assert cert.gamma1 == pytest.approx(qc.gamma1, rel=1e-4)


def _one_vertex_sdp(loop, F, n: int, tau_bar: float, weight, *, minimise: bool = True):
    """The LMIs (31)-(32) of one loop (designer.lmi.pi_hat) with weight `weight(mu)` on w,
    mu >= 0 a scalar, minimised or any feasible one; returns (status, values, mu)."""
    X = {k: [cp.Variable((n, n), symmetric=k in "PQ")] for k in "PQRST"}
    X.update({k: cp.Variable((n, n)) for k in "UVW"})
    mu = cp.Variable(nonneg=True)
    X["g11"] = weight(mu)
    M = lmi.pi_hat(0, 0, X, [loop], [F], tau_bar=tau_bar, bmat=cp.bmat, D11=[loop.D11])
    problem = cp.Problem(cp.Minimize(mu if minimise else 0), [-(M + M.T) / 2 - lmi.SDP_STRICTNESS
                                           * np.eye(M.shape[0]) >> 0])
    problem.solve(solver=cp.CLARABEL)
    values = {k: np.asarray(X[k][0].value) for k in "PQRST"}
    values.update({k: np.asarray(X[k].value) for k in "UVW"})
    return problem.status, values, float(mu.value)


def test_the_full_cars_lmis_admit_the_quarter_cars_solution():
    """The decoupling, sharply and cheaply (designer.whole_car_lmi, module doc): in modal
    coordinates (the corner patterns heave, pitch, roll, warp) the empty paper-full-car's
    reduced loop is three copies of the paper's quarter car at 320 kg plus a warp mode z1 does
    not see; the quarter car's LMI solution on the three body modes, plus a solution of the
    warp mode's own LMIs, transformed into the full car's coordinates, satisfies every block
    of the full car's LMIs at the quarter car's gamma_1."""
    car = load_whole_car("paper-full-car")
    lmis = whole_car_lmis([load_case_vertex(car, GAINS, car.load_case(None))],
                          delay_bound_s=TAU)
    (loop,), s = lmis.loops, lmis.scaling
    # The quarter car at 320 kg in the full car's units (its states in the quarter car's).
    qc = PAPER_CAR.with_sprung_mass(320.0)
    Dq = 1.0 / np.sqrt([qc.suspension_stiffness_n_per_m / 320.0,
                        qc.tyre_stiffness_n_per_m / qc.unsprung_mass_kg, 1.0, 1.0])
    q_units = lmi.Scaling(s.time_rad_per_s, Dq, float(s.input_n[0]), s.disturbance, s.output)
    q = dataclasses.replace(lmi.scale_plant(plant(qc), q_units), C2=None)
    q = type("Loop", (), {**q.__dict__, "D11": np.zeros((1, 1))})
    Fq = GAINS.state_gain_at(320.0)[None] * Dq / q_units.input_n
    status, Xq, g_qc = _one_vertex_sdp(q, Fq, 4, lmis.tau_bar,
                                       lambda g: cp.reshape(g, (1, 1), order="C"))
    assert status == "optimal"
    assert lmis.gamma1(g_qc) == pytest.approx(_quarter_car_gamma1(320.0), rel=2e-5)
    # Psi: zeta (ker l', scaled) -> [heave, pitch, roll (4 quarter-car states each), warp
    # (x1, z_u')], each h' x1, h' x2, h' v (v the strut-top velocities), h' z_u'.
    h = np.array([[1, 1, 1, 1], [1, 1, -1, -1], [1, -1, 1, -1], [1, -1, -1, 1]]).T / 2
    loaded = car.loaded(car.load_case(None))
    E = np.column_stack([np.ones(4), loaded.corner_x_m, loaded.corner_y_m])
    rows = []
    for k in range(4):
        x1, x2, v, wv = (np.zeros(15) for _ in range(4))
        x1[:4], x2[4:8], v[8:11], wv[11:] = h[:, k] / Dq[0], h[:, k] / Dq[1], h[:, k] @ E, h[:, k]
        rows += [x1, x2, v, wv] if k < 3 else [x1, wv]
    Psi = np.array(rows) @ np.diag(s.state) @ lmis.basis
    Psi_inv = np.linalg.inv(Psi)
    hw = np.eye(5)
    hw[:4, :4] = h  # [w; w2] -> [modal w; w2]
    modal = type("Loop", (), dict(
        A=Psi @ loop.A @ Psi_inv, B1=Psi @ loop.B1 @ hw, B2=Psi @ loop.B2 @ h,
        C1=h.T @ loop.C1 @ Psi_inv, D12=h.T @ loop.D12 @ h, D11=h.T @ loop.D11 @ hw))
    F = h.T @ loop.F @ Psi_inv
    body = [slice(4 * k, 4 * k + 4) for k in range(3)]
    block = np.zeros((14, 14), bool)
    for b in [*body, slice(12, 14)]:
        block[b, b] = True
    assert np.abs(modal.A[~block]).max() < 1e-13  # decoupled
    for k, b in enumerate(body):  # each body mode is the quarter car
        for got, want in ((modal.A[b, b], q.A), (modal.B1[b, k:k + 1], q.B1),
                          (modal.B2[b, k:k + 1], q.B2), (modal.C1[k:k + 1, b], q.C1),
                          (modal.D12[k:k + 1, k:k + 1], q.D12), (F[k:k + 1, b], Fq)):
            assert np.abs(got - want).max() < 1e-13
    b_modal = lmis.warp_rate @ h
    assert np.abs(b_modal[:3]).max() < 1e-13  # the warp rate is the warp pattern's alone
    assert np.abs(modal.C1[3]).max() < 1e-13 and np.abs(modal.D11).max() < 1e-13
    # The warp mode's LMIs at weights (g_qc - mu |b|^2, mu) on (h_warp' w, w2).
    warp = type("Loop", (), dict(A=modal.A[12:, 12:], B1=modal.B1[12:, 3:], B2=modal.B2[12:, 3:],
                                 C1=modal.C1[3:, 12:], D12=modal.D12[3:, 3:],
                                 D11=modal.D11[3:, 3:]))
    b2 = float(b_modal[3] ** 2)
    status, Xw, mu_w = _one_vertex_sdp(warp, F[3:, 12:], 2, lmis.tau_bar, lambda mu: cp.bmat(
        [[cp.reshape(g_qc - mu * b2, (1, 1), order="C"), np.zeros((1, 1))],
         [np.zeros((1, 1)), cp.reshape(mu, (1, 1), order="C")]]), minimise=False)
    assert status == "optimal"

    def candidate(k):
        out = np.zeros((14, 14))
        for b in body:
            out[b, b] = Xq[k]
        out[12:, 12:] = Xw[k]
        return Psi.T @ out @ Psi

    vals = {k: [candidate(k)] for k in "PQRST"}
    vals.update({k: candidate(k) for k in "UVW"}, g=g_qc, g11=lmis.weight(g_qc, mu_w))
    assert lmis.margin(vals) > lmi.NUMPY_MARGIN
    # Charging mu |b|^2 to every direction of w (weight g I on w, bound g + mu |b|^2, the
    # formulation before) does not admit it: the warp mode alone then needs mu > 0.
    vals["g11"] = np.diag([g_qc - mu_w * b2] * 4 + [mu_w])
    assert lmis.margin(vals) < 0


@pytest.mark.slow
def test_the_full_car_certifies_at_the_quarter_cars_gamma1():
    """The solve reaches the candidate above (about 10 s of CPU)."""
    car = load_whole_car("paper-full-car")
    cert = certify_vertices([load_case_vertex(car, GAINS, car.load_case(None))],
                            delay_bound_s=TAU)
    assert cert.is_feasible and cert.n_states == 14 and cert.lmi_size == 65
    assert cert.gamma1 == pytest.approx(_quarter_car_gamma1(320.0), rel=1e-5)


def test_the_decoupled_cars_exact_hinf_is_the_quarter_cars():
    qc = exact_grid(GAINS.K, GAINS.C, GAINS.vertex_sprung_mass_kg, sprung_mass_kg=[384.0, 256.0],
                    delay_s=[TAU]).hinf[:, 0]
    full = load_whole_car("paper-full-car")
    body = exact_whole_car(body_scale_vertices(full, GAINS), [TAU])
    assert body.hinf[:, 0] == pytest.approx(qc, rel=1e-6)
    assert body.delay_margin_s == pytest.approx([0.1758, 0.1403], abs=5e-4)
    half = load_whole_car("paper-half-car")
    empty = load_case_vertex(half, GAINS, half.load_case(None))
    qc320 = exact_grid(GAINS.K, GAINS.C, GAINS.vertex_sprung_mass_kg, sprung_mass_kg=[320.0],
                       delay_s=[TAU]).hinf[0, 0]
    assert hinf(empty, TAU)[0] == pytest.approx(qc320, rel=1e-6)


def test_the_bmws_corners_are_rougher_together_than_alone():
    """With the paper's gains the BMW's whole car has a far larger exact H-inf than any of its
    corners' quarter cars (the suite's random roads measure 39-53 % rougher corners), and a
    delay margin that still clears 50 ms."""
    car = load_whole_car("commonroad-bmw-320i")
    v = load_case_vertex(car, GAINS, car.load_case(None))
    whole = exact_whole_car([v], [TAU])
    corners = []
    for c, m in zip(car.corners, v.scheduled_mass_kg, strict=True):
        qc = car.corner_quarter_car(c)  # its own mass, its gains scheduled as the suite's
        corners.append(hinf_norm(*closed_loop(qc, qc.sprung_mass_kg, GAINS.state_gain_at(m)),
                                 TAU).norm)
    assert min(corners) > 12
    assert whole.is_stable and whole.delay_margin_s[0] > TAU
    assert whole.max_hinf > 2 * max(corners)


@pytest.mark.slow
def test_the_bmws_verdict_is_honest():
    """The empty BMW is stable at every delay up to 74 ms, but the LMIs cannot certify it at
    50 ms, nor with a driver (infeasible, not a solver failure: the auxiliary problem of
    designer.lmi misses by beta = 0.95 and 0.74, far beyond the strictness 1e-5); fully laden,
    its corners in their design range, it certifies above its exact H-inf."""
    car = load_whole_car("commonroad-bmw-320i")
    for name, margin_s in (("empty", 0.0744), ("driver", 0.0766)):
        v = load_case_vertex(car, GAINS, car.load_case(name))
        cert = certify_vertices([v], delay_bound_s=TAU)
        assert not cert.is_feasible and cert.status == "infeasible"
        assert cert.delay_margin_s[0] == pytest.approx(margin_s, abs=5e-4)
    full = load_case_vertex(car, GAINS, car.load_case("full"))
    cert = certify_vertices([full], delay_bound_s=TAU)
    assert cert.is_feasible
    assert cert.gamma1 >= exact_whole_car([full], np.linspace(0, TAU, 3)).max_hinf


def test_the_auxiliary_beta_measures_infeasibility():
    """What decides a solver failure (designer.whole_car_lmi.certify_vertices): the auxiliary
    beta is negative for certified gains and positive for gains the LMIs cannot certify
    though their loop is stable to 75 ms (the published gains times 2.6 on the half car)."""
    car = load_whole_car("paper-half-car")
    betas = []
    for factor, status in ((1.0, "optimal"), (2.6, "infeasible")):
        v = load_case_vertex(car, dataclasses.replace(GAINS, K=GAINS.K * factor),
                             car.load_case(None))
        cert = certify_vertices([v], delay_bound_s=TAU)
        assert cert.status == status and cert.delay_margin_s[0] > TAU
        betas.append(auxiliary_beta(whole_car_lmis([v], delay_bound_s=TAU)))
    assert betas[0] < -0.5 and betas[1] > 0.1


@pytest.mark.parametrize("argv, message", [
    (["--vehicle", "paper-full-car", "--delay-variation", "fast"], "constant delay only"),
    (["--vehicle", "commonroad-bmw-320i"], "--allow-foreign-gains"),
])
def test_refusals_are_one_line_before_any_solve(argv, message, capsys):
    refused("designer", ["certify", *argv], capsys, message)
