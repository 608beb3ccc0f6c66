/* osc1_cs: a hand-written FMI 1.0 Co-Simulation FMU (model in osc1_model.h). Each
 * fmiDoStep integrates the model with SUBSTEPS classical Runge-Kutta steps, the input
 * held, then counts a sign change of x. Supports fmiResetSlave. */
#define OSC1_ID osc1_cs
#include "osc1_model.h"

#define GUID "{osc1-cs-fmi1-0001}"
#define SUBSTEPS 10

typedef enum { fmiDoStepStatus, fmiPendingStatus, fmiLastSuccessfulTime } fmiStatusKind;

EXPORT const char *FN(fmiGetTypesPlatform)(void) { return "standard32"; }

EXPORT fmiComponent FN(fmiInstantiateSlave)(fmiString name, fmiString guid, fmiString location,
                                            fmiString mime, fmiReal timeout, fmiBoolean visible,
                                            fmiBoolean interactive, fmiCallbackFunctions cb,
                                            fmiBoolean logging) {
    (void)location; (void)mime; (void)timeout; (void)visible; (void)interactive; (void)logging;
    if (!guid || strcmp(guid, GUID) != 0) return NULL;
    return osc_new(name, &cb);
}
EXPORT void FN(fmiFreeSlaveInstance)(fmiComponent c) { free(c); }
EXPORT fmiStatus FN(fmiInitializeSlave)(fmiComponent c, fmiReal t0, fmiBoolean stopDefined,
                                        fmiReal tStop) {
    Osc *m = (Osc *)c;
    (void)stopDefined; (void)tStop;
    if (!m) return fmiError;
    if (m->initialized) return osc_error(m, "fmiInitializeSlave called twice");
    m->initialized = 1;
    m->t = t0;
    m->positive = osc_side(m);
    osc_eval(m);
    return fmiOK;
}
EXPORT fmiStatus FN(fmiTerminateSlave)(fmiComponent c) { return c ? fmiOK : fmiError; }
EXPORT fmiStatus FN(fmiResetSlave)(fmiComponent c) {
    Osc *m = (Osc *)c;
    if (!m) return fmiError;
    osc_defaults(m);
    return fmiOK;
}
EXPORT fmiStatus FN(fmiSetRealInputDerivatives)(fmiComponent c, const fmiValueReference vr[],
                                                size_t n, const fmiInteger order[],
                                                const fmiReal v[]) {
    (void)vr; (void)order; (void)v;
    return n ? osc_error((Osc *)c, "input derivatives are not supported") : fmiOK;
}
EXPORT fmiStatus FN(fmiGetRealOutputDerivatives)(fmiComponent c, const fmiValueReference vr[],
                                                 size_t n, const fmiInteger order[],
                                                 fmiReal v[]) {
    (void)vr; (void)order; (void)v;
    return n ? osc_error((Osc *)c, "output derivatives are not supported") : fmiOK;
}
EXPORT fmiStatus FN(fmiCancelStep)(fmiComponent c) { (void)c; return fmiError; }

static void deriv(const Osc *m, double x, double v, double *dx, double *dv) {
    *dx = v;
    *dv = -m->r[R_K] * x - m->r[R_D] * v + m->r[R_U];
}

EXPORT fmiStatus FN(fmiDoStep)(fmiComponent c, fmiReal t, fmiReal h, fmiBoolean newStep) {
    Osc *m = (Osc *)c;
    double x, v, dt, k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
    int i;
    (void)newStep;
    if (!m || !m->initialized) return fmiError;
    if (!(h > 0) || fabs(t - m->t) > 1e-9 * (1 + fabs(t)))
        return osc_error(m, "fmiDoStep: bad communication point or step");
    x = m->r[R_X], v = m->r[R_V], dt = h / SUBSTEPS;
    for (i = 0; i < SUBSTEPS; i++) {
        deriv(m, x, v, &k1x, &k1v);
        deriv(m, x + 0.5 * dt * k1x, v + 0.5 * dt * k1v, &k2x, &k2v);
        deriv(m, x + 0.5 * dt * k2x, v + 0.5 * dt * k2v, &k3x, &k3v);
        deriv(m, x + dt * k3x, v + dt * k3v, &k4x, &k4v);
        x += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
        v += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
    m->r[R_X] = x, m->r[R_V] = v;
    m->t = t + h;
    osc_update_side(m);
    osc_eval(m);
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetStatus)(fmiComponent c, fmiStatusKind k, fmiStatus *v) {
    (void)c; (void)k;
    *v = fmiOK;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetRealStatus)(fmiComponent c, fmiStatusKind k, fmiReal *v) {
    Osc *m = (Osc *)c;
    if (k != fmiLastSuccessfulTime) return fmiDiscard;
    *v = m->t;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetIntegerStatus)(fmiComponent c, fmiStatusKind k, fmiInteger *v) {
    (void)c; (void)k; (void)v;
    return fmiDiscard;
}
EXPORT fmiStatus FN(fmiGetBooleanStatus)(fmiComponent c, fmiStatusKind k, fmiBoolean *v) {
    (void)c; (void)k; (void)v;
    return fmiDiscard;
}
EXPORT fmiStatus FN(fmiGetStringStatus)(fmiComponent c, fmiStatusKind k, fmiString *v) {
    (void)c; (void)k; (void)v;
    return fmiDiscard;
}
