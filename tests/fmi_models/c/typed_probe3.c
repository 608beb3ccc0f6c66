/* A hand-written FMI 3.0 test FMU (Model Exchange and Co-Simulation) with the variable
 * types our exported 3.0 FMUs do not have: Float32, Int8, UInt16, Int64, UInt64, Boolean,
 * String, Binary, and a matrix parameter with a vector input and output.
 *
 *   f32_out = 2 f32_in, i8_out = -i8_in, u16_out = u16_in + 1, i64_out = 2 i64_in,
 *   u64_out = u64_in + 1, b_out = !b_in, s_out = "seen:" + s_in, blob = the bytes of s_in,
 *   w = A v (A 2x2 row-major, v and w 2-vectors), x' = -x + w[1] (x(0) = x_start).
 * CS steps use the exact solution for a held w[1]: x(t+h) = w1 + (x - w1) exp(-h).
 * At t_end the FMU asks to terminate: ME a time event whose update says terminateSimulation,
 * CS the step that reaches it ends there (lastSuccessfulTime = t_end).
 * It is lenient on modes (every variable can be set whenever); the functions a master
 * needs for clocks, configuration mode and derivatives return fmi3Error.
 * The header is not included: the unsupported functions are defined without parameters.
 */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
typedef unsigned int VR;
typedef void (*Logger)(void *env, int status, const char *category, const char *message);

enum { OK = 0, ERR = 3 };

typedef struct {
    void *env;
    Logger log;
    double t, x, x_start, t_end, A[4], v[2];
    float f32;
    int8_t i8;
    uint16_t u16;
    int64_t i64;
    uint64_t u64;
    bool b;
    char s[128], s_out[160];
} Inst;

static void fail(Inst *m, const char *what, VR vr) {
    char msg[128];
    snprintf(msg, sizeof msg, "%s: %u is not such a variable of this FMU", what, vr);
    if (m->log) m->log(m->env, ERR, "logStatusError", msg);
}

static void outputs(const Inst *m, double *w) {
    w[0] = m->A[0] * m->v[0] + m->A[1] * m->v[1];
    w[1] = m->A[2] * m->v[0] + m->A[3] * m->v[1];
}

static void *make(void *env, Logger log) {
    Inst *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->env = env, m->log = log;
    m->x_start = 1.0;
    m->t_end = INFINITY;
    m->A[0] = 1, m->A[1] = 2, m->A[2] = 3, m->A[3] = 4;
    m->x = m->x_start;
    return m;
}

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }
EXPORT int fmi3SetDebugLogging() { return OK; }

EXPORT void *fmi3InstantiateModelExchange(const char *name, const char *token, const char *res,
                                          bool visible, bool logging, void *env, Logger log) {
    (void)name, (void)token, (void)res, (void)visible, (void)logging;
    return make(env, log);
}

EXPORT void *fmi3InstantiateCoSimulation(const char *name, const char *token, const char *res,
                                         bool visible, bool logging, bool event_mode,
                                         bool early, const VR *req, size_t nreq, void *env,
                                         Logger log, void *update) {
    (void)name, (void)token, (void)res, (void)visible, (void)logging, (void)event_mode;
    (void)early, (void)req, (void)nreq, (void)update;
    return make(env, log);
}

EXPORT void *fmi3InstantiateScheduledExecution() { return NULL; }
EXPORT void fmi3FreeInstance(void *c) { free(c); }

EXPORT int fmi3EnterInitializationMode(void *c, bool tol_defined, double tol, double start,
                                       bool stop_defined, double stop) {
    Inst *m = c;
    (void)tol_defined, (void)tol, (void)stop_defined, (void)stop;
    m->t = start;
    return OK;
}

EXPORT int fmi3ExitInitializationMode(void *c) {
    Inst *m = c;
    m->x = m->x_start;
    return OK;
}

EXPORT int fmi3EnterEventMode(void *c) { (void)c; return OK; }
EXPORT int fmi3Terminate(void *c) { (void)c; return OK; }

EXPORT int fmi3Reset(void *c) {
    Inst *m = c;
    void *env = m->env;
    Logger log = m->log;
    Inst *fresh = make(env, log);
    if (!fresh) return ERR;
    *m = *fresh;
    free(fresh);
    return OK;
}

