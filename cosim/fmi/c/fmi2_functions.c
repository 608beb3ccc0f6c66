/* fmi2_functions.c - the FMI 2.0 API (Model Exchange and Co-Simulation) over the version-free
 * core (fmu_core.h).  Each fmi2* function passes its own name to the core, so a message
 * names the function the importer called; messages go to the 2.0 logger with every '%'
 * doubled (its message is itself a format string).  What only FMI 2.0 has (the status
 * queries, input/output derivatives, cancelling a step) is answered here.
 */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#define CHECK_FAILED fmi2Error
#include "fmu_core.h"

#define C2(comp) ((Instance *)(comp))
#define ST2(x) ((fmi2Status)(x))

/* Copy `in` with every '%' doubled, so that loggers that format (C) and loggers that cannot
 * take varargs (ctypes) both show the text. */
static void escape_percent(const char *in, char *out, size_t n) {
    size_t i, j = 0;
    for (i = 0; in[i] && j + 2 < n; i++) {
        if (in[i] == '%') out[j++] = '%';
        out[j++] = in[i];
    }
    out[j] = 0;
}

static void emit2(const Instance *c, CoreStatus st, const char *category, const char *msg) {
    char buf[2048];
    fmi2CallbackLogger log = (fmi2CallbackLogger)c->logger;
    if (!log) return;
    escape_percent(msg, buf, sizeof buf);
    log(c->env, c->name, (fmi2Status)st, category, buf);
}

