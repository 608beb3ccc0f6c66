/* The master's compiled fast path: a generic interpreter of a resolved co-simulation plan.
 *
 * cosim/master/kernel.py fills one KPlan (component handles and FMI function pointers taken
 * from the loaded FMU libraries, value references, the connection schedule with gains,
 * signal tables, record columns, the communication grid) and hands kernel_rhs/kernel_root
 * to CVODE with the plan as user data. kernel_advance runs the stretch between events:
 * CVode calls up to the next record point or hard stop, fmi2CompletedIntegratorStep,
 * co-simulation steps with propagation, records and the divergence check. It returns to
 * Python for everything Python handles (a root, a time or step event, an event iteration
 * after a co-simulation step, scenario sets, the end, an error) and is re-entered where it
 * left. It mirrors cosim/master/engine.py operation for operation so that both paths give
 * the same numbers; any change to the algorithm there must be made here too.
 *
 * No FMI header is needed: only the FMI 2.0 C calling convention (status as int, values as
 * double/int arrays, value references as unsigned int). Errors never abort: they set
 * err_* fields and a return code, and Python raises a MasterError with the FMU's message.
 */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

typedef int64_t i64;
typedef unsigned int fmi2VR;

typedef int (*f_setTime)(void *, double);
typedef int (*f_vec)(void *, double *, size_t);                 /* set/get states, der, z */
typedef int (*f_real)(void *, const fmi2VR *, size_t, double *);
typedef int (*f_int)(void *, const fmi2VR *, size_t, int *);
typedef int (*f_completed)(void *, int, int *, int *);
typedef int (*f_doStep)(void *, double, double, int);
typedef int (*f_comp_t)(void *);
typedef double *(*f_nvdata)(void *);
typedef int (*f_cvode)(void *, double, void *, double *, int);
typedef int (*f_setstop)(void *, double);
typedef int (*f_gettcur)(void *, double *);
typedef int (*f_reinit)(void *, double, void *);
typedef int (*f_initstep)(void *, double);

typedef struct {            /* fmi2EventInfo */
    int newDiscreteStatesNeeded, terminateSimulation, nominalsOfContinuousStatesChanged;
    int valuesOfContinuousStatesChanged, nextEventTimeDefined;
    double nextEventTime;
} EventInfo;
typedef int (*f_newdiscrete)(void *, EventInfo *);
/* FMI 3.0: getters/setters take nValues, flags are C bool, no event-info struct */
typedef int (*f_real3)(void *, const fmi2VR *, size_t, double *, size_t);
typedef int (*f_int3)(void *, const fmi2VR *, size_t, int *, size_t);
typedef int (*f_completed3)(void *, bool, bool *, bool *);
typedef int (*f_doStep3)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*f_update3)(void *, bool *, bool *, bool *, bool *, bool *, double *);
/* FMI 1.0 (fmiBoolean is a char; fmiEventUpdate has its own event info) */
typedef struct {
    char iterationConverged, stateValueReferencesChanged, stateValuesChanged;
    char terminateSimulation, upcomingTimeEvent;
    double nextEventTime;
} EventInfo1;
typedef int (*f_completed1)(void *, char *);
typedef int (*f_update1)(void *, char, EventInfo1 *);
typedef int (*f_doStep1)(void *, double, double, char);
typedef int (*f_bool1)(void *, const fmi2VR *, size_t, char *);
typedef int (*f_dd)(void *, const fmi2VR *, size_t, const fmi2VR *, size_t, const double *,
                    double *);
typedef int (*f_dd3)(void *, const fmi2VR *, size_t, const fmi2VR *, size_t, const double *,
                     size_t, double *, size_t);

/* every field is 8 bytes wide (i64, double or pointer): the ctypes mirror has no padding */
typedef struct {
    void *c;
    void *setTime, *setX, *getX, *getDx, *getZ, *completed, *getReal, *setReal;
    void *getInteger, *getBoolean, *doStep, *enterEvent, *enterCont, *newDiscrete;
    i64 nx, nz, xoff, zoff, is_me, needs_completed, cs_due, me_index;
    i64 feeds_me;        /* CS: an output feeds an ME input (its steps are hard stops) */
    i64 fmi;             /* the calling conventions of FMI 1, 2 or 3 (3.0: Float64 and Int32
                            scalars only; 1.0: model-identifier prefixed names, char
                            Booleans, no event or continuous-time mode: NULL pointers) */
    double last_t;       /* FMI 3.0 CS: lastSuccessfulTime of a step that terminated, else NaN */
    void *getDD;         /* fmi2/fmi3GetDirectionalDerivative (loop Jacobians), or NULL */
} KComp;

static int get_real(const KComp *c, const fmi2VR *vr, size_t nvr, size_t n, double *v) {
    return c->fmi == 3 ? ((f_real3)c->getReal)(c->c, vr, nvr, v, n) : ((f_real)c->getReal)(c->c, vr, n, v);
}

static int set_real(const KComp *c, const fmi2VR *vr, size_t nvr, size_t n, double *v) {
    return c->fmi == 3 ? ((f_real3)c->setReal)(c->c, vr, nvr, v, n) : ((f_real)c->setReal)(c->c, vr, n, v);
}

/* d(unknowns)/d(known): one directional derivative with seed 1 (scalars only) */
static int dir_deriv(const KComp *c, const fmi2VR *unk, size_t nu, fmi2VR known, double *out) {
    const double seed = 1.0;
    if (c->fmi == 3) return ((f_dd3)c->getDD)(c->c, unk, nu, &known, 1, &seed, 1, out, nu);
    return ((f_dd)c->getDD)(c->c, unk, nu, &known, 1, &seed, out);
}

static int completed_step(const KComp *c, int *ev, int *term) {
    bool e = 0, t = 0;
    int s;
    if (c->fmi == 2) return ((f_completed)c->completed)(c->c, 1, ev, term);
    if (c->fmi == 1) {              /* fmiCompletedIntegratorStep(c, &callEventUpdate) */
        char call = 0;
        s = ((f_completed1)c->completed)(c->c, &call);
        *ev = call != 0, *term = 0;
        return s;
    }
    s = ((f_completed3)c->completed)(c->c, 1, &e, &t);
    *ev = e, *term = t;
    return s;
}

static int new_discrete(const KComp *c, EventInfo *ei) {
    bool need = 0, term = 0, nom = 0, changed = 0, defined = 0;
    double nxt = 0.0;
    int s;
    if (c->fmi == 2) return ((f_newdiscrete)c->newDiscrete)(c->c, ei);
    if (c->fmi == 1) {              /* fmiEventUpdate iterates to convergence itself */
        EventInfo1 e1;
        memset(&e1, 0, sizeof e1);
        s = ((f_update1)c->newDiscrete)(c->c, 0, &e1);
        ei->newDiscreteStatesNeeded = !e1.iterationConverged;
        ei->terminateSimulation = e1.terminateSimulation != 0;
        ei->nominalsOfContinuousStatesChanged = 0;
        ei->valuesOfContinuousStatesChanged = e1.stateValuesChanged != 0;
        ei->nextEventTimeDefined = e1.upcomingTimeEvent != 0;
        ei->nextEventTime = e1.nextEventTime;
        return s;
    }
    s = ((f_update3)c->newDiscrete)(c->c, &need, &term, &nom, &changed, &defined, &nxt);
    ei->newDiscreteStatesNeeded = need, ei->terminateSimulation = term;
    ei->nominalsOfContinuousStatesChanged = nom, ei->valuesOfContinuousStatesChanged = changed;
    ei->nextEventTimeDefined = defined, ei->nextEventTime = nxt;
    return s;
}

