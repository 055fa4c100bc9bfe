"""A small interior-point method for the LMIs of designer.lmi, compiled with numba.

Why: one certificate evaluation through cvxpy + Clarabel costs ~37-40 ms, of which Clarabel's
KKT factorisations are ~20 ms and its cone scaling, solves and start ~10 ms (the three dense
171 x 171 Hessian blocks of the 18 x 18 PSD cones inside a sparse LDL^T); cvxpy's data mapping
and solution recovery ~4 ms. This module solves the same conic problem (cvxpy's own problem
data, so the same variables, constraints and scaling) with an algorithm that exploits what the
LMIs look like: the Newton system is reduced to its Schur complement in the 185 variables,
H = sum_b G_b^T (Omega_b (x) Omega_b) G_b, and H of each 18 x 18 block is formed from the
block's structure (below) in ~0.2 ms instead of ~3 ms generically.

Algorithm: CVXOPT's conelp (homogeneous self-dual embedding, Nesterov-Todd scaling, Mehrotra
predictor-corrector, step 0.99, sigma = (1 - alpha_affine)^3, CVXOPT's starting point) for a
product of PSD cones (the nonnegative orthant as 1 x 1 blocks), with Clarabel's termination
test (relative residuals, relative gap, kappa/tau, infeasibility certificate), so that at the
same tolerance it stops where Clarabel does and returns gamma_1 within ~1e-4 of it.

    minimize c^T x  subject to  s = h - G x  in  S^{n_1}_+ x ... x S^{n_B}_+

Data are in "full vec" form: block b is an n_b x n_b symmetric matrix stored row-major with all
n_b^2 entries (<s, z> = s . z, ||s|| the Frobenius norm); Clarabel's scaled upper triangles are
converted by `_svec_to_full`.

Structure of an 18 x 18 block (pair (i, j) of vertices, c = 1/2 if i == j else 1), as built by
designer.lmi.pi_hat:
    G_b x = c * sym( sum_t E_{a_t} X_t R_t ) - 2 c g e_w e_w^T   [+ beta I in the aux problem]
with sym(M) = M + M^T and terms (X_t, block row a_t, R_t): U, V, W (rows 0, 1, 2;
R = [-As, -BK, 2I, 0, -B1s, 0]); R_i + R_j, S_i + S_j, T_i + T_j (rows 0, 1, 2;
R = [I, -I, 0, -I, 0, 0]); P_i + P_j (row 0, R = E3^T); Q_i + Q_j (row 2, R = (tau/2) E3^T and
row 3, R = -(1/(2 tau)) E4^T). Every coordinate alpha of the block is one entry X[I_a, J_a] of a
17 x 21 matrix (rows: the first 17 rows of the block, columns: the 21 distinct rows R_dist of
the R_t, g included as R row -e_w^T), with weight w_a, and
    <G_a, Omega G_b Omega> = 2 w_a w_b (Omega[I_a, I_b] Phi[J_a, J_b] + Psi[I_a, J_b] Psi[I_b, J_a])
with Psi = Omega[:17, :] R_dist^T and Phi = R_dist Omega R_dist^T. Columns outside this
structure (beta, the 4 x 4 and 1 x 1 blocks) are handled generically. `SDP.verify` checks the
structured H against the generic one at construction; a mismatch (e.g. pi_hat changed) raises,
and designer.lmi then falls back to Clarabel.
"""

from __future__ import annotations

import math
import types
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

_OPTIMAL, _PRIMAL_INFEASIBLE, _MAX_ITER, _NUM_ERROR = 0, 1, 2, 3
_STATUS_TEXT = {_OPTIMAL: "optimal", _PRIMAL_INFEASIBLE: "infeasible", _MAX_ITER: "ipm max_iter",
                _NUM_ERROR: "ipm numerical error"}
# Rows of the 18 x 18 block that the matrix terms' left factors select (x, x_tau, x', the
# integral term, w) and number of distinct right factors' rows (Hm 4, J 4, E3 4, E3 4, E4 4, g 1).
_NL, _NR = 17, 21
# CVXOPT's step rule.
_STEP, _EXPON = 0.99, 3.0
# Clarabel's default tol_ktratio (its infeasibility test needs kappa/tau > 1e3 / tol_ktratio).
_TOL_KTRATIO = 1e-6


# -- numba kernels ----------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def _matvec(indptr, indices, data, x, nrows):
    y = np.zeros(nrows)
    for j in range(len(indptr) - 1):
        xj = x[j]
        if xj != 0.0:
            for k in range(indptr[j], indptr[j + 1]):
                y[indices[k]] += data[k] * xj
    return y


