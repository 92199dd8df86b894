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


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _contact_row(phi, dofs, weights, step, point, free, inv_s, out, row, prev):
    """out[row] = Σ_l weights[step, point, l]·phi[dofs[step, point, l]]: the mode shapes at a
    moving point. Returns their products with the free response, Σ φ·free, with themselves,
    Σ φ²/s, and with row ``prev`` if prev ≥ 0, Σ φ·out[prev]/s (the next pantograph's coupling
    comes in the same pass). Indices, not array views, keep reference counting out of the loop."""
    d0, d1, d2, d3 = dofs[step, point, 0], dofs[step, point, 1], dofs[step, point, 2], dofs[step, point, 3]
    w0, w1, w2 = weights[step, point, 0], weights[step, point, 1], weights[step, point, 2]
    w3 = weights[step, point, 3]
    dot = 0.0
    self_ = 0.0
    cross = 0.0
    for j in range(out.shape[1]):  # prev is loop-invariant: LLVM unswitches the branch
        shape = w0 * phi[d0, j] + w1 * phi[d1, j] + w2 * phi[d2, j] + w3 * phi[d3, j]
        out[row, j] = shape
        dot += shape * free[j]
        scaled = shape * inv_s[j]
        self_ += shape * scaled
        if prev >= 0:
            cross += out[prev, j] * scaled
    return dot, self_, cross