/* fmi3DoStep read as fmi2DoStep: a step after which the FMU asks to terminate is reported
   as fmi2Discard with last_t set (Python then ends the run cleanly, as for 2.0) */
static int do_step(KComp *c, double t, double h) {
    bool evn = 0, term = 0, early = 0;
    double last = NAN;
    int s;
    if (c->fmi == 2) return ((f_doStep)c->doStep)(c->c, t, h, 1);
    if (c->fmi == 1) return ((f_doStep1)c->doStep)(c->c, t, h, 1);
    c->last_t = NAN;
    s = ((f_doStep3)c->doStep)(c->c, t, h, 1, &evn, &term, &early, &last);
    if (s <= 2 && term) { c->last_t = isfinite(last) ? last : t; return 2; }
    if (s <= 1 && early && last < t + h) return 3;
    return s;
}

typedef struct KOp_ {
    i64 kind;            /* 0: get outputs into V[slot..], 1: set inputs from V[idx]*gain,
                          * 2: an algebraic loop (loops.py): n unknowns at V[idx[..]],
                          *    solved over its members; buf: n*(2n+6) doubles of work space */
    i64 comp, n;
    fmi2VR *vrs;
    i64 slot;            /* get: first V slot; loop: its number (for messages) */
    i64 *idx;
    double *gain, *buf;
    struct KOp_ *members;   /* loop: its get/set operations in this context */
    i64 nmembers;
    struct KOp_ *alt;       /* loop at a communication point: the variant used when its CS
                             * components are not due (their outputs held) */
    i64 due_comp;           /* loop: one of its CS components (all share one step), or -1 */
    i64 max_iter;
    double tol;
    double *jac;            /* loop: the kept Jacobian, n x n (loops.LoopSolver.J, shared) */
    i64 *jac_ok;            /* loop: whether it is kept (LoopSolver.jac_ok, shared) */
    i64 nvr;                /* get/set: number of value references (FMI 3.0: each array
                             * once, whole, so nvr <= n values; FMI 2.0: nvr == n) */
    /* loop: its Jacobian from directional derivatives (engine._loop_directional), dd_n
     * entries (-1: forward differences); entry e: component dd_comp[e], known dd_known[e]
     * fed by unknown dd_col[e] through gain dd_gain[e]; its unknowns dd_unk[dd_off[e]..]
     * (dd_cnt[e] of them) are rows dd_rows[dd_off[e]..]; dd_buf: work space */
    i64 dd_n;
    i64 *dd_comp, *dd_col, *dd_off, *dd_cnt, *dd_rows;
    fmi2VR *dd_known, *dd_unk;
    double *dd_gain, *dd_buf;
    /* FMI 3.0 get/set of some elements of Float64 arrays (component3.py typed_reader and
     * typed_writer, operation for operation): the call moves ntot values of the nvr arrays
     * and scalars through `call`; value j is call[pick[j]]. A set writes value j into its
     * array's shadow copy (shp[j], Component3._shadow, shared) or, for a scalar, into
     * call[pick[j]], then copies every shadowed slot f (flat_sh[f]) into call. pick NULL:
     * the plain call of n values. */
    i64 ntot;
    i64 *pick;
    double **shp, **flat_sh;
    double *call;
    double *offset;         /* set: added after the gain (NULL: none, v * gain exactly) */
} KOp;

enum { S_PWC = 1, S_HOLD, S_LINEAR, S_SQUARE, S_RAMP, S_SINE };

typedef struct {
    i64 kind, width, slot, rhs;   /* rhs: feeds a model-exchange input */
    i64 n;                        /* number of times */
    double *t;                    /* times (PWC, tables) */
    double *v;                    /* PWC: (n+1) x width rows [initial, v0..]; tables n x width */
    i64 nbp;
    double *bp;                   /* sorted breakpoints (Signal.left of Square) */
    double *a, *b;                /* width-vectors: square lo/hi, ramp from/to, sine amplitude */
    double p[6];                  /* square: period duty start stop; ramp: t0 t1; sine: f ph off start */
} KSig;

enum { R_V = 0, R_REAL, R_INT, R_BOOL, R_SIG };

typedef struct {
    i64 kind, comp, n;
    fmi2VR *vrs;
    i64 *src;            /* R_V: V slots; R_SIG: signal index */
    i64 *elem;           /* R_SIG: element */
    i64 *col;            /* row columns */
    double *dbuf;
    int *ibuf;
    i64 nvr;             /* as KOp.nvr */
    i64 ntot;            /* as KOp.ntot and pick (some elements of FMI 3.0 arrays) */
    i64 *pick;
    double *call;
} KRec;

enum { W_SETTIME = 1, W_SETX, W_GETX, W_GETDX, W_GETZ, W_GETREAL, W_SETREAL, W_GETINT,
       W_GETBOOL, W_COMPLETED, W_DOSTEP, W_ENTEREVENT, W_NEWDISCRETE, W_ENTERCONT, W_DIRDERIV };

enum { RET_END = 0, RET_DIVERGED, RET_ROOT, RET_TIME, RET_STEP, RET_CS, RET_SETS,
       RET_FMU, RET_CVODE, RET_PROGRESS, RET_BAD, RET_NOCONV, RET_REINIT, RET_PAUSE };

enum { P_TOP = 0, P_INTEG_START, P_INTEGRATE, P_AFTER_EVENT };

typedef struct {
    i64 ncomp, nfull, nrhs, nsig, nrec;
    KComp *comps;
    KOp *full, *rhs;
    KSig *sigs;
    KRec *recs;
    double *V, *X, *DX, *Z, *zoff, *row, *data;
    i64 NX, NZ, nrow, ncols;           /* nrow: len(row); ncols: recorded labels */
    /* grid */
    double *grid;
    int8_t *is_rec;
    i64 last, k, rec_i;
    double tol_t;
    /* CVODE */
    void *cvmem, *y, *nvdata, *cvode, *setstop, *gettcur, *reinit, *initstep;
    i64 stop_set;
    double stop_val, last_tcur;
    /* time events */
    double *static_times;
    i64 nstatic;
    double *next_event;
    i64 nnext, hard_valid;
    double hard_cache, seg_end;
    /* loop state */
    i64 phase, has_me, has_ops, cs_every, terminated, term_comp, n_rhs, yield_every;
    double t, ti, t_end, tr, next_pending, term_t;
    i64 hard_end, cvflag;
    /* errors (first one wins until Python clears err_comp) */
    i64 err_comp, err_what, err_status, cb_err;
    double err_t, err_h;
    /* the propagation at a communication point, CS output reads included (read into V
     * only at their component's communication points, after its inputs: held over it) */
    KOp *comm;
    i64 ncomm, has_cs;
    /* V slots of the CS outputs feeding ME inputs, and their values as of the last ME
     * restart (Master._held_me, shared): only a change restarts the ME part */
    i64 *me_slots;
    i64 nme;
    double *held;
    /* algebraic loops: the one that did not converge (-1: none), its residual; counters */
    i64 loop_fail;
    double loop_err;
    i64 loop_solves, loop_iters, loop_evals;
    i64 k_stop;          /* Session.advance: pause before grid point k_stop (RET_PAUSE) */
    double last_yield;   /* monotonic clock at the last RET_PROGRESS */
    i64 k10;             /* k % 10, counted along (the divergence check's period) */
    i64 loop_jacs, loop_dds;   /* loop Jacobians built; directional-derivative calls */
    void *pool;          /* communication.threads: the KPool stepping CS components in
                            parallel (kernel_pool_new), or NULL: one after the other */
    i64 par_stepped;     /* a parallel round failed: every due component was stepped */
    /* called after each recorded row (NULL in a plain run): the sensitivities record
     * theirs at the same instant (senslin.c's sens_record); nonzero stops the run */
    void *rec_hook, *rec_user;
} KPlan;

