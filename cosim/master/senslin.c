/* The linearised pass of the sensitivities (sensitivity.py) in C: for every column j, the
 * schedule's set/get actions with fmi2GetDirectionalDerivative seeded by the column, then
 * the derivatives' directional derivatives. The same operations, in the same order, as
 * SensitivityRun._seed_pass/_lin_rhs in Python (which remain for loops and foreign
 * parameter columns). Plain data only: the Python side owns every array. */
#include <math.h>
#include <stddef.h>
#include <string.h>

typedef int (*DD)(void *, const unsigned *, size_t, const unsigned *, size_t, const double *,
                  double *);

typedef struct {
    long P, n, nslot, ncomp, nops;
    void **cc, **cf;                 /* per component: fmi2Component, its directional call */
    long *nk, *koff;                 /* per component: its knowns in known[] / seed[] */
    unsigned *known;
    double *seed;
    long *nx, *xoff;                 /* per component: states and their offset in x */
    long *kind, *comp, *cnt, *aoff;  /* per op: 0 set, 1 get, 2 der; its entries */
    long *a, *b;                     /* set: seed position, source slot; get: slot; der: x index */
    double *gain;
    unsigned *unk;                   /* get/der: the unknowns' value references */
    long *pcomp, *ppos, *active;     /* per column: the exact parameter's component/seed */
    double *out;                     /* scratch */
    long failed_op, status;
} Lin;

long senslin_size(void) { return (long)sizeof(Lin); }

/* Returns 0, or -1 with failed_op/status set (an FMU call returned status > 1). */
int lin_pass(Lin *L, const double *S, const double *dheld, double *dV, double *dX) {
    long j, c, o, i;
    for (j = 0; j < L->P; j++) {
        double *v = dV + j * L->nslot;
        const double *s = S + j * L->n;
        memcpy(v, dheld + j * L->nslot, sizeof(double) * (size_t)L->nslot);
        for (c = 0; c < L->ncomp; c++) {
            double *sd = L->seed + L->koff[c];
            memset(sd, 0, sizeof(double) * (size_t)L->nk[c]);
            if (L->nx[c]) memcpy(sd, s + L->xoff[c], sizeof(double) * (size_t)L->nx[c]);
        }
        if (L->pcomp[j] >= 0 && L->active[j]) L->seed[L->koff[L->pcomp[j]] + L->ppos[j]] = 1.0;
        for (o = 0; o < L->nops; o++) {
            long k = L->kind[o], cm = L->comp[o], e = L->aoff[o], m = L->cnt[o];
            if (k == 2 && !dX) continue;          /* records: no derivatives */
            if (k == 0) {
                double *sd = L->seed + L->koff[cm];
                for (i = 0; i < m; i++) sd[L->a[e + i]] = L->gain[e + i] * v[L->b[e + i]];
            } else {
                int st = ((DD)L->cf[cm])(L->cc[cm], L->unk + e, (size_t)m, L->known + L->koff[cm],
                                         (size_t)L->nk[cm], L->seed + L->koff[cm], L->out);
                if (st > 1) {
                    L->failed_op = o;
                    L->status = st;
                    return -1;
                }
                if (k == 1) {
                    for (i = 0; i < m; i++) v[L->a[e + i]] = L->out[i];
                } else if (dX) {
                    for (i = 0; i < m; i++) dX[j * L->n + L->a[e + i]] = L->out[i];
                }
            }
        }
    }
    return 0;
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
    if (r->lin->P && lin_pass(r->lin, yd + r->n, r->dheld, r->dV, dd + r->n)) {
        r->failed = 1;
        return -1;
    }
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
 * n (1 + P) of CVODE's own difference quotient over the whole augmented system. */
typedef double *(*MatData)(void *);
int sens_jac(double t, void *y, void *fy, void *J, void *user, void *t1, void *t2, void *t3) {
    SensRhs *r = (SensRhs *)user;
    NvData nv = (NvData)r->nvdata;
    long n = r->n, P = r->lin->P, N = n * (1 + P), c, i, b;
    double *yd = nv(y), *fd = nv(fy), *a = nv(t1), *f1 = nv(t2), *M = ((MatData)r->matdata)(J);
    (void)t3;
    memcpy(a, yd, sizeof(double) * (size_t)N);
    memset(M, 0, sizeof(double) * (size_t)(N * N));
    for (c = 0; c < n; c++) {
        double h = 1.4901161193847656e-08 * fmax(fabs(yd[c]), 1.0);
        int s;
        a[c] = yd[c] + h;
        s = ((RhsFn)r->krhs)(t, t1, t2, r->kplan);
        a[c] = yd[c];
        if (s) return s;
        for (i = 0; i < n; i++) {
            double d = (f1[i] - fd[i]) / h;
            for (b = 0; b <= P; b++) M[(b * n + c) * N + b * n + i] = d;   /* column-major */
        }
    }
    r->jacs++;
    return 0;
}