@njit(cache=True, fastmath=FASTMATH)
def run_steps(first, last, coef, modal, phi, panto, contact, forces, probes, supports, state, out, work):
    """Advance steps first..last−1 (step 0 is the initial state). Returns −1, or the step at
    which the run diverged (non-finite values or an unsettled active set).

    coef: (dt, alpha, beta, gamma, a0, a1, weight, kc, support_every)
    modal: (inv_s, omega2, cmod)                 each (m,)
    panto: (mp, cp, kp, inv_sp, load_p, heads)   (d, d)… (d,), heads (P,)
    contact: (cdofs (n, P, 4), cweights (n, P, 4), surface (n, P), cself (n, P))
    forces: (fdofs (n, F, 4), fweights (n, F, 4), fvalues (F,), fsurface (n, F), fself (n, F))
    probes: (rows (R, m) mode shapes there, residual (n_dofs, R) flexibility columns)
    supports: (rows_t (m, S) mode shapes there, transposed; residual (n_dofs, S)); sampled every
    support_every steps, in batches (see ``_flush_supports``)
    cself/fself: residual flexibility of the left-out modes at each moving point under its own
    force (m/N); it acts quasi-statically, in series with the modes.
    state: (eta, deta, ddeta, q, dq, ddq, fprev (m,), qload_prev (d,), active (P,))
    out: (force (n, P), head (n, P), wire (n, P), fwire (n, F), probe (n, R), support_max (S,))
    work: (upred, vpred, free, fnew (m,), shapes (max(1, P + F), m), qpred, qvpred, qfree (d,),
           tq, tv, ta (d, d), t0 (d,), h (P, P), d0, mult, gap (P,), lcp (P, P + 1),
           batch (K, m), batch_residual, batch_modal (K, S))
    """
    dt, alpha, beta, gamma, a0, _, weight, kc, support_every = coef
    inv_s, omega2, cmod = modal
    mp, cp, kp, inv_sp, load_p, heads = panto
    cdofs, cweights, surface, cself = contact
    fdofs, fweights, fvalues, fsurface, fself = forces
    probe_rows, probe_res = probes
    support_rows_t, support_res = supports
    eta, deta, ddeta, q, dq, ddq, fprev, qload_prev, active = state
    o_force, o_head, o_wire, o_fwire, o_probe, o_support = out
    (upred, vpred, free, fnew, shapes, qpred, qvpred, qfree, tq, tv, ta, t0, h, d0, mult, gap, lcp,
     batch, batch_residual, batch_modal) = work

    m = eta.shape[0]
    d = q.shape[0]
    n_p = heads.shape[0]
    n_f = fvalues.shape[0]
    every = int(support_every)
    n_s = support_res.shape[1]
    batched = 0
    sample = (first + every - 1) // every * every  # next sampled step (no division per step)
    kappa = weight * kc
    c_u, c_v = dt * dt * (0.5 - beta), (1.0 - gamma) * dt
    _pantograph_operators(mp, cp, kp, inv_sp, load_p, coef, tq, tv, ta, t0)

    _predict(eta, deta, ddeta, fprev, inv_s, omega2, cmod, coef, upred, vpred, free)
    for step in range(first, last):
        # moving constant forces: their modal load at this step joins the free response
        if n_f > 0:
            for j in range(m):
                fnew[j] = 0.0
            for f in range(n_f):
                _contact_row(phi, fdofs, fweights, step, f, free, inv_s, shapes, n_p + f, -1)
                value = fvalues[f]
                for j in range(m):
                    fnew[j] += value * shapes[n_p + f, j]
            for j in range(m):
                free[j] += weight * fnew[j] * inv_s[j]

        # pantographs (small dense blocks): Newmark prediction and response without contact
        for i in range(d):
            qpred[i] = q[i] + dt * dq[i] + c_u * ddq[i]
            qvpred[i] = dq[i] + c_v * ddq[i]
        for i in range(d):
            total = t0[i]
            for k in range(d):
                total += tq[i, k] * q[k] + tv[i, k] * dq[k] + ta[i, k] * ddq[k]
            if alpha != 0.0:
                for k in range(d):
                    total -= alpha * inv_sp[i, k] * qload_prev[k]
            qfree[i] = total

        # contact sensitivities H = GᵀS⁻¹G and free gaps d0
        for p in range(n_p):
            dot, self_, cross = _contact_row(phi, cdofs, cweights, step, p, free, inv_s, shapes, p, p - 1)
            d0[p] = qfree[heads[p]] - dot - surface[step, p]
            h[p, p] = self_ + inv_sp[heads[p], heads[p]] + cself[step, p] / weight
            if p > 0:
                h[p - 1, p] = h[p, p - 1] = cross + inv_sp[heads[p - 1], heads[p]]
        for p in range(n_p):  # couplings beyond neighbours (three or more pantographs)
            for r in range(p + 2, n_p):
                total = 0.0
                for j in range(m):
                    total += shapes[p, j] * shapes[r, j] * inv_s[j]
                h[p, r] = h[r, p] = total + inv_sp[heads[p], heads[r]]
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
        for p in range(2, n_p):
            c = mult[p]
            for j in range(m):
                free[j] -= inv_s[j] * shapes[p, j] * c
        c0 = mult[0] if n_p > 0 else 0.0
        c1 = mult[1] if n_p > 1 else 0.0
        _update_and_predict(eta, deta, ddeta, fprev, inv_s, omega2, cmod, coef, upred, vpred, free,
                            shapes, c0, min(1, max(n_p, 1) - 1), c1, alpha != 0.0 or step == last - 1)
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
            _residual_deflection(probe_res, cdofs, cweights, o_force, fdofs, fweights, fvalues, step, o_probe, step)
            for r in range(probe_rows.shape[0]):
                total = 0.0
                for j in range(m):
                    total += probe_rows[r, j] * eta[j]
                o_probe[step, r] += total
        if step == sample and n_s > 0:
            sample += every
            _residual_deflection(support_res, cdofs, cweights, o_force, fdofs, fweights, fvalues, step,
                                 batch_residual, batched)
            for j in range(m):
                batch[batched, j] = eta[j]
            batched += 1
            if batched == batch.shape[0]:
                _flush_supports(batch, batch_residual, batch_modal, support_rows_t, batched, o_support)
                batched = 0
    if batched > 0:
        _flush_supports(batch, batch_residual, batch_modal, support_rows_t, batched, o_support)
    return -1


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _pantograph_operators(mp, cp, kp, inv_sp, load_p, coef, tq, tv, ta, t0):
    """The pantographs' response without contact, qfree = Tq q + Tv q̇ + Ta q̈ + t0 (− α S⁻¹ F_n
    for HHT): Newmark's predictor and right-hand side folded into three matrices."""
    dt, alpha, beta, gamma, a0, a1, weight = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    c_u, c_v = dt * dt * (0.5 - beta), (1.0 - gamma) * dt
    d = load_p.shape[0]
    for i in range(d):
        t0[i] = 0.0
        for k in range(d):
            t0[i] += inv_sp[i, k] * weight * load_p[k]
            tq[i, k] = tv[i, k] = ta[i, k] = 0.0
            for l in range(d):
                e = a0 * mp[l, k] + weight * a1 * cp[l, k]  # S-weighted predictor terms
                tq[i, k] += inv_sp[i, l] * (e + alpha * kp[l, k])
                tv[i, k] += inv_sp[i, l] * (dt * e - (weight - alpha) * cp[l, k])
                ta[i, k] += inv_sp[i, l] * (c_u * e - weight * c_v * cp[l, k])


