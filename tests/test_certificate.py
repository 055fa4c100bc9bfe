"""The LMI certificate of designer.lmi: real Clarabel solves, checked against exact analysis."""

from __future__ import annotations

import dataclasses
import json
import math
import pickle

import cvxpy as cp
import numpy as np
import pytest

from designer.cli import main
from designer.controllers import save_controller as save_gains
from designer.errors import ParameterError
from designer.exact import check_certificate, exact_grid
from designer.gains import paper_gains
from designer.lmi import (
    DEFAULT_GAMMA2,
    NUMPY_MARGIN,
    PRESCREEN_BETA_BASE,
    STATUS_INFEASIBLE,
    STATUS_OPTIMAL,
    STATUS_UNSTABLE,
    CertificateProblem,
    certify,
    default_scaling,
    pi_hat,
)
from designer.model import plant, vertex_weights
from designer.parameters import PAPER_CAR, PAPER_MASS_RANGE, tyre_hop_floor_gamma1

FLOOR = tyre_hop_floor_gamma1(PAPER_CAR, PAPER_MASS_RANGE)
# gamma_1 of the published gains at DEFAULT_GAMMA2, computed by `designer certify --paper
# state|output`; SOLVER_TOL = 1e-5 and the strictness margin make them reproducible to ~1e-5.
GAMMA1_COMPUTED = {"state": 11.8576, "output": 11.8176}
GAMMA1_RTOL = 1e-4


@pytest.fixture(scope="module")
def problems():
    out = {}
    for fb in ("state", "output"):
        g = paper_gains(fb)
        out[fb] = (g, CertificateProblem(PAPER_CAR, g.vertex_sprung_mass_kg, g.C,
                                         gamma2=DEFAULT_GAMMA2))
    return out


@pytest.mark.parametrize("feedback", ["state", "output"])
def test_published_gains_certify_above_exact_hinf_and_floor(problems, feedback):
    gains, problem = problems[feedback]
    cert = problem.evaluate(gains.K)
    assert cert.is_feasible and cert.status == STATUS_OPTIMAL
    assert cert.numpy_margin >= NUMPY_MARGIN and cert.beta < 0
    assert cert.gamma1 == pytest.approx(GAMMA1_COMPUTED[feedback], rel=GAMMA1_RTOL)
    grid = exact_grid(gains.K, gains.C, gains.vertex_sprung_mass_kg)
    assert grid.is_stable and np.all(grid.delay_margin_s > problem.delay_bound_s)
    assert np.all(cert.gamma1 > grid.hinf) and cert.gamma1 > FLOOR
    assert np.all(grid.ratios(cert.gamma1) > 1.0)
    check_certificate(cert.gamma1, grid)  # raises on any contradiction


@pytest.mark.parametrize("make", [lambda K: -K, lambda K: 4.0 * K], ids=["sign", "x4"])
def test_destabilising_gains_not_certified(problems, make):
    """Sign-flipped gains are unstable without delay; 4x the published ones lose stability
    below tau_bar = 50 ms (delay margins 58 / 42 ms). The pre-screen catches both, and the
    SDP alone (pre-screen off) agrees: infeasible, beta > 0."""
    gains, problem = problems["state"]
    K = make(gains.K)
    cert = problem.evaluate(K)
    assert not cert.is_feasible and cert.status == STATUS_UNSTABLE
    assert cert.beta > PRESCREEN_BETA_BASE and math.isinf(cert.gamma1)
    assert min(cert.delay_margin_s) <= problem.delay_bound_s
    sdp_only = CertificateProblem(PAPER_CAR, gains.vertex_sprung_mass_kg, gains.C,
                                  gamma2=DEFAULT_GAMMA2, prescreen=False).evaluate(K)
    assert not sdp_only.is_feasible and sdp_only.status == STATUS_INFEASIBLE
    assert 0 < sdp_only.beta < PRESCREEN_BETA_BASE


