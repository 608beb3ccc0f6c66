/* osc1: the model of the hand-written FMI 1.0 test FMUs osc1_me.c and osc1_cs.c.
 *
 *   x' = v,  v' = -k x - d v + u                       (a damped oscillator, input u)
 *   outputs y = x (no direct feedthrough), yu = x + g u (direct feedthrough of u),
 *   crossings (Integer): sign changes of x so far, positive (Boolean): x > 0.
 *
 * FMI 1.0 names every function <modelIdentifier>_fmiXxx; OSC1_ID is the identifier
 * (fmi1_types.h: FN(name) is the prefixed name).
 */
#define FMI1_ID OSC1_ID
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi1_types.h"

/* Real value references */
enum { R_X, R_V, R_DX, R_DV, R_K, R_D, R_G, R_U, R_Y, R_YU, NR };

typedef struct {
    double r[NR];
    int crossings;
    char positive;
    double t;
    int initialized;
    fmiCallbackFunctions cb;
    char name[64];
} Osc;

static void osc_defaults(Osc *m) {
    memset(m->r, 0, sizeof m->r);
    m->r[R_X] = 1.0;
    m->r[R_K] = 4.0;
    m->r[R_D] = 0.4;
    m->r[R_G] = 2.0;
    m->crossings = 0;
    m->positive = 1;
    m->t = 0.0;
    m->initialized = 0;
}

static void osc_eval(Osc *m) {
    double *r = m->r;
    r[R_DX] = r[R_V];
    r[R_DV] = -r[R_K] * r[R_X] - r[R_D] * r[R_V] + r[R_U];
    r[R_Y] = r[R_X];
    r[R_YU] = r[R_X] + r[R_G] * r[R_U];
}

/* the side of zero x is on; at a crossing (|x| tiny) the direction of travel decides */
static char osc_side(const Osc *m) {
    double x = m->r[R_X];
    return fabs(x) > 1e-9 ? x > 0 : m->r[R_V] > 0;
}

static void osc_update_side(Osc *m) {
    char s = osc_side(m);
    if (s != m->positive) m->crossings++;
    m->positive = s;
}

static Osc *osc_new(fmiString name, const fmiCallbackFunctions *cb) {
    Osc *m = (Osc *)calloc(1, sizeof *m);
    if (!m) return NULL;
    osc_defaults(m);
    if (cb) m->cb = *cb;
    strncpy(m->name, name ? name : "osc1", sizeof m->name - 1);
    return m;
}

static fmiStatus osc_error(Osc *m, const char *msg) {
    if (m->cb.logger) m->cb.logger(m, m->name, fmiError, "error", msg);
    return fmiError;
}

/* writable: parameters and states before initialisation, the input always */
static int osc_settable(const Osc *m, fmiValueReference vr) {
    if (vr == R_U) return 1;
    if (m->initialized) return 0;
    return vr == R_X || vr == R_V || vr == R_K || vr == R_D || vr == R_G;
}

EXPORT const char *FN(fmiGetVersion)(void) { return "1.0"; }
EXPORT fmiStatus FN(fmiSetDebugLogging)(fmiComponent c, fmiBoolean on) {
    (void)c; (void)on;
    return fmiOK;
}

EXPORT fmiStatus FN(fmiGetReal)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                fmiReal v[]) {
    Osc *m = (Osc *)c;
    size_t i;
    if (!m) return fmiError;
    osc_eval(m);
    for (i = 0; i < n; i++) {
        if (vr[i] >= NR) return osc_error(m, "fmiGetReal: unknown value reference");
        v[i] = m->r[vr[i]];
    }
    return fmiOK;
}
EXPORT fmiStatus FN(fmiSetReal)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                const fmiReal v[]) {
    Osc *m = (Osc *)c;
    size_t i;
    if (!m) return fmiError;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NR || !osc_settable(m, vr[i]))
            return osc_error(m, "fmiSetReal: not settable now");
        m->r[vr[i]] = v[i];
    }
    return fmiOK;
}
EXPORT fmiStatus FN(fmiGetInteger)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   fmiInteger v[]) {
    Osc *m = (Osc *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0) return osc_error(m, "fmiGetInteger: unknown value reference");
        v[i] = m->crossings;
    }
    return fmiOK;
}
EXPORT fmiStatus FN(fmiSetInteger)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   const fmiInteger v[]) {
    (void)vr; (void)v;
    return n ? osc_error((Osc *)c, "fmiSetInteger: nothing settable") : fmiOK;
}
EXPORT fmiStatus FN(fmiGetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   fmiBoolean v[]) {
    Osc *m = (Osc *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0) return osc_error(m, "fmiGetBoolean: unknown value reference");
        v[i] = m->positive;
    }
    return fmiOK;
}
EXPORT fmiStatus FN(fmiSetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                   const fmiBoolean v[]) {
    (void)vr; (void)v;
    return n ? osc_error((Osc *)c, "fmiSetBoolean: nothing settable") : fmiOK;
}
EXPORT fmiStatus FN(fmiGetString)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                  fmiString v[]) {
    (void)vr; (void)v;
    return n ? osc_error((Osc *)c, "fmiGetString: no String variables") : fmiOK;
}
EXPORT fmiStatus FN(fmiSetString)(fmiComponent c, const fmiValueReference vr[], size_t n,
                                  const fmiString v[]) {
    (void)vr; (void)v;
    return n ? osc_error((Osc *)c, "fmiSetString: no String variables") : fmiOK;
}
