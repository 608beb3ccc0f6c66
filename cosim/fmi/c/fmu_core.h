/* fmu_core.h - the version-free core of every FMU cosim.fmi generates: the instance, its
 * modes, the checks, the integrator, events and FMU states.  It includes no FMI header.
 *
 * Two peer layers sit on it and are the only exported API: fmi2_functions.c (FMI 2.0) and
 * fmi3_functions.c (FMI 3.0); an FMU compiles the core with one of them.  A layer passes
 * the name of the function the importer called (`fn`) into every core call, so messages
 * name that version's function; it turns the core's status (numbered as fmi2Status and
 * fmi3Status both are) into its own, and delivers messages through its own logger.
 *
 * Every core call checks its instance, its arguments and the mode: a wrong call returns
 * ST_ERROR after logging why and changes nothing; a numerical failure also puts the
 * instance into M_ERROR.
 */
#ifndef COSIM_FMU_CORE_H
#define COSIM_FMU_CORE_H

#include <stddef.h>
#include "model.h"

/* the values of fmi2Status and fmi3Status alike */
typedef enum { ST_OK = 0, ST_WARNING = 1, ST_DISCARD = 2, ST_ERROR = 3 } CoreStatus;
/* the interface an instance was made for (the values of fmi2Type) */
typedef enum { IF_ME = 0, IF_CS = 1 } Interface;
typedef unsigned int ValueRef;   /* fmi2ValueReference and fmi3ValueReference */

enum {
    M_INSTANTIATED = 1 << 0,
    M_INIT = 1 << 1,
    M_EVENT = 1 << 2,
    M_CT = 1 << 3,
    M_STEP_COMPLETE = 1 << 4,
    M_STEP_FAILED = 1 << 5,
    M_TERMINATED = 1 << 6,
    M_ERROR = 1 << 7
};
#define M_ANY (M_INSTANTIATED | M_INIT | M_EVENT | M_CT | M_STEP_COMPLETE | M_STEP_FAILED | \
               M_TERMINATED | M_ERROR)
#define M_READABLE (M_INIT | M_EVENT | M_CT | M_STEP_COMPLETE | M_STEP_FAILED | M_TERMINATED | \
                    M_ERROR)

enum { LOG_EVENTS = 1, LOG_WARNING = 2, LOG_ERROR = 4, LOG_CALLS = 8 };

/* Everything an FMU state (get/set, serialisation) stores. Plain data: memcpy-able. */
typedef struct {
    double time;
    double x[ATLEAST1(NX)];
    double u[ATLEAST1(NU)];
    double p[ATLEAST1(NP)];
    double x_start[ATLEAST1(NX)];  /* the start parameters of the states */
    int count[ATLEAST1(NE)];
    int t_fired[ATLEAST1(NT)];
    double z_prev[ATLEAST1(NZ)];   /* CS: indicators at the last accepted point; ME: signs */
    double y_held[ATLEAST1(NY)];   /* sampled CS: outputs held since the last sample */
    double rtol;                   /* CS integrator relative tolerance (atol = rtol / 100) */
    double sample_origin;          /* sampled CS: t_k = sample_origin + k * Ts */
    long long sample_k;
    int mode;                      /* the instance's mode when the state was taken */
} Snapshot;

struct Instance;
/* A layer's delivery of one formatted message to its importer's logger. */
typedef void (*CoreEmit)(const struct Instance *c, CoreStatus st, const char *category,
                         const char *msg);

typedef struct Instance {
    Snapshot s;
    int mode;
    Interface type;
    char *name;
    CoreEmit emit;                 /* set by the layer that made the instance */
    void (*logger)(void);          /* the importer's logger, as the layer stores it */
    void *env;                     /* the importer's environment pointer */
    int early_return;              /* CS: return from a step at a state event inside it */
    unsigned log_mask;
    ModelWork work;
    double y[ATLEAST1(NY)];
    double xdot[ATLEAST1(NX)];
    double z[ATLEAST1(NZ)];
    /* integrator scratch */
    double k[7][ATLEAST1(NX)];
    double xs[ATLEAST1(NX)], x5[ATLEAST1(NX)], xe[ATLEAST1(NX)], err[ATLEAST1(NX)];
    double ztmp[ATLEAST1(NZ)];
    /* FMU states this instance made (see core_set_state) */
    void **states;
    size_t n_states, cap_states;
} Instance;

/* What ME's event update reports (fmi2EventInfo, fmi3UpdateDiscreteStates' outputs). */
typedef struct {
    int values_changed;
    int next_defined;
    double next_time;
} CoreEventInfo;