#define DIVERGED 1e8
#define Z_EPS 1e-10

static int fail(KPlan *p, i64 comp, i64 what, int status) {
    if (p->err_comp < 0) {
        p->err_comp = comp;
        p->err_what = what;
        p->err_status = status;
    }
    return -1;
}

/* ---- signals (cosim/scenario/signals.py, value for value) -------------------------- */
static i64 bisect_right(const double *a, i64 n, double x) {
    i64 lo = 0, hi = n;
    while (lo < hi) {
        i64 mid = (lo + hi) / 2;
        if (x < a[mid]) hi = mid; else lo = mid + 1;
    }
    return lo;
}

static i64 bisect_left(const double *a, i64 n, double x) {
    i64 lo = 0, hi = n;
    while (lo < hi) {
        i64 mid = (lo + hi) / 2;
        if (a[mid] < x) lo = mid + 1; else hi = mid;
    }
    return lo;
}

static int in_sorted(const double *a, i64 n, double x) {
    i64 i = bisect_left(a, n, x);
    return i < n && a[i] == x;
}

/* numpy.interp for one column (compiled_base.c semantics for an increasing xp) */
static double interp(double x, const double *xp, const double *fp, i64 n, i64 stride) {
    i64 j;
    double slope, r;
    if (isnan(x)) return x;
    if (n == 1) return fp[0];
    if (x < xp[0]) return fp[0];
    if (x > xp[n - 1]) return fp[(n - 1) * stride];
    j = bisect_right(xp, n, x) - 1;         /* xp[j] <= x < xp[j+1] */
    if (j >= n - 1) return fp[(n - 1) * stride];
    if (xp[j] == x) return fp[j * stride];
    slope = (fp[(j + 1) * stride] - fp[j * stride]) / (xp[j + 1] - xp[j]);
    r = slope * (x - xp[j]) + fp[j * stride];
    if (isnan(r)) {
        r = slope * (x - xp[j + 1]) + fp[(j + 1) * stride];
        if (isnan(r) && fp[j * stride] == fp[(j + 1) * stride]) r = fp[j * stride];
    }
    return r;
}

static void sig_eval(const KSig *s, double t, int left, double *out) {
    i64 w = s->width, j, i;
    switch (s->kind) {
    case S_PWC:
        i = left ? bisect_left(s->t, s->n, t) : bisect_right(s->t, s->n, t);
        memcpy(out, s->v + i * w, 8 * w);
        return;
    case S_HOLD:
        i = (left ? bisect_left(s->t, s->n, t) : bisect_right(s->t, s->n, t)) - 1;
        if (i < 0) i = 0;
        memcpy(out, s->v + i * w, 8 * w);
        return;
    case S_LINEAR:
        for (j = 0; j < w; j++) out[j] = interp(t, s->t, s->v + j, s->n, w);
        return;
    case S_SQUARE: {
        double period = s->p[0], duty = s->p[1], start = s->p[2], stop = s->p[3], ph;
        const double *v;
        if (left && in_sorted(s->bp, s->nbp, t))       /* Signal.left */
            t = t - 1e-12 * fmax(1.0, fabs(t));
        if (t < start || t >= stop) v = s->a;
        else {
            ph = (t - start) / period;
            v = (ph - floor(ph) < duty) ? s->b : s->a;
        }
        memcpy(out, v, 8 * w);
        return;
    }
    case S_RAMP: {
        double t0 = s->p[0], t1 = s->p[1];
        if (t <= t0) memcpy(out, s->a, 8 * w);
        else if (t >= t1) memcpy(out, s->b, 8 * w);
        else for (j = 0; j < w; j++) out[j] = s->a[j] + (s->b[j] - s->a[j]) * (t - t0) / (t1 - t0);
        return;
    }
    case S_SINE: {
        double f = s->p[0], ph = s->p[1], off = s->p[2], start = s->p[3], x;
        x = t < start ? sin(ph) : sin(2 * M_PI * f * (t - start) + ph);
        for (j = 0; j < w; j++) out[j] = off + s->a[j] * x;
        return;
    }
    }
}

static void signals(KPlan *p, double t, int rhs_only) {
    int left = t >= p->seg_end;
    i64 i;
    for (i = 0; i < p->nsig; i++) {
        const KSig *s = &p->sigs[i];
        if (s->rhs < 0 || (rhs_only && !s->rhs)) continue;     /* -1: recorded only */
        sig_eval(s, t, left, p->V + s->slot);
    }
}

/* ---- evaluation primitives (engine.py: _put_state, _propagate, ...) ----------------- */
static int solve_loop(KPlan *p, KOp *L);

static int run_op(KPlan *p, KOp *o) {
    i64 j;
    int s;
    KComp *c;
    if (o->kind == 2) return solve_loop(p, o);
    c = &p->comps[o->comp];
    if (o->pick) {
        if (o->kind == 0) {
            s = get_real(c, o->vrs, (size_t)o->nvr, (size_t)o->ntot, o->call);
            if (s > 1) return fail(p, o->comp, W_GETREAL, s);
            for (j = 0; j < o->n; j++) p->V[o->slot + j] = o->call[o->pick[j]];
        } else {
            for (j = 0; j < o->n; j++) {
                double v = p->V[o->idx[j]] * o->gain[j];
                if (o->offset) v = v + o->offset[j];
                if (o->shp[j]) *o->shp[j] = v;
                else o->call[o->pick[j]] = v;
            }
            for (j = 0; j < o->ntot; j++)
                if (o->flat_sh[j]) o->call[j] = *o->flat_sh[j];
            s = set_real(c, o->vrs, (size_t)o->nvr, (size_t)o->ntot, o->call);
            if (s > 1) return fail(p, o->comp, W_SETREAL, s);
        }
    } else if (o->kind == 0) {
        s = get_real(c, o->vrs, (size_t)o->nvr, (size_t)o->n, p->V + o->slot);
        if (s > 1) return fail(p, o->comp, W_GETREAL, s);
    } else {
        for (j = 0; j < o->n; j++) o->buf[j] = p->V[o->idx[j]] * o->gain[j];
        if (o->offset)          /* an SSP LinearTransformation's offset (NULL: none) */
            for (j = 0; j < o->n; j++) o->buf[j] = o->buf[j] + o->offset[j];
        s = set_real(c, o->vrs, (size_t)o->nvr, (size_t)o->n, o->buf);
        if (s > 1) return fail(p, o->comp, W_SETREAL, s);
    }
    return 0;
}

static int run_ops(KPlan *p, KOp *ops, i64 n) {
    i64 i;
    for (i = 0; i < n; i++)
        if (run_op(p, &ops[i])) return -1;
    return 0;
}

/* ---- algebraic loops: loops.py LoopSolver, operation for operation ------------------ */
#define SQRT_EPS 1.4901161193847656e-08

/* G(y): y into V, the members, the outputs back from V */
static int loop_eval(KPlan *p, KOp *L, const double *y, double *g) {
    i64 j;
    for (j = 0; j < L->n; j++) p->V[L->idx[j]] = y[j];
    if (run_ops(p, L->members, L->nmembers)) return -1;
    for (j = 0; j < L->n; j++) g[j] = p->V[L->idx[j]];
    p->loop_evals++;
    return 0;
}