def test_stable_but_uncertifiable_gains_rank_by_beta(problems):
    """2.5x and 3x the published state gains keep delay margins > tau_bar at the vertices but
    the LMIs are infeasible: beta > 0, larger the further out, below the zero-point bound."""
    gains, problem = problems["state"]
    betas = []
    for k in (2.5, 3.0):
        cert = problem.evaluate(k * gains.K)
        assert cert.status == STATUS_INFEASIBLE and min(cert.delay_margin_s) > 0.05
        assert 0 < cert.beta <= problem.zero_point_beta(k * gains.K) < PRESCREEN_BETA_BASE
        betas.append(cert.beta)
    assert betas[0] < betas[1]


def test_dpp_compiled_once_and_not_recompiled(problems):
    gains, problem = problems["state"]
    assert problem.problem.is_dpp() and problem.aux_problem.is_dpp()
    problem.evaluate(gains.K)
    compiled = problem.problem._cache.param_prog
    first = problem.evaluate(1.1 * gains.K)
    second = problem.evaluate(0.9 * gains.K)
    assert problem.problem._cache.param_prog is compiled  # same compiled program, new data
    assert first.is_feasible and second.is_feasible and first.gamma1 != second.gamma1
    assert problem.problem.compilation_time < 0.02  # a DPP re-solve only applies parameters


def test_same_gains_same_bits_whatever_came_before(problems):
    gains, problem = problems["state"]
    fresh = CertificateProblem(PAPER_CAR, gains.vertex_sprung_mass_kg, gains.C,
                               gamma2=DEFAULT_GAMMA2)
    K = 1.2 * gains.K
    a = fresh.evaluate(K)
    for k in (0.5, 2.0, 3.0, -1.0):  # feasible, retried, infeasible, pre-screened
        problem.evaluate(k * gains.K)
    b = problem.evaluate(K)
    assert a.gamma1 == b.gamma1 and a.numpy_margin == b.numpy_margin


def test_problem_pickles_for_worker_processes(problems):
    gains, problem = problems["output"]
    clone = pickle.loads(pickle.dumps(problem))
    assert clone.evaluate(gains.K).gamma1 == problem.evaluate(gains.K).gamma1


def test_lmi_blocks_are_symmetric(problems):
    """cvxpy would silently take the symmetric part of a PSD constraint's expression: each
    block is built with its lower triangle as the transpose of the upper one, so at random
    variable values it is symmetric up to the rounding of the matrix products."""
    gains, problem = problems["state"]
    problem.evaluate(gains.K)  # sets the gain parameters
    rng = np.random.default_rng(3)
    for var in problem.problem.variables():
        M = rng.standard_normal(var.shape)
        var.value = M + M.T if var.attributes["symmetric"] else M
    for M in problem._pi_expressions:
        value = M.value
        assert np.max(np.abs(value - value.T)) <= 1e-13 * np.max(np.abs(value))


def _pi_hat_29(alpha, mats, K_of, C, tau_bar, X, g):
    """Eq. (29) at one alpha, written out directly from eqs. (23)-(24) and (29)."""
    A = sum(a * m.A for a, m in zip(alpha, mats, strict=True))
    B1 = sum(a * m.B1 for a, m in zip(alpha, mats, strict=True))
    B2 = sum(a * m.B2 for a, m in zip(alpha, mats, strict=True))
    C1 = sum(a * m.C1 for a, m in zip(alpha, mats, strict=True))
    D12 = sum(a * m.D12 for a, m in zip(alpha, mats, strict=True))
    P, Q, R, S, T = (sum(a * M for a, M in zip(alpha, X[k], strict=True)) for k in "PQRST")
    U, V, W = X["U"], X["V"], X["W"]
    BKC = B2 @ K_of @ C
    DKC = D12 @ K_of @ C
    z = np.zeros((4, 1))
    rows = [
        [R + R.T - U @ A - A.T @ U.T, -R + S.T - U @ BKC - A.T @ V.T,
         P + U + T.T - A.T @ W.T, -R, -U @ B1, C1.T],
        [None, -S - S.T - V @ BKC - BKC.T @ V.T, V - T.T - BKC.T @ W.T, -S, -V @ B1, DKC.T],
        [None, None, tau_bar * Q + W + W.T, -T, -W @ B1, z],
        [None, None, None, -Q / tau_bar, z, z],
        [None, None, None, None, -g * np.eye(1), np.zeros((1, 1))],
        [None, None, None, None, None, -np.eye(1)],
    ]
    for i in range(6):
        for j in range(i):
            rows[i][j] = rows[j][i].T
    return np.block(rows)


