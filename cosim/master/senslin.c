/* The linearised pass of the sensitivities (sensitivity.py) in C: for every column j, the
 * schedule's set/get actions with fmi2GetDirectionalDerivative seeded by the column, then
 * the derivatives' directional derivatives. The same operations, in the same order, as
 * SensitivityRun._seed_pass/_lin_rhs in Python (which remain for loops and foreign
 * parameter columns). Plain data only: the Python side owns every array. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

typedef int (*DD)(void *, const unsigned *, size_t, const unsigned *, size_t, const double *,
                  double *);
typedef int (*DD3)(void *, const unsigned *, size_t, const unsigned *, size_t, const double *,
                   size_t, double *, size_t);

typedef struct {
    long P, n, nslot, ncomp, nops;
    void **cc, **cf;                 /* per component: fmi2Component, its directional call */
    long *nk, *koff;                 /* per component: its knowns in known[] / seed[] */
    unsigned *known;
    double *seed;
    long *nx, *xoff;                 /* per component: states and their offset in x */
    long *kind, *comp, *cnt, *aoff;  /* per op: 0 set, 1 get, 2 der, 3 get + der, 4 recorded
                                      * outputs (records only), 5 compressed get; its entries */
    long *a, *b;                     /* set: seed position, source slot; get: slot; der: x index;
                                      * get + der: slots then x indices, b[first] the slots */
    double *gain;
    unsigned *unk;                   /* get/der: the unknowns' value references */
    long *pcomp, *ppos, *active;     /* per column: the exact parameter's component/seed */
    double *out;                     /* scratch */
    long failed_op, status;
    double *rec_out;                 /* records: kind 4 ops write (P, nrecme) here */
    long nrecme;
    /* kind 5, a get whose Jacobian is compressed (its outputs' declared dependencies,
     * structurally orthogonal groups of knowns): per op its groups (b[first entry]: the
     * first group, b[first + 1]: their number), per group its knowns (known positions);
     * per entry its dependencies (known position, group) and their values */
    long *g_cnt, *g_off, *g_pos;
    long *d_cnt, *d_off, *d_pos, *d_grp;
    double *d_val;
    /* FMI 3.0 components (fmi3[c] nonzero; NULL: none): fmi3GetDirectionalDerivative on
     * whole arrays. Per component its knowns' arrays (k3 from k3off[c], nk3[c] of them,
     * nseed3[c] values) and each known's place among those values (kpos3, indexed as
     * known[]); per op its unknowns' arrays (u3 from u3off[o], nu3[o], nsens3[o] values)
     * and each entry's place (upos3, indexed as unk[]) */
    long *fmi3, *k3off, *nk3, *nseed3, *kpos3, *u3off, *nu3, *nsens3, *upos3;
    unsigned *k3, *u3;
    double *seed3, *sens3;
    /* our FMUs' cosimGetJacobian (jf[c]; NULL: none, or the jf array NULL): per op its
     * unknowns' rows over the component's knowns, row-major at jac + joff[o] (-1: none),
     * once per pass, then kept as each row's nonzeros (values in jac, their knowns in jk,
     * per entry their number jn); each column is then a sparse product with the seeds */
    void **jf;
    long *joff;
    double *jac;
    long *jk, *jn;
} Lin;

typedef int (*JF)(void *, const unsigned *, size_t, const unsigned *, size_t, double *);

/* One directional derivative of op o (component cm, entries e .. e + m) seeded by sd, into
 * L->out: the FMI 2.0 call, or the 3.0 one with the seeds placed in the knowns' arrays and
 * the entries picked from the unknowns'. */
static int dd(Lin *L, long o, long cm, long e, long m, const double *sd) {
    if (L->fmi3 && L->fmi3[cm]) {
        long i, ko = L->koff[cm];
        int st;
        memset(L->seed3, 0, sizeof(double) * (size_t)L->nseed3[cm]);
        for (i = 0; i < L->nk[cm]; i++) L->seed3[L->kpos3[ko + i]] = sd[i];
        st = ((DD3)L->cf[cm])(L->cc[cm], L->u3 + L->u3off[o], (size_t)L->nu3[o],
                              L->k3 + L->k3off[cm], (size_t)L->nk3[cm], L->seed3,
                              (size_t)L->nseed3[cm], L->sens3, (size_t)L->nsens3[o]);
        if (st <= 1)
            for (i = 0; i < m; i++) L->out[i] = L->sens3[L->upos3[e + i]];
        return st;
    }
    return ((DD)L->cf[cm])(L->cc[cm], L->unk + e, (size_t)m, L->known + L->koff[cm],
                           (size_t)L->nk[cm], sd, L->out);
}