/* loops.py lu_solve: A (n x n, row-major) x = b, partial pivoting; 1 if singular */
static int lin_solve(double *A, double *b, double *x, i64 n) {
    i64 c, r, k;
    for (c = 0; c < n; c++) {
        i64 pv = c;
        double best = fabs(A[c * n + c]);
        for (r = c + 1; r < n; r++)
            if (fabs(A[r * n + c]) > best) { pv = r; best = fabs(A[r * n + c]); }
        if (best == 0.0 || !isfinite(best)) return 1;
        if (pv != c) {
            for (k = 0; k < n; k++) {
                double t = A[pv * n + k];
                A[pv * n + k] = A[c * n + k];
                A[c * n + k] = t;
            }
            { double t = b[pv]; b[pv] = b[c]; b[c] = t; }
        }
        for (r = c + 1; r < n; r++) {
            double f = A[r * n + c] / A[c * n + c];
            for (k = c; k < n; k++) A[r * n + k] = A[r * n + k] - f * A[c * n + k];
            b[r] = b[r] - f * b[c];
        }
    }
    for (r = n - 1; r >= 0; r--) {
        double s = b[r];
        for (k = r + 1; k < n; k++) s = s - A[r * n + k] * x[k];
        x[r] = s / A[r * n + r];
    }
    return 0;
}

static int solve_loop(KPlan *p, KOp *L) {
    i64 n = L->n, i, j, it;
    int fresh = 0;          /* the Jacobian in use came from directional derivatives */
    double *y, *g, *r, *dy, *yj, *gj, *J, *A;
    double prev = INFINITY, err = 0.0;
    if (n == 0) return run_ops(p, L->members, L->nmembers);   /* sets only */
    y = L->buf; g = y + n; r = g + n; dy = r + n; yj = dy + n; gj = yj + n;
    A = gj + n + n * n;
    J = L->jac;
    for (j = 0; j < n; j++) y[j] = p->V[L->idx[j]];
    p->loop_solves++;
    for (it = 0; it < L->max_iter; it++) {
        if (loop_eval(p, L, y, g)) return -1;
        err = 0.0;
        for (i = 0; i < n; i++) {
            double e;
            r[i] = g[i] - y[i];
            e = fabs(r[i]) / fmax(1.0, fabs(g[i]));
            if (!(e <= err)) err = e;
        }
        if (err <= L->tol) { p->loop_iters += it + 1; return 0; }
        if (err != err) break;                          /* NaN: no iteration can help */
        int built = 0;
        if (!*L->jac_ok || err > 0.5 * prev) {
            p->loop_jacs++;
            if (L->dd_n >= 0 && !fresh) {   /* at the inputs loop_eval just set from y */
                i64 e, k;
                for (i = 0; i < n; i++)
                    for (j = 0; j < n; j++) J[i * n + j] = i == j ? -1.0 : 0.0;
                for (e = 0; e < L->dd_n; e++) {
                    const KComp *c = &p->comps[L->dd_comp[e]];
                    i64 off = L->dd_off[e], cnt = L->dd_cnt[e], col = L->dd_col[e];
                    int s = dir_deriv(c, L->dd_unk + off, (size_t)cnt, L->dd_known[e], L->dd_buf);
                    if (s > 1) return fail(p, L->dd_comp[e], W_DIRDERIV, s);
                    for (k = 0; k < cnt; k++) {
                        i64 at = L->dd_rows[off + k] * n + col;
                        J[at] = J[at] + L->dd_buf[k] * L->dd_gain[e];
                    }
                }
                p->loop_dds += L->dd_n;
                built = 1;
            } else for (j = 0; j < n; j++) {   /* also where the FMUs' Jacobian failed */
                double h = SQRT_EPS * fmax(1.0, fabs(y[j]));
                for (i = 0; i < n; i++) yj[i] = y[i];
                yj[j] = y[j] + h;
                if (loop_eval(p, L, yj, gj)) return -1;
                for (i = 0; i < n; i++)
                    J[i * n + j] = (gj[i] - g[i]) / h - (i == j ? 1.0 : 0.0);
            }
            *L->jac_ok = 1;
        }
        fresh = built;
        for (i = 0; i < n * n; i++) A[i] = J[i];
        for (i = 0; i < n; i++) gj[i] = -r[i];
        if (lin_solve(A, gj, dy, n)) {
            *L->jac_ok = 0;
            for (i = 0; i < n; i++) y[i] = g[i];        /* fixed-point step */
        } else {
            for (i = 0; i < n; i++) y[i] = y[i] + dy[i];
        }
        prev = err;
    }
    p->loop_iters += it < L->max_iter ? it + 1 : L->max_iter;
    for (j = 0; j < n; j++) p->V[L->idx[j]] = y[j];   /* the last iterate, for the message */
    if (p->loop_fail < 0) { p->loop_fail = L->slot; p->loop_err = err; }
    return fail(p, -1, 0, 3);
}

/* a CS component at one of its communication points (every one at the end of the run) */
static int cs_due_at(const KPlan *p, const KComp *c, i64 k) {
    return !c->is_me && (p->cs_every || k % c->cs_due == 0 || k == p->last);
}

/* engine.py comm_ops: the propagation at communication point k; a CS output is read only
 * where its component is due (elsewhere V holds its last sample) */
static int run_comm_ops(KPlan *p, i64 k) {
    i64 i;
    for (i = 0; i < p->ncomm; i++) {
        KOp *o = &p->comm[i];
        if (o->kind == 2) {         /* a loop with CS members: held unless they are due */
            if (o->due_comp >= 0 && !cs_due_at(p, &p->comps[o->due_comp], k)) o = o->alt;
        } else if (o->kind == 0) {
            KComp *c = &p->comps[o->comp];
            if (!c->is_me && !cs_due_at(p, c, k)) continue;
        }
        if (run_op(p, o)) return -1;
    }
    return 0;
}

static int put_state(KPlan *p, double t) {
    i64 i;
    int s;
    for (i = 0; i < p->ncomp; i++) {
        KComp *c = &p->comps[i];
        if (!c->is_me) continue;
        s = ((f_setTime)c->setTime)(c->c, t);
        if (s > 1) return fail(p, i, W_SETTIME, s);
    }
    for (i = 0; i < p->ncomp; i++) {
        KComp *c = &p->comps[i];
        if (!c->is_me || !c->nx) continue;
        s = ((f_vec)c->setX)(c->c, p->X + c->xoff, (size_t)c->nx);
        if (s > 1) return fail(p, i, W_SETX, s);
    }
    return 0;
}

static int propagate(KPlan *p, double t, KOp *ops, i64 n) {
    signals(p, t, 0);
    return run_ops(p, ops, n);
}

int kernel_rhs(double t, void *y, void *ydot, void *user) {
    KPlan *p = (KPlan *)user;
    f_nvdata nv = (f_nvdata)p->nvdata;
    double *yd = nv(y), *dd = nv(ydot);
    i64 i;
    int s;
    memcpy(p->X, yd, 8 * p->NX);
    if (put_state(p, t)) goto bad;
    signals(p, t, 1);
    if (run_ops(p, p->rhs, p->nrhs)) goto bad;
    for (i = 0; i < p->ncomp; i++) {
        KComp *c = &p->comps[i];
        if (!c->is_me || !c->nx) continue;
        s = ((f_vec)c->getDx)(c->c, p->DX + c->xoff, (size_t)c->nx);
        if (s > 1) { fail(p, i, W_GETDX, s); goto bad; }
    }
    if (p->NX) memcpy(dd, p->DX, 8 * p->NX);
    else dd[0] = 0.0;        /* no continuous state: one dummy state, x' = 0 */
    p->n_rhs++;
    return 0;
bad:
    p->cb_err = 1;
    return -1;
}

