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
    probes, supports: (rows (R, m) mode shapes there, residual (R, n_dofs) flexibility columns)
    cself/fself: residual flexibility of the left-out modes at each moving point under its own
    force (m/N); it acts quasi-statically, in series with the modes.
    state: (eta, deta, ddeta, q, dq, ddq, fprev (m,), qload_prev (d,), active (P,))
    out: (force (n, P), head (n, P), wire (n, P), fwire (n, F), probe (n, R), support_max (S,))
    work: (upred, vpred, free, fnew (m,), shapes (P + F, m), scaled (P, m), qpred, qvpred, qfree, qrhs (d,),
           h (P, P), d0, mult, gap (P,), lcp (P, P + 1))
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
    upred, vpred, free, fnew, shapes, scaled, qpred, qvpred, qfree, qrhs, h, d0, mult, gap, lcp = work

    m = eta.shape[0]
    d = q.shape[0]
    n_p = heads.shape[0]
    n_f = fvalues.shape[0]
    every = int(support_every)
    kappa = weight * kc

    for step in range(first, last):
        # moving constant forces: their modal load at the new step
        for j in range(m):
            fnew[j] = 0.0
        for f in range(n_f):
            _shape_row(phi, fdofs, fweights, step, f, shapes, n_p + f)
            value = fvalues[f]
            for j in range(m):
                fnew[j] += value * shapes[n_p + f, j]

        # catenary modes: predictor and response without contact forces
        if alpha == 0.0:
            for j in range(m):
                up = eta[j] + dt * deta[j] + dt * dt * (0.5 - beta) * ddeta[j]
                vp = deta[j] + (1.0 - gamma) * dt * ddeta[j]
                upred[j] = up
                vpred[j] = vp
                free[j] = (a0 * up + weight * (cmod[j] * (a1 * up - vp) + fnew[j])) * inv_s[j]
        else:
            for j in range(m):
                up = eta[j] + dt * deta[j] + dt * dt * (0.5 - beta) * ddeta[j]
                vp = deta[j] + (1.0 - gamma) * dt * ddeta[j]
                upred[j] = up
                vpred[j] = vp
                rhs = a0 * up + weight * (cmod[j] * (a1 * up - vp) + fnew[j])
                rhs += alpha * (cmod[j] * deta[j] + omega2[j] * eta[j] - fprev[j])
                free[j] = rhs * inv_s[j]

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

        # correct, update velocities and accelerations
        for p in range(n_p):
            c = mult[p]
            for j in range(m):
                free[j] -= scaled[p, j] * c
        for j in range(m):
            new = free[j]
            acc = a0 * (new - upred[j])
            ddeta[j] = acc
            deta[j] = vpred[j] + gamma * dt * acc
            eta[j] = new
        for i in range(d):
            total = qfree[i]
            for p in range(n_p):
                total += inv_sp[i, heads[p]] * mult[p]
            acc = a0 * (total - qpred[i])
            ddq[i] = acc
            dq[i] = qvpred[i] + gamma * dt * acc
            q[i] = total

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

        # outputs
        for p in range(n_p):
            if not (gap[p] == gap[p]) or abs(gap[p]) > 1e30:
                return step
            o_force[step, p] = kc * max(gap[p], 0.0)
            o_head[step, p] = q[heads[p]]
            o_wire[step, p] = q[heads[p]] - gap[p]
        for f in range(n_f):
            total = 0.0
            for j in range(m):
                total += shapes[n_p + f, j] * eta[j]
            o_fwire[step, f] = total + fsurface[step, f] + fself[step, f] * fvalues[f]
        for r in range(probe_rows.shape[0]):
            total = _residual(probe_res, r, cdofs, cweights, o_force, fdofs, fweights, fvalues, step)
            for j in range(m):
                total += probe_rows[r, j] * eta[j]
            o_probe[step, r] = total
        if step % every == 0:
            for s in range(support_rows.shape[0]):
                total = _residual(support_res, s, cdofs, cweights, o_force, fdofs, fweights, fvalues, step)
                for j in range(m):
                    total += support_rows[s, j] * eta[j]
                if total > o_support[s]:
                    o_support[s] = total
    return -1


@njit(cache=True, fastmath=FASTMATH)
def _residual(columns, row, cdofs, cweights, contact_force, fdofs, fweights, fvalues, step):
    """Quasi-static deflection of the left-out modes at a fixed point under the moving forces."""
    total = 0.0
    for p in range(cdofs.shape[1]):
        weighted = 0.0
        for l in range(4):
            weighted += cweights[step, p, l] * columns[row, cdofs[step, p, l]]
        total += weighted * contact_force[step, p]
    for f in range(fdofs.shape[1]):
        weighted = 0.0
        for l in range(4):
            weighted += fweights[step, f, l] * columns[row, fdofs[step, f, l]]
        total += weighted * fvalues[f]
    return total


def allocate_work(m: int, d: int, n_p: int, n_f: int):
    """Scratch arrays for run_steps."""
    return (np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros((n_p + n_f, m)), np.zeros((n_p, m)),
            np.zeros(d), np.zeros(d), np.zeros(d), np.zeros(d),
            np.zeros((n_p, n_p)), np.zeros(n_p), np.zeros(n_p), np.zeros(n_p), np.zeros((n_p, n_p + 1)))