@njit(cache=True, fastmath=FASTMATH, inline="always")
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


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _update_and_predict(eta, deta, ddeta, fprev, inv_s, omega2, cmod, coef, upred, vpred, free,
                        shapes, c0, row1, c1, keep):
    """Correct ``free`` by the contact multipliers of shapes rows 0 and ``row1`` (c0, c1),
    take it as the step's result (Newmark update of velocity and acceleration), then predict
    the next step as ``_predict`` does. Velocities and accelerations are stored only if
    ``keep`` (HHT, or the call's last step): the prediction alone carries them on."""
    dt, alpha, beta, gamma, a0, a1, weight = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    c_u, c_v = dt * dt * (0.5 - beta), (1.0 - gamma) * dt
    for j in range(eta.shape[0]):  # alpha and keep are loop-invariant: LLVM unswitches the branches
        new = free[j] - inv_s[j] * (c0 * shapes[0, j] + c1 * shapes[row1, j])
        acc = a0 * (new - upred[j])
        vel = vpred[j] + gamma * dt * acc
        if keep:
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


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _residual_deflection(residual, cdofs, cweights, contact_force, fdofs, fweights, fvalues, step, out, row):
    """out[row] = the left-out modes' quasi-static deflection at fixed points (probes, supports)
    under the contact and moving forces of ``step``. residual is (n_dofs, R), so that the few
    DOFs under a moving point give contiguous rows."""
    n_r = residual.shape[1]
    for r in range(n_r):
        out[row, r] = 0.0
    for p in range(cdofs.shape[1]):  # inner loops run along contiguous rows of residual
        force = contact_force[step, p]
        for l in range(4):
            w = cweights[step, p, l] * force
            dof = cdofs[step, p, l]
            for r in range(n_r):
                out[row, r] += w * residual[dof, r]
    for f in range(fdofs.shape[1]):
        for l in range(4):
            w = fweights[step, f, l] * fvalues[f]
            dof = fdofs[step, f, l]
            for r in range(n_r):
                out[row, r] += w * residual[dof, r]


@njit(cache=True, fastmath=FASTMATH)
def _flush_supports(batch, batch_residual, batch_modal, rows_t, count, support_max):
    """Support displacements of the first ``count`` batched samples, modes (one matrix product,
    BLAS) plus residual, folded into their running maxima. Batching keeps the support mode
    shapes, larger than the L1 cache, from evicting the step's working set at every sample."""
    np.dot(batch[:count], rows_t, batch_modal[:count])
    for i in range(count):
        for r in range(support_max.shape[0]):
            support_max[r] = max(support_max[r], batch_modal[i, r] + batch_residual[i, r])


SUPPORT_BATCH = 128  # support samples per matrix product


def allocate_work(m: int, d: int, n_p: int, n_f: int, n_supports: int):
    """Scratch arrays for run_steps."""
    return (np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros((max(1, n_p + n_f), m)),
            np.zeros(d), np.zeros(d), np.zeros(d), np.zeros((d, d)), np.zeros((d, d)), np.zeros((d, d)), np.zeros(d),
            np.zeros((n_p, n_p)), np.zeros(n_p), np.zeros(n_p), np.zeros(n_p), np.zeros((n_p, n_p + 1)),
            np.zeros((SUPPORT_BATCH, m)), np.zeros((SUPPORT_BATCH, n_supports)),
            np.zeros((SUPPORT_BATCH, n_supports)))
