/* fmi3_functions.c - the FMI 3.0 API (Model Exchange and Co-Simulation) over the
 * version-free core (fmu_core.h), a peer of fmi2_functions.c.  Each fmi3* function passes
 * its own name to the core, so a message names the 3.0 function the importer called; the
 * 3.0 logger takes plain text.
 *
 * - value references are the core's; Float64 is its Real range, Int32 its Integer range
 *   (event counters).  A Float64 array (model.h VAR_LEN) is the scalars VAR_ELEM[..]
 *   (row-major, not necessarily consecutive), the array at its first element's reference.
 * - the continuous state vector of the ME calls is in the description's order (X_ORDER: the
 *   ContinuousStateDerivative order, arrays flattened), the core's in the model's order.
 * - ModelExchange as the core has it (UpdateDiscreteStates is its event update).
 *   CoSimulation has no event mode (hasEventMode="false"); with earlyReturnAllowed a step
 *   ends at the first state event inside it (the reset applied), lastSuccessfulTime at the
 *   event.
 * - Adjoint derivatives from casadi's reverse mode (model_vjp), directional ones forward.
 * - What this FMU does not have (clocks, structural parameters, scheduled execution, other
 *   variable types) is refused with fmi3Error and a message, never ignored.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#define CHECK_FAILED fmi3Error
#include "fmu_core.h"

#define F3(c) ((Instance *)(c))
#define ST(x) ((fmi3Status)(x))

static void emit3(const Instance *c, CoreStatus st, const char *category, const char *msg) {
    fmi3LogMessageCallback log = (fmi3LogMessageCallback)c->logger;
    if (log) log(c->env, (fmi3Status)st, category, msg);
}

static fmi3Status refuse(fmi3Instance inst, const char *fn, const char *why) {
    Instance *c = F3(inst);
    if (!c) return fmi3Error;
    core_log(c, ST_ERROR, LOG_ERROR, "%s: %s", fn, why);
    return fmi3Error;
}

/* The 3.0 instantiation: the instance name and token checked, the 3.0 logger. */
static Instance *instantiate3(fmi3String name, Interface type, fmi3String token,
                              fmi3Boolean logging_on, fmi3InstanceEnvironment env,
                              fmi3LogMessageCallback log) {
    Instance *c;
    if (!log) return NULL;
    if (!name || !name[0]) {
        log(env, fmi3Error, "logStatusError", "fmi3Instantiate: missing instance name");
        return NULL;
    }
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        char buf[512];
        snprintf(buf, sizeof buf, "fmi3Instantiate%s: instantiationToken %s does not match "
                 "this binary (%s)", type == IF_ME ? "ModelExchange" :
                 "CoSimulation", token ? token : "(null)", MODEL_GUID);
        log(env, fmi3Error, "logStatusError", buf);
        return NULL;
    }
    c = core_new_instance(name, type, logging_on);
    if (!c) return NULL;
    c->emit = emit3;
    c->logger = (void (*)(void))log;
    c->env = env;
    return c;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance inst, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    return ST(core_set_debug_logging(F3(inst), "fmi3SetDebugLogging", on, n, categories));
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token,
                                          fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging_on, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log) {
    (void)resources;
    (void)visible;
    return instantiate3(name, IF_ME, token, logging_on, env, log);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token,
                                         fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging_on, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update) {
    Instance *c;
    (void)resources;
    (void)visible;
    (void)required;
    (void)update;
    if (event_mode_used) {
        if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: "
                     "eventModeUsed requested, but this FMU declares hasEventMode=\"false\" "
                     "(state events are handled inside fmi3DoStep)");
        return NULL;
    }
    if (n_required > 0) {
        if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: no "
                     "intermediate variables are provided (canReturnEarlyAfterIntermediateUpdate"
                     "=\"false\")");
        return NULL;
    }
    c = instantiate3(name, IF_CS, token, logging_on, env, log);
    if (c) c->early_return = early_return_allowed ? 1 : 0;
    return c;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token,
                                               fmi3String resources, fmi3Boolean visible,
                                               fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock) {
    (void)name;
    (void)token;
    (void)resources;
    (void)visible;
    (void)logging_on;
    (void)clock_update;
    (void)lock;
    (void)unlock;
    if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateScheduledExecution: this "
                 "FMU has no Scheduled Execution interface (Model Exchange and Co-Simulation "
                 "only)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance inst) { core_free_instance(F3(inst)); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean tol_defined,
                                       fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stop_defined, fmi3Float64 t_stop) {
    const char *fn = "fmi3EnterInitializationMode";
    CoreStatus st = core_setup_experiment(F3(inst), fn, tol_defined, tol, t0, stop_defined,
                                          t_stop);
    if (st > ST_WARNING) return ST(st);
    return ST(core_enter_initialization(F3(inst), fn));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) {
    return ST(core_exit_initialization(F3(inst), "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance inst) {
    return ST(core_enter_event_mode(F3(inst), "fmi3EnterEventMode"));
}

fmi3Status fmi3Terminate(fmi3Instance inst) {
    return ST(core_terminate(F3(inst), "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance inst) { return ST(core_reset(F3(inst), "fmi3Reset")); }

/* ---- values ----------------------------------------------------------------------------- */
#define SCALARS(fn, nvr, nvalues) do { \
        if ((nvr) != (nvalues)) \
            return refuse(inst, fn, "nValues differs from nValueReferences (every variable " \
                          "of this FMU is a scalar)"); \
    } while (0)

/* ---- Float64: scalars and arrays over the core's references of their elements ----------- */
#define EXPAND_MAX 4096   /* elements of one call (a bound on the work, repeats included) */

/* Length of the 3.0 variable at `vr` (Float64), 0 if no such variable. */
static int length3(fmi3ValueReference vr) {
    if (vr < VR_END) return VAR_LEN[vr];
    return vr == VR_TIME;
}

/* The core's references of vr[0..nvr) element by element into out (at most EXPAND_MAX);
 * returns their number, or -1 after logging why (unknown reference, too many, nValues). */
static long expand(Instance *c, const char *fn, const fmi3ValueReference vr[], size_t nvr,
                   size_t nvalues, unsigned *out) {
    size_t i;
    long n = 0;
    int k;
    if (nvr && !vr) {
        core_log(c, ST_ERROR, LOG_ERROR, "%s: NULL valueReferences", fn);
        return -1;
    }
    for (i = 0; i < nvr; i++) {
        int len = length3(vr[i]);
        if (len == 0) {
            core_log(c, ST_ERROR, LOG_ERROR, "%s: %u is no Float64 variable of this FMU%s", fn,
                   vr[i], vr[i] < VR_END ? " (it is an element of an array: use the array's "
                   "value reference)" : "");
            return -1;
        }
        if (n + len > EXPAND_MAX) {
            core_log(c, ST_ERROR, LOG_ERROR, "%s: more than %d values in one call", fn,
                   EXPAND_MAX);
            return -1;
        }
        for (k = 0; k < len; k++)
            out[n++] = vr[i] < VR_END ? (unsigned)VAR_ELEM[VAR_OFF[vr[i]] + k] : vr[i];
    }
    if ((size_t)n != nvalues) {
        core_log(c, ST_ERROR, LOG_ERROR, "%s: nValues is %zu, the variables given hold %ld "
               "values", fn, nvalues, n);
        return -1;
    }
    return n;
}

fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nvalues) {
    Instance *c = F3(inst);
    unsigned e[EXPAND_MAX];
    long n, i, start = 0;
    if (!c) return fmi3Error;
    if ((n = expand(c, "fmi3GetFloat64", vr, nvr, nvalues, e)) < 0) return fmi3Error;
    if (n && !values) return refuse(inst, "fmi3GetFloat64", "NULL values");
    /* one core read per run between `time` references (outputs evaluated once a run) */
    for (i = 0; i <= n; i++) {
        if (i == n || e[i] == VR_TIME) {
            if (i > start) {
                CoreStatus st = core_get_real(c, "fmi3GetFloat64", e + start,
                                              (size_t)(i - start), values + start);
                if (st > ST_WARNING) return ST(st);
            }
            if (i < n) {
                if (!core_allowed(c, "fmi3GetFloat64", M_READABLE | M_INSTANTIATED,
                             M_READABLE | M_INSTANTIATED))
                    return fmi3Error;
                values[i] = c->s.time;
            }
            start = i + 1;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nvalues) {
    Instance *c = F3(inst);
    unsigned e[EXPAND_MAX];
    long n, i;
    if (!c) return fmi3Error;
    if ((n = expand(c, "fmi3SetFloat64", vr, nvr, nvalues, e)) < 0) return fmi3Error;
    for (i = 0; i < n; i++)
        if (e[i] == VR_TIME)
            return refuse(inst, "fmi3SetFloat64", "time is the independent variable: set it "
                          "with fmi3SetTime (Model Exchange)");
    return ST(core_set_real(c, "fmi3SetFloat64", e, (size_t)n, values));
}

fmi3Status fmi3GetInt32(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nvalues) {
    if (!inst) return fmi3Error;
    SCALARS("fmi3GetInt32", nvr, nvalues);
    return ST(core_get_integer(F3(inst), "fmi3GetInt32", vr, nvr, values));
}

fmi3Status fmi3SetInt32(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nvalues) {
    if (!inst) return fmi3Error;
    SCALARS("fmi3SetInt32", nvr, nvalues);
    (void)values;
    return ST(core_set_integer(F3(inst), "fmi3SetInt32", vr, nvr));
}

/* A type this FMU has no variables of: any reference is unknown. */
#define NO_TYPE(NAME, CT, CONST) \
    fmi3Status fmi3Get##NAME(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, \
                             CT values[], size_t nvalues) { \
        (void)vr; (void)values; (void)nvalues; \
        if (!inst) return fmi3Error; \
        return nvr ? refuse(inst, "fmi3Get" #NAME, "this FMU has no " #NAME " variables") \
                   : fmi3OK; \
    } \
    fmi3Status fmi3Set##NAME(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, \
                             CONST CT values[], size_t nvalues) { \
        (void)vr; (void)values; (void)nvalues; \
        if (!inst) return fmi3Error; \
        return nvr ? refuse(inst, "fmi3Set" #NAME, "this FMU has no " #NAME " variables") \
                   : fmi3OK; \
    }

NO_TYPE(Float32, fmi3Float32, const)
NO_TYPE(Int8, fmi3Int8, const)
NO_TYPE(UInt8, fmi3UInt8, const)
NO_TYPE(Int16, fmi3Int16, const)
NO_TYPE(UInt16, fmi3UInt16, const)
NO_TYPE(UInt32, fmi3UInt32, const)
NO_TYPE(Int64, fmi3Int64, const)
NO_TYPE(UInt64, fmi3UInt64, const)
NO_TYPE(Boolean, fmi3Boolean, const)
NO_TYPE(String, fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         size_t sizes[], fmi3Binary values[], size_t nvalues) {
    (void)vr; (void)sizes; (void)values; (void)nvalues;
    if (!inst) return fmi3Error;
    return nvr ? refuse(inst, "fmi3GetBinary", "this FMU has no Binary variables") : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary values[], size_t nvalues) {
    (void)vr; (void)sizes; (void)values; (void)nvalues;
    if (!inst) return fmi3Error;
    return nvr ? refuse(inst, "fmi3SetBinary", "this FMU has no Binary variables") : fmi3OK;
}

/* ---- clocks, configuration, dependencies: not provided -------------------------------- */
#define NO_CLOCKS "this FMU has no clocks"

fmi3Status fmi3GetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)vr; (void)values;
    return nvr ? refuse(inst, "fmi3GetClock", NO_CLOCKS) : (inst ? fmi3OK : fmi3Error);
}

fmi3Status fmi3SetClock(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr; (void)values;
    return nvr ? refuse(inst, "fmi3SetClock", NO_CLOCKS) : (inst ? fmi3OK : fmi3Error);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)intervals; (void)q;
    return refuse(inst, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)q;
    return refuse(inst, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                               fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    return refuse(inst, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return refuse(inst, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[]) {
    (void)vr; (void)n; (void)intervals;
    return refuse(inst, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return refuse(inst, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    return refuse(inst, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance inst, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return refuse(inst, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance inst, fmi3ValueReference clock,
                                      fmi3Float64 t) {
    (void)clock; (void)t;
    return refuse(inst, "fmi3ActivateModelPartition", "this FMU has no Scheduled Execution "
                  "interface");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance inst) {
    return refuse(inst, "fmi3EnterConfigurationMode", "this FMU has no structural "
                  "parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance inst) {
    return refuse(inst, "fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance inst) {
    return refuse(inst, "fmi3EvaluateDiscreteStates", "this FMU has no clocked partitions");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance inst, fmi3ValueReference vr,
                                               size_t *n) {
    (void)vr; (void)n;
    return refuse(inst, "fmi3GetNumberOfVariableDependencies", "not provided: the "
                  "dependencies are in modelDescription.xml (providesPerElementDependencies="
                  "\"false\")");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance inst, fmi3ValueReference dependent,
                                       size_t element_dependent[], fmi3ValueReference indep[],
                                       size_t element_indep[], fmi3DependencyKind kinds[],
                                       size_t n) {
    (void)dependent; (void)element_dependent; (void)indep; (void)element_indep; (void)kinds;
    (void)n;
    return refuse(inst, "fmi3GetVariableDependencies", "not provided: the dependencies are in "
                  "modelDescription.xml (providesPerElementDependencies=\"false\")");
}

/* ---- FMU state -------------------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance inst, fmi3FMUState *state) {
    return ST(core_get_state(F3(inst), "fmi3GetFMUState", state));
}

fmi3Status fmi3SetFMUState(fmi3Instance inst, fmi3FMUState state) {
    return ST(core_set_state(F3(inst), "fmi3SetFMUState", state,
                             "fmi3GetFMUState or fmi3DeserializeFMUState"));
}

fmi3Status fmi3FreeFMUState(fmi3Instance inst, fmi3FMUState *state) {
    return ST(core_free_state(F3(inst), "fmi3FreeFMUState", state));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance inst, fmi3FMUState state, size_t *size) {
    return ST(core_serialized_size(F3(inst), "fmi3SerializedFMUStateSize", state, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance inst, fmi3FMUState state, fmi3Byte data[],
                                 size_t size) {
    return ST(core_serialize(F3(inst), "fmi3SerializeFMUState", state, data, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance inst, const fmi3Byte data[], size_t size,
                                   fmi3FMUState *state) {
    return ST(core_deserialize(F3(inst), "fmi3DeserializeFMUState", data, size, state));
}

/* ---- derivatives ------------------------------------------------------------------------ */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance inst, const fmi3ValueReference unknowns[],
                                        size_t n_unknowns, const fmi3ValueReference knowns[],
                                        size_t n_knowns, const fmi3Float64 seed[],
                                        size_t n_seed, fmi3Float64 sensitivity[],
                                        size_t n_sensitivity) {
    Instance *c = F3(inst);
    unsigned eu[EXPAND_MAX], ek[EXPAND_MAX];
    long nu, nk;
    const char *fn = "fmi3GetDirectionalDerivative";
    if (!c) return fmi3Error;
    if ((nk = expand(c, fn, knowns, n_knowns, n_seed, ek)) < 0 ||
        (nu = expand(c, fn, unknowns, n_unknowns, n_sensitivity, eu)) < 0)
        return fmi3Error;
    return ST(core_directional(c, fn, eu, (size_t)nu, ek, (size_t)nk, seed, sensitivity));
}

/* sensitivity[j] = sum_i seed[i] * d unknown_i / d known_j: one casadi reverse sweep. */
fmi3Status fmi3GetAdjointDerivative(fmi3Instance inst, const fmi3ValueReference unknowns[],
                                    size_t n_unknowns, const fmi3ValueReference knowns[],
                                    size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
                                    fmi3Float64 sensitivity[], size_t n_sensitivity) {
    Instance *c = F3(inst);
    const char *fn = "fmi3GetAdjointDerivative";
    unsigned eu[EXPAND_MAX], ek[EXPAND_MAX];
    long nu, nk;
    CHECK(fn, M_READABLE, M_READABLE);
    if ((nu = expand(c, fn, unknowns, n_unknowns, n_seed, eu)) < 0 ||
        (nk = expand(c, fn, knowns, n_knowns, n_sensitivity, ek)) < 0)
        return fmi3Error;
    return ST(core_adjoint(c, fn, eu, (size_t)nu, ek, (size_t)nk, seed, sensitivity));
}

/* A vendor function (Annotations, cosim.sensitivity <Jacobian>): the dense Jacobian of the
 * unknowns' values in the knowns' values (arrays element by element, as in the directional
 * derivatives), jacobian[i * nKnownValues + k] = d unknown value i / d known value k; one
 * evaluation for what nKnownValues directional calls give. */
FMI3_Export fmi3Status cosimGetJacobian(fmi3Instance inst, const fmi3ValueReference unknowns[],
                                        size_t n_unknowns, size_t n_unknown_values,
                                        const fmi3ValueReference knowns[], size_t n_knowns,
                                        size_t n_known_values, fmi3Float64 jacobian[],
                                        size_t n_jacobian) {
    Instance *c = F3(inst);
    const char *fn = "cosimGetJacobian";
    unsigned eu[EXPAND_MAX], ek[EXPAND_MAX];
    long nu, nk;
    CHECK(fn, M_READABLE, M_READABLE);
    if ((nu = expand(c, fn, unknowns, n_unknowns, n_unknown_values, eu)) < 0 ||
        (nk = expand(c, fn, knowns, n_knowns, n_known_values, ek)) < 0)
        return fmi3Error;
    if (n_jacobian != (size_t)nu * (size_t)nk) {
        core_log(c, ST_ERROR, LOG_ERROR, "%s: nJacobian is %zu, the unknowns' and knowns' "
                 "values make %ld x %ld", fn, n_jacobian, nu, nk);
        return fmi3Error;
    }
    return ST(core_jacobian(c, fn, eu, (size_t)nu, ek, (size_t)nk, jacobian));
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance inst, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 order[], fmi3Float64 values[],
                                    size_t nvalues) {
    (void)vr; (void)order; (void)values; (void)nvalues;
    if (!inst) return fmi3Error;
    return nvr ? refuse(inst, "fmi3GetOutputDerivatives", "not provided "
                        "(maxOutputDerivativeOrder=\"0\")") : fmi3OK;
}

/* ---- Model Exchange --------------------------------------------------------------------- */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance inst) {
    return ST(core_enter_continuous_time_mode(F3(inst), "fmi3EnterContinuousTimeMode"));
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance inst, fmi3Boolean *update_needed,
                                    fmi3Boolean *terminate, fmi3Boolean *nominals_changed,
                                    fmi3Boolean *values_changed, fmi3Boolean *next_defined,
                                    fmi3Float64 *next_time) {
    CoreEventInfo info;
    CoreStatus st;
    Instance *c = F3(inst);
    if (!c) return fmi3Error;
    if (c->type != IF_ME)
        return refuse(inst, "fmi3UpdateDiscreteStates", "not in Event Mode: this "
                      "Co-Simulation FMU has no event mode (hasEventMode=\"false\")");
    st = core_new_discrete_states(c, "fmi3UpdateDiscreteStates", &info);
    if (st > ST_WARNING) return ST(st);
    if (update_needed) *update_needed = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (nominals_changed) *nominals_changed = fmi3False;
    if (values_changed) *values_changed = info.values_changed != 0;
    if (next_defined) *next_defined = info.next_defined != 0;
    if (next_time) *next_time = info.next_time;
    return ST(st);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance inst, fmi3Boolean no_set_prior,
                                       fmi3Boolean *enter_event, fmi3Boolean *terminate) {
    int e = 0, t = 0;
    CoreStatus st;
    (void)no_set_prior;
    if (!inst) return fmi3Error;
    if (!enter_event || !terminate)
        return refuse(inst, "fmi3CompletedIntegratorStep", "NULL argument");
    st = core_completed_integrator_step(F3(inst), "fmi3CompletedIntegratorStep", &e, &t);
    *enter_event = e != 0;
    *terminate = t != 0;
    return ST(st);
}

fmi3Status fmi3SetTime(fmi3Instance inst, fmi3Float64 t) {
    return ST(core_set_time(F3(inst), "fmi3SetTime", t));
}

/* The ME state vector in the description's order: permuted to and from the core's order.
 * A call with another length or NULL goes to the core as it is (which refuses it with a
 * message). */
typedef CoreStatus (*GetX)(Instance *, const char *, double[], size_t);

static fmi3Status get_x3(fmi3Instance inst, GetX get, const char *fn, fmi3Float64 x[],
                         size_t nx) {
    double x2[ATLEAST1(NX)];
    size_t i;
    CoreStatus st;
    if (nx != NX || !x || !inst) return ST(get(F3(inst), fn, x, nx));
    st = get(F3(inst), fn, x2, nx);
    if (st <= ST_WARNING)
        for (i = 0; i < nx; i++) x[i] = x2[X_ORDER[i]];
    return ST(st);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance inst, const fmi3Float64 x[], size_t nx) {
    const char *fn = "fmi3SetContinuousStates";
    double x2[ATLEAST1(NX)];
    size_t i;
    if (nx != NX || !x || !inst) return ST(core_set_continuous_states(F3(inst), fn, x, nx));
    for (i = 0; i < nx; i++) x2[X_ORDER[i]] = x[i];
    return ST(core_set_continuous_states(F3(inst), fn, x2, nx));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance inst, fmi3Float64 dx[], size_t nx) {
    return get_x3(inst, core_get_derivatives, "fmi3GetContinuousStateDerivatives", dx, nx);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance inst, fmi3Float64 z[], size_t nz) {
    return ST(core_get_event_indicators(F3(inst), "fmi3GetEventIndicators", z, nz));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance inst, fmi3Float64 x[], size_t nx) {
    return get_x3(inst, core_get_continuous_states, "fmi3GetContinuousStates", x, nx);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance inst, fmi3Float64 xn[], size_t nx) {
    return get_x3(inst, core_get_nominals, "fmi3GetNominalsOfContinuousStates", xn, nx);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance inst, size_t *n) {
    if (!inst) return fmi3Error;
    if (!n) return refuse(inst, "fmi3GetNumberOfEventIndicators", "NULL argument");
    *n = NZ;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance inst, size_t *n) {
    if (!inst) return fmi3Error;
    if (!n) return refuse(inst, "fmi3GetNumberOfContinuousStates", "NULL argument");
    *n = NX;
    return fmi3OK;
}

/* ---- Co-Simulation ---------------------------------------------------------------------- */
fmi3Status fmi3EnterStepMode(fmi3Instance inst) {
    return refuse(inst, "fmi3EnterStepMode", "this Co-Simulation FMU has no event mode "
                  "(hasEventMode=\"false\"): it is in Step Mode after initialisation");
}

fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean no_set_prior, fmi3Boolean *event_needed,
                      fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_time) {
    Instance *c = F3(inst);
    int early = 0;
    CoreStatus st;
    (void)no_set_prior;
    if (!c) return fmi3Error;
    if (!event_needed || !terminate || !early_return || !last_time)
        return refuse(inst, "fmi3DoStep", "NULL output argument");
    st = core_do_step(c, "fmi3DoStep", t, h, &early);
    *event_needed = fmi3False;     /* events are handled inside the step */
    *terminate = fmi3False;
    *early_return = early ? fmi3True : fmi3False;
    *last_time = c->s.time;
    if (early)
        core_log(c, ST_OK, LOG_EVENTS, "fmi3DoStep: returned early at the state event at "
               "t=%.17g", c->s.time);
    return ST(st);
}
