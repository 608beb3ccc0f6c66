/* osc2_me: the FMI 2.0 model-exchange twin of osc1_me.c (the same model, osc1_model.h's
 * equations: x' = v, v' = -k x - d v + u; y = x, yu = x + g u; crossings counted at the
 * event indicator z = x), hand-written, so that the master's cost per FMI 1.0 step can be
 * measured against a 2.0 one on the same arithmetic (bench/fmi1_step_cost.py). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{osc2-me-fmi2-0001}"
enum { R_X, R_V, R_DX, R_DV, R_K, R_D, R_G, R_U, R_Y, R_YU, NR };

typedef struct {
    double r[NR], t;
    int crossings, initialized;
    fmi2Boolean positive;
} Osc;

static void defaults(Osc *m) {
    memset(m, 0, sizeof *m);
    m->r[R_X] = 1.0, m->r[R_K] = 4.0, m->r[R_D] = 0.4, m->r[R_G] = 2.0;
    m->positive = 1;
}
static void eval(Osc *m) {
    double *r = m->r;
    r[R_DX] = r[R_V];
    r[R_DV] = -r[R_K] * r[R_X] - r[R_D] * r[R_V] + r[R_U];
    r[R_Y] = r[R_X];
    r[R_YU] = r[R_X] + r[R_G] * r[R_U];
}
static fmi2Boolean side(const Osc *m) {
    double x = m->r[R_X];
    return fabs(x) > 1e-9 ? x > 0 : m->r[R_V] > 0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean lo) {
    Osc *m;
    (void)name; (void)res; (void)cb; (void)vis; (void)lo;
    if (type != fmi2ModelExchange || !guid || strcmp(guid, GUID) != 0) return NULL;
    m = (Osc *)malloc(sizeof *m);
    if (m) defaults(m);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real ts) {
    (void)td; (void)tol; (void)sd; (void)ts;
    ((Osc *)c)->t = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Osc *m = (Osc *)c;
    m->initialized = 1;
    m->positive = side(m);
    eval(m);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { defaults((Osc *)c); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Osc *m = (Osc *)c;
    size_t i;
    eval(m);
    for (i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi2Error;
        v[i] = m->r[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Osc *m = (Osc *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NR || (vr[i] != R_U && m->initialized)) return fmi2Error;
        m->r[vr[i]] = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        v[i] = ((Osc *)c)->crossings;
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        v[i] = ((Osc *)c)->positive;
    }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *ei) {
    Osc *m = (Osc *)c;
    fmi2Boolean s = side(m);
    if (s != m->positive) m->crossings++;
    m->positive = s;
    memset(ei, 0, sizeof *ei);
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noset, fmi2Boolean *ev,
                                       fmi2Boolean *term) {
    (void)c; (void)noset;
    *ev = *term = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Osc *)c)->t = t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Osc *m = (Osc *)c;
    if (nx != 2) return fmi2Error;
    m->r[R_X] = x[0], m->r[R_V] = x[1];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Osc *m = (Osc *)c;
    if (nx != 2) return fmi2Error;
    eval(m);
    dx[0] = m->r[R_DX], dx[1] = m->r[R_DV];
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    if (nz != 1) return fmi2Error;
    z[0] = ((Osc *)c)->r[R_X];
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Osc *m = (Osc *)c;
    if (nx != 2) return fmi2Error;
    x[0] = m->r[R_X], x[1] = m->r[R_V];
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c;
    if (nx != 2) return fmi2Error;
    x[0] = x[1] = 1.0;
    return fmi2OK;
}

/* not supported: an error, never a crash */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) { (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
                                        const fmi2ValueReference b[], size_t nb,
                                        const fmi2Real dv[], fmi2Real out[]) {
    (void)c; (void)a; (void)na; (void)b; (void)nb; (void)dv; (void)out; return fmi2Error;
}