@njit(cache=True, error_model="numpy")
def _rmatvec(indptr, indices, data, z):
    n = len(indptr) - 1
    y = np.zeros(n)
    for j in range(n):
        acc = 0.0
        for k in range(indptr[j], indptr[j + 1]):
            acc += data[k] * z[indices[k]]
        y[j] = acc
    return y


@njit(cache=True, error_model="numpy")
def _blk(v, off, n):
    return v[off:off + n * n].reshape((n, n))


@njit(cache=True, error_model="numpy")
def _struct_block(H, Om, Phi, Psi, I, J, W, C):
    """H += one 18 x 18 block's structured part: the coordinates come as runs of 16 (one
    4 x 4 variable in one term, I = I0 + r, J = J0 + q), then single ones (g)."""
    n = len(I)
    T = n // 16
    for t in range(T):
        i0, j0, w0 = I[16 * t], J[16 * t], 2.0 * W[16 * t]
        for u in range(t, T):
            i1, j1, w = I[16 * u], J[16 * u], w0 * W[16 * u]
            for r in range(4):
                for q in range(4):
                    ca = C[16 * t + 4 * r + q]
                    for r2 in range(4):
                        a = w * Om[i0 + r, i1 + r2]
                        d = w * Psi[i1 + r2, j0 + q]
                        for q2 in range(4):
                            v = a * Phi[j0 + q, j1 + q2] + d * Psi[i0 + r, j1 + q2]
                            cb = C[16 * u + 4 * r2 + q2]
                            H[ca, cb] += v
                            if u != t:
                                H[cb, ca] += v
    for a in range(16 * T, n):
        Ia, Ja, wa, ca = I[a], J[a], 2.0 * W[a], C[a]
        for b in range(n):
            if b >= 16 * T and b < a:
                continue
            v = wa * W[b] * (Om[Ia, I[b]] * Phi[Ja, J[b]] + Psi[Ia, J[b]] * Psi[I[b], Ja])
            cb = C[b]
            H[ca, cb] += v
            if b != a:
                H[cb, ca] += v