/* Float64: time 0, A 16 (4 values), v 17 (2), w 18 (2), x 19, der(x) 20, x_start 21 */
EXPORT int fmi3GetFloat64(void *c, const VR *vr, size_t n, double *val, size_t nval) {
    Inst *m = c;
    size_t i, k = 0;
    double w[2];
    outputs(m, w);
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: val[k++] = m->t; break;
        case 16: if (k + 4 > nval) return ERR; memcpy(val + k, m->A, sizeof m->A); k += 4; break;
        case 17: if (k + 2 > nval) return ERR; memcpy(val + k, m->v, sizeof m->v); k += 2; break;
        case 18: if (k + 2 > nval) return ERR; val[k++] = w[0]; val[k++] = w[1]; break;
        case 19: val[k++] = m->x; break;
        case 20: val[k++] = -m->x + w[0]; break;
        case 21: val[k++] = m->x_start; break;
        case 22: val[k++] = m->t_end; break;
        default: fail(m, "fmi3GetFloat64", vr[i]); return ERR;
        }
    }
    return k == nval ? OK : ERR;
}

EXPORT int fmi3SetFloat64(void *c, const VR *vr, size_t n, const double *val, size_t nval) {
    Inst *m = c;
    size_t i, k = 0;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 16: if (k + 4 > nval) return ERR; memcpy(m->A, val + k, sizeof m->A); k += 4; break;
        case 17: if (k + 2 > nval) return ERR; memcpy(m->v, val + k, sizeof m->v); k += 2; break;
        case 19: m->x = val[k++]; break;
        case 21: m->x_start = val[k++]; break;
        case 22: m->t_end = val[k++]; break;
        default: fail(m, "fmi3SetFloat64", vr[i]); return ERR;
        }
    }
    return k == nval ? OK : ERR;
}

