/* A hand-written FMI 2.0 test FMU (Model Exchange and Co-Simulation) for the master's
 * typed-variable, discrete-input and termination rules, which casadi-generated FMUs cannot
 * express. It is strict where FMI 2.0 is: discrete inputs (every non-Real input and the
 * discrete Real `ud`) are refused in continuous-time mode.
 *
 *   x' = u + ud + k_in + (b_in ? bias : 0) + 0.5 (mode_in - 1)      (Real x, vr 0)
 *   yf = 3 u (direct feedthrough), k_out = 2 k_in, b_out = !b_in, mode_out = mode_in,
 *   label_out = "seen:" + label_in, count (Integer, vr 0 like x) = number of event-mode
 *   updates or CS steps in which a discrete input had changed.
 * The run ends at t_end: a time event asking to terminate (ME), or fmi2Discard with
 * fmi2Terminated from the step that would pass it (CS, which integrates exactly to t_end).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{7e1c2b9a-typed-probe-0001}"

enum { R_X, R_DX, R_U, R_UD, R_TEND, R_BIAS, R_YF, NR };
enum { I_COUNT, I_KIN, I_KOUT, I_MODE_IN, I_MODE_OUT, NI };
enum { B_IN, B_OUT, NB };
enum { S_IN, S_OUT, NS };
enum { M_INST = 1, M_INIT = 2, M_EVENT = 4, M_CT = 8, M_STEP = 16, M_TERM = 32 };

typedef struct {
    fmi2Type type;
    int mode;
    fmi2CallbackLogger log;
    fmi2ComponentEnvironment env;
    char name[64];
    double t, r[NR];
    int i[NI], b[NB];
    char s_in[128], s_out[160];
    /* values latched at the last event or step, to see which discrete inputs changed */
    double ud_seen;
    int k_seen, b_seen, mode_seen;
    char s_seen[128];
    int terminated;
} Probe;

static fmi2Status fail(Probe *p, const char *what) {
    if (p->log) p->log(p->env, p->name, fmi2Error, "logStatusError", what);
    return fmi2Error;
}

static double deriv(const Probe *p) {
    return p->r[R_U] + p->r[R_UD] + p->i[I_KIN] + (p->b[B_IN] ? p->r[R_BIAS] : 0.0) +
           0.5 * (p->i[I_MODE_IN] - 1);
}

static void outputs(Probe *p) {
    p->r[R_DX] = deriv(p);
    p->r[R_YF] = 3.0 * p->r[R_U];
    p->i[I_KOUT] = 2 * p->i[I_KIN];
    p->b[B_OUT] = !p->b[B_IN];
    p->i[I_MODE_OUT] = p->i[I_MODE_IN];
    snprintf(p->s_out, sizeof p->s_out, "seen:%s", p->s_in);
}

/* count a discrete update if a discrete input changed since the last one */
static void latch(Probe *p) {
    if (p->ud_seen != p->r[R_UD] || p->k_seen != p->i[I_KIN] || p->b_seen != p->b[B_IN] ||
        p->mode_seen != p->i[I_MODE_IN] || strcmp(p->s_seen, p->s_in) != 0)
        p->i[I_COUNT]++;
    p->ud_seen = p->r[R_UD];
    p->k_seen = p->i[I_KIN];
    p->b_seen = p->b[B_IN];
    p->mode_seen = p->i[I_MODE_IN];
    strcpy(p->s_seen, p->s_in);
}

