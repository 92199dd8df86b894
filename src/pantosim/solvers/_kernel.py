"""Compiled time loop of the modal solver: pure functions over flat arrays (numba).

State: catenary modal coordinates η (m,) and pantograph DOFs q (d,) with their velocities and
accelerations. Per step and retained mode the work is a few dozen flops: predictor, free
response, contact sensitivities, active set, correction, output. Nothing is allocated inside
the loop; every array is passed in. Running with NUMBA_DISABLE_JIT=1 gives the pure-Python path.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..contact import resolve_active_set

# all fast-math flags except nnan/ninf, so that divergence (NaN, inf) is still detected
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, fastmath=FASTMATH)
def _shape_row(phi, dofs, weights, step, point, out, row):
    """out[row, j] = Σ_l weights[step, point, l]·phi[dofs[step, point, l], j]: the mode shapes
    at a moving point. Indices, not array views, keep reference counting out of the loop."""
    m = out.shape[1]
    d0, d1, d2, d3 = dofs[step, point, 0], dofs[step, point, 1], dofs[step, point, 2], dofs[step, point, 3]
    w0, w1, w2 = weights[step, point, 0], weights[step, point, 1], weights[step, point, 2]
    w3 = weights[step, point, 3]
    for j in range(m):
        out[row, j] = w0 * phi[d0, j] + w1 * phi[d1, j] + w2 * phi[d2, j] + w3 * phi[d3, j]


@njit(cache=True, fastmath=FASTMATH)
def run_steps(first, last, coef, modal, phi, panto, contact, forces, probes, supports, state, out, work):
    """Advance steps first..last−1 (step 0 is the initial state). Returns −1, or the step at
    which the run diverged (non-finite values or an unsettled active set).

    coef: (dt, alpha, beta, gamma, a0, a1, weight, kc, support_every)
    modal: (inv_s, omega2, cmod)                 each (m,)
    panto: (mp, cp, kp, inv_sp, load_p, heads)   (d, d)… (d,), heads (P,)
    contact: (cdofs (n, P, 4), cweights (n, P, 4), surface (n, P), cself (n, P))
    forces: (fdofs (n, F, 4), fweights (n, F, 4), fvalues (F,), fsurface (n, F), fself (n, F))
    probes, supports: (rows (R, m) mode shapes there, residual (n_dofs, R) flexibility columns)
    cself/fself: residual flexibility of the left-out modes at each moving point under its own
    force (m/N); it acts quasi-statically, in series with the modes.
    state: (eta, deta, ddeta, q, dq, ddq, fprev (m,), qload_prev (d,), active (P,))
    out: (force (n, P), head (n, P), wire (n, P), fwire (n, F), probe (n, R), support_max (S,))
    work: (upred, vpred, free, fnew (m,), shapes (P + F, m), scaled (P, m), qpred, qvpred, qfree, qrhs (d,),
           h (P, P), d0, mult, gap (P,), lcp (P, P + 1), fixed (max(R, S),))
    """
    dt, alpha, beta, gamma, a0, a1, weight, kc, support_every = coef
    inv_s, omega2, cmod = modal
    mp, cp, kp, inv_sp, load_p, heads = panto
    cdofs, cweights, surface, cself = contact
    fdofs, fweights, fvalues, fsurface, fself = forces
    probe_rows, probe_res = probes
    support_rows, support_res = supports
    eta, deta, ddeta, q, dq, ddq, fprev, qload_prev, active = state
    o_force, o_head, o_wire, o_fwire, o_probe, o_support = out
    upred, vpred, free, fnew, shapes, scaled, qpred, qvpred, qfree, qrhs, h, d0, mult, gap, lcp, fixed = work

    m = eta.shape[0]
    d = q.shape[0]
    n_p = heads.shape[0]
    n_f = fvalues.shape[0]
    every = int(support_every)
    kappa = weight * kc

    _predict(eta, deta, ddeta, fprev, inv_s, omega2, cmod, coef, upred, vpred, free)
    for step in range(first, last):
        # moving constant forces: their modal load at this step joins the free response
        if n_f > 0:
            for j in range(m):
                fnew[j] = 0.0
            for f in range(n_f):
                _shape_row(phi, fdofs, fweights, step, f, shapes, n_p + f)
                value = fvalues[f]
                for j in range(m):
                    fnew[j] += value * shapes[n_p + f, j]
            for j in range(m):
                free[j] += weight * fnew[j] * inv_s[j]

        # pantographs (small dense blocks)
        for i in range(d):
            qpred[i] = q[i] + dt * dq[i] + dt * dt * (0.5 - beta) * ddq[i]
            qvpred[i] = dq[i] + (1.0 - gamma) * dt * ddq[i]
        for i in range(d):
            rhs = weight * load_p[i] - alpha * qload_prev[i]
            for k in range(d):
                rhs += a0 * mp[i, k] * qpred[k] + weight * cp[i, k] * (a1 * qpred[k] - qvpred[k])
                rhs += alpha * (cp[i, k] * dq[k] + kp[i, k] * q[k])
            qrhs[i] = rhs
        for i in range(d):
            total = 0.0
            for k in range(d):
                total += inv_sp[i, k] * qrhs[k]
            qfree[i] = total

        # contact sensitivities H = GᵀS⁻¹G and free gaps d0; scaled[p] = S⁻¹ φ_p
        for p in range(n_p):
            _shape_row(phi, cdofs, cweights, step, p, shapes, p)
            dot = 0.0
            for j in range(m):
                scaled[p, j] = shapes[p, j] * inv_s[j]
                dot += shapes[p, j] * free[j]
            d0[p] = qfree[heads[p]] - dot - surface[step, p]
        for p in range(n_p):
            for r in range(p, n_p):
                total = 0.0
                for j in range(m):
                    total += shapes[p, j] * scaled[r, j]
                h[p, r] = total + inv_sp[heads[p], heads[r]]
                h[r, p] = h[p, r]
            h[p, p] += cself[step, p] / weight
        if n_p > 0 and resolve_active_set(h, d0, kappa, active, mult, gap, lcp) < 0:
            return step

        # loads at this step, kept for HHT's α-weighting at the next
        if alpha != 0.0:
            for j in range(m):
                total = fnew[j]
                for p in range(n_p):
                    total += shapes[p, j] * kc * max(gap[p], 0.0)
                fprev[j] = total
            for i in range(d):
                qload_prev[i] = load_p[i]
            for p in range(n_p):
                qload_prev[heads[p]] -= kc * max(gap[p], 0.0)

        # correct; update velocities and accelerations, and predict the next step in one pass
        for p in range(n_p):
            c = mult[p]
            for j in range(m):
                free[j] -= scaled[p, j] * c
        _update_and_predict(eta, deta, ddeta, fprev, inv_s, omega2, cmod, coef, upred, vpred, free)
        for i in range(d):
            total = qfree[i]
            for p in range(n_p):
                total += inv_sp[i, heads[p]] * mult[p]
            acc = a0 * (total - qpred[i])
            ddq[i] = acc
            dq[i] = qvpred[i] + gamma * dt * acc
            q[i] = total

        # outputs
        for p in range(n_p):
            if not abs(gap[p]) <= 1e30:  # false for NaN and inf too
                return step
            o_force[step, p] = kc * max(gap[p], 0.0)
            o_head[step, p] = q[heads[p]]
            o_wire[step, p] = q[heads[p]] - gap[p]
        for f in range(n_f):
            total = 0.0
            for j in range(m):
                total += shapes[n_p + f, j] * eta[j]
            o_fwire[step, f] = total + fsurface[step, f] + fself[step, f] * fvalues[f]
        if probe_rows.shape[0] > 0:
            _fixed_points(probe_rows, probe_res, eta, cdofs, cweights, o_force, fdofs, fweights, fvalues,
                          step, fixed)
            for r in range(probe_rows.shape[0]):
                o_probe[step, r] = fixed[r]
        if step % every == 0 and support_rows.shape[0] > 0:
            _fixed_points(support_rows, support_res, eta, cdofs, cweights, o_force, fdofs, fweights, fvalues,
                          step, fixed)
            for r in range(support_rows.shape[0]):
                o_support[r] = max(o_support[r], fixed[r])
    return -1


@njit(cache=True, fastmath=FASTMATH)
def _predict(eta, deta, ddeta, fprev, inv_s, omega2, cmod, coef, upred, vpred, free):
    """Newmark predictor of the modes and their response without contact or moving forces."""
    dt, alpha, beta, gamma, a0, a1, weight = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    for j in range(eta.shape[0]):
        up = eta[j] + dt * deta[j] + dt * dt * (0.5 - beta) * ddeta[j]
        vp = deta[j] + (1.0 - gamma) * dt * ddeta[j]
        upred[j] = up
        vpred[j] = vp
        rhs = a0 * up + weight * cmod[j] * (a1 * up - vp)
        if alpha != 0.0:
            rhs += alpha * (cmod[j] * deta[j] + omega2[j] * eta[j] - fprev[j])
        free[j] = rhs * inv_s[j]


@njit(cache=True, fastmath=FASTMATH)
def _update_and_predict(eta, deta, ddeta, fprev, inv_s, omega2, cmod, coef, upred, vpred, free):
    """Take the corrected displacements in ``free`` as the step's result (Newmark update of
    velocity and acceleration), then predict the next step as ``_predict`` does."""
    dt, alpha, beta, gamma, a0, a1, weight = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    c_u, c_v = dt * dt * (0.5 - beta), (1.0 - gamma) * dt
    for j in range(eta.shape[0]):  # alpha is loop-invariant: LLVM unswitches the branch
        new = free[j]
        acc = a0 * (new - upred[j])
        vel = vpred[j] + gamma * dt * acc
        ddeta[j] = acc
        deta[j] = vel
        eta[j] = new
        up = new + dt * vel + c_u * acc
        vp = vel + c_v * acc
        upred[j] = up
        vpred[j] = vp
        rhs = a0 * up + weight * cmod[j] * (a1 * up - vp)
        if alpha != 0.0:
            rhs += alpha * (cmod[j] * vel + omega2[j] * new - fprev[j])
        free[j] = rhs * inv_s[j]


@njit(cache=True, fastmath=FASTMATH)
def _fixed_points(rows, residual, eta, cdofs, cweights, contact_force, fdofs, fweights, fvalues, step, out):
    """Displacement at fixed points (probes, supports): modes plus the left-out modes'
    quasi-static deflection under the moving forces. residual is (n_dofs, R), so that the
    few DOFs under a moving point give contiguous rows."""
    n_r = rows.shape[0]
    m = rows.shape[1]
    for r in range(n_r):
        out[r] = 0.0
    for p in range(cdofs.shape[1]):
        force = contact_force[step, p]
        for l in range(4):
            w = cweights[step, p, l] * force
            dof = cdofs[step, p, l]
            for r in range(n_r):
                out[r] += w * residual[dof, r]
    for f in range(fdofs.shape[1]):
        for l in range(4):
            w = fweights[step, f, l] * fvalues[f]
            dof = fdofs[step, f, l]
            for r in range(n_r):
                out[r] += w * residual[dof, r]
    for r in range(n_r):
        total = 0.0
        for j in range(m):
            total += rows[r, j] * eta[j]
        out[r] += total


def allocate_work(m: int, d: int, n_p: int, n_f: int, n_fixed: int):
    """Scratch arrays for run_steps."""
    return (np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros((n_p + n_f, m)), np.zeros((n_p, m)),
            np.zeros(d), np.zeros(d), np.zeros(d), np.zeros(d),
            np.zeros((n_p, n_p)), np.zeros(n_p), np.zeros(n_p), np.zeros(n_p), np.zeros((n_p, n_p + 1)),
            np.zeros(n_fixed))