static int read_z(KPlan *p) {
    i64 i;
    int s;
    for (i = 0; i < p->ncomp; i++) {
        KComp *c = &p->comps[i];
        if (!c->is_me || !c->nz) continue;
        s = ((f_vec)c->getZ)(c->c, p->Z + c->zoff, (size_t)c->nz);
        if (s > 1) return fail(p, i, W_GETZ, s);
    }
    return 0;
}

int kernel_root(double t, void *y, double *gout, void *user) {
    KPlan *p = (KPlan *)user;
    f_nvdata nv = (f_nvdata)p->nvdata;
    i64 i;
    memcpy(p->X, nv(y), 8 * p->NX);
    if (put_state(p, t) || propagate(p, t, p->rhs, p->nrhs) || read_z(p)) {
        p->cb_err = 1;
        return -1;
    }
    for (i = 0; i < p->NZ; i++) gout[i] = p->Z[i] + p->zoff[i];
    return 0;
}

/* ---- records ------------------------------------------------------------------------- */
static int record(KPlan *p, double t) {
    i64 g, j;
    int s;
    double tmp[64];
    for (g = 0; g < p->nrec; g++) {
        KRec *r = &p->recs[g];
        KComp *c = r->kind == R_V || r->kind == R_SIG ? NULL : &p->comps[r->comp];
        switch (r->kind) {
        case R_V:
            for (j = 0; j < r->n; j++) p->row[r->col[j]] = p->V[r->src[j]];
            break;
        case R_REAL:
            if (r->pick) {
                s = get_real(c, r->vrs, (size_t)r->nvr, (size_t)r->ntot, r->call);
                if (s > 1) return fail(p, r->comp, W_GETREAL, s);
                for (j = 0; j < r->n; j++) p->row[r->col[j]] = r->call[r->pick[j]];
                break;
            }
            s = get_real(c, r->vrs, (size_t)r->nvr, (size_t)r->n, r->dbuf);
            if (s > 1) return fail(p, r->comp, W_GETREAL, s);
            for (j = 0; j < r->n; j++) p->row[r->col[j]] = r->dbuf[j];
            break;
        case R_INT:
        case R_BOOL:
            if (c->fmi == 1 && r->kind == R_BOOL) {     /* fmiBoolean is a char */
                char *cb = (char *)r->ibuf;
                s = ((f_bool1)c->getBoolean)(c->c, r->vrs, (size_t)r->n, cb);
                if (s > 1) return fail(p, r->comp, W_GETBOOL, s);
                for (j = r->n - 1; j >= 0; j--) r->ibuf[j] = cb[j] != 0;   /* in place */
                for (j = 0; j < r->n; j++) p->row[r->col[j]] = (double)r->ibuf[j];
                break;
            }
            s = c->fmi == 3 ? ((f_int3)c->getInteger)(c->c, r->vrs, (size_t)r->nvr, r->ibuf, (size_t)r->n)
                        : ((f_int)(r->kind == R_INT ? c->getInteger : c->getBoolean))(
                            c->c, r->vrs, (size_t)r->n, r->ibuf);
            if (s > 1) return fail(p, r->comp, r->kind == R_INT ? W_GETINT : W_GETBOOL, s);
            for (j = 0; j < r->n; j++) p->row[r->col[j]] = (double)r->ibuf[j];
            break;
        case R_SIG:
            for (j = 0; j < r->n; j++) {
                const KSig *sg = &p->sigs[r->src[j]];
                if (sg->width > 64) return fail(p, -1, 0, 3);
                sig_eval(sg, t, 0, tmp);
                p->row[r->col[j]] = tmp[r->elem[j]];
            }
            break;
        }
    }
    {   /* a few columns: a loop beats a call to memcpy */
        double *dst = p->data + p->rec_i * p->ncols;
        for (g = 0; g < p->ncols; g++) dst[g] = p->row[g];
    }
    if (p->rec_hook && ((int (*)(void *, double, i64))p->rec_hook)(p->rec_user, t, p->rec_i))
        return -1;
    p->rec_i++;
    return 0;
}

static int diverged(KPlan *p) {
    double sum = 0.0;
    i64 i;
    for (i = 0; i < p->nrow; i++) sum += p->row[i];
    if (!(fabs(sum) < INFINITY)) return 1;
    for (i = 0; i < p->NX; i++)
        if (!(fabs(p->X[i]) < DIVERGED)) return 1;
    return 0;
}

/* ---- the stretch between events ------------------------------------------------------ */
static int is_event_time(KPlan *p, double t) {
    i64 i = bisect_left(p->static_times, p->nstatic, t - p->tol_t);
    if (i < p->nstatic && fabs(p->static_times[i] - t) <= p->tol_t) return 1;
    for (i = 0; i < p->nnext; i++)
        if (fabs(p->next_event[i] - t) <= p->tol_t) return 1;
    return 0;
}

static int set_stop(KPlan *p, double t) {
    if (!p->stop_set || p->stop_val != t) {
        int f = ((f_setstop)p->setstop)(p->cvmem, t);
        if (f < 0) { p->cvflag = f; return -1; }
        p->stop_set = 1;
        p->stop_val = t;
    }
    return 0;
}

static int took_step(KPlan *p) {
    double tc = 0.0;
    int changed;
    ((f_gettcur)p->gettcur)(p->cvmem, &tc);
    changed = tc != p->last_tcur;
    p->last_tcur = tc;
    return changed;
}

/* engine.py Master._cs_restart, the model-exchange restart after a co-simulation step of
 * a mixed run, only when a CS output the ME part reads changed since its last restart:
 * _event_iteration(t), solver.reinit(t, X), _set_domains(t). */
static int cs_restart(KPlan *p, double t) {
    f_nvdata nv = (f_nvdata)p->nvdata;
    i64 i, j;
    int s, round, more = 0, f, changed = 0;
    for (j = 0; j < p->nme; j++) {
        double a = p->V[p->me_slots[j]], b = p->held[j];
        if (!(a == b || (isnan(a) && isnan(b)))) changed = 1;
    }
    if (!changed) return -1;
    for (j = 0; j < p->nme; j++) p->held[j] = p->V[p->me_slots[j]];
    for (i = 0; i < p->ncomp; i++) {
        KComp *c = &p->comps[i];
        if (!c->is_me) continue;
        if (!c->enterEvent) continue;          /* FMI 1.0: no event mode */
        s = ((f_comp_t)c->enterEvent)(c->c);
        if (s > 1) { fail(p, i, W_ENTEREVENT, s); return RET_FMU; }
    }
    if (propagate(p, t, p->full, p->nfull)) return RET_FMU;
    for (round = 0; round < 100; round++) {
        more = 0;
        for (i = 0; i < p->ncomp; i++) {
            KComp *c = &p->comps[i];
            EventInfo ei;
            if (!c->is_me) continue;
            memset(&ei, 0, sizeof ei);
            s = new_discrete(c, &ei);
            if (s > 1) { fail(p, i, W_NEWDISCRETE, s); return RET_FMU; }
            p->next_event[c->me_index] = ei.nextEventTimeDefined ? ei.nextEventTime : INFINITY;
            if (ei.terminateSimulation) { p->terminated = 1; p->term_comp = i; p->term_t = t; }
            more |= ei.newDiscreteStatesNeeded != 0;
        }
        if (propagate(p, t, p->full, p->nfull)) return RET_FMU;
        if (!more) break;
    }
    if (more) { p->tr = t; return RET_NOCONV; }
    for (i = 0; i < p->ncomp; i++) {
        KComp *c = &p->comps[i];
        if (!c->is_me) continue;
        if (!c->enterCont) continue;
        s = ((f_comp_t)c->enterCont)(c->c);
        if (s > 1) { fail(p, i, W_ENTERCONT, s); return RET_FMU; }
    }
    for (i = 0; i < p->ncomp; i++) {
        KComp *c = &p->comps[i];
        if (!c->is_me || !c->nx) continue;
        s = ((f_vec)c->getX)(c->c, p->X + c->xoff, (size_t)c->nx);
        if (s > 1) { fail(p, i, W_GETX, s); return RET_FMU; }
    }
    if (p->NX) memcpy(nv(p->y), p->X, 8 * p->NX);
    else nv(p->y)[0] = 0.0;
    f = ((f_reinit)p->reinit)(p->cvmem, t, p->y);
    if (f < 0) { p->cvflag = f; return RET_REINIT; }
    ((f_initstep)p->initstep)(p->cvmem, 0.0);
    p->stop_set = 0;
    p->last_tcur = t;
    if (p->NZ) {
        if (put_state(p, t) || propagate(p, t, p->rhs, p->nrhs) || read_z(p)) return RET_FMU;
        for (j = 0; j < p->NZ; j++) {
            double z = p->Z[j];
            p->zoff[j] = (z <= 0 && z > -Z_EPS) ? -Z_EPS : ((z > 0 && z < Z_EPS) ? Z_EPS : 0.0);
        }
    }
    return -1;
}