long senslin_size(void) { return (long)sizeof(Lin); }

/* The Jacobians of this pass's ops on components with cosimGetJacobian (derivatives only
 * with dX, recorded outputs only without; a get + der's derivative rows only with dX). */
static int op_jacobians(Lin *L, int with_dx) {
    long o;
    for (o = 0; o < L->nops; o++) {
        long k = L->kind[o], cm = L->comp[o], e = L->aoff[o], m = L->cnt[o];
        int st;
        if (L->joff[o] < 0 || !L->jf[cm] || k == 0) continue;
        if ((k == 2 && !with_dx) || (k == 4 && with_dx)) continue;
        if (k == 3 && !with_dx) m = L->b[e];
        double *J = L->jac + L->joff[o];
        long *jk = L->jk + L->joff[o], nk = L->nk[cm], i, q, w = 0;
        st = ((JF)L->jf[cm])(L->cc[cm], L->unk + e, (size_t)m, L->known + L->koff[cm],
                             (size_t)nk, J);
        if (st > 1) {
            L->failed_op = o;
            L->status = st;
            return -1;
        }
        for (i = 0; i < m; i++) {          /* in place: a row's nonzeros, in known order */
            long w0 = w;
            for (q = 0; q < nk; q++)
                if (J[i * nk + q] != 0.0) {
                    J[w] = J[i * nk + q];
                    jk[w++] = q;
                }
            L->jn[e + i] = w - w0;
        }
    }
    return 0;
}

/* The directional derivative of op o's first m entries along sd from its Jacobian. */
static void jac_times(Lin *L, long o, long e, long m, const double *sd) {
    long i, q = 0, r;
    const double *J = L->jac + L->joff[o];
    const long *jk = L->jk + L->joff[o];
    for (i = 0; i < m; i++) {
        double acc = 0.0;
        for (r = q + L->jn[e + i]; q < r; q++) acc += J[q] * sd[jk[q]];
        L->out[i] = acc;
    }
}

/* Returns 0, or -1 with failed_op/status set (an FMU call returned status > 1). */
/* The Jacobians of the kind 5 gets at the current point: one call per group, seeded by 1
 * on every known of the group (a structurally orthogonal set: each output depends on at
 * most one of them, so each output's derivative along the group is its derivative with
 * respect to that one known). Columns then need no FMU call for these gets. */
static int compressed_jacobians(Lin *L) {
    long o, g, i, k;
    for (o = 0; o < L->nops; o++) {
        long cm = L->comp[o], e = L->aoff[o], m = L->cnt[o], g0, ng;
        double *sd = L->seed + L->koff[cm];
        if (L->kind[o] != 5) continue;
        g0 = L->b[e];
        ng = L->b[e + 1];
        for (g = g0; g < g0 + ng; g++) {
            int st;
            memset(sd, 0, sizeof(double) * (size_t)L->nk[cm]);
            for (k = 0; k < L->g_cnt[g]; k++) sd[L->g_pos[L->g_off[g] + k]] = 1.0;
            st = dd(L, o, cm, e, m, sd);
            if (st > 1) {
                L->failed_op = o;
                L->status = st;
                return -1;
            }
            for (i = 0; i < m; i++)
                for (k = L->d_off[e + i]; k < L->d_off[e + i] + L->d_cnt[e + i]; k++)
                    if (L->d_grp[k] == g) L->d_val[k] = L->out[i];
        }
    }
    return 0;
}

/* The columns' pass at the FMUs' current point (their Jacobians already taken): ncol
 * columns of state sensitivities S (n each), held sensitivities dheld (nslot each), the
 * parameter seeds only with params (0: the columns of J_x, sens_jac's exact Jacobian). */
