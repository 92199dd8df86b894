/* The catenary's modal core in C: the steps of the numba kernel (pantosim/solvers/_kernel.py,
 * run_steps) for contact rows and pantograph chains, without moving forces, probes or support
 * sampling. It is the core a co-simulation FMU steps; a test ties it to the numba kernel on the
 * same inputs. C99, libc and libm only, and no allocation: the caller owns every array.
 *
 * Arrays are row-major float64 (int64 for indices, one byte per flag), laid out as the kernel's
 * named tuples hold them; see core.h. Units are SI. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "core.h"

#define AT(a, row, cols, col) ((a)[(int64_t)(row) * (cols) + (col)])

static double shape_row(const pc_call *c, int64_t i, int64_t r, double *shapes, int64_t prev, int64_t hi,
                        const double *free_, double *self_out, double *cross_out)
{
    /* shapes[r, :hi] = the mode shapes at row r's point of step i; returns Σ φ·free, and sets
     * Σ φ²/s and (prev ≥ 0) Σ φ·shapes[prev]/s. The arrays do not overlap (restrict), and the
     * branch on prev is taken outside the loop: both let the loops vectorise. */
    const int64_t *dofs = c->rdofs + (i * c->n_r + r) * 4;
    const double *w = c->rweights + (i * c->n_r + r) * 4;
    const int64_t m = c->m;
    const double w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3];
    const double *restrict p0 = c->phi + dofs[0] * m, *restrict p1 = c->phi + dofs[1] * m;
    const double *restrict p2 = c->phi + dofs[2] * m, *restrict p3 = c->phi + dofs[3] * m;
    const double *restrict before = shapes + (prev > 0 ? prev : 0) * m;
    const double *restrict inv_s = c->inv_s, *restrict free_r = free_;
    double *restrict out = shapes + r * m;
    double dot = 0.0, self_ = 0.0, cross = 0.0;
    if (prev >= 0) {
        for (int64_t j = 0; j < hi; j++) {
            double shape = w0 * p0[j] + w1 * p1[j] + w2 * p2[j] + w3 * p3[j];
            out[j] = shape;
            dot += shape * free_r[j];
            double scaled = shape * inv_s[j];
            self_ += shape * scaled;
            cross += before[j] * scaled;
        }
    } else {
        for (int64_t j = 0; j < hi; j++) {
            double shape = w0 * p0[j] + w1 * p1[j] + w2 * p2[j] + w3 * p3[j];
            out[j] = shape;
            dot += shape * free_r[j];
            self_ += shape * shape * inv_s[j];
        }
    }
    *self_out = self_;
    *cross_out = cross;
    return dot;
}

static int64_t min4(const int64_t *v) {
    int64_t a = v[0] < v[1] ? v[0] : v[1], b = v[2] < v[3] ? v[2] : v[3];
    return a < b ? a : b;
}

static int64_t max4(const int64_t *v) {
    int64_t a = v[0] > v[1] ? v[0] : v[1], b = v[2] > v[3] ? v[2] : v[3];
    return a > b ? a : b;
}

static double residual_pair(const pc_call *c, int64_t i, int64_t a, int64_t b)
{
    /* N_aᵀ G N_b at step i between rows a and b, from the band of the residual flexibility */
    const int64_t half = c->band_width / 2;
    const int64_t *da_ = c->rdofs + (i * c->n_r + a) * 4, *db = c->rdofs + (i * c->n_r + b) * 4;
    const double *wa = c->rweights + (i * c->n_r + a) * 4, *wb = c->rweights + (i * c->n_r + b) * 4;
    int64_t lo = min4(db), hi = max4(db), a_lo = min4(da_), a_hi = max4(da_);
    if (lo - a_hi > half || a_lo - hi > half)
        return 0.0;
    double total = 0.0;
    for (int k = 0; k < 4; k++) {
        int64_t da = da_[k];
        const double *row = c->band + da * c->band_width;
        if (hi - da <= half && da - lo <= half) {
            int64_t base = half - da;
            total += wa[k] * (wb[0] * row[db[0] + base] + wb[1] * row[db[1] + base]
                              + wb[2] * row[db[2] + base] + wb[3] * row[db[3] + base]);
        } else {
            for (int idx = 0; idx < 4; idx++) {
                int64_t offset = db[idx] - da;
                if (-half <= offset && offset <= half)
                    total += wa[k] * wb[idx] * row[offset + half];
            }
        }
    }
    return total;
}

