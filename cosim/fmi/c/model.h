/* model.h - the contract between the version-free core (fmu_core.c, under the FMI 2.0 and 3.0
 * layers) and one generated model (config.h + model.c + model_casadi.c).
 *
 * The wrapper knows nothing about a particular model: sizes and value-reference layout come
 * from config.h, start values/bounds/names from the const tables below, and the equations
 * from the model_* functions, which call the casadi-generated code with caller-owned work
 * memory (so instances never share mutable state).
 */
#ifndef COSIM_MODEL_H
#define COSIM_MODEL_H

#include "config.h"

/* C has no zero-length arrays: every table is sized at least 1. */
#define ATLEAST1(n) ((n) > 0 ? (n) : 1)

/* Real value references: [states | derivatives | inputs | outputs | parameters |
 * start parameters of the states | event indicators].  A start parameter (<state>_start) is the state's initial
 * value as a parameter, for tools that bind values to parameters and inputs only. */
#define VR_X  0
#define VR_DX (VR_X + NX)
#define VR_U  (VR_DX + NX)
#define VR_Y  (VR_U + NU)
#define VR_P  (VR_Y + NY)
#define VR_XS (VR_P + NP)
#define VR_Z  (VR_XS + NX)   /* event indicators (calculated, read-only) */
#define VR_END (VR_Z + NZ)
/* Integer value references, after the Reals (a range of their own): the event counters,
 * state events first, then time events. */
#define NE (NZ + NT)
#define VR_INT VR_END
#define VR_INT_END (VR_INT + NE)
/* the independent variable `time` (the FMI 3.0 layer declares it), after every other
 * reference. */
#define VR_TIME VR_INT_END

/* Scratch memory for one casadi call (sizes: maxima over all generated functions). */
typedef struct {
    const double *arg[ATLEAST1(WORK_ARG)];
    double *res[ATLEAST1(WORK_RES)];
    long long iw[ATLEAST1(WORK_IW)];
    double w[ATLEAST1(WORK_W)];
    double resets[ATLEAST1(NX * NE)];
#if HAS_JACOBIAN
    double jfxu[ATLEAST1(NX * (NX + NU))];   /* cosimGetJacobian's parts, column-major */
    double jgxu[ATLEAST1(NY * (NX + NU))];
    double jfp[ATLEAST1(NX * NP)];
    double jgp[ATLEAST1(NY * NP)];
#endif
} ModelWork;

extern const double X_START[ATLEAST1(NX)];
extern const double U_START[ATLEAST1(NU)];
extern const double P_START[ATLEAST1(NP)];
extern const char *const X_NAMES[ATLEAST1(NX)];
extern const char *const U_NAMES[ATLEAST1(NU)];
extern const char *const Y_NAMES[ATLEAST1(NY)];
extern const char *const P_NAMES[ATLEAST1(NP)];
extern const char *const P_UNITS[ATLEAST1(NP)];
extern const char *const EVENT_NAMES[ATLEAST1(NE)];
extern const int P_TUNABLE[ATLEAST1(NP)];
extern const int P_HAS_MIN[ATLEAST1(NP)];
extern const int P_HAS_MAX[ATLEAST1(NP)];
extern const int P_MIN_EXCLUSIVE[ATLEAST1(NP)];
extern const double P_MIN[ATLEAST1(NP)];
extern const double P_MAX[ATLEAST1(NP)];
extern const int X_HAS_LIMITS[ATLEAST1(NX)];  /* a start outside [X_LOWER, X_UPPER] is refused */
extern const double X_LOWER[ATLEAST1(NX)];
extern const double X_UPPER[ATLEAST1(NX)];
extern const char *const X_UNITS[ATLEAST1(NX)];
extern const int Z_DIRECTION[ATLEAST1(NZ)];   /* +1: - to + only, -1: + to - only, 0: both */
extern const int T_PARAM[ATLEAST1(NT)];       /* parameter index holding each time event's time */
/* The variables of the model description over the Real references (one per reference where
 * the description has scalars only; an array groups several): VAR_LEN[vr] is 1 for a scalar,
 * n for the first element of an array of n, 0 for a further element.  The elements of the
 * variable at vr are the references VAR_ELEM[VAR_OFF[vr] + k], k < VAR_LEN[vr] (not
 * necessarily consecutive: trlm's FMI 3.0 q is th1, th2, th3 at 0, 2, 4).  X_ORDER[i]: the
 * model's index of continuous state i in the description's state order. */
extern const int VAR_LEN[ATLEAST1(VR_END)];
extern const int VAR_OFF[ATLEAST1(VR_END)];
extern const int VAR_ELEM[ATLEAST1(VR_END)];
extern const int X_ORDER[ATLEAST1(NX)];

/* Each returns 0 on success, nonzero if casadi reported a failure. */
int model_f(const double *x, const double *u, const double *p, double *xdot, ModelWork *w);
int model_g(const double *x, const double *u, const double *p, double *y, ModelWork *w);
int model_z(const double *x, const double *u, const double *p, double *z, ModelWork *w);
/* Post-event state for event k (k < NZ: state event k, else time event k - NZ). */
int model_reset(int k, const double *x, const double *u, const double *p, double *xnew,
                ModelWork *w);
/* Forward directional derivative: (dxdot, dy) = J(x, u, p) * (dx, du, dp). */
int model_jvp(const double *x, const double *u, const double *p, const double *dx,
              const double *du, const double *dp, double *dxdot, double *dy, ModelWork *w);
/* Reverse (adjoint) derivative: (bx, bu) = J(x, u, p)^T * (wdx, wy). */
int model_vjp(const double *x, const double *u, const double *p, const double *wdx,
              const double *wy, double *bx, double *bu, ModelWork *w);
#if HAS_JACOBIAN
/* A dense Jacobian, column-major: part JAC_F_XU d xdot/d(x, u), JAC_G_XU d y/d(x, u),
 * JAC_F_P d xdot/dp, JAC_G_P d y/dp. */
enum { JAC_F_XU, JAC_G_XU, JAC_F_P, JAC_G_P };
int model_jacobian(int part, const double *x, const double *u, const double *p, double *out,
                   ModelWork *w);
#endif

#endif