def test_vertex_blocks_reproduce_eq_29_through_eq_30(problems):
    """sum alpha_i^2 Pi_ii + sum alpha_i alpha_j Pi_ij (eq. (30)) equals eq. (29) built at
    alpha with the alpha-interpolated plant and K(alpha) (eq. (13))."""
    gains, problem = problems["state"]
    rng = np.random.default_rng(5)
    vx, n = problem.vertices, 4
    sym = [(lambda M: M + M.T)(rng.standard_normal((n, n))) for _ in range(4)]
    X = {"P": sym[:2], "Q": sym[2:], **{k: [rng.standard_normal((n, n)) for _ in range(2)]
                                       for k in "RST"},
         **{k: rng.standard_normal((n, n)) for k in "UVW"}, "g11": np.array([[1.7]])}
    F = [rng.standard_normal((1, n)) for _ in range(2)]
    tau = problem._tau_bar
    for a1 in (0.0, 0.3, 1.0):
        alpha = (a1, 1 - a1)
        summed = (alpha[0] ** 2 * pi_hat(0, 0, X, vx, F, tau_bar=tau, bmat=np.block)
                  + alpha[1] ** 2 * pi_hat(1, 1, X, vx, F, tau_bar=tau, bmat=np.block)
                  + alpha[0] * alpha[1] * pi_hat(0, 1, X, vx, F, tau_bar=tau, bmat=np.block))
        K_of = alpha[0] * F[0] + alpha[1] * F[1]
        direct = _pi_hat_29(alpha, vx, K_of, np.eye(n), tau, X, 1.7)
        np.testing.assert_allclose(summed, direct, rtol=1e-12, atol=1e-12)


def test_vertex_interpolation_is_the_plant_at_that_mass():
    """alpha affine in 1/m_s makes A(alpha), B2(alpha), C1(alpha), D12(alpha) the plant at
    m_s exactly, so the polytope certifies every mass in the range (not only the vertices)."""
    vm = (384.0, 256.0)
    for m in (256.0, 300.0, 384.0):
        a = vertex_weights(vm, m)
        p, p1, p2 = plant(PAPER_CAR.with_sprung_mass(m)), *(plant(PAPER_CAR.with_sprung_mass(v))
                                                            for v in vm)
        for name in ("A", "B1", "B2", "C1", "D12"):
            np.testing.assert_allclose(a[0] * getattr(p1, name) + a[1] * getattr(p2, name),
                                       getattr(p, name), rtol=1e-12, atol=1e-12)


def test_scaling_does_not_change_gamma1():
    """The scaled LMIs are a congruence and change of variables of the original ones: another
    admissible scaling (time unit, state, input, w and z1 units) gives the same gamma_1, here
    with the GH2 condition active (gamma2 = 13)."""
    gains = paper_gains("state")
    base = default_scaling(PAPER_CAR, gains.vertex_sprung_mass_kg, delay_bound_s=0.05)
    other = dataclasses.replace(base, time_rad_per_s=40.0, disturbance=2 * base.disturbance,
                                output=2 * base.output)
    g1 = [CertificateProblem(PAPER_CAR, gains.vertex_sprung_mass_kg, gains.C, gamma2=13.0,
                             scaling=s, solver_tol=1e-7, strictness=1e-6,
                             numpy_margin=1e-7).evaluate(gains.K) for s in (base, other)]
    assert all(c.is_feasible for c in g1)
    assert g1[0].gamma1 == pytest.approx(g1[1].gamma1, rel=2e-4)  # both within strictness