static int same_part(const pc_call *c, int64_t a, int64_t b)
{
    return c->mode_lo[a] == c->mode_lo[b] && c->mode_hi[a] == c->mode_hi[b] && c->mode_lo[a] < c->mode_hi[a];
}

static void solve_active(int64_t n, const double *h, const double *d0, const double *kappa, const uint8_t *active,
                         double *multiplier, double *work)
{
    /* (diag(1/κ) + H)_AA c_A = −d0_A by elimination without pivoting (contact.py says why) */
    int64_t m = 0, cols = n + 1;
    for (int64_t i = 0; i < n; i++) {
        multiplier[i] = 0.0;
        if (!active[i])
            continue;
        int64_t k = 0;
        for (int64_t j = 0; j < n; j++)
            if (active[j]) {
                AT(work, m, cols, k) = AT(h, i, n, j) + (i == j ? 1.0 / kappa[i] : 0.0);
                k++;
            }
        AT(work, m, cols, n) = -d0[i];
        m++;
    }
    for (int64_t col = 0; col < m; col++) {
        double pivot = AT(work, col, cols, col);
        for (int64_t row = col + 1; row < m; row++) {
            double factor = AT(work, row, cols, col) / pivot;
            for (int64_t k = col; k < m; k++)
                AT(work, row, cols, k) -= factor * AT(work, col, cols, k);
            AT(work, row, cols, n) -= factor * AT(work, col, cols, n);
        }
    }
    for (int64_t row = m - 1; row >= 0; row--) {
        double total = AT(work, row, cols, n);
        for (int64_t k = row + 1; k < m; k++)
            total -= AT(work, row, cols, k) * AT(work, k, cols, n);
        AT(work, row, cols, n) = total / AT(work, row, cols, row);
    }
    m = 0;
    for (int64_t i = 0; i < n; i++)
        if (active[i])
            multiplier[i] = AT(work, m++, cols, n);
}

static int64_t resolve_active_set(int64_t n, const double *h, const double *d0, const double *kappa, uint8_t *active,
                                  double *multiplier, double *gap, double *work)
{
    /* Murty's least-index pivoting: the solves, or −1 past the flip budget max(64, 16 n²) */
    int64_t budget = 16 * n * n > 64 ? 16 * n * n : 64;
    for (int64_t solves = 1; solves <= budget; solves++) {
        solve_active(n, h, d0, kappa, active, multiplier, work);
        /* δ = d0 + H·c over the active columns only: the others' c is 0 (no bit changes) */
        for (int64_t i = 0; i < n; i++)
            gap[i] = d0[i];
        for (int64_t j = 0; j < n; j++) {
            double cj = multiplier[j];
            if (cj != 0.0)
                for (int64_t i = 0; i < n; i++)
                    gap[i] += AT(h, i, n, j) * cj;
        }
        int64_t flip = -1;
        for (int64_t i = 0; i < n; i++)
            if ((active[i] != 0) != (gap[i] > 0.0)) {
                flip = i;
                break;
            }
        if (flip < 0)
            return solves;
        active[flip] = !active[flip];
    }
    return -1;
}