/* one scalar input (vr `in`) and its output (vr `out`) per type */
#define SCALAR_PAIR(T, CT, in, out, field, expr)                                           \
    EXPORT int fmi3Get##T(void *c, const VR *vr, size_t n, CT *val, size_t nval) {         \
        Inst *m = c;                                                                       \
        size_t i;                                                                          \
        if (n != nval) return ERR;                                                         \
        for (i = 0; i < n; i++) {                                                          \
            if (vr[i] == in) val[i] = m->field;                                            \
            else if (vr[i] == out) val[i] = (CT)(expr);                                    \
            else { fail(m, "fmi3Get" #T, vr[i]); return ERR; }                             \
        }                                                                                  \
        return OK;                                                                         \
    }                                                                                      \
    EXPORT int fmi3Set##T(void *c, const VR *vr, size_t n, const CT *val, size_t nval) {   \
        Inst *m = c;                                                                       \
        size_t i;                                                                          \
        if (n != nval) return ERR;                                                         \
        for (i = 0; i < n; i++) {                                                          \
            if (vr[i] == in) m->field = val[i];                                            \
            else { fail(m, "fmi3Set" #T, vr[i]); return ERR; }                             \
        }                                                                                  \
        return OK;                                                                         \
    }

SCALAR_PAIR(Float32, float, 1, 2, f32, 2.0f * m->f32)
SCALAR_PAIR(Int8, int8_t, 3, 4, i8, -m->i8)
SCALAR_PAIR(UInt16, uint16_t, 5, 6, u16, m->u16 + 1)
SCALAR_PAIR(Int64, int64_t, 7, 8, i64, 2 * m->i64)
SCALAR_PAIR(UInt64, uint64_t, 9, 10, u64, m->u64 + 1)
SCALAR_PAIR(Boolean, bool, 11, 12, b, !m->b)

EXPORT int fmi3GetString(void *c, const VR *vr, size_t n, const char **val, size_t nval) {
    Inst *m = c;
    size_t i;
    if (n != nval) return ERR;
    for (i = 0; i < n; i++) {
        if (vr[i] == 13) val[i] = m->s;
        else if (vr[i] == 14) {
            snprintf(m->s_out, sizeof m->s_out, "seen:%s", m->s);
            val[i] = m->s_out;
        } else { fail(m, "fmi3GetString", vr[i]); return ERR; }
    }
    return OK;
}

EXPORT int fmi3SetString(void *c, const VR *vr, size_t n, const char *const *val, size_t nval) {
    Inst *m = c;
    size_t i;
    if (n != nval) return ERR;
    for (i = 0; i < n; i++) {
        if (vr[i] != 13) { fail(m, "fmi3SetString", vr[i]); return ERR; }
        snprintf(m->s, sizeof m->s, "%s", val[i] ? val[i] : "");
    }
    return OK;
}

EXPORT int fmi3GetBinary(void *c, const VR *vr, size_t n, size_t *sizes, const uint8_t **val,
                         size_t nval) {
    Inst *m = c;
    size_t i;
    if (n != nval) return ERR;
    for (i = 0; i < n; i++) {
        if (vr[i] != 15) { fail(m, "fmi3GetBinary", vr[i]); return ERR; }
        sizes[i] = strlen(m->s);
        val[i] = (const uint8_t *)m->s;
    }
    return OK;
}

#define UNSUPPORTED(name) EXPORT int name() { return ERR; }
UNSUPPORTED(fmi3GetUInt8) UNSUPPORTED(fmi3SetUInt8) UNSUPPORTED(fmi3GetInt16)
UNSUPPORTED(fmi3SetInt16) UNSUPPORTED(fmi3GetInt32) UNSUPPORTED(fmi3SetInt32)
UNSUPPORTED(fmi3GetUInt32) UNSUPPORTED(fmi3SetUInt32) UNSUPPORTED(fmi3SetBinary)
UNSUPPORTED(fmi3GetClock) UNSUPPORTED(fmi3SetClock)
UNSUPPORTED(fmi3GetNumberOfVariableDependencies) UNSUPPORTED(fmi3GetVariableDependencies)
UNSUPPORTED(fmi3GetFMUState) UNSUPPORTED(fmi3SetFMUState) UNSUPPORTED(fmi3FreeFMUState)
UNSUPPORTED(fmi3SerializedFMUStateSize) UNSUPPORTED(fmi3SerializeFMUState)
UNSUPPORTED(fmi3DeserializeFMUState) UNSUPPORTED(fmi3GetDirectionalDerivative)
UNSUPPORTED(fmi3GetAdjointDerivative) UNSUPPORTED(fmi3EnterConfigurationMode)
UNSUPPORTED(fmi3ExitConfigurationMode) UNSUPPORTED(fmi3GetIntervalDecimal)
UNSUPPORTED(fmi3GetIntervalFraction) UNSUPPORTED(fmi3GetShiftDecimal)
UNSUPPORTED(fmi3GetShiftFraction) UNSUPPORTED(fmi3SetIntervalDecimal)
UNSUPPORTED(fmi3SetIntervalFraction) UNSUPPORTED(fmi3SetShiftDecimal)
UNSUPPORTED(fmi3SetShiftFraction) UNSUPPORTED(fmi3EvaluateDiscreteStates)
UNSUPPORTED(fmi3GetOutputDerivatives) UNSUPPORTED(fmi3ActivateModelPartition)

EXPORT int fmi3UpdateDiscreteStates(void *c, bool *need, bool *term, bool *nominals,
                                    bool *values, bool *next_defined, double *next) {
    Inst *m = c;
    *need = false, *nominals = false, *values = false;
    *term = m->t >= m->t_end;
    *next_defined = isfinite(m->t_end) && m->t < m->t_end, *next = m->t_end;
    return OK;
}

EXPORT int fmi3EnterContinuousTimeMode(void *c) { (void)c; return OK; }

EXPORT int fmi3CompletedIntegratorStep(void *c, bool no_set, bool *enter, bool *term) {
    (void)c, (void)no_set;
    *enter = false, *term = false;
    return OK;
}

EXPORT int fmi3SetTime(void *c, double t) { ((Inst *)c)->t = t; return OK; }

EXPORT int fmi3SetContinuousStates(void *c, const double *x, size_t n) {
    if (n != 1) return ERR;
    ((Inst *)c)->x = x[0];
    return OK;
}

EXPORT int fmi3GetContinuousStates(void *c, double *x, size_t n) {
    if (n != 1) return ERR;
    x[0] = ((Inst *)c)->x;
    return OK;
}

EXPORT int fmi3GetContinuousStateDerivatives(void *c, double *dx, size_t n) {
    Inst *m = c;
    double w[2];
    if (n != 1) return ERR;
    outputs(m, w);
    dx[0] = -m->x + w[0];
    return OK;
}

EXPORT int fmi3GetNominalsOfContinuousStates(void *c, double *x, size_t n) {
    (void)c;
    if (n != 1) return ERR;
    x[0] = 1.0;
    return OK;
}

EXPORT int fmi3GetEventIndicators(void *c, double *z, size_t n) { (void)c, (void)z; return n ? ERR : OK; }
EXPORT int fmi3GetNumberOfEventIndicators(void *c, size_t *n) { (void)c; *n = 0; return OK; }
EXPORT int fmi3GetNumberOfContinuousStates(void *c, size_t *n) { (void)c; *n = 1; return OK; }
EXPORT int fmi3EnterStepMode(void *c) { (void)c; return OK; }

EXPORT int fmi3DoStep(void *c, double t, double h, bool no_set, bool *event, bool *term,
                      bool *early, double *last) {
    Inst *m = c;
    double w[2];
    (void)no_set;
    outputs(m, w);
    *term = t + h >= m->t_end;
    if (*term) h = m->t_end - t;
    m->x = w[0] + (m->x - w[0]) * exp(-h);
    m->t = t + h;
    *event = false, *early = false, *last = m->t;
    return OK;
}