/* engine.py Master._integrate: one pass of its loop per iteration here */
static int integrate(KPlan *p) {
    double tol = p->tol_t;
    f_nvdata nv = (f_nvdata)p->nvdata;
    while (p->ti < p->t_end - tol) {
        double t_hard, tout, tr = 0.0;
        int flag, at_hard, step_event = 0;
        i64 i;
        if (!p->hard_valid || p->hard_cache <= p->ti + tol) {
            double th = INFINITY;
            for (i = 0; i < p->nnext; i++)
                if (p->next_event[i] > p->ti + tol && p->next_event[i] < th) th = p->next_event[i];
            i = bisect_right(p->static_times, p->nstatic, p->ti + tol);
            if (i < p->nstatic && p->static_times[i] < th) th = p->static_times[i];
            p->hard_cache = th;
            p->hard_valid = 1;
        }
        t_hard = p->hard_cache;
        if (p->hard_end && p->t_end < t_hard) t_hard = p->t_end;
        tout = p->t_end < t_hard ? p->t_end : t_hard;
        if (t_hard < INFINITY) {
            if (set_stop(p, t_hard)) { p->tr = p->ti; return RET_BAD; }
            p->seg_end = t_hard - tol;
        } else {
            p->seg_end = INFINITY;
        }
        flag = ((f_cvode)p->cvode)(p->cvmem, tout, p->y, &tr, 1);
        if (flag == 1) p->stop_set = 0;       /* CVODE drops a stop time once reached */
        p->tr = tr;
        if (flag < 0) { p->cvflag = flag; return RET_CVODE; }
        if (p->NX) memcpy(p->X, nv(p->y), 8 * p->NX);
        at_hard = fabs(tr - t_hard) <= tol && !(p->hard_end && fabs(tr - p->t_end) <= tol &&
                                                !is_event_time(p, tr));
        if (put_state(p, tr)) return RET_FMU;
        {
            int any = 0;
            for (i = 0; i < p->ncomp; i++) any |= (int)p->comps[i].needs_completed;
            if (any && took_step(p)) {
                for (i = 0; i < p->ncomp; i++) {
                    KComp *c = &p->comps[i];
                    int ev = 0, term = 0, s;
                    if (!c->needs_completed) continue;
                    s = completed_step(c, &ev, &term);
                    if (s > 1) { fail(p, i, W_COMPLETED, s); return RET_FMU; }
                    step_event |= ev != 0;
                    if (term) { p->terminated = 1; p->term_comp = i; p->term_t = tr; }
                }
            }
        }
        if (flag == 2) return RET_ROOT;
        if (at_hard && tr < INFINITY) { p->seg_end = INFINITY; return RET_TIME; }
        if (step_event) return RET_STEP;
        p->seg_end = INFINITY;
        if (propagate(p, tr, p->rhs, p->nrhs)) return RET_FMU;
        p->ti = tr;
        if (p->terminated) break;
    }
    return -1;      /* reached t_end */
}

/* ---- parallel co-simulation steps (communication: {threads: N}) -------------------------
 * The steps at a communication point are independent (every input was set and every
 * output sampled before them), so components step on `nlanes` lanes: the caller's (lane
 * 0) and nlanes - 1 worker threads, each component always on the same lane (kernel.py
 * assigns them). A round: the caller publishes t and each component's h, bumps `gen`,
 * steps its own lane, and waits until every worker has finished its lane. Workers and
 * the caller spin briefly, then sleep on a condition variable (a loaded machine). Each
 * FMU computes what it would one after the other, so the results are the same bits; a
 * failure is reported for the first failing component in the serial order. */
#define POOL_SPIN 4000

typedef struct KPool_ KPool;
typedef struct { KPool *q; i64 lane; } KLaneArg;
struct KPool_ {
    pthread_mutex_t mu;
    pthread_cond_t go, done;
    i64 nlanes, ncomp, nthreads;
    i64 *lane;                  /* per component: its lane (-1: never stepped here) */
    int *status;                /* per component: its step's status this round */
    double *h;                  /* per component: its step this round (NaN: not due) */
    double t;
    KComp *comps;
    atomic_long gen, pending;
    int quit;
    pthread_t *th;
    KLaneArg *args;
    /* whether the lanes pay (pool_steps): averages of timed rounds each way, and when the
     * way not in use is tried next (every POOL_PROBE rounds, doubling while it loses) */
    i64 round, nser, npar, next_probe, probe_every;   /* nser, npar: rounds timed */
    i64 rounds_ser, rounds_par;                        /* rounds stepped each way */
    double ser_avg, par_avg;
};
#define POOL_PROBE 64

static void cpu_relax(void) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

static void lane_steps(KPool *q, i64 lane) {
    i64 i;
    for (i = 0; i < q->ncomp; i++)
        if (q->lane[i] == lane && q->h[i] == q->h[i])
            q->status[i] = do_step(&q->comps[i], q->t, q->h[i]);
}

static void *lane_worker(void *arg) {
    KLaneArg *a = (KLaneArg *)arg;
    KPool *q = a->q;
    long seen = 0;
    for (;;) {
        long g = atomic_load_explicit(&q->gen, memory_order_acquire);
        int spins = 0;
        while (g == seen && spins++ < POOL_SPIN) {
            cpu_relax();
            g = atomic_load_explicit(&q->gen, memory_order_acquire);
        }
        if (g == seen) {
            pthread_mutex_lock(&q->mu);
            while ((g = atomic_load(&q->gen)) == seen && !q->quit) pthread_cond_wait(&q->go, &q->mu);
            pthread_mutex_unlock(&q->mu);
        }
        if (q->quit) return NULL;
        seen = g;
        lane_steps(q, a->lane);
        if (atomic_fetch_sub(&q->pending, 1) == 1) {
            pthread_mutex_lock(&q->mu);
            pthread_cond_signal(&q->done);
            pthread_mutex_unlock(&q->mu);
        }
    }
}

static void pool_round(KPool *q) {
    int spins = 0;
    atomic_store(&q->pending, (long)q->nthreads);
    pthread_mutex_lock(&q->mu);
    atomic_fetch_add_explicit(&q->gen, 1, memory_order_release);
    pthread_cond_broadcast(&q->go);
    pthread_mutex_unlock(&q->mu);
    lane_steps(q, 0);
    while (atomic_load(&q->pending) > 0 && spins++ < POOL_SPIN) cpu_relax();
    if (atomic_load(&q->pending) > 0) {
        pthread_mutex_lock(&q->mu);
        while (atomic_load(&q->pending) > 0) pthread_cond_wait(&q->done, &q->mu);
        pthread_mutex_unlock(&q->mu);
    }
}