def test_gamma2_sets_the_gh2_trade_off():
    """Below ~11.5 the published state gains cannot meet (39)-(40); above ~15 gamma_1 no
    longer depends on gamma2 (DEFAULT_GAMMA2 = 20 sits there)."""
    gains = paper_gains("state")
    low = certify(gains, gamma2=11.0)
    assert not low.is_feasible and low.status == STATUS_INFEASIBLE and low.beta > 0
    binding = certify(gains, gamma2=13.0)
    assert binding.is_feasible and binding.gamma1 > GAMMA1_COMPUTED["state"] * 1.05


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_bad_gamma2_or_delay_bound_raise(bad):
    gains = paper_gains("state")
    with pytest.raises(ParameterError, match="gamma2"):
        CertificateProblem(PAPER_CAR, gains.vertex_sprung_mass_kg, gains.C, gamma2=bad)
    with pytest.raises(ParameterError, match="delay_bound_s"):
        CertificateProblem(PAPER_CAR, gains.vertex_sprung_mass_kg, gains.C, delay_bound_s=bad)


def test_wrong_gain_shape_names_it(problems):
    _, problem = problems["output"]
    with pytest.raises(ParameterError, match=r"shape \(2, 2\)"):
        problem.evaluate(np.zeros((2, 4)))


# -- CLI ---------------------------------------------------------------------------------------