static int lin_columns(Lin *L, long ncol, int params, const double *S, const double *dheld,
                       double *dV, double *dX) {
    long j, c, o, i;
    for (j = 0; j < ncol; j++) {
        double *v = dV + j * L->nslot;
        const double *s = S + j * L->n;
        memcpy(v, dheld + j * L->nslot, sizeof(double) * (size_t)L->nslot);
        for (c = 0; c < L->ncomp; c++) {
            double *sd = L->seed + L->koff[c];
            memset(sd, 0, sizeof(double) * (size_t)L->nk[c]);
            if (L->nx[c]) memcpy(sd, s + L->xoff[c], sizeof(double) * (size_t)L->nx[c]);
        }
        if (params && L->pcomp[j] >= 0 && L->active[j])
            L->seed[L->koff[L->pcomp[j]] + L->ppos[j]] = 1.0;
        for (o = 0; o < L->nops; o++) {
            long k = L->kind[o], cm = L->comp[o], e = L->aoff[o], m = L->cnt[o];
            long m1 = m;
            if (k == 2 && !dX) continue;          /* records: no derivatives */
            if (k == 4 && dX) continue;           /* right-hand side: no record outputs */
            if (k == 3) {                          /* a get and its component's derivatives */
                m1 = L->b[e];
                if (!dX) m = m1;
            }
            if (k == 0) {
                double *sd = L->seed + L->koff[cm];
                for (i = 0; i < m; i++) sd[L->a[e + i]] = L->gain[e + i] * v[L->b[e + i]];
            } else if (k == 5) {
                const double *sd = L->seed + L->koff[cm];
                for (i = 0; i < m; i++) {
                    double acc = 0.0;
                    long q;
                    for (q = L->d_off[e + i]; q < L->d_off[e + i] + L->d_cnt[e + i]; q++)
                        acc += L->d_val[q] * sd[L->d_pos[q]];
                    v[L->a[e + i]] = acc;
                }
            } else {
                int st = 0;
                if (L->jf && L->jf[cm] && L->joff[o] >= 0)
                    jac_times(L, o, e, m, L->seed + L->koff[cm]);
                else
                    st = dd(L, o, cm, e, m, L->seed + L->koff[cm]);
                if (st > 1) {
                    L->failed_op = o;
                    L->status = st;
                    return -1;
                }
                if (k == 4) {
                    for (i = 0; i < m; i++) L->rec_out[j * L->nrecme + L->a[e + i]] = L->out[i];
                } else if (k == 3) {
                    for (i = 0; i < m1; i++) v[L->a[e + i]] = L->out[i];
                    for (; i < m; i++) dX[j * L->n + L->a[e + i]] = L->out[i];
                } else if (k == 1) {
                    for (i = 0; i < m; i++) v[L->a[e + i]] = L->out[i];
                } else if (dX) {
                    for (i = 0; i < m; i++) dX[j * L->n + L->a[e + i]] = L->out[i];
                }
            }
        }
    }
    return 0;
}

int lin_pass(Lin *L, const double *S, const double *dheld, double *dV, double *dX) {
    if (L->g_cnt && compressed_jacobians(L)) return -1;
    if (L->jf && op_jacobians(L, dX != NULL)) return -1;
    return lin_columns(L, L->P, 1, S, dheld, dV, dX);
}

/* The whole augmented right-hand side for CVODE: the kernel's nominal right-hand side
 * (kernel.c's kernel_rhs: it reads the first n entries of y and writes the first n of ydot,
 * the same operations as the Python engine), then lin_pass on the sensitivity columns. */
typedef int (*RhsFn)(double, void *, void *, void *);
typedef double *(*NvData)(void *);
typedef int (*RootFn)(double, void *, double *, void *);
typedef struct {
    void *krhs, *kplan, *nvdata, *kroot, *matdata;
    Lin *lin;
    double *dheld, *dV;
    long n, calls, failed, jacs;
    long block;                      /* the block solver below reads block 0 only */
    /* exact: J_x from the components' cosimGetJacobian (every op has one): the pass over
     * the n unit columns (jx_s: n x n identity, jx_held: n x nslot zeros, jx_dv: n x nslot
     * scratch) into jx_out (n x n, column-major: sens_jac's block as it is) */
    long exact;
    double *jx_s, *jx_held, *jx_dv, *jx_out;
    /* reuse (every op has cosimGetJacobian): the ops' Jacobians taken at the first
     * right-hand side of a time t (a step's predictor) serve its Newton iterations at the
     * same t; jvalid 0: none kept (set by Python after events, by the record hook) */
    long reuse, jvalid;
    double jt;
} SensRhs;

long sensrhs_size(void) { return (long)sizeof(SensRhs); }