static inline void modes_pass(int64_t m, const double *restrict inv_s, const double *restrict omega2,
                              const double *restrict cmod, double *restrict eta, double *restrict deta,
                              double *restrict ddeta, const double *restrict fprev, double *restrict upred,
                              double *restrict vpred, double *restrict free_, const double *restrict s0,
                              const double *restrict s1, double c0, double c1, double dt, double beta, double gamma,
                              double a0, double a1, double weight, double alpha, int update, int keep)
{
    /* One pass over the modes: (update) correct η by the rows 0 and 1 (shapes s0, s1, multipliers
     * c0, c1) and update the velocities and accelerations (kept if ``keep``), then predict the
     * next step and its free response. Restrict pointers (no array overlaps another) and the
     * callers' constant flags let each variant vectorise without a branch in its loop. */
    const double c_u = dt * dt * (0.5 - beta), c_v = (1.0 - gamma) * dt;
    for (int64_t j = 0; j < m; j++) {
        double value = eta[j], vel = deta[j], acc = ddeta[j];
        if (update) {
            value = free_[j] - inv_s[j] * (c0 * s0[j] + c1 * s1[j]);
            acc = a0 * (value - upred[j]);
            vel = vpred[j] + gamma * dt * acc;
            if (keep) {
                ddeta[j] = acc;
                deta[j] = vel;
            }
            eta[j] = value;
        }
        double up = value + dt * vel + c_u * acc;
        double vp = vel + c_v * acc;
        upred[j] = up;
        vpred[j] = vp;
        double rhs = a0 * up + weight * cmod[j] * (a1 * up - vp);
        if (alpha != 0.0)
            rhs += alpha * (cmod[j] * vel + omega2[j] * value - fprev[j]);
        free_[j] = rhs * inv_s[j];
    }
}

static void predict(const pc_call *c, pc_state *s, pc_work *w)
{
    if (c->alpha != 0.0)
        modes_pass(c->m, c->inv_s, c->omega2, c->cmod, s->eta, s->deta, s->ddeta, s->fprev, w->upred, w->vpred,
                   w->free_, w->shapes, w->shapes, 0.0, 0.0, c->dt, c->beta, c->gamma, c->a0, c->a1, c->weight,
                   c->alpha, 0, 0);
    else
        modes_pass(c->m, c->inv_s, c->omega2, c->cmod, s->eta, s->deta, s->ddeta, s->fprev, w->upred, w->vpred,
                   w->free_, w->shapes, w->shapes, 0.0, 0.0, c->dt, c->beta, c->gamma, c->a0, c->a1, c->weight,
                   0.0, 0, 0);
}

static void update_and_predict(const pc_call *c, pc_state *s, pc_work *w, double c0, int64_t row1, double c1,
                               int keep)
{
    const double *s1 = w->shapes + row1 * c->m;
#define PASS(alpha, keep)                                                                                          \
    modes_pass(c->m, c->inv_s, c->omega2, c->cmod, s->eta, s->deta, s->ddeta, s->fprev, w->upred, w->vpred,     \
               w->free_, w->shapes, s1, c0, c1, c->dt, c->beta, c->gamma, c->a0, c->a1, c->weight, alpha, 1, keep)
    if (c->alpha != 0.0)
        PASS(c->alpha, 1);
    else if (keep)
        PASS(0.0, 1);
    else
        PASS(0.0, 0);
#undef PASS
}