def test_cli_certifies_published_gains_and_writes_json(tmp_path, capsys):
    out = tmp_path / "cert.json"
    assert main(["certify", "--paper", "output", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "CERTIFIED gamma1 = 11.8" in text and "delay margin" in text
    data = json.loads(out.read_text())
    assert data["certified"] is True and data["gamma2"] == DEFAULT_GAMMA2 and data["beta"] < 0
    assert data["gamma1"] >= max(max(r) for r in data["exact"]["hinf"])
    assert min(min(r) for r in data["exact"]["ratio_gamma1_over_hinf"]) > 1


def test_cli_not_certified_exit_1(tmp_path, capsys):
    gains = paper_gains("state")
    path = tmp_path / "flipped.json"
    save_gains(dataclasses.replace(gains, K=-gains.K, name="flipped"), path)
    out = tmp_path / "cert.json"
    assert main(["certify", "--gains", str(path), "--json", str(out)]) == 1
    data = json.loads(out.read_text())
    assert data["certified"] is False and data["beta"] > 0 and data["gamma1"] == "inf"


@pytest.mark.parametrize("argv, message", [
    (["--gamma2", "0"], "--gamma2 must be finite and > 0, got 0.0"),
    (["--gamma2", "nan"], "--gamma2 must be finite and > 0, got nan"),
    (["--delay-bound-ms", "-5"], "--delay-bound-ms must be finite and > 0"),
    (["--gains", "/nonexistent/gains.json"], "controller file not found"),
])
def test_cli_bad_input_exit_2_before_any_solve(argv, message, capsys):
    assert main(["certify", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_cli_bad_gains_file_exit_2(tmp_path, capsys):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    assert main(["certify", "--gains", str(path)]) == 2
    assert "is not JSON" in capsys.readouterr().err
    path.write_text(json.dumps({"C": [[1, 0, 0, 0]], "K": [[1.0, 2.0]],
                                "vertex_sprung_mass_kg": [384, 256]}))
    assert main(["certify", "--gains", str(path)]) == 2
    assert "K must have one row" in capsys.readouterr().err


def test_cli_help_does_not_import_cvxpy():
    import subprocess
    import sys

    code = ("import sys; from designer.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "assert 'cvxpy' not in sys.modules and 'control' not in sys.modules, 'heavy import'")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_cvxpy_is_available_for_the_solver():
    assert cp.CLARABEL in cp.installed_solvers()


def _random_gains_consistency(feedback: str, count: int, seed: int) -> int:
    """Certify random gains (published ones perturbed by 30 %, scaled 0.05-3x, or uniform in
    the paper's search space [-1e4, 1e4]) and hold every certificate against exact analysis;
    returns how many certified."""
    gains = paper_gains(feedback)
    problem = CertificateProblem(PAPER_CAR, gains.vertex_sprung_mass_kg, gains.C)
    rng = np.random.default_rng(seed)
    certified = 0
    for trial in range(count):
        K = (gains.K * (1 + 0.3 * rng.standard_normal(gains.K.shape)), gains.K *
             rng.uniform(0.05, 3.0), rng.uniform(-1e4, 1e4, gains.K.shape))[trial % 3]
        cert = problem.evaluate(K)
        assert cert.status in (STATUS_OPTIMAL, STATUS_INFEASIBLE, STATUS_UNSTABLE), cert
        assert cert.is_feasible == (cert.beta < 0)
        if cert.is_feasible:
            check_certificate(cert.gamma1, exact_grid(K, gains.C, gains.vertex_sprung_mass_kg))
            certified += 1
    return certified


def test_random_gains_never_contradict_exact_analysis():
    assert _random_gains_consistency("output", 6, seed=11) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("feedback", ["state", "output"])
def test_many_random_gains_never_contradict_exact_analysis(feedback):
    """60 gains each (~15 s): measured 74 of 120 certified, gamma1 / max H-inf 1.02-4.6."""
    assert _random_gains_consistency(feedback, 60, seed=42) >= 20


def test_three_vertices_and_mass_range_constructor():
    """(31)-(36) are built for every vertex and vertex pair: with a third vertex at 320 kg
    (its gain interpolated, eq. (13)) the published state gains still certify, with three
    Pi_ii and three Pi_ij blocks. A MassRange gives the paper's vertex order (384, 256)."""
    gains = paper_gains("state")
    K3 = np.vstack([gains.K[0], gains.gain_at(320.0), gains.K[1]])
    problem = CertificateProblem(PAPER_CAR, (384.0, 320.0, 256.0), gains.C)
    assert len(problem.pairs) == 6
    cert = problem.evaluate(K3)
    assert cert.is_feasible and FLOOR < cert.gamma1 < 1.05 * GAMMA1_COMPUTED["state"]
    assert CertificateProblem(PAPER_CAR, PAPER_MASS_RANGE).vertex_sprung_mass_kg == (384.0,
                                                                                     256.0)


def test_cli_bench_writes_median_ms(tmp_path, capsys):
    # one repeat per category: what is written, not the timing, is under test
    out = tmp_path / "bench.json"
    assert main(["bench", "--repeats", "1", "--processes", "0", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["median_ms"] == data["categories"]["paper_state"]["median_ms"] > 0
    assert data["categories"]["paper_state"]["statuses"] == {"optimal": 1}
    assert data["categories"]["unstable"]["statuses"] == {"prescreened_unstable": 1}
    assert data["categories"]["stable_not_certified"]["statuses"] == {"infeasible": 1}
    # The baselines of the same run: Clarabel on the compiled problem, a rebuild per evaluation.
    assert data["categories"]["clarabel_reused"]["statuses"] == {"optimal": 1}
    assert data["categories"]["rebuilt_each_time"]["statuses"] == {"optimal": 1}
    printed = capsys.readouterr().out
    assert "target median <= 20 ms" in printed and "times faster than building" in printed
    assert main(["bench", "--repeats", "0"]) == 2


@pytest.mark.slow
def test_cli_bench_throughput_with_worker_processes(tmp_path):
    out = tmp_path / "bench.json"
    assert main(["bench", "--repeats", "4", "--processes", "2", "--json", str(out)]) == 0
    tp = json.loads(out.read_text())["throughput_paper_state"]
    assert tp["processes"] == 2 and tp["evaluations"] >= 8 and tp["ms_per_evaluation"] > 0


def test_prescreen_beta_grows_with_instability(problems):
    """Unstable gains still rank: more delay-margin shortfall, or a larger spectral abscissa
    without delay, gives a larger beta."""
    gains, problem = problems["state"]
    betas = [problem.evaluate(k * gains.K).beta for k in (4.0, 5.0, 6.0, -1.0, -3.0)]
    assert PRESCREEN_BETA_BASE < betas[0] < betas[1] < betas[2] < betas[3] < betas[4]
    assert betas[4] < PRESCREEN_BETA_BASE + 4  # 2 vertices x at most 2