@njit(cache=True, error_model="numpy")
def _schur(Om_all, bn, boff, indptr, indices, data, s_blocks, s_coff, sI, sJ, sW, sCol, sR,
           g_eoff, g_ext, g_coff, g_cols, g_cst, g_cen, g_isext, n_x):
    """H = sum_b G_b^T (Omega_b (x) Omega_b) G_b (module docstring)."""
    H = np.zeros((n_x, n_x))
    for k in range(len(s_blocks)):
        b = s_blocks[k]
        n = bn[b]
        Om = _blk(Om_all, boff[b], n).copy()
        Rd = sR[k]
        OmRT = np.dot(Om, Rd.T.copy())
        Phi = np.dot(Rd, OmRT)
        Psi = OmRT[:_NL, :].copy()
        lo, hi = s_coff[k], s_coff[k + 1]
        _struct_block(H, Om, Phi, Psi, sI[lo:hi], sJ[lo:hi], sW[lo:hi], sCol[lo:hi])
    for b in range(len(bn)):
        n = bn[b]
        off = boff[b]
        Om = _blk(Om_all, off, n)
        for ei in range(g_eoff[b], g_eoff[b + 1]):
            e = g_ext[ei]
            st, en = 0, 0
            for ci in range(g_coff[b], g_coff[b + 1]):
                if g_cols[ci] == e:
                    st, en = g_cst[ci], g_cen[ci]
                    break
            Y = np.zeros((n, n))  # Omega mat(G_e) Omega
            for kk in range(st, en):
                li = indices[kk] - off
                r, q = li // n, li % n
                v = data[kk]
                for i in range(n):
                    vi = v * Om[i, r]
                    for j in range(n):
                        Y[i, j] += vi * Om[q, j]
            for ci in range(g_coff[b], g_coff[b + 1]):
                j = g_cols[ci]
                acc = 0.0
                for kk in range(g_cst[ci], g_cen[ci]):
                    li = indices[kk] - off
                    acc += data[kk] * Y[li // n, li % n]
                H[e, j] += acc
                if not g_isext[b, j]:
                    H[j, e] += acc
    return H


@njit(cache=True, error_model="numpy")
def _chol_solve(L, b):
    n = L.shape[0]
    y = b.copy()
    for i in range(n):
        acc = y[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):
        y[i] /= L[i, i]
        yi = y[i]
        for k in range(i):
            y[k] -= L[i, k] * yi
    return y


@njit(cache=True, error_model="numpy")
def _min_eig_scaled(lam, loff, d, boff, bn):
    """min over blocks of lambda_min(Lambda^-1/2 D Lambda^-1/2)."""
    m = np.inf
    for b in range(len(bn)):
        n = bn[b]
        D = _blk(d, boff[b], n)
        li = 1.0 / np.sqrt(lam[loff[b]:loff[b] + n])
        if n == 1:
            ev = D[0, 0] * li[0] * li[0]
        else:
            M = np.empty((n, n))
            for i in range(n):
                for j in range(n):
                    M[i, j] = D[i, j] * li[i] * li[j]
            ev = np.linalg.eigvalsh(M)[0]
        if ev < m:
            m = ev
    return m


@njit(cache=True, error_model="numpy")
def _shift_into_cone(v, boff, bn):
    tmin = np.inf
    for b in range(len(bn)):
        n = bn[b]
        B = _blk(v, boff[b], n).copy()
        ev = B[0, 0] if n == 1 else np.linalg.eigvalsh(B)[0]
        if ev < tmin:
            tmin = ev
    out = v.copy()
    if -tmin >= -1e-8 * max(np.sqrt(np.dot(v, v)), 1.0):
        for b in range(len(bn)):
            n = bn[b]
            for i in range(n):
                out[boff[b] + i * n + i] += 1.0 - tmin
    return out


@njit(cache=True, error_model="numpy")
def _nt_factors(St, Zt, n):
    """Ls, Lz (Cholesky factors of St, Zt), then Lz^T Ls = U diag(D) V^T."""
    if n == 1:
        ls, lz = np.sqrt(St[0, 0]), np.sqrt(Zt[0, 0])
        one = np.ones((1, 1))
        return one * ls, one * lz, one.copy(), np.array([ls * lz]), one.copy()
    Ls = np.ascontiguousarray(np.linalg.cholesky(St))
    Lz = np.ascontiguousarray(np.linalg.cholesky(Zt))
    U, D, Vt = np.linalg.svd(np.dot(Lz.T.copy(), Ls))
    return Ls, Lz, np.ascontiguousarray(U), D, np.ascontiguousarray(Vt)


@njit(cache=True, error_model="numpy")
def _kkt(bx, bz, Om, L, rti, indptr, indices, data, bn, boff):
    """Solve G dx - (W^T W) dz = bz, G^T dz = bx; returns dx and dz~ = W dz."""
    dim = len(bz)
    t = np.empty(dim)
    for b in range(len(bn)):
        n, o = bn[b], boff[b]
        O = _blk(Om, o, n)
        t[o:o + n * n] = np.dot(O, np.dot(_blk(bz, o, n).copy(), O)).ravel()
    dx = _chol_solve(L, bx + _rmatvec(indptr, indices, data, t))
    u = _matvec(indptr, indices, data, dx, dim) - bz
    dzt = np.empty(dim)
    for b in range(len(bn)):
        n, o = bn[b], boff[b]
        q = _blk(rti, o, n).copy()
        dzt[o:o + n * n] = np.dot(q.T.copy(), np.dot(_blk(u, o, n).copy(), q)).ravel()
    return dx, dzt


@njit(cache=True, error_model="numpy")
def _newton(sig, rs, rk, lam, loff, r, rti, Om, L, px, pz, pt, tau, kappa, c, th, dx1, dzt1,
            den, indptr, indices, data, bn, boff):
    """Newton direction for the complementarity right-hand side rs (scaled) and rk."""
    dim = len(pz)
    qv = np.empty(dim)
    rqr = np.empty(dim)
    for b in range(len(bn)):
        n, o = bn[b], boff[b]
        lb = lam[loff[b]:loff[b] + n]
        R = _blk(rs, o, n)
        Q = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                Q[i, j] = 2.0 * R[i, j] / (lb[i] + lb[j])
        qv[o:o + n * n] = Q.ravel()
        rb = _blk(r, o, n).copy()
        rqr[o:o + n * n] = np.dot(rb, np.dot(Q, rb.T.copy())).ravel()
    dx0, dzt0 = _kkt(-(1.0 - sig) * px, -(1.0 - sig) * pz - rqr, Om, L, rti, indptr, indices,
                     data, bn, boff)
    dtau = (-(1.0 - sig) * pt - rk / tau - np.dot(c, dx0) - np.dot(th, dzt0)) / den
    dx = dx0 + dtau * dx1
    dzt = dzt0 + dtau * dzt1
    return dx, qv - dzt, dzt, dtau, (rk - kappa * dtau) / tau


@njit(cache=True, error_model="numpy")
def _max_step(dst, dzt, dtau, dkappa, tau, kappa, lam, loff, boff, bn):
    t = max(0.0, -dtau / tau, -dkappa / kappa)
    return max(t, -_min_eig_scaled(lam, loff, dst, boff, bn),
               -_min_eig_scaled(lam, loff, dzt, boff, bn))


@njit(cache=True, error_model="numpy")
def _solve_kernel(c, indptr, indices, data, h, bn, boff, loff, s_blocks, s_coff, sI, sJ, sW, sCol,
                  sR, g_eoff, g_ext, g_coff, g_cols, g_cst, g_cen, g_isext, tol, max_iter,
                  slack_tol):
    """The interior-point method (module docstring). Returns (status, iterations, x, s, z,
    pcost, dcost, pres, dres, gap_rel); x, s, z divided by tau. Besides Clarabel's test,
    "optimal" needs the primal point itself to satisfy every block to within slack_tol:
    lambda_min(h - G x) >= -slack_tol (inf: no such condition)."""
    nb = len(bn)
    dim = len(h)
    n_x = len(c)
    nu = 0
    for b in range(nb):
        nu += bn[b]
    normh = np.sqrt(np.dot(h, h))
    normc = np.sqrt(np.dot(c, c))
    status = _MAX_ITER
    it = 0
    pcost = dcost = pres = dres = gap_rel = np.nan
    tau = kappa = 1.0
    # starting point (CVXOPT): the least-squares problems with W = I
    Om = np.zeros(dim)
    for b in range(nb):
        for i in range(bn[b]):
            Om[boff[b] + i * bn[b] + i] = 1.0
    H = _schur(Om, bn, boff, indptr, indices, data, s_blocks, s_coff, sI, sJ, sW, sCol, sR,
               g_eoff, g_ext, g_coff, g_cols, g_cst, g_cen, g_isext, n_x)
    L = np.linalg.cholesky(H)
    x = _chol_solve(L, _rmatvec(indptr, indices, data, h))
    s = _shift_into_cone(h - _matvec(indptr, indices, data, x, dim), boff, bn)
    z = _shift_into_cone(-_matvec(indptr, indices, data, _chol_solve(L, c), dim), boff, bn)
    r = np.zeros(dim)
    rti = np.zeros(dim)
    lam = np.zeros(nu)
    for b in range(nb):
        n, o = bn[b], boff[b]
        Ls, Lz, U, D, Vt = _nt_factors(_blk(s, o, n).copy(), _blk(z, o, n).copy(), n)
        rb = np.dot(Ls, Vt.T.copy())
        qb = np.dot(Lz, U)
        for j in range(n):
            f = 1.0 / np.sqrt(D[j])
            for i in range(n):
                rb[i, j] *= f
                qb[i, j] *= f
        r[o:o + n * n] = rb.ravel()
        rti[o:o + n * n] = qb.ravel()
        lam[loff[b]:loff[b] + n] = D
    th = np.empty(dim)
    for it in range(max_iter + 1):
        Gtz = _rmatvec(indptr, indices, data, z)
        px = Gtz + c * tau
        Gx = _matvec(indptr, indices, data, x, dim)
        pz = s + Gx - h * tau
        cx = np.dot(c, x)
        hz = np.dot(h, z)
        pt = kappa + cx + hz
        pcost = cx / tau
        dcost = -hz / tau
        nx = np.sqrt(np.dot(x, x)) / tau
        pres = np.sqrt(np.dot(pz, pz)) / tau / max(1.0, normh + nx + np.sqrt(np.dot(s, s)) / tau)
        dres = np.sqrt(np.dot(px, px)) / tau / max(1.0, normc + nx + np.sqrt(np.dot(z, z)) / tau)
        gap_abs = abs(pcost - dcost)
        gap_rel = gap_abs / max(1.0, min(abs(pcost), abs(dcost)))
        if not (np.isfinite(pres) and np.isfinite(dres) and np.isfinite(gap_abs) and tau > 0.0):
            status = _NUM_ERROR
            break
        if kappa / tau <= 1.0 and (gap_abs < tol or gap_rel < tol) and pres < tol and dres < tol \
                and (slack_tol == np.inf or
                     _min_eig_scaled(np.ones(nu), loff, h - Gx / tau, boff, bn) >= -slack_tol):
            status = _OPTIMAL
            break
        if kappa / tau > 1e3 / _TOL_KTRATIO and hz < -tol and \
                np.sqrt(np.dot(Gtz, Gtz)) / max(1.0, np.sqrt(np.dot(z, z))) < -tol * hz:
            status = _PRIMAL_INFEASIBLE
            break
        if it == max_iter:
            break
        for b in range(nb):
            n, o = bn[b], boff[b]
            q = _blk(rti, o, n).copy()
            Om[o:o + n * n] = np.dot(q, q.T.copy()).ravel()
            th[o:o + n * n] = np.dot(q.T.copy(), np.dot(_blk(h, o, n).copy(), q)).ravel()
        H = _schur(Om, bn, boff, indptr, indices, data, s_blocks, s_coff, sI, sJ, sW, sCol, sR,
                   g_eoff, g_ext, g_coff, g_cols, g_cst, g_cen, g_isext, n_x)
        L = np.linalg.cholesky(H)
        dx1, dzt1 = _kkt(-c, h, Om, L, rti, indptr, indices, data, bn, boff)
        den = np.dot(c, dx1) + np.dot(th, dzt1) - kappa / tau
        mu = (np.dot(lam, lam) + tau * kappa) / (nu + 1)
        # predictor
        rs = np.zeros(dim)
        for b in range(nb):
            n = bn[b]
            for i in range(n):
                rs[boff[b] + i * n + i] = -lam[loff[b] + i] ** 2
        dxa, dsta, dzta, dtaua, dkappaa = _newton(
            0.0, rs, -tau * kappa, lam, loff, r, rti, Om, L, px, pz, pt, tau, kappa, c, th, dx1,
            dzt1, den, indptr, indices, data, bn, boff)
        t = _max_step(dsta, dzta, dtaua, dkappaa, tau, kappa, lam, loff, boff, bn)
        alpha = 1.0 if t == 0.0 else min(1.0, 1.0 / t)
        sig = (1.0 - alpha) ** _EXPON
        # corrector (Mehrotra)
        for b in range(nb):
            n, o = bn[b], boff[b]
            AB = np.dot(_blk(dsta, o, n).copy(), _blk(dzta, o, n).copy())
            for i in range(n):
                for j in range(n):
                    rs[o + i * n + j] = -0.5 * (AB[i, j] + AB[j, i])
                rs[o + i * n + i] += -lam[loff[b] + i] ** 2 + sig * mu
        dx, dst, dzt, dtau, dkappa = _newton(
            sig, rs, -tau * kappa + sig * mu - dtaua * dkappaa, lam, loff, r, rti, Om, L, px, pz,
            pt, tau, kappa, c, th, dx1, dzt1, den, indptr, indices, data, bn, boff)
        t = _max_step(dst, dzt, dtau, dkappa, tau, kappa, lam, loff, boff, bn)
        alpha = 1.0 if t == 0.0 else min(1.0, _STEP / t)
        if not (np.isfinite(alpha) and np.isfinite(dtau) and np.isfinite(dkappa)):
            status = _NUM_ERROR
            break
        # update: x, tau, kappa; the scaling from the factors of the new scaled s and z
        x = x + alpha * dx
        tau = tau + alpha * dtau
        kappa = kappa + alpha * dkappa
        for b in range(nb):
            n, o = bn[b], boff[b]
            St = alpha * _blk(dst, o, n)
            Zt = alpha * _blk(dzt, o, n)
            for i in range(n):
                St[i, i] += lam[loff[b] + i]
                Zt[i, i] += lam[loff[b] + i]
            Ls, Lz, U, D, Vt = _nt_factors(St, Zt, n)
            nr = np.dot(_blk(r, o, n).copy(), np.dot(Ls, Vt.T.copy()))
            nq = np.dot(_blk(rti, o, n).copy(), np.dot(Lz, U))
            for j in range(n):
                f = 1.0 / np.sqrt(D[j])
                for i in range(n):
                    nr[i, j] *= f
                    nq[i, j] *= f
            r[o:o + n * n] = nr.ravel()
            rti[o:o + n * n] = nq.ravel()
            lam[loff[b]:loff[b] + n] = D
            lb = lam[loff[b]:loff[b] + n]
            RL = nr.copy()
            QL = nq.copy()
            for j in range(n):
                for i in range(n):
                    RL[i, j] *= lb[j]
                    QL[i, j] *= lb[j]
            s[o:o + n * n] = np.dot(RL, nr.T.copy()).ravel()
            z[o:o + n * n] = np.dot(QL, nq.T.copy()).ravel()
    return status, it, x / tau, s / tau, z / tau, pcost, dcost, pres, dres, gap_rel


# -- problem data -----------------------------------------------------------------------------

def _svec_to_full(psd_sizes: list[int], nonneg: int):
    """Sparse T (full-vec rows x svec rows) from Clarabel's cone layout (nonnegative orthant,
    then PSD upper triangles column by column, off-diagonals times sqrt 2)."""
    import scipy.sparse as sp

    rows, cols, vals = [], [], []
    fo = so = 0
    for _ in range(nonneg):
        rows.append(fo)
        cols.append(so)
        vals.append(1.0)
        fo += 1
        so += 1
    w = 1.0 / math.sqrt(2.0)
    for n in psd_sizes:
        for j in range(n):
            for i in range(j + 1):
                if i == j:
                    rows.append(fo + i * n + j)
                    cols.append(so)
                    vals.append(1.0)
                else:
                    rows += [fo + i * n + j, fo + j * n + i]
                    cols += [so, so]
                    vals += [w, w]
                so += 1
        fo += n * n
    return sp.csr_matrix((vals, (rows, cols)), shape=(fo, so))


@dataclass
class Result:
    """One IPM solve: status code, iterations, and the variables' values (only if optimal)."""

    status: int
    iterations: int
    values: dict[int, np.ndarray] | None  # cvxpy variable id -> value

    @property
    def text(self) -> str:
        return _STATUS_TEXT[self.status]


class SDP:
    """One of the SDPs of a designer.lmi.CertificateProblem (`cvx_problem`, DPP in the gain
    parameters F_i), as affine data G(f), h(f) in the scaled gains f and the structure of its
    18 x 18 blocks. `solve(F_scaled)` runs the interior-point method."""

    def __init__(self, problem, cvx_problem, problem_data):
        """problem_data(): cvxpy's (data, chain, inverse_data) for Clarabel at the current
        parameter values (designer.lmi passes it, so that cvxpy is imported there only)."""
        import scipy.sparse as sp

        self.problem, self.cvx = problem, cvx_problem
        params = problem._F
        self._params = params
        nf = sum(int(np.prod(p.shape)) for p in params)
        saved = [p.value for p in params]
        mats = []
        for k in range(-1, nf):  # A, b at f = 0 and at f = e_k (A and b are affine in f: DPP)
            f = np.zeros(nf)
            if k >= 0:
                f[k] = 1.0
            self._set(f)
            data, chain, inverse = problem_data()
            mats.append((sp.csc_matrix(data["A"], dtype=float), np.asarray(data["b"], float),
                         np.asarray(data["c"], float)))
        dims = data["dims"]
        if dims.zero or dims.soc or dims.exp or getattr(dims, "p3d", None):
            raise ValueError("only nonnegative and PSD cones are supported")
        T = _svec_to_full(list(dims.psd), dims.nonneg)
        A0, b0, c0 = mats[0]
        Gs = [sp.csc_matrix(T @ A0)] + [sp.csc_matrix(T @ (A - A0)) for A, _, _ in mats[1:]]
        hs = [T @ b0] + [T @ (b - b0) for _, b, _ in mats[1:]]
        if any(not np.array_equal(cc, c0) for _, _, cc in mats[1:]):
            raise ValueError("the objective depends on the gains")
        self.c = np.ascontiguousarray(c0)
        pattern = sp.csc_matrix(sum(abs(G) for G in Gs))
        pattern.sort_indices()
        self.indptr = pattern.indptr.astype(np.int64)
        self.indices = pattern.indices.astype(np.int64)
        self.shape = pattern.shape
        col_of = np.repeat(np.arange(pattern.shape[1]), np.diff(pattern.indptr))
        self._D = np.array([np.asarray(G[self.indices, col_of]).ravel() for G in Gs])
        self._H = np.array(hs)
        # x -> variable values: cvxpy's recovery is a selection (symmetric variables repeat
        # entries); found by inverting x = 1..n once
        self._chain, self._inverse = chain, inverse
        self.index = self._probe_variables()
        # check affinity at a random f against a fresh cvxpy compile
        rng = np.random.default_rng(20240601)
        f = rng.standard_normal(nf)
        self._set(f)
        data, _, _ = problem_data()
        G = sp.csc_matrix((self._data(f), self.indices, self.indptr), shape=self.shape)
        if abs(G - T @ data["A"]).max() > 1e-12 * max(1.0, abs(G).max()) or \
                np.abs(self._h(f) - T @ data["b"]).max() > 1e-12 * max(1.0, np.abs(self._h(f)).max()):
            raise ValueError("cvxpy's problem data are not affine in the gains")
        for p, v in zip(params, saved, strict=True):
            p.value = v
        self._layout(dims)
        self._structure()
        self.verify(rng)

    # data ------------------------------------------------------------------------------------
    def _set(self, f):
        o = 0
        for p in self._params:
            k = int(np.prod(p.shape))
            p.value = np.asarray(f[o:o + k]).reshape(p.shape)
            o += k

    def _data(self, f):
        return self._D[0] + f @ self._D[1:]

    def _h(self, f):
        return self._H[0] + f @ self._H[1:]

    def _probe_variables(self) -> dict[int, np.ndarray]:
        n = self.shape[1]
        inv = self._inverse
        if getattr(inv[-1], "solver_options", 0) is None:
            inv[-1].solver_options = {}

        def invert(x):
            sol = types.SimpleNamespace(status="Solved", x=x, z=np.zeros(self.shape[0]), s=None,
                                        obj_val=0.0, solve_time=0.0, iterations=0)
            return self._chain.invert(sol, inv).primal_vars

        probe = invert(np.arange(1.0, n + 1.0))
        check = np.random.default_rng(7).standard_normal(n)
        out, back = {}, invert(check)
        for v in self.cvx.variables():
            val = np.asarray(probe[v.id], float)
            idx = np.rint(val).astype(np.int64) - 1
            if not (np.array_equal(val, idx + 1.0) and
                    np.array_equal(np.asarray(back[v.id]).reshape(idx.shape), check[idx])):
                raise ValueError(f"cvxpy's recovery of {v.name()} is not a selection")
            out[v.id] = idx
        return out

    def _layout(self, dims):
        sizes = np.array([1] * dims.nonneg + list(dims.psd), dtype=np.int64)
        self.bn = sizes
        self.boff = np.concatenate([[0], np.cumsum(sizes ** 2)[:-1]]).astype(np.int64)
        self.loff = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)

    def _structure(self):
        """Coordinates (column, I, J, w) of each 18 x 18 block (module docstring)."""
        p = self.problem
        X = p._X
        big = [b for b, n in enumerate(self.bn) if n == 18]
        if len(big) != len(p.pairs):
            raise ValueError("unexpected block layout")

        def coords(var, a, jb, w):
            idx = self.index[var.id]
            return [(int(idx[r, q]), 4 * a + r, jb + q, w) for r in range(4) for q in range(4)]

        sI, sJ, sW, sCol, s_coff = [], [], [], [], [0]
        covered = np.zeros((len(self.bn), self.shape[1]), dtype=bool)
        for b, (i, j) in zip(big, p.pairs, strict=True):
            c = 0.5 if i == j else 1.0
            terms = []
            for v in sorted({i, j}):  # X_i + X_j (2 X_i if i == j: weight c * 2 = 1)
                for var, a in ((X["R"][v], 0), (X["S"][v], 1), (X["T"][v], 2)):
                    terms += coords(var, a, 4, 1.0)
                terms += coords(X["P"][v], 0, 8, 1.0)
                terms += coords(X["Q"][v], 2, 12, 1.0)
                terms += coords(X["Q"][v], 3, 16, 1.0)
            for var, a in ((X["U"], 0), (X["V"], 1), (X["W"], 2)):
                terms += coords(var, a, 0, c)
            terms.append((int(self.index[p._g.id].ravel()[0]), 16, 20, c))  # after the runs of 16
            for col, I, J, w in terms:
                sCol.append(col)
                sI.append(I)
                sJ.append(J)
                sW.append(w)
                covered[b, col] = True
            s_coff.append(len(sCol))
        self.pairs = list(p.pairs)
        self.s_blocks = np.array(big, dtype=np.int64)
        self.s_coff = np.array(s_coff, dtype=np.int64)
        self.sI = np.array(sI, dtype=np.int64)
        self.sJ = np.array(sJ, dtype=np.int64)
        self.sW = np.array(sW, dtype=float)
        self.sCol = np.array(sCol, dtype=np.int64)
        rowblk = np.repeat(np.arange(len(self.bn)), self.bn ** 2)
        g_cols, g_cst, g_cen, g_coff, g_ext, g_eoff = [], [], [], [0], [], [0]
        isext = np.zeros((len(self.bn), self.shape[1]), dtype=np.bool_)
        for b in range(len(self.bn)):
            for jc in range(self.shape[1]):
                lo, hi = self.indptr[jc], self.indptr[jc + 1]
                inb = np.flatnonzero(rowblk[self.indices[lo:hi]] == b)
                if len(inb):  # rows are sorted and blocks contiguous: one range per block
                    g_cols.append(jc)
                    g_cst.append(lo + inb[0])
                    g_cen.append(lo + inb[-1] + 1)
                    if not covered[b, jc]:
                        g_ext.append(jc)
                        isext[b, jc] = True
            g_coff.append(len(g_cols))
            g_eoff.append(len(g_ext))
        self.g = tuple(np.array(a, dtype=np.int64) for a in (g_eoff, g_ext, g_coff, g_cols, g_cst,
                                                             g_cen)) + (isext,)

    def _rd(self, F_scaled):
        """The distinct right factors R_dist (21 x 18) of each 18 x 18 block."""
        p = self.problem
        vx, tau = p.vertices, p._tau_bar
        out = np.zeros((len(self.pairs), _NR, 18))
        I4 = np.eye(4)
        for k, (i, j) in enumerate(self.pairs):
            a, b = vx[i], vx[j]
            Rd = out[k]
            Rd[0:4, 0:4] = -(a.A + b.A)
            Rd[0:4, 4:8] = -(a.B2 @ F_scaled[j:j + 1] + b.B2 @ F_scaled[i:i + 1])
            Rd[0:4, 8:12] = 2 * I4
            Rd[0:4, 16:17] = -(a.B1 + b.B1)
            Rd[4:8, 0:4], Rd[4:8, 4:8], Rd[4:8, 12:16] = I4, -I4, -I4
            Rd[8:12, 8:12] = I4
            Rd[12:16, 8:12] = 0.5 * tau * I4
            Rd[16:20, 12:16] = -0.5 / tau * I4
            Rd[20, 16] = -1.0
        return out

    def _schur(self, Om, data, Rd):
        return _schur(Om, self.bn, self.boff, self.indptr, self.indices, data, self.s_blocks,
                      self.s_coff, self.sI, self.sJ, self.sW, self.sCol, Rd, *self.g, self.shape[1])

    def verify(self, rng):
        """Raise unless the structured Schur complement equals the generic one (random gains,
        random Omega), i.e. unless the blocks are what the module docstring says."""
        import scipy.sparse as sp

        F = rng.standard_normal((len(self.problem.vertices), 4))
        f = F.ravel()
        data = self._data(f)
        G = sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)
        Om = np.zeros(self.shape[0])
        Hg = np.zeros((self.shape[1], self.shape[1]))
        for b, n in enumerate(self.bn):
            A = rng.standard_normal((n, n))
            O = A @ A.T + n * np.eye(n)
            Om[self.boff[b]:self.boff[b] + n * n] = O.ravel()
            Gb = G[self.boff[b]:self.boff[b] + n * n].toarray()
            Hg += Gb.T @ (np.kron(O, O) @ Gb)
        Hs = self._schur(Om, data, self._rd(F))
        err = float(np.abs(Hs - Hg).max() / np.abs(Hg).max())
        if not err < 1e-12:
            raise ValueError(f"structured Schur complement differs from the generic one ({err:.2g})")

    # solve -----------------------------------------------------------------------------------
    def solve(self, F_scaled: np.ndarray, *, tol: float, max_iter: int,
              slack_tol: float = math.inf) -> Result:
        """Solve at the scaled gains F_scaled (N, 4); slack_tol: see `_solve_kernel`."""
        f = np.ascontiguousarray(F_scaled, dtype=float).ravel()
        with _one_blas_thread():
            try:
                out = _solve_kernel(self.c, self.indptr, self.indices, self._data(f), self._h(f),
                                    self.bn, self.boff, self.loff, self.s_blocks, self.s_coff,
                                    self.sI, self.sJ, self.sW, self.sCol, self._rd(F_scaled),
                                    *self.g, float(tol), int(max_iter), float(slack_tol))
            except (np.linalg.LinAlgError, ArithmeticError, ValueError):
                # a Cholesky factorisation lost definiteness, an SVD did not converge
                return Result(_NUM_ERROR, 0, None)
        status, iterations, x = int(out[0]), int(out[1]), out[2]
        values = None
        if status == _OPTIMAL and not np.all(np.isfinite(x)):
            status = _NUM_ERROR
        if status == _OPTIMAL:
            values = {vid: x[idx] for vid, idx in self.index.items()}
        return Result(status, iterations, values)


_CONTROLLER: Any = None


def _one_blas_thread():
    """The 185 x 185 Cholesky factorisation goes to OpenBLAS, whose threads only contend
    here: the solve took 65 ms instead of 11 with OpenBLAS's two threads on a busy machine."""
    global _CONTROLLER
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        import contextlib
        return contextlib.nullcontext()
    if _CONTROLLER is None:
        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")
