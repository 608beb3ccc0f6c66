/* modelica_names: a co-simulation block whose variables carry the names that Modelica and
 * 20-sim exports write (taken from libcosim's demo case FMUs CraneController and
 * KnuckleBoomCrane, and from the Modelica Standard Library's MultiBody frames): dotted names,
 * array elements, der(...) and a quoted name with a space. The equations are trivial so that
 * a test knows every value: p_Crane.e[i] = Spring_Joint.k * p_Crane.f[i];
 * body.frame_a.r_0[1] integrates 'my input' (exactly, for an input held over the step);
 * der(body.frame_a.r_0[1]) = 'my input'; HydraulicCylinder1.AChamber.p.e = Spring_Joint.k.
 * tests/test_scenario_names.py wires two of them.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{7b2d3e21-modelica-names-0001}"
enum { V_E1 = 0, V_F1 = 3, V_K = 6, V_U = 7, V_R = 8, V_DR = 9, V_P = 10, NV = 11 };

typedef struct {
    double t, v[NV];
} Gain;

static void defaults(Gain *d) {
    memset(d, 0, sizeof *d);
    d->v[V_K] = 2.0;
}

static void output(Gain *d) {
    int i;
    for (i = 0; i < 3; i++) d->v[V_E1 + i] = d->v[V_K] * d->v[V_F1 + i];
    d->v[V_DR] = d->v[V_U];
    d->v[V_P] = d->v[V_K];
}

static int settable(fmi2ValueReference vr) {
    return (vr >= V_F1 && vr < V_F1 + 3) || vr == V_K || vr == V_U || vr == V_R;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean lo) {
    Gain *d;
    (void)name; (void)res; (void)cb; (void)vis; (void)lo;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) return NULL;
    d = (Gain *)malloc(sizeof *d);
    if (d) defaults(d);
    return d;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real ts) {
    (void)td; (void)tol; (void)sd; (void)ts;
    ((Gain *)c)->t = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    output((Gain *)c);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    defaults((Gain *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Gain *d = (Gain *)c;
    size_t k;
    for (k = 0; k < n; k++) {
        if (vr[k] >= NV) return fmi2Error;
        v[k] = d->v[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Gain *d = (Gain *)c;
    size_t k;
    for (k = 0; k < n; k++) {
        if (vr[k] >= NV || !settable(vr[k])) return fmi2Error;
        d->v[vr[k]] = v[k];
    }
    output(d);          /* direct feedthrough: y follows u at once */
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean nsp) {
    Gain *d = (Gain *)c;
    (void)nsp;
    if (h < 0) return fmi2Error;
    d->v[V_R] += h * d->v[V_U];
    output(d);
    d->t = t + h;
    return fmi2OK;
}

/* the rest of the API: not supported (an error, never a crash) */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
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
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Gain *d = (Gain *)c;
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = d->t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k;
    *v = fmi2False;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