/* On x86-64 Linux with GCC, the step loop is compiled twice, for the baseline and for AVX2 with
 * FMA, and the loader picks the one the CPU runs (an ifunc); -DPC_BASELINE_ONLY, or another
 * compiler or target, builds the baseline alone. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && !defined(PC_BASELINE_ONLY)
__attribute__((target_clones("arch=x86-64-v3", "default"), flatten))
#endif
int64_t pc_run_steps(const pc_call *c, pc_state *s, pc_out *out, pc_work *w, int64_t n, int predicted)
{
    const int64_t m = c->m, d = c->d, n_r = c->n_r, n_fix = c->n_fix, n_mov = n_r - n_fix;
    const double dt = c->dt, beta = c->beta, gamma = c->gamma, alpha = c->alpha, weight = c->weight;
    const double c_u = dt * dt * (0.5 - beta), c_v = (1.0 - gamma) * dt;
    for (int64_t r = 0; r < n_r; r++) {
        w->kappa[r] = weight * c->stiffness[r];
        for (int64_t j = c->mode_hi[r]; j < m; j++)  /* a row's shapes are zero past its modes */
            w->shapes[r * m + j] = 0.0;
    }
    for (int64_t f = 0; f < n_fix; f++)  /* the structure's rows among themselves: fixed for the call */
        for (int64_t g = 0; g < n_fix; g++)
            AT(w->h, n_mov + f, n_r, n_mov + g) = AT(c->structure_h, f, n_fix, g);
    if (!predicted)  /* else the last call's final pass left the prediction in w */
        predict(c, s, w);
    for (int64_t i = 0; i < n; i++) {
        /* pantographs: Newmark prediction and response without contact */
        for (int64_t k = 0; k < d; k++) {
            w->qpred[k] = s->q[k] + dt * s->dq[k] + c_u * s->ddq[k];
            w->qvpred[k] = s->dq[k] + c_v * s->ddq[k];
        }
        for (int64_t k = 0; k < d; k++) {
            double total = AT(c->panto_response, i, d, k);
            for (int64_t idx = 0; idx < d; idx++)
                total += AT(c->tq, k, d, idx) * s->q[idx] + AT(c->tv, k, d, idx) * s->dq[idx]
                         + AT(c->ta, k, d, idx) * s->ddq[idx];
            if (alpha != 0.0)
                for (int64_t idx = 0; idx < d; idx++)
                    total -= alpha * AT(c->inv_sp, k, d, idx) * s->qload_prev[idx];
            w->qfree[k] = total;
        }
        /* contact sensitivities H and free gaps */
        for (int64_t r = 0; r < n_mov; r++) {
            double self_, cross;
            double dot = shape_row(c, i, r, w->shapes, r - 1, c->mode_hi[r], w->free_, &self_, &cross);
            int64_t col = c->collector[r];
            w->d0[r] = (col >= 0 ? w->qfree[col] : 0.0) - dot - AT(c->surface, i, n_r, r);
            double pantograph = col >= 0 ? AT(c->inv_sp, col, d, col) : 0.0;
            AT(w->h, r, n_r, r) = self_ + pantograph + AT(c->rself, i, n_r, r) / weight;
            if (r > 0) {
                int64_t p = c->collector[r - 1];
                double link = (col >= 0 && p >= 0) ? AT(c->inv_sp, p, d, col) : 0.0;
                double residual = residual_pair(c, i, r - 1, r);
                AT(w->h, r - 1, n_r, r) = AT(w->h, r, n_r, r - 1) = cross + link + residual / weight;
            }
        }
        for (int64_t r = 0; r < n_mov; r++)
            for (int64_t q = r + 2; q < n_mov; q++) {
                double total = 0.0, residual = 0.0;
                if (same_part(c, r, q)) {
                    for (int64_t j = 0; j < c->mode_hi[r]; j++)
                        total += w->shapes[r * m + j] * w->shapes[q * m + j] * c->inv_s[j];
                    residual = residual_pair(c, i, r, q);
                }
                int64_t a = c->collector[r], b = c->collector[q];
                double link = (a >= 0 && b >= 0) ? AT(c->inv_sp, a, d, b) : 0.0;
                AT(w->h, r, n_r, q) = AT(w->h, q, n_r, r) = total + link + residual / weight;
            }
        for (int64_t f = 0; f < n_fix; f++) {
            int64_t r = n_mov + f;
            double total = 0.0;
            for (int64_t j = c->mode_lo[r]; j < c->mode_hi[r]; j++)  /* the row's part's modes: zero elsewhere */
                total += AT(c->structure_shapes, f, m, j) * w->free_[j];
            w->d0[r] = -total - AT(c->surface, i, n_r, r);
            for (int64_t p = 0; p < n_mov; p++) {
                double link = 0.0;
                for (int k = 0; k < 4; k++)
                    link += c->rweights[(i * n_r + p) * 4 + k]
                            * AT(c->structure_cross, f, c->n_dofs, c->rdofs[(i * n_r + p) * 4 + k]);
                AT(w->h, p, n_r, r) = AT(w->h, r, n_r, p) = link;
            }
        }
        if (n_r > 0) {
            int64_t solved = resolve_active_set(n_r, w->h, w->d0, w->kappa, s->active, w->mult, w->gap, w->lcp);
            if (solved < 0)
                return i;
            s->solves[0] += solved;
        }
        for (int64_t r = 0; r < n_r; r++)
            w->force[r] = c->stiffness[r] * (w->gap[r] > 0.0 ? w->gap[r] : 0.0);
        /* loads at this step, kept for HHT's α-weighting at the next */
        if (alpha != 0.0) {
            for (int64_t j = 0; j < m; j++) {
                double total = 0.0;
                for (int64_t r = 0; r < n_mov; r++)
                    total += w->shapes[r * m + j] * w->force[r];
                s->fprev[j] = total;
            }
            for (int64_t f = 0; f < n_fix; f++)  /* each taut row on its part's modes, in the same order */
                if (w->force[n_mov + f] != 0.0)
                    for (int64_t j = c->mode_lo[n_mov + f]; j < c->mode_hi[n_mov + f]; j++)
                        s->fprev[j] += AT(c->structure_shapes, f, m, j) * w->force[n_mov + f];
            for (int64_t k = 0; k < d; k++)
                s->qload_prev[k] = AT(c->panto_load, i, d, k);
            for (int64_t r = 0; r < n_r; r++)
                if (c->collector[r] >= 0)
                    s->qload_prev[c->collector[r]] -= w->force[r];
        }
        /* correct, update and predict: rows 0 and 1 in the modes' pass, the others before it */
        for (int64_t r = 2; r < n_mov; r++)
            if (w->mult[r] != 0.0)
                for (int64_t j = 0; j < c->mode_hi[r]; j++)
                    w->free_[j] -= c->inv_s[j] * w->shapes[r * m + j] * w->mult[r];
        for (int64_t f = 0; f < n_fix; f++)
            if (w->mult[n_mov + f] != 0.0)
                for (int64_t j = c->mode_lo[n_mov + f]; j < c->mode_hi[n_mov + f]; j++)
                    w->free_[j] -= c->inv_s[j] * AT(c->structure_shapes, f, m, j) * w->mult[n_mov + f];
        double c0 = n_mov > 0 ? w->mult[0] : 0.0, c1 = n_mov > 1 ? w->mult[1] : 0.0;
        int64_t row1 = n_mov > 1 ? 1 : 0;
        update_and_predict(c, s, w, c0, row1, c1, alpha != 0.0 || i == n - 1);
        for (int64_t k = 0; k < d; k++) {
            double total = w->qfree[k];
            for (int64_t r = 0; r < n_r; r++)
                if (c->collector[r] >= 0)
                    total += AT(c->inv_sp, k, d, c->collector[r]) * w->mult[r];
            double acc = c->a0 * (total - w->qpred[k]);
            s->ddq[k] = acc;
            s->dq[k] = w->qvpred[k] + gamma * dt * acc;
            s->q[k] = total;
        }
        for (int64_t r = 0; r < n_r; r++) {
            if (!(fabs(w->gap[r]) <= 1e30))
                return i;
            AT(out->gap, i, n_r, r) = w->gap[r];
            AT(out->collector, i, n_r, r) = c->collector[r] >= 0 ? s->q[c->collector[r]] : 0.0;
        }
    }
    return -1;
}
