/* fmi2.c: the FMI 2.0 co-simulation entry points of a native Duet FMU, over core.h. Model
 * exchange is not offered (the model description has no ModelExchange element). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "core.h"

typedef struct {
    duet_instance *core;
    fmi2CallbackFunctions cb;
    double start;
} fmu2;

#define CORE(c) (((fmu2 *)(c))->core)
#define NEED(c) if (!(c)) return fmi2Error
#define NEED_ARRAYS(c, vr, n, values)                                                   \
    if ((n) > 0 && (!(vr) || !(values)))                                                \
        return (fmi2Status)duet_fail(CORE(c), "a get or set without its arrays")

/* The message goes as the format itself, its '%' doubled: a host that formats it and one
 * that takes it as text (fmpy's ctypes logger) both show it. */
static void forward_log(void *env, const char *instance, int status, const char *msg) {
    fmu2 *w = env;
    char text[2048];
    size_t i, k = 0;
    for (i = 0; msg[i] && k + 2 < sizeof text; i++) {
        if (msg[i] == '%') text[k++] = '%';
        text[k++] = msg[i];
    }
    text[k] = 0;
    if (w->cb.logger)
        w->cb.logger(w->cb.componentEnvironment, instance, (fmi2Status)status,
                     "logStatusError", text);
}

static fmi2Status unsupported(fmi2Component c, const char *what) {
    NEED(c);
    return (fmi2Status)duet_fail(CORE(c), "%s is not supported by this FMU", what);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)loggingOn, (void)nCategories, (void)categories;
    NEED(c);
    return fmi2OK;  /* errors are always logged; there is nothing else to log */
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    fmu2 *w;
    (void)fmuResourceLocation, (void)visible, (void)loggingOn;
    if (!functions) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "this FMU is for co-simulation only");
        return NULL;
    }
    if (!(w = calloc(1, sizeof *w))) return NULL;
    w->cb = *functions;
    w->core = duet_new(instanceName, fmuGUID, forward_log, w);
    if (!w->core) {
        free(w);
        return NULL;
    }
    return w;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    duet_free(CORE(c));
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    NEED(c);
    if (duet_mode(CORE(c)) != DUET_INSTANTIATED)
        return (fmi2Status)duet_fail(CORE(c), "setupExperiment after enterInitializationMode");
    if (!isfinite(startTime))
        return (fmi2Status)duet_fail(CORE(c), "start time %g is not finite", startTime);
    ((fmu2 *)c)->start = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    NEED(c);
    return (fmi2Status)duet_enter_init(CORE(c), ((fmu2 *)c)->start);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    NEED(c);
    return (fmi2Status)duet_exit_init(CORE(c));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    NEED(c);
    return (fmi2Status)duet_terminate(CORE(c));
}

fmi2Status fmi2Reset(fmi2Component c) {
    NEED(c);
    ((fmu2 *)c)->start = 0.0;
    return (fmi2Status)duet_reset(CORE(c));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; i++)
        if (duet_get_real(CORE(c), vr[i], &value[i]) != DUET_OK) return fmi2Error;
    return fmi2OK;
}

static fmi2Status get_ints(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                           fmi2Integer value[], int type) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; i++)
        if (duet_get_int(CORE(c), vr[i], type, &value[i]) != DUET_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    return get_ints(c, vr, nvr, value, DUET_INTEGER);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    return get_ints(c, vr, nvr, value, DUET_BOOLEAN);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; i++)
        if (duet_get_string(CORE(c), vr[i], &value[i]) != DUET_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; i++)
        if (duet_set_real(CORE(c), vr[i], value[i]) != DUET_OK) return fmi2Error;
    return fmi2OK;
}

static fmi2Status set_ints(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                           const fmi2Integer value[], int type) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; i++)
        if (duet_set_int(CORE(c), vr[i], type, value[i]) != DUET_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    return set_ints(c, vr, nvr, value, DUET_INTEGER);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    return set_ints(c, vr, nvr, value, DUET_BOOLEAN);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, value);
    for (i = 0; i < nvr; i++)
        if (duet_set_string(CORE(c), vr[i], value[i]) != DUET_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    void *s;
    NEED(c);
    if (!FMUstate) return (fmi2Status)duet_fail(CORE(c), "fmi2GetFMUstate without a pointer");
    if (!(s = duet_state_get(CORE(c), *FMUstate))) return fmi2Error;
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    NEED(c);
    return (fmi2Status)duet_state_set(CORE(c), FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    NEED(c);
    if (FMUstate) {
        duet_state_free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    NEED(c);
    if (!size) return (fmi2Status)duet_fail(CORE(c), "fmi2SerializedFMUstateSize without a size");
    *size = duet_state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    NEED(c);
    return (fmi2Status)duet_state_serialize(CORE(c), FMUstate,
                                            (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    void *s;
    NEED(c);
    if (!FMUstate) return (fmi2Status)duet_fail(CORE(c), "fmi2DeSerializeFMUstate without a pointer");
    s = duet_state_deserialize(CORE(c), (const unsigned char *)serializedState, size, *FMUstate);
    if (!s) return fmi2Error;
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    return unsupported(c, "getDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "setRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "getRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    NEED(c);
    return (fmi2Status)duet_do_step(CORE(c), currentCommunicationPoint, communicationStepSize,
                                    NULL);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "cancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return unsupported(c, "getStatus (steps are never asynchronous)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    NEED(c);
    if (s != fmi2LastSuccessfulTime || !value) return unsupported(c, "this getRealStatus");
    *value = duet_time(CORE(c));
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return unsupported(c, "getIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s, (void)value;
    return unsupported(c, "getBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return unsupported(c, "getStringStatus");
}