void kernel_pool_free(void *pool) {
    KPool *q = (KPool *)pool;
    i64 i;
    if (!q) return;
    pthread_mutex_lock(&q->mu);
    q->quit = 1;
    pthread_cond_broadcast(&q->go);
    pthread_mutex_unlock(&q->mu);
    for (i = 0; i < q->nthreads; i++) pthread_join(q->th[i], NULL);
    pthread_mutex_destroy(&q->mu);
    pthread_cond_destroy(&q->go);
    pthread_cond_destroy(&q->done);
    free(q->lane); free(q->status); free(q->h); free(q->th); free(q->args); free(q);
}

/* a pool of nlanes lanes over the plan's components (lane[i]: component i's lane, -1 for
 * model exchange); NULL if threads cannot be started (the caller steps serially) */
void *kernel_pool_new(KPlan *p, i64 nlanes, const i64 *lane) {
    KPool *q = calloc(1, sizeof *q);
    i64 i, n = p->ncomp;
    if (!q || nlanes < 2) { free(q); return NULL; }
    q->nlanes = nlanes, q->ncomp = n, q->comps = p->comps;
    q->probe_every = q->next_probe = POOL_PROBE;
    q->lane = calloc((size_t)n + 1, sizeof *q->lane);
    q->status = calloc((size_t)n + 1, sizeof *q->status);
    q->h = calloc((size_t)n + 1, sizeof *q->h);
    q->th = calloc((size_t)nlanes, sizeof *q->th);
    q->args = calloc((size_t)nlanes, sizeof *q->args);
    if (!q->lane || !q->status || !q->h || !q->th || !q->args) { kernel_pool_free(q); return NULL; }
    for (i = 0; i < n; i++) q->lane[i] = lane[i];
    pthread_mutex_init(&q->mu, NULL);
    pthread_cond_init(&q->go, NULL);
    pthread_cond_init(&q->done, NULL);
    atomic_init(&q->gen, 0);
    atomic_init(&q->pending, 0);
    for (i = 1; i < nlanes; i++) {
        q->args[i].q = q, q->args[i].lane = i;
        if (pthread_create(&q->th[q->nthreads], NULL, lane_worker, &q->args[i]) != 0) break;
        q->nthreads++;
    }
    if (q->nthreads != nlanes - 1) { kernel_pool_free(q); return NULL; }
    return q;
}

static double mono_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* one round, on the lanes or on the caller alone (the same calls in both, so the same
 * bits): the way that has been cheaper (an average of its last rounds), the other now and
 * then to see whether that changed, less and less often while it keeps losing (cheap steps
 * on a loaded machine: waking the threads costs more than it saves) */
static void pool_steps(KPool *q) {
    int serial, warm = q->nser < 2 || q->npar < 2, probe = !warm && q->round >= q->next_probe;
    int timed = warm || probe || (q->round & 7) == 0;   /* the clock: 1 round in 8 */
    double t0 = timed ? mono_now() : 0.0, dt;
    i64 i;
    if (warm) serial = q->nser <= q->npar;          /* measure both */
    else if (probe) serial = !(q->ser_avg < q->par_avg);
    else serial = q->ser_avg < q->par_avg;
    if (serial) {
        for (i = 0; i < q->ncomp; i++)
            if (q->lane[i] >= 0 && q->h[i] == q->h[i])
                q->status[i] = do_step(&q->comps[i], q->t, q->h[i]);
        q->rounds_ser++;
    } else {
        pool_round(q);
        q->rounds_par++;
    }
    q->round++;
    if (!timed) return;
    dt = mono_now() - t0;
    if (probe) {
        /* the other way lost again: look at it half as often, and at most so often that
         * the probes cost 1 % (a wake-up of 100 us against steps of 0.1 us: rarely) */
        double in_use = serial ? q->par_avg : q->ser_avg;
        int won = dt < in_use;
        double every = won ? POOL_PROBE : fmax(2.0 * (double)q->probe_every,
                                               100.0 * dt / fmax(in_use, 1e-12));
        q->probe_every = (i64)fmin(every, (double)((i64)1 << 40));
        q->next_probe = q->round + q->probe_every;
    }
    if (serial) q->ser_avg = q->nser++ ? 0.75 * q->ser_avg + 0.25 * dt : dt;
    else q->par_avg = q->npar++ ? 0.75 * q->par_avg + 0.25 * dt : dt;
}

/* rounds stepped so far: out[0] one after the other, out[1] on the lanes */
void kernel_pool_rounds(void *pool, i64 *out) {
    KPool *q = (KPool *)pool;
    out[0] = q ? q->rounds_ser : 0;
    out[1] = q ? q->rounds_par : 0;
}

/* the due CS steps at grid point k on the pool: the same t and h as the serial loops */
static int par_steps(KPlan *p, i64 k, double t, double t_next) {
    KPool *q = (KPool *)p->pool;
    i64 i;
    for (i = 0; i < p->ncomp; i++) {
        const KComp *c = &p->comps[i];
        i64 d = c->cs_due, kk;
        if (c->is_me || !(p->cs_every || k % d == 0)) { q->h[i] = NAN; continue; }
        kk = k + d < p->last ? k + d : p->last;
        q->h[i] = (d == 1 ? t_next : p->grid[kk]) - t;
    }
    q->t = t;
    pool_steps(q);
    for (i = 0; i < p->ncomp; i++)
        if (q->h[i] == q->h[i] && q->status[i] > 1) {
            fail(p, i, W_DOSTEP, q->status[i]);
            p->err_t = t;
            p->err_h = q->h[i];
            p->par_stepped = 1;
            return -1;
        }
    return 0;
}

/* cs_only's propagation when every operation is a plain FMI 1.0/2.0 get or set (no loop,
 * no FMI 3.0 element picks): run_op's calls, in the same order, without its dispatch */
static int plain_ops(const KPlan *p) {
    i64 i;
    for (i = 0; i < p->ncomm; i++) {
        const KOp *o = &p->comm[i];
        if (o->kind == 2 || o->pick || p->comps[o->comp].fmi == 3) return 0;
    }
    return 1;
}

static int plain_comm(KPlan *p) {
    i64 i, j;
    double *V = p->V;
    for (i = 0; i < p->ncomm; i++) {
        KOp *o = &p->comm[i];
        const KComp *c = &p->comps[o->comp];
        int s;
        if (o->kind == 0) {
            s = ((f_real)c->getReal)(c->c, o->vrs, (size_t)o->n, V + o->slot);
            if (s > 1) return fail(p, o->comp, W_GETREAL, s);
            continue;
        }
        for (j = 0; j < o->n; j++) o->buf[j] = V[o->idx[j]] * o->gain[j];
        if (o->offset)
            for (j = 0; j < o->n; j++) o->buf[j] = o->buf[j] + o->offset[j];
        s = ((f_real)c->setReal)(c->c, o->vrs, (size_t)o->n, o->buf);
        if (s > 1) return fail(p, o->comp, W_SETREAL, s);
    }
    return 0;
}

/* record() when every recorded column is a V slot (one R_V group): row and data at once */
static void record_v(KPlan *p) {
    const KRec *r = p->recs;
    double *dst = p->data + p->rec_i * p->ncols, *row = p->row;
    const double *V = p->V;
    i64 j;
    for (j = 0; j < r->n; j++) {
        double v = V[r->src[j]];
        row[r->col[j]] = v;
        dst[r->col[j]] = v;
    }
    p->rec_i++;
}