/* ---- checks and messages (for the layers too) ----------------------------------------- */
extern const char *const CORE_LOG_NAMES[4];
void core_log(const Instance *c, CoreStatus st, unsigned cat, const char *fmt, ...);
int core_allowed(const Instance *c, const char *fn, int me_modes, int cs_modes);
#define ERR(c, ...) (core_log((c), ST_ERROR, LOG_ERROR, __VA_ARGS__), ST_ERROR)
#ifndef CHECK_FAILED
#define CHECK_FAILED ST_ERROR   /* what CHECK returns (a layer defines its own status first) */
#endif
#define CHECK(fn, me, cs) do { if (!core_allowed(c, fn, me, cs)) return CHECK_FAILED; } while (0)
#define NONNULL(ptr, n, fn) do { if ((n) > 0 && !(ptr)) return ERR(c, "%s: NULL " #ptr, fn); } \
    while (0)

/* ---- life cycle ------------------------------------------------------------------------ */
/* A fresh instance in M_INSTANTIATED, NULL if out of memory (the layer sets emit, logger). */
Instance *core_new_instance(const char *name, Interface type, int logging_on);
void core_free_instance(Instance *c);
CoreStatus core_set_debug_logging(Instance *c, const char *fn, int on, size_t n,
                                  const char *const categories[]);
CoreStatus core_setup_experiment(Instance *c, const char *fn, int tol_defined, double tol,
                                 double t0, int stop_defined, double t_stop);
CoreStatus core_enter_initialization(Instance *c, const char *fn);
CoreStatus core_exit_initialization(Instance *c, const char *fn);
CoreStatus core_terminate(Instance *c, const char *fn);
CoreStatus core_reset(Instance *c, const char *fn);

/* ---- values (the Real references of model.h; Integers: the event counters) -------------- */
CoreStatus core_get_real(Instance *c, const char *fn, const ValueRef vr[], size_t n,
                         double value[]);
CoreStatus core_set_real(Instance *c, const char *fn, const ValueRef vr[], size_t n,
                         const double value[]);
CoreStatus core_get_integer(Instance *c, const char *fn, const ValueRef vr[], size_t n,
                            int value[]);
CoreStatus core_set_integer(Instance *c, const char *fn, const ValueRef vr[], size_t n);
/* a type this FMU has no variables of: any reference is refused */
CoreStatus core_no_variables(Instance *c, const char *fn, const char *type, size_t n);

/* ---- FMU state; `made_by`: the layer's names of the calls that make a state ------------ */
CoreStatus core_get_state(Instance *c, const char *fn, void **state);
CoreStatus core_set_state(Instance *c, const char *fn, void *state, const char *made_by);
CoreStatus core_free_state(Instance *c, const char *fn, void **state);
CoreStatus core_serialized_size(Instance *c, const char *fn, void *state, size_t *size);
CoreStatus core_serialize(Instance *c, const char *fn, void *state, unsigned char data[],
                          size_t size);
CoreStatus core_deserialize(Instance *c, const char *fn, const unsigned char data[],
                            size_t size, void **state);

/* ---- derivatives ----------------------------------------------------------------------- */
CoreStatus core_directional(Instance *c, const char *fn, const ValueRef unknown[],
                            size_t n_unknown, const ValueRef known[], size_t n_known,
                            const double dknown[], double dunknown[]);
/* jac[i * n_known + k] = d unknown_i / d known_k (row-major), every column from one casadi
 * Jacobian evaluation: the vendor function cosimGetJacobian (HAS_JACOBIAN; else an error) */
CoreStatus core_jacobian(Instance *c, const char *fn, const ValueRef unknown[],
                         size_t n_unknown, const ValueRef known[], size_t n_known,
                         double jac[]);
CoreStatus core_adjoint(Instance *c, const char *fn, const ValueRef unknown[],
                        size_t n_unknown, const ValueRef known[], size_t n_known,
                        const double seed[], double sensitivity[]);

/* ---- Model Exchange -------------------------------------------------------------------- */
CoreStatus core_enter_event_mode(Instance *c, const char *fn);
CoreStatus core_new_discrete_states(Instance *c, const char *fn, CoreEventInfo *info);
CoreStatus core_enter_continuous_time_mode(Instance *c, const char *fn);
CoreStatus core_completed_integrator_step(Instance *c, const char *fn, int *enter_event,
                                          int *terminate);
CoreStatus core_set_time(Instance *c, const char *fn, double t);
CoreStatus core_set_continuous_states(Instance *c, const char *fn, const double x[],
                                      size_t nx);
CoreStatus core_get_derivatives(Instance *c, const char *fn, double dx[], size_t nx);
CoreStatus core_get_event_indicators(Instance *c, const char *fn, double z[], size_t nz);
CoreStatus core_get_continuous_states(Instance *c, const char *fn, double x[], size_t nx);
CoreStatus core_get_nominals(Instance *c, const char *fn, double xn[], size_t nx);

/* ---- Co-Simulation: one communication step; *early = 1 if it ended at a state event
 * inside it (c->early_return) ------------------------------------------------------------- */
CoreStatus core_do_step(Instance *c, const char *fn, double t, double h, int *early);

#endif