int sens_rhs(double t, void *y, void *ydot, void *user) {
    SensRhs *r = (SensRhs *)user;
    double *yd, *dd;
    int s = ((RhsFn)r->krhs)(t, y, ydot, r->kplan);
    if (s) return s;
    yd = ((NvData)r->nvdata)(y);
    dd = ((NvData)r->nvdata)(ydot);
    r->calls++;
    if (!r->lin->P) return 0;
    if (r->reuse && r->jvalid && t == r->jt) {
        if (lin_columns(r->lin, r->lin->P, 1, yd + r->n, r->dheld, r->dV, dd + r->n)) {
            r->failed = 1;
            return -1;
        }
        return 0;
    }
    r->jvalid = 0;
    if (lin_pass(r->lin, yd + r->n, r->dheld, r->dV, dd + r->n)) {
        r->failed = 1;
        return -1;
    }
    r->jt = t;
    r->jvalid = 1;
    return 0;
}

/* The kernel's root function (event indicators with their domain offsets) under the same
 * user data as sens_rhs (CVODE passes one pointer to both). */
int sens_root(double t, void *y, double *gout, void *user) {
    SensRhs *r = (SensRhs *)user;
    return ((RootFn)r->kroot)(t, y, gout, r->kplan);
}

/* The Newton matrix's Jacobian for CVODE: block diagonal, J_x in every block (the
 * simultaneous corrector's usual approximation, as in CVODES: the coupling of the columns
 * through d(J_x s)/dx is left out; it changes Newton's convergence, not the accuracy).
 * J_x by forward differences of the kernel's nominal right-hand side: n calls, not the
 * n (1 + P) of CVODE's own difference quotient over the whole augmented system; or exact,
 * where every component has cosimGetJacobian: one right-hand side and the pass. */
typedef double *(*MatData)(void *);
int sens_jac(double t, void *y, void *fy, void *J, void *user, void *t1, void *t2, void *t3) {
    SensRhs *r = (SensRhs *)user;
    NvData nv = (NvData)r->nvdata;
    long n = r->n, P = r->lin->P, N = n * (1 + P), c, i, b;
    double *yd = nv(y), *fd = nv(fy), *a = nv(t1), *f1 = nv(t2), *M = ((MatData)r->matdata)(J);
    (void)t3;
    if (r->exact && r->block) {       /* the FMUs put at y, then the unit columns' pass */
        int s = ((RhsFn)r->krhs)(t, y, t2, r->kplan);
        if (s) return s;
        if (op_jacobians(r->lin, 1) ||
            lin_columns(r->lin, n, 0, r->jx_s, r->jx_held, r->jx_dv, r->jx_out)) {
            r->failed = 1;
            return -1;
        }
        memcpy(M, r->jx_out, sizeof(double) * (size_t)(n * n));
        r->jt = t;                     /* the ops' Jacobians at this step's predictor */
        r->jvalid = 1;
        r->jacs++;
        return 0;
    }
    memcpy(a, yd, sizeof(double) * (size_t)N);
    if (!r->block) memset(M, 0, sizeof(double) * (size_t)(N * N));
    else N = n;                       /* the matrix is the n x n block itself */
    for (c = 0; c < n; c++) {
        double h = 1.4901161193847656e-08 * fmax(fabs(yd[c]), 1.0);
        int s;
        a[c] = yd[c] + h;
        s = ((RhsFn)r->krhs)(t, t1, t2, r->kplan);
        a[c] = yd[c];
        if (s) return s;
        for (i = 0; i < n; i++) {
            double d = (f1[i] - fd[i]) / h;
            for (b = 0; b <= (r->block ? 0 : P); b++) M[(b * n + c) * N + b * n + i] = d;
        }
    }
    r->jacs++;
    return 0;
}

/* ---- the Newton systems, block by block ---------------------------------------------
 * The Newton matrix I - gamma J of the augmented system is block diagonal with 1 + P equal
 * blocks I - gamma J_x (sens_jac). SUNDIALS' dense solver factors all of it, (n (1 + P))^3;
 * this one factors the n x n block once and solves every block with it. It takes the place
 * of the dense solver's setup and solve in that solver's operations table; its content
 * begins with the dense solver's fields (N, pivots, last_flag), so the dense solver's other
 * operations (initialize, last flag, space, free) work on it unchanged. */
typedef struct {
    long N;                /* SUNDIALS' dense content: N, pivots, last_flag */
    long *pivots;
    long last_flag;
    long n, nb;            /* block size, number of blocks */
    MatData matdata;
    double *lu;            /* n x n, column-major, LU with row pivots piv */
    long *piv;
    double *dinv;          /* 1 / U's diagonal */
    double *w;             /* n x nb: block_solve's right-hand sides, blocks innermost */
} BlockLS;