/* engine.py Master._run's loop over the communication grid, from where it was left */
/* The loop below specialised to co-simulation only, every component stepping every point, no
 * scenario sets pending: the same operations in the same order (the sampled hold, records,
 * the divergence check, fmi2DoStep), with the plan's hot fields in registers. Returns a
 * kernel code, or -1 at k_stop (the caller pauses there). */
static int cs_only(KPlan *p) {
    i64 k = p->k, k10 = p->k10, i;
    const i64 last = p->last, kstop = p->k_stop, nc = p->ncomp, mask = p->yield_every - 1;
    const double *grid = p->grid;
    const int8_t *is_rec = p->is_rec;
    KComp *comps = p->comps;
    const int ops = (int)p->has_ops, nsig = p->nsig > 0;
    const int plain = ops && plain_ops(p);
    /* every column a V slot: the group covers all ncols columns (each column is in one) */
    const int vrec = p->nrec == 1 && p->recs[0].kind == R_V && p->recs[0].n == p->ncols;
    double t = p->t;
    while (k < kstop) {
        double t_next;
        if (ops) {
            if (nsig) signals(p, t, 0);
            if (plain ? plain_comm(p) : run_comm_ops(p, k)) goto stop_fmu;
        }
        if (is_rec[k]) {
            if (vrec) record_v(p);
            else if (record(p, t)) goto stop_fmu;
        }
        if ((k10 == 0 || k == last) && diverged(p)) { p->k = k; p->k10 = k10; p->t = t; return RET_DIVERGED; }
        if (k == last) { p->k = k; p->k10 = k10; p->t = t; return RET_END; }
        t_next = grid[k + 1];
        if (p->pool) {
            if (par_steps(p, k, t, t_next)) goto stop_fmu;
        } else for (i = 0; i < nc; i++) {
            KComp *c = &comps[i];
            int s;
            if (c->is_me) continue;
            s = do_step(c, t, t_next - t);
            if (s > 1) {
                fail(p, i, W_DOSTEP, s);
                p->err_t = t;
                p->err_h = t_next - t;
                goto stop_fmu;
            }
        }
        k++;
        if (++k10 == 10) k10 = 0;
        t = t_next;
        if ((k & mask) == 0) {
            struct timespec ts;
            double now;
            clock_gettime(CLOCK_MONOTONIC, &ts);
            now = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
            if (now - p->last_yield >= 0.05) {
                p->last_yield = now;
                p->k = k; p->k10 = k10; p->t = p->ti = t;
                return RET_PROGRESS;
            }
        }
    }
    p->k = k; p->k10 = k10; p->t = p->ti = t;
    return -1;
stop_fmu:
    p->k = k; p->k10 = k10; p->t = t;
    return RET_FMU;
}

int kernel_advance(KPlan *p) {
    for (;;) {
        i64 k = p->k, i;
        if (p->phase == P_AFTER_EVENT) {       /* Python handled the event at tr */
            p->ti = p->tr;
            p->phase = P_INTEGRATE;
            if (p->terminated) goto integrated;
        }
        if (p->phase == P_INTEGRATE) {
            int r = integrate(p);
            if (r >= 0) return r;
            goto integrated;
        }
        /* Python finished the steps at k after a CS FMU ended the run at t_k+1 */
        if (p->phase == P_INTEG_START) goto start_integrate;
        /* P_TOP: at grid point k (time t); the ordering rule of master/README.md */
        if (k >= p->k_stop) return RET_PAUSE;          /* Session.advance: paused here */
        if (p->terminated && p->t < p->grid[k] - p->tol_t) return RET_END;
        if (!p->has_me && p->next_pending <= p->t + p->tol_t) return RET_SETS;
        if (!p->has_me && p->has_cs && p->cs_every && !p->terminated &&
            p->next_pending == INFINITY) {
            int r = cs_only(p);
            if (r >= 0) return r;
            continue;                   /* at k_stop: the pause above */
        }
        {
            int stepping = 0, due = 0;
            if (p->cs_every) due = (int)p->has_cs;
            else
                for (i = 0; i < p->ncomp; i++)
                    if (cs_due_at(p, &p->comps[i], k)) due = 1;
            stepping = due && k != p->last;
            /* the values of t reach the CS inputs, then the due CS outputs are sampled:
             * held over [t, t + h) for every consumer, and what the record shows */
            if (p->has_cs && p->has_ops && (stepping || p->is_rec[k] || p->terminated)) {
                signals(p, p->t, 0);
                if (run_comm_ops(p, k)) return RET_FMU;
                if (p->has_me && due) {
                    int r = cs_restart(p, p->t);
                    if (r >= 0) return r;
                }
            }
        }
        /* the last valid sample of a run an FMU ended is recorded, on the grid or not */
        if ((p->is_rec[k] || p->terminated) && record(p, p->t)) return RET_FMU;
        /* every 10th point (k10 = k % 10, kept by counting: no division per step) */
        if ((p->k10 == 0 || k == p->last) && diverged(p)) return RET_DIVERGED;
        if (k == p->last || p->terminated) return RET_END;
        {
            double t = p->t, t_next = p->grid[k + 1];
            int stepping = 0;
            if (p->cs_every) stepping = (int)p->has_cs;
            else
                for (i = 0; i < p->ncomp; i++)
                    if (!p->comps[i].is_me && k % p->comps[i].cs_due == 0) stepping = 1;
            if (stepping && p->pool) {
                if (par_steps(p, k, t, t_next)) return RET_FMU;
            } else if (stepping) {
                for (i = 0; i < p->ncomp; i++) {
                    KComp *c = &p->comps[i];
                    i64 d = c->cs_due, kk;
                    double h;
                    int s;
                    if (c->is_me || !(p->cs_every || k % d == 0)) continue;
                    kk = k + d < p->last ? k + d : p->last;
                    h = (d == 1 ? t_next : p->grid[kk]) - t;
                    s = do_step(c, t, h);
                    if (s > 1) {
                        fail(p, i, W_DOSTEP, s);
                        p->err_t = t;
                        p->err_h = h;
                        return RET_FMU;
                    }
                }
            }
        }
    start_integrate:
        if (p->has_me) {
            p->ti = p->t;
            p->t_end = p->grid[k + 1];
            p->hard_end = 0;
            for (i = 0; i < p->ncomp; i++)
                if (!p->comps[i].is_me && p->comps[i].feeds_me &&
                    (k + 1) % p->comps[i].cs_due == 0)
                    p->hard_end = 1;
            p->phase = P_INTEGRATE;
            {
                int r = integrate(p);
                if (r >= 0) return r;
            }
        } else {
            p->ti = p->grid[k + 1];
        }
    integrated:
        p->t = p->ti;
        p->k++;
        if (++p->k10 == 10) p->k10 = 0;
        p->phase = P_TOP;
        /* back in Python now and then (progress lines, Ctrl-C): every yield_every points,
         * looked at, and taken only when 50 ms have passed since the last time, so cheap
         * steps do not pay Python's round trip */
        if ((p->k & (p->yield_every - 1)) == 0) {      /* yield_every: a power of 2 */
            struct timespec ts;
            double now;
            clock_gettime(CLOCK_MONOTONIC, &ts);
            now = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
            if (now - p->last_yield >= 0.05) {
                p->last_yield = now;
                return RET_PROGRESS;
            }
        }
    }
}

/* struct sizes, checked against the ctypes mirror when the library is loaded */
void kernel_sizes(i64 *out) {
    out[0] = (i64)sizeof(KPlan);
    out[1] = (i64)sizeof(KComp);
    out[2] = (i64)sizeof(KOp);
    out[3] = (i64)sizeof(KSig);
    out[4] = (i64)sizeof(KRec);
}
