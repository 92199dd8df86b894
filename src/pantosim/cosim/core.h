/* The catenary's modal core: the arrays of one kernel call (see core.c). Every pointer is
 * row-major, owned by the caller; int64 for indices and counts, uint8 for flags, else float64. */
#ifndef PANTOSIM_CORE_H
#define PANTOSIM_CORE_H

#include <stdint.h>

typedef struct {
    /* Newmark/HHT constants (the static step: a0 = a1 = 0, weight = 1) */
    double dt, alpha, beta, gamma, a0, a1, weight;
    /* the modes: phi (n_dofs, m), inv_s, omega2, cmod (m), band (n_dofs, band_width) */
    int64_t n_dofs, m, band_width;
    const double *phi, *inv_s, *omega2, *cmod, *band;
    /* the pantographs' chain DOFs: inv_sp, tq, tv, ta (d, d) */
    int64_t d;
    const double *inv_sp, *tq, *tv, *ta;
    /* contact rows (the moving ones first, then n_fix fixed rows of the structure):
     * collector (n_r), stiffness (n_r), rdofs (n, n_r, 4), rweights (n, n_r, 4),
     * surface (n, n_r), rself (n, n_r), mode_lo, mode_hi (n_r) */
    int64_t n_r, n_fix;
    const int64_t *collector, *rdofs, *mode_lo, *mode_hi;
    const double *stiffness, *rweights, *surface, *rself;
    /* the pantographs' loads (n, d) and their response without contact (n, d) */
    const double *panto_load, *panto_response;
    /* the fixed rows' shapes (n_fix, m), sensitivities (n_fix, n_fix), flexibility (n_fix, n_dofs) */
    const double *structure_shapes, *structure_h, *structure_cross;
} pc_call;

typedef struct {
    double *eta, *deta, *ddeta, *fprev;  /* (m) */
    double *q, *dq, *ddq, *qload_prev;   /* (d) */
    uint8_t *active;                     /* (n_r) */
    int64_t *solves;                     /* (1) */
} pc_state;

typedef struct {
    double *gap, *collector;  /* (n, n_r) */
} pc_out;

typedef struct {
    double *upred, *vpred, *free_;            /* (m) */
    double *shapes;                           /* (n_r, m) */
    double *qpred, *qvpred, *qfree;           /* (d) */
    double *h;                                /* (n_r, n_r) */
    double *d0, *mult, *gap, *kappa, *force;  /* (n_r) */
    double *lcp;                              /* (n_r, n_r + 1) */
} pc_work;

/* Advance n steps; returns −1, or the step at which the run diverged (a non-finite or runaway
 * gap, or an active set that did not settle). ``predicted``: the work already holds the
 * prediction of the first step (the previous call's last pass made it, with these coefficients
 * and this state); else it is made from the state. */
int64_t pc_run_steps(const pc_call *call, pc_state *state, pc_out *out, pc_work *work, int64_t n, int predicted);

#endif