typedef struct { void *content; void **ops; void *ctx; } GenericLS;

static int block_setup(void *S, void *A) {
    BlockLS *b = (BlockLS *)((GenericLS *)S)->content;
    long n = b->n, N = b->N, i, j, k;
    double *M = b->matdata(A), *lu = b->lu;
    (void)N;
    memcpy(lu, M, sizeof(double) * (size_t)(n * n));
    for (k = 0; k < n; k++) {         /* partial pivoting, as the dense GETRF */
        long p = k;
        double mx = fabs(lu[k * n + k]), piv;
        for (i = k + 1; i < n; i++)
            if (fabs(lu[k * n + i]) > mx) { mx = fabs(lu[k * n + i]); p = i; }
        b->piv[k] = p;
        if (lu[k * n + p] == 0.0) { b->last_flag = k + 1; return 1; }   /* recoverable */
        if (p != k)
            for (j = 0; j < n; j++) {
                double t = lu[j * n + k];
                lu[j * n + k] = lu[j * n + p];
                lu[j * n + p] = t;
            }
        piv = 1.0 / lu[k * n + k];
        b->dinv[k] = piv;
        for (i = k + 1; i < n; i++) lu[k * n + i] *= piv;
        for (j = k + 1; j < n; j++) {
            double a = lu[j * n + k];
            if (a != 0.0)
                for (i = k + 1; i < n; i++) lu[j * n + i] -= a * lu[k * n + i];
        }
    }
    b->last_flag = 0;
    return 0;
}

/* All blocks at once: the right-hand sides gathered (row-permuted) into W, an n x nb
 * row-major array whose inner dimension runs over the blocks, so that every step of the
 * triangular solves is one loop over the blocks (independent, contiguous), then scattered
 * back. The same operations per block as a block-by-block GETRS. */
static int block_solve(void *S, void *A, void *x, void *bv, double tol) {
    BlockLS *b = (BlockLS *)((GenericLS *)S)->content;
    long n = b->n, nb = b->nb, k, i, blk;
    NvData nv = *(NvData *)&b->lu[n * n];        /* N_VGetArrayPointer, kept after lu */
    double *xd = nv(x), *bd = nv(bv), *lu = b->lu, *W = b->w;
    (void)A; (void)tol;
    for (blk = 0; blk < nb; blk++) {
        const double *v = bd + blk * n;
        for (i = 0; i < n; i++) W[i * nb + blk] = v[i];
    }
    for (k = 0; k < n; k++) {              /* the pivots' row swaps, in order */
        long p = b->piv[k];
        if (p != k)
            for (blk = 0; blk < nb; blk++) {
                double t = W[k * nb + blk];
                W[k * nb + blk] = W[p * nb + blk];
                W[p * nb + blk] = t;
            }
    }
    for (k = 0; k < n; k++) {              /* L y = b (unit diagonal) */
        const double *wk = W + k * nb;
        for (i = k + 1; i < n; i++) {
            double l = lu[k * n + i], *wi = W + i * nb;
            for (blk = 0; blk < nb; blk++) wi[blk] -= l * wk[blk];
        }
    }
    for (k = n - 1; k >= 0; k--) {         /* U x = y (the diagonal's inverses kept) */
        double d = b->dinv[k], *wk = W + k * nb;
        for (blk = 0; blk < nb; blk++) wk[blk] *= d;
        for (i = 0; i < k; i++) {
            double u = lu[k * n + i], *wi = W + i * nb;
            for (blk = 0; blk < nb; blk++) wi[blk] -= u * wk[blk];
        }
    }
    for (blk = 0; blk < nb; blk++) {
        double *v = xd + blk * n;
        for (i = 0; i < n; i++) v[i] = W[i * nb + blk];
    }
    b->last_flag = 0;
    return 0;
}

/* Put the block solver into a dense SUNLinearSolver LS made for the n x n block (its
 * matrix is that block: Cvode(block=n)), for vectors of N = n nb; its setup and solve
 * operations are dense_setup and dense_solve (found in its table, so a different table
 * layout is refused rather than misread). Returns 0, or -1 (LS left as it was). */