/* may a discrete input be set now? (ME: not in continuous-time mode) */
static int discrete_ok(Probe *p) {
    return p->type == fmi2CoSimulation ? (p->mode & (M_INST | M_INIT | M_STEP)) != 0
                                       : (p->mode & (M_INST | M_INIT | M_EVENT)) != 0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean lo) {
    Probe *p;
    (void)res; (void)vis; (void)lo;
    if (!guid || strcmp(guid, GUID) != 0 || !name) return NULL;
    p = (Probe *)calloc(1, sizeof(Probe));
    if (!p) return NULL;
    p->type = type;
    p->mode = M_INST;
    p->log = cb ? cb->logger : NULL;
    p->env = cb ? cb->componentEnvironment : NULL;
    snprintf(p->name, sizeof p->name, "%s", name);
    p->r[R_TEND] = 1e9;
    p->r[R_BIAS] = 1.0;
    p->i[I_MODE_IN] = 1;
    strcpy(p->s_in, "a");
    return p;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real ts) {
    (void)td; (void)tol; (void)sd; (void)ts;
    ((Probe *)c)->t = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ((Probe *)c)->mode = M_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Probe *p = (Probe *)c;
    p->ud_seen = p->r[R_UD];
    p->k_seen = p->i[I_KIN];
    p->b_seen = p->b[B_IN];
    p->mode_seen = p->i[I_MODE_IN];
    strcpy(p->s_seen, p->s_in);
    p->mode = p->type == fmi2CoSimulation ? M_STEP : M_EVENT;
    outputs(p);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Probe *)c)->mode = M_TERM;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    (void)c;
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    outputs(p);
    for (k = 0; k < n; k++) {
        if (vr[k] >= NR) return fail(p, "fmi2GetReal: unknown value reference");
        v[k] = p->r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    outputs(p);
    for (k = 0; k < n; k++) {
        if (vr[k] >= NI) return fail(p, "fmi2GetInteger: unknown value reference");
        v[k] = p->i[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    outputs(p);
    for (k = 0; k < n; k++) {
        if (vr[k] >= NB) return fail(p, "fmi2GetBoolean: unknown value reference");
        v[k] = p->b[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    outputs(p);
    for (k = 0; k < n; k++) {
        if (vr[k] >= NS) return fail(p, "fmi2GetString: unknown value reference");
        v[k] = vr[k] == S_IN ? p->s_in : p->s_out;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    for (k = 0; k < n; k++) {
        unsigned r = vr[k];
        if (r == R_U) {
            p->r[r] = v[k];
        } else if (r == R_UD) {
            if (!discrete_ok(p)) return fail(p, "fmi2SetReal: discrete input ud set in "
                                                 "continuous-time mode");
            p->r[r] = v[k];
        } else if (r == R_X || r == R_TEND) {
            if (!(p->mode & (M_INST | M_INIT))) return fail(p, "fmi2SetReal: x/t_end only "
                                                                "before initialization ends");
            p->r[r] = v[k];
        } else if (r == R_BIAS) {
            if (p->mode & M_CT) return fail(p, "fmi2SetReal: bias is tunable in event mode");
            p->r[r] = v[k];
        } else {
            return fail(p, "fmi2SetReal: not settable");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    if (n && !discrete_ok(p)) return fail(p, "fmi2SetInteger: discrete input set in "
                                             "continuous-time mode");
    for (k = 0; k < n; k++) {
        if (vr[k] == I_KIN) {
            p->i[I_KIN] = v[k];
        } else if (vr[k] == I_MODE_IN) {
            if (v[k] < 1 || v[k] > 3) return fail(p, "fmi2SetInteger: mode_in must be 1..3");
            p->i[I_MODE_IN] = v[k];
        } else if (vr[k] == 5) {
            /* level_in: accepted, unused (only the connection rules look at it) */
        } else {
            return fail(p, "fmi2SetInteger: not an input");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    if (n && !discrete_ok(p)) return fail(p, "fmi2SetBoolean: discrete input set in "
                                             "continuous-time mode");
    for (k = 0; k < n; k++) {
        if (vr[k] != B_IN) return fail(p, "fmi2SetBoolean: not an input");
        p->b[B_IN] = v[k] != 0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    Probe *p = (Probe *)c;
    size_t k;
    if (n && !discrete_ok(p)) return fail(p, "fmi2SetString: discrete input set in "
                                            "continuous-time mode");
    for (k = 0; k < n; k++) {
        if (vr[k] != S_IN || !v[k]) return fail(p, "fmi2SetString: not an input");
        snprintf(p->s_in, sizeof p->s_in, "%s", v[k]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
                                        const fmi2ValueReference b[], size_t nb,
                                        const fmi2Real dv[], fmi2Real df[]) {
    (void)c; (void)a; (void)na; (void)b; (void)nb; (void)dv; (void)df;
    return fmi2Error;
}

/* ---- Model Exchange ---------------------------------------------------------------- */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ((Probe *)c)->mode = M_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *ei) {
    Probe *p = (Probe *)c;
    latch(p);
    ei->newDiscreteStatesNeeded = fmi2False;
    ei->terminateSimulation = p->t >= p->r[R_TEND] - 1e-12;
    ei->nominalsOfContinuousStatesChanged = fmi2False;
    ei->valuesOfContinuousStatesChanged = fmi2False;
    ei->nextEventTimeDefined = p->t < p->r[R_TEND] - 1e-12;
    ei->nextEventTime = p->r[R_TEND];
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ((Probe *)c)->mode = M_CT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean nsp, fmi2Boolean *ev,
                                       fmi2Boolean *term) {
    (void)c; (void)nsp;
    *ev = fmi2False;
    *term = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ((Probe *)c)->t = t;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Probe *p = (Probe *)c;
    if (nx != 1) return fail(p, "fmi2SetContinuousStates: one state");
    p->r[R_X] = x[0];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Probe *p = (Probe *)c;
    if (nx != 1) return fail(p, "fmi2GetDerivatives: one state");
    dx[0] = deriv(p);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    (void)c; (void)z;
    return nz == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Probe *p = (Probe *)c;
    if (nx != 1) return fail(p, "fmi2GetContinuousStates: one state");
    x[0] = p->r[R_X];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c;
    if (nx == 1) x[0] = 1.0;
    return fmi2OK;
}

/* ---- Co-Simulation ----------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)o; (void)v;
    return n ? fail((Probe *)c, "fmi2SetRealInputDerivatives: not supported") : fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)o; (void)v;
    return n ? fail((Probe *)c, "fmi2GetRealOutputDerivatives: not supported") : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean nsp) {
    Probe *p = (Probe *)c;
    double t_end = p->r[R_TEND], t1 = t + h;
    (void)nsp;
    if (p->terminated) return fmi2Discard;
    latch(p);
    if (t1 > t_end + 1e-12 * fmax(1.0, fabs(t_end))) {
        /* the model ends at t_end: integrate exactly to it and say so */
        p->r[R_X] += (t_end - t) * deriv(p);
        p->t = t_end;
        p->terminated = 1;
        return fmi2Discard;
    }
    p->r[R_X] += h * deriv(p);
    p->t = t1;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Probe *p = (Probe *)c;
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = p->t;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    Probe *p = (Probe *)c;
    if (k != fmi2Terminated) return fmi2Discard;
    *v = p->terminated;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
