/* decay1: the FMI 1.0 co-simulation twin of decay.c (the trivial FMU of the benchmarks),
 * hand-written: x' = -a x + u, one explicit Euler step per fmiDoStep, output y = x, input
 * u, parameter a, x0. The same arithmetic as decay.c, so both give the same bits; the
 * master's cost per FMI 1.0 step is measured against the 2.0 one on it. */
#define FMI1_ID decay1
#include <stdlib.h>
#include <string.h>

#include "fmi1_types.h"

#define GUID "{3b8f0d2e-decay-1001}"
enum { V_Y = 0, V_U = 1, V_A = 2, V_X0 = 3, NV = 4 };
typedef enum { fmiDoStepStatus, fmiPendingStatus, fmiLastSuccessfulTime } fmiStatusKind;

typedef struct {
    double t, x, v[NV];
    int started;
} Decay;

static void defaults(Decay *d) {
    memset(d, 0, sizeof *d);
    d->v[V_A] = 1.0;
    d->v[V_X0] = 1.0;
}

EXPORT const char *FN(fmiGetTypesPlatform)(void) { return "standard32"; }
EXPORT const char *FN(fmiGetVersion)(void) { return "1.0"; }
EXPORT fmiStatus FN(fmiSetDebugLogging)(fmiComponent c, fmiBoolean on) {
    (void)c; (void)on;
    return fmiOK;
}
EXPORT fmiComponent FN(fmiInstantiateSlave)(fmiString name, fmiString guid, fmiString location,
                                            fmiString mime, fmiReal timeout, fmiBoolean visible,
                                            fmiBoolean interactive, fmiCallbackFunctions cb,
                                            fmiBoolean logging) {
    Decay *d;
    (void)name; (void)location; (void)mime; (void)timeout; (void)visible; (void)interactive;
    (void)cb; (void)logging;
    if (!guid || strcmp(guid, GUID) != 0) return NULL;
    d = (Decay *)malloc(sizeof *d);
    if (d) defaults(d);
    return d;
}
EXPORT void FN(fmiFreeSlaveInstance)(fmiComponent c) { free(c); }
EXPORT fmiStatus FN(fmiInitializeSlave)(fmiComponent c, fmiReal t0, fmiBoolean sd, fmiReal ts) {
    Decay *d = (Decay *)c;
    (void)sd; (void)ts;
    d->t = t0;
    d->x = d->v[V_X0];
    d->v[V_Y] = d->x;
    d->started = 1;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiTerminateSlave)(fmiComponent c) { (void)c; return fmiOK; }
EXPORT fmiStatus FN(fmiResetSlave)(fmiComponent c) {
    defaults((Decay *)c);
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetReal)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                fmiReal v[]) {
    Decay *d = (Decay *)c;
    size_t k;
    for (k = 0; k < n; k++) {
        if (vr[k] >= NV) return fmiError;
        v[k] = d->v[vr[k]];
    }
    return fmiOK;
}
EXPORT fmiStatus FN(fmiSetReal)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                const fmiReal v[]) {
    Decay *d = (Decay *)c;
    size_t k;
    for (k = 0; k < n; k++) {
        if (vr[k] == V_Y || vr[k] >= NV || (vr[k] == V_X0 && d->started)) return fmiError;
        d->v[vr[k]] = v[k];
    }
    return fmiOK;
}
EXPORT fmiStatus FN(fmiDoStep)(fmiComponent c, fmiReal t, fmiReal h, fmiBoolean nsp) {
    Decay *d = (Decay *)c;
    (void)nsp;
    if (h < 0) return fmiError;
    d->x += h * (-d->v[V_A] * d->x + d->v[V_U]);
    d->v[V_Y] = d->x;
    d->t = t + h;
    return fmiOK;
}

/* the rest of the API: not supported (an error, never a crash) */
EXPORT fmiStatus FN(fmiGetInteger)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   fmiInteger v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
EXPORT fmiStatus FN(fmiGetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   fmiBoolean v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
EXPORT fmiStatus FN(fmiGetString)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                  fmiString v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
EXPORT fmiStatus FN(fmiSetInteger)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   const fmiInteger v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
EXPORT fmiStatus FN(fmiSetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   const fmiBoolean v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
EXPORT fmiStatus FN(fmiSetString)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                  const fmiString v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
EXPORT fmiStatus FN(fmiSetRealInputDerivatives)(fmiComponent c, const fmiValueReference vr[],
                                                size_t n, const fmiInteger o[], const fmiReal v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmiError;
}
EXPORT fmiStatus FN(fmiGetRealOutputDerivatives)(fmiComponent c, const fmiValueReference vr[],
                                                 size_t n, const fmiInteger o[], fmiReal v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmiError;
}
EXPORT fmiStatus FN(fmiCancelStep)(fmiComponent c) { (void)c; return fmiError; }
EXPORT fmiStatus FN(fmiGetStatus)(fmiComponent c, fmiStatusKind k, fmiStatus *v) {
    (void)c; (void)k; (void)v; return fmiDiscard;
}
EXPORT fmiStatus FN(fmiGetRealStatus)(fmiComponent c, fmiStatusKind k, fmiReal *v) {
    Decay *d = (Decay *)c;
    if (k != fmiLastSuccessfulTime) return fmiDiscard;
    *v = d->t;
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetIntegerStatus)(fmiComponent c, fmiStatusKind k, fmiInteger *v) {
    (void)c; (void)k; (void)v; return fmiDiscard;
}
EXPORT fmiStatus FN(fmiGetBooleanStatus)(fmiComponent c, fmiStatusKind k, fmiBoolean *v) {
    (void)c; (void)k; (void)v; return fmiDiscard;
}
EXPORT fmiStatus FN(fmiGetStringStatus)(fmiComponent c, fmiStatusKind k, fmiString *v) {
    (void)c; (void)k; (void)v; return fmiDiscard;
}