long block_ls_install(void *LS, void *dense_setup, void *dense_solve, void *matdata, void *nvdata,
                      long N, long n) {
    GenericLS *g = (GenericLS *)LS;
    BlockLS *old = (BlockLS *)g->content, *b;
    long i, is = -1, iv = -1;
    if (!g->ops || !old || old->N != n || n <= 0 || N % n) return -1;
    for (i = 0; i < 24; i++) {
        if (g->ops[i] == dense_setup) is = i;
        if (g->ops[i] == dense_solve) iv = i;
    }
    if (is < 0 || iv < 0) return -1;
    b = (BlockLS *)calloc(1, sizeof(BlockLS));
    if (!b) return -1;
    b->N = N;
    b->pivots = old->pivots;            /* freed with the content by the dense free */
    b->n = n;
    b->nb = N / n;
    b->matdata = (MatData)matdata;
    b->lu = (double *)calloc((size_t)(n * n + 1), sizeof(double));
    b->piv = (long *)calloc((size_t)n, sizeof(long));
    b->dinv = (double *)calloc((size_t)n, sizeof(double));
    b->w = (double *)calloc((size_t)N, sizeof(double));
    if (!b->lu || !b->piv || !b->dinv || !b->w) {
        free(b->lu); free(b->piv); free(b->dinv); free(b->w); free(b);
        return -1;
    }
    memcpy(&b->lu[n * n], &nvdata, sizeof(void *));
    free(old);
    g->content = b;
    g->ops[is] = (void *)block_setup;
    g->ops[iv] = (void *)block_solve;
    return 0;
}

/* Before SUNLinSolFree: our buffers (the dense free frees pivots and the content). */
void block_ls_release(void *LS) {
    BlockLS *b = (BlockLS *)((GenericLS *)LS)->content;
    free(b->lu);
    free(b->piv);
    free(b->dinv);
    free(b->w);
    b->w = NULL;
    b->lu = NULL;
    b->piv = NULL;
    b->dinv = NULL;
}

/* ---- records ----------------------------------------------------------------------------
 * kernel.c's record hook: after the kernel recorded row rec_i at t, the sensitivities of the
 * recorded labels at t (SensitivityRun._record_sens, the compiled case): the FMUs at the
 * solver's state with the inputs propagated (kernel_root does exactly that where Python
 * acted last), the linearised
 * pass without derivatives, then per label the slot it reads (times a gain) or 1 for a
 * differentiated parameter recorded as itself. */
typedef struct {
    SensRhs *r;
    void *y;                   /* the solver's N_Vector */
    double *zbuf, *sens;       /* sens: (rows, nlab, P), C order */
    long nlab, nin, ncs, npar;
    long *in_i, *in_slot;
    double *in_gain;
    long *cs_i, *cs_slot, *par_i, *par_j;
    long failed;               /* 1 the kernel's pass, 2 a directional derivative */
    long nme;                  /* outputs read by kind 4 ops: their labels */
    long *me_i;
    long stale;                /* Python acted on the FMUs since the kernel last put the
                                * state and propagated (set at the start and after events) */
} SensRec;

long sensrec_size(void) { return (long)sizeof(SensRec); }

int sens_record(void *user, double t, long rec_i) {
    SensRec *q = (SensRec *)user;
    SensRhs *r = q->r;
    Lin *L = r->lin;
    long P = L->P, k, j;
    double *yd = ((NvData)r->nvdata)(q->y), *out = q->sens + rec_i * q->nlab * P;
    /* the kernel records right after putting the state and propagating (the end of its
     * stretch): the FMUs are at t then; after Python's start or events, do it here */
    if (q->stale) {
        if (((RootFn)r->kroot)(t, q->y, q->zbuf, r->kplan)) { q->failed = 1; return -1; }
        q->stale = 0;
    }
    r->jvalid = 0;                     /* the ops' Jacobians are the record's now */
    if (lin_pass(L, yd + r->n, r->dheld, r->dV, NULL)) { q->failed = 2; return -1; }
    for (k = 0; k < q->nin; k++)
        for (j = 0; j < P; j++)
            out[q->in_i[k] * P + j] = q->in_gain[k] * r->dV[j * L->nslot + q->in_slot[k]];
    for (k = 0; k < q->ncs; k++)
        for (j = 0; j < P; j++) out[q->cs_i[k] * P + j] = r->dV[j * L->nslot + q->cs_slot[k]];
    for (k = 0; k < q->nme; k++)
        for (j = 0; j < P; j++) out[q->me_i[k] * P + j] = L->rec_out[j * L->nrecme + k];
    for (k = 0; k < q->npar; k++)
        out[q->par_i[k] * P + q->par_j[k]] = L->active[q->par_j[k]] ? 1.0 : 0.0;
    return 0;
}