/* ---- common ------------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    return ST2(core_set_debug_logging(C2(comp), "fmi2SetDebugLogging", on, n, categories));
}

/* A message from fmi2Instantiate, before an instance exists: formatted and escaped here. */
static void instantiate_error(const fmi2CallbackFunctions *cb, fmi2String name,
                              const char *fmt, ...) {
    char buf[512], msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    escape_percent(buf, msg, sizeof msg);
    cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", msg);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    Instance *c;
    (void)resources;
    (void)visible;
    if (!cb || !cb->logger) return NULL;
    if (!name || !name[0]) {
        instantiate_error(cb, "?", "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (type != fmi2ModelExchange && type != fmi2CoSimulation) {
        instantiate_error(cb, name, "fmi2Instantiate: unknown fmuType %d (valid: 0 Model "
                          "Exchange, 1 Co-Simulation)", (int)type);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        instantiate_error(cb, name, "fmi2Instantiate: GUID %s does not match this binary (%s)",
                          guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    c = core_new_instance(name, type == fmi2ModelExchange ? IF_ME : IF_CS, logging_on);
    if (!c) return NULL;
    c->emit = emit2;
    c->logger = (void (*)(void))cb->logger;
    c->env = cb->componentEnvironment;
    return c;
}

void fmi2FreeInstance(fmi2Component comp) { core_free_instance(C2(comp)); }

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real t0, fmi2Boolean stop_defined, fmi2Real t_stop) {
    return ST2(core_setup_experiment(C2(comp), "fmi2SetupExperiment", tol_defined, tol, t0,
                                     stop_defined, t_stop));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    return ST2(core_enter_initialization(C2(comp), "fmi2EnterInitializationMode"));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    return ST2(core_exit_initialization(C2(comp), "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    return ST2(core_terminate(C2(comp), "fmi2Terminate"));
}

fmi2Status fmi2Reset(fmi2Component comp) { return ST2(core_reset(C2(comp), "fmi2Reset")); }

/* ---- values ------------------------------------------------------------------------------ */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    return ST2(core_get_real(C2(comp), "fmi2GetReal", vr, n, value));
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    return ST2(core_set_real(C2(comp), "fmi2SetReal", vr, n, value));
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    return ST2(core_get_integer(C2(comp), "fmi2GetInteger", vr, n, value));
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    (void)value;
    return ST2(core_set_integer(C2(comp), "fmi2SetInteger", vr, n));
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return ST2(core_no_variables(C2(comp), "fmi2GetBoolean", "Boolean", n));
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
    (void)vr;
    (void)value;
    return ST2(core_no_variables(C2(comp), "fmi2GetString", "String", n));
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return ST2(core_no_variables(C2(comp), "fmi2SetBoolean", "Boolean", n));
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
    (void)vr;
    (void)value;
    return ST2(core_no_variables(C2(comp), "fmi2SetString", "String", n));
}

/* ---- FMU state --------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    return ST2(core_get_state(C2(comp), "fmi2GetFMUstate", state));
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    return ST2(core_set_state(C2(comp), "fmi2SetFMUstate", state,
                              "fmi2GetFMUstate or fmi2DeSerializeFMUstate"));
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    return ST2(core_free_state(C2(comp), "fmi2FreeFMUstate", state));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    return ST2(core_serialized_size(C2(comp), "fmi2SerializedFMUstateSize", state, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte data[],
                                 size_t size) {
    return ST2(core_serialize(C2(comp), "fmi2SerializeFMUstate", state,
                              (unsigned char *)data, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte data[], size_t size,
                                   fmi2FMUstate *state) {
    return ST2(core_deserialize(C2(comp), "fmi2DeSerializeFMUstate",
                                (const unsigned char *)data, size, state));
}

/* ---- directional derivatives (parameters as knowns: an extension the description declares
 * in VendorAnnotations, ParameterDerivatives) ---------------------------------------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference unknown[],
                                        size_t n_unknown, const fmi2ValueReference known[],
                                        size_t n_known, const fmi2Real dknown[],
                                        fmi2Real dunknown[]) {
    return ST2(core_directional(C2(comp), "fmi2GetDirectionalDerivative", unknown, n_unknown,
                                known, n_known, dknown, dunknown));
}

/* A vendor function (VendorAnnotations, cosim.sensitivity <Jacobian>): the dense Jacobian,
 * jacobian[i * nKnown + k] = d unknown_i / d known_k, knowns as in the directional
 * derivatives (states, inputs, parameters); what nKnown unit-seeded directional calls give,
 * in one evaluation. */
FMI2_Export fmi2Status cosimGetJacobian(fmi2Component comp, const fmi2ValueReference unknown[],
                                        size_t n_unknown, const fmi2ValueReference known[],
                                        size_t n_known, fmi2Real jacobian[]) {
    return ST2(core_jacobian(C2(comp), "cosimGetJacobian", unknown, n_unknown, known, n_known,
                             jacobian));
}

/* ---- Model Exchange ---------------------------------------------------------------------- */
fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    return ST2(core_enter_event_mode(C2(comp), "fmi2EnterEventMode"));
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    Instance *c = C2(comp);
    CoreEventInfo e;
    CoreStatus st;
    CHECK("fmi2NewDiscreteStates", M_EVENT, 0);
    if (!info) return ST2(ERR(c, "fmi2NewDiscreteStates: NULL eventInfo"));
    st = core_new_discrete_states(c, "fmi2NewDiscreteStates", &e);
    if (st != ST_OK) return ST2(st);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = e.values_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = e.next_defined ? fmi2True : fmi2False;
    info->nextEventTime = e.next_time;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    return ST2(core_enter_continuous_time_mode(C2(comp), "fmi2EnterContinuousTimeMode"));
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean no_set_prior,
                                       fmi2Boolean *enter_event, fmi2Boolean *terminate) {
    (void)no_set_prior;
    return ST2(core_completed_integrator_step(C2(comp), "fmi2CompletedIntegratorStep",
                                              enter_event, terminate));
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real t) {
    return ST2(core_set_time(C2(comp), "fmi2SetTime", t));
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    return ST2(core_set_continuous_states(C2(comp), "fmi2SetContinuousStates", x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t nx) {
    return ST2(core_get_derivatives(C2(comp), "fmi2GetDerivatives", dx, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real z[], size_t nz) {
    return ST2(core_get_event_indicators(C2(comp), "fmi2GetEventIndicators", z, nz));
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    return ST2(core_get_continuous_states(C2(comp), "fmi2GetContinuousStates", x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real xn[], size_t nx) {
    return ST2(core_get_nominals(C2(comp), "fmi2GetNominalsOfContinuousStates", xn, nx));
}

/* ---- Co-Simulation ----------------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    int early;
    (void)no_set_prior;
    return ST2(core_do_step(C2(comp), "fmi2DoStep", t, h, &early));
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    Instance *c = C2(comp);
    CHECK("fmi2CancelStep", 0, M_ANY);
    return ST2(ERR(c, "fmi2CancelStep: doStep never returns fmi2Pending, nothing to cancel"));
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    Instance *c = C2(comp);
    (void)vr;
    (void)order;
    (void)value;
    CHECK("fmi2SetRealInputDerivatives", 0, M_ANY);
    if (n > 0) return ST2(ERR(c, "fmi2SetRealInputDerivatives: not supported "
                              "(canInterpolateInputs=false)"));
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[],
                                        fmi2Real value[]) {
    Instance *c = C2(comp);
    (void)vr;
    (void)order;
    (void)value;
    CHECK("fmi2GetRealOutputDerivatives", 0, M_ANY);
    if (n > 0) return ST2(ERR(c, "fmi2GetRealOutputDerivatives: not supported "
                              "(maxOutputDerivativeOrder=0)"));
    return fmi2OK;
}

#define AFTER_STEP (M_STEP_COMPLETE | M_STEP_FAILED | M_TERMINATED)

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Status *value) {
    Instance *c = C2(comp);
    CHECK("fmi2GetStatus", 0, AFTER_STEP);
    if (!value) return ST2(ERR(c, "fmi2GetStatus: NULL value"));
    if (kind != fmi2DoStepStatus) return ST2(ERR(c, "fmi2GetStatus: unsupported status kind"));
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real *value) {
    Instance *c = C2(comp);
    CHECK("fmi2GetRealStatus", 0, AFTER_STEP);
    if (!value) return ST2(ERR(c, "fmi2GetRealStatus: NULL value"));
    if (kind != fmi2LastSuccessfulTime)
        return ST2(ERR(c, "fmi2GetRealStatus: unsupported kind"));
    *value = c->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind kind,
                                fmi2Integer *value) {
    Instance *c = C2(comp);
    (void)kind;
    (void)value;
    CHECK("fmi2GetIntegerStatus", 0, AFTER_STEP);
    return ST2(ERR(c, "fmi2GetIntegerStatus: no Integer status is provided"));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind kind,
                                fmi2Boolean *value) {
    Instance *c = C2(comp);
    CHECK("fmi2GetBooleanStatus", 0, AFTER_STEP);
    if (!value) return ST2(ERR(c, "fmi2GetBooleanStatus: NULL value"));
    if (kind != fmi2Terminated) return ST2(ERR(c, "fmi2GetBooleanStatus: unsupported kind"));
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind kind,
                               fmi2String *value) {
    Instance *c = C2(comp);
    (void)kind;
    (void)value;
    CHECK("fmi2GetStringStatus", 0, AFTER_STEP);
    return ST2(ERR(c, "fmi2GetStringStatus: no String status is provided"));
}
