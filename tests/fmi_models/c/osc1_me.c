/* osc1_me: a hand-written FMI 1.0 Model Exchange FMU (model in osc1_model.h).
 * One event indicator, z = x: at each crossing fmiEventUpdate counts it. */
#define OSC1_ID osc1_me
#include "osc1_model.h"

#define GUID "{osc1-me-fmi1-0001}"

typedef struct {
    fmiBoolean iterationConverged, stateValueReferencesChanged, stateValuesChanged;
    fmiBoolean terminateSimulation, upcomingTimeEvent;
    fmiReal nextEventTime;
} fmiEventInfo;

EXPORT const char *FN(fmiGetModelTypesPlatform)(void) { return "standard32"; }

EXPORT fmiComponent FN(fmiInstantiateModel)(fmiString name, fmiString guid,
                                            fmiCallbackFunctions cb, fmiBoolean logging) {
    (void)logging;
    if (!guid || strcmp(guid, GUID) != 0) return NULL;
    return osc_new(name, &cb);
}
EXPORT void FN(fmiFreeModelInstance)(fmiComponent c) { free(c); }

EXPORT fmiStatus FN(fmiSetTime)(fmiComponent c, fmiReal t) {
    if (!c) return fmiError;
    ((Osc *)c)->t = t;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiSetContinuousStates)(fmiComponent c, const fmiReal x[], size_t nx) {
    Osc *m = (Osc *)c;
    if (!m || nx != 2) return fmiError;
    m->r[R_X] = x[0];
    m->r[R_V] = x[1];
    return fmiOK;
}
EXPORT fmiStatus FN(fmiCompletedIntegratorStep)(fmiComponent c, fmiBoolean *callEventUpdate) {
    if (!c || !callEventUpdate) return fmiError;
    *callEventUpdate = 0;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiInitialize)(fmiComponent c, fmiBoolean tolControlled, fmiReal relTol,
                                   fmiEventInfo *ei) {
    Osc *m = (Osc *)c;
    (void)tolControlled; (void)relTol;
    if (!m || !ei) return fmiError;
    if (m->initialized) return osc_error(m, "fmiInitialize called twice");
    m->initialized = 1;
    m->positive = osc_side(m);
    osc_eval(m);
    memset(ei, 0, sizeof *ei);
    ei->iterationConverged = 1;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetDerivatives)(fmiComponent c, fmiReal dx[], size_t nx) {
    Osc *m = (Osc *)c;
    if (!m || nx != 2) return fmiError;
    if (!m->initialized) return osc_error(m, "fmiGetDerivatives before fmiInitialize");
    osc_eval(m);
    dx[0] = m->r[R_DX];
    dx[1] = m->r[R_DV];
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetEventIndicators)(fmiComponent c, fmiReal z[], size_t nz) {
    Osc *m = (Osc *)c;
    if (!m || nz != 1) return fmiError;
    z[0] = m->r[R_X];
    return fmiOK;
}
EXPORT fmiStatus FN(fmiEventUpdate)(fmiComponent c, fmiBoolean intermediate, fmiEventInfo *ei) {
    Osc *m = (Osc *)c;
    (void)intermediate;
    if (!m || !ei) return fmiError;
    if (!m->initialized) return osc_error(m, "fmiEventUpdate before fmiInitialize");
    osc_update_side(m);
    memset(ei, 0, sizeof *ei);
    ei->iterationConverged = 1;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetContinuousStates)(fmiComponent c, fmiReal x[], size_t nx) {
    Osc *m = (Osc *)c;
    if (!m || nx != 2) return fmiError;
    x[0] = m->r[R_X];
    x[1] = m->r[R_V];
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetNominalContinuousStates)(fmiComponent c, fmiReal x[], size_t nx) {
    if (!c || nx != 2) return fmiError;
    x[0] = x[1] = 1.0;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetStateValueReferences)(fmiComponent c, fmiValueReference vr[], size_t nx) {
    if (!c || nx != 2) return fmiError;
    vr[0] = R_X;
    vr[1] = R_V;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiTerminate)(fmiComponent c) { return c ? fmiOK : fmiError; }
