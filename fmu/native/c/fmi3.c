/* fmi3.c: the FMI 3.0 co-simulation entry points of a native Duet FMU, over core.h. Model
 * exchange, scheduled execution, event mode, clocks and derivatives are not offered: those
 * functions log an error and return fmi3Error. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "core.h"

typedef struct {
    duet_instance *core;
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
} fmu3;

#define CORE(c) (((fmu3 *)(c))->core)
#define NEED(c) if (!(c)) return fmi3Error
#define NEED_ARRAYS(c, vr, n, values, nv)                                                 \
    if (((n) > 0 && (!(vr) || !(values))) || (nv) != (n))                                \
        return (fmi3Status)duet_fail(CORE(c), "a get or set needs one value per scalar "   \
                                     "value reference (%zu given for %zu)", (size_t)(nv), \
                                     (size_t)(n))

static void forward_log(void *env, const char *instance, int status, const char *msg) {
    fmu3 *w = env;
    (void)instance;
    if (w->log) w->log(w->env, (fmi3Status)status, "logStatusError", msg);
}

static fmi3Status unsupported(fmi3Instance c, const char *what) {
    NEED(c);
    return (fmi3Status)duet_fail(CORE(c), "%s is not supported by this FMU", what);
}

static fmi3Status no_such_type(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                               const char *type) {
    NEED(c);
    if (n == 0) return fmi3OK;
    return (fmi3Status)duet_fail(CORE(c), "value reference %u: this FMU has no %s variable",
                                 vr ? vr[0] : 0u, type);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)loggingOn, (void)nCategories, (void)categories;
    NEED(c);
    return fmi3OK;  /* errors are always logged; there is nothing else to log */
}

static fmi3Instance refuse(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                           const char *msg) {
    if (log) log(env, fmi3Error, "logStatusError", msg);
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible,
        (void)loggingOn;
    return refuse(instanceEnvironment, logMessage, "this FMU is for co-simulation only");
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    fmu3 *w;
    (void)resourcePath, (void)visible, (void)loggingOn, (void)earlyReturnAllowed,
        (void)requiredIntermediateVariables, (void)intermediateUpdate;
    if (eventModeUsed)
        return refuse(instanceEnvironment, logMessage, "this FMU has no event mode");
    if (nRequiredIntermediateVariables > 0)
        return refuse(instanceEnvironment, logMessage, "this FMU gives no intermediate updates");
    if (!(w = calloc(1, sizeof *w))) return NULL;
    w->log = logMessage;
    w->env = instanceEnvironment;
    w->core = duet_new(instanceName, instantiationToken, forward_log, w);
    if (!w->core) {
        free(w);
        return NULL;
    }
    return w;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible,
        (void)loggingOn, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    return refuse(instanceEnvironment, logMessage, "this FMU is for co-simulation only");
}

void fmi3FreeInstance(fmi3Instance c) {
    if (!c) return;
    duet_free(CORE(c));
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    NEED(c);
    if (isnan(startTime))
        return (fmi3Status)duet_fail(CORE(c), "start time is not a number");
    return (fmi3Status)duet_enter_init(CORE(c), startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    NEED(c);
    return (fmi3Status)duet_exit_init(CORE(c));
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return unsupported(c, "enterEventMode"); }

fmi3Status fmi3Terminate(fmi3Instance c) {
    NEED(c);
    return (fmi3Status)duet_terminate(CORE(c));
}

fmi3Status fmi3Reset(fmi3Instance c) {
    NEED(c);
    return (fmi3Status)duet_reset(CORE(c));
}

/* -- the types this FMU has ------------------------------------------------------------- */
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++)
        if (duet_get_real(CORE(c), vr[i], &values[i]) != DUET_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++)
        if (duet_set_real(CORE(c), vr[i], values[i]) != DUET_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++)
        if (duet_get_int(CORE(c), vr[i], DUET_INTEGER, &values[i]) != DUET_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++)
        if (duet_set_int(CORE(c), vr[i], DUET_INTEGER, values[i]) != DUET_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    size_t i;
    int b;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++) {
        if (duet_get_int(CORE(c), vr[i], DUET_BOOLEAN, &b) != DUET_OK) return fmi3Error;
        values[i] = b != 0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++)
        if (duet_set_int(CORE(c), vr[i], DUET_BOOLEAN, values[i] ? 1 : 0) != DUET_OK)
            return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++)
        if (duet_get_string(CORE(c), vr[i], &values[i]) != DUET_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    size_t i;
    NEED(c);
    NEED_ARRAYS(c, vr, nvr, values, nValues);
    for (i = 0; i < nvr; i++)
        if (duet_set_string(CORE(c), vr[i], values[i]) != DUET_OK) return fmi3Error;
    return fmi3OK;
}

/* -- the types it has not ---------------------------------------------------------------- */
#define NO_TYPE(fn, ctype, label)                                                           \
    fmi3Status fmi3Get##fn(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,        \
                           ctype values[], size_t nValues) {                                \
        (void)values, (void)nValues;                                                        \
        return no_such_type(c, vr, nvr, label);                                             \
    }                                                                                       \
    fmi3Status fmi3Set##fn(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,        \
                           const ctype values[], size_t nValues) {                          \
        (void)values, (void)nValues;                                                        \
        return no_such_type(c, vr, nvr, label);                                             \
    }

NO_TYPE(Float32, fmi3Float32, "Float32")
NO_TYPE(Int8, fmi3Int8, "Int8")
NO_TYPE(UInt8, fmi3UInt8, "UInt8")
NO_TYPE(Int16, fmi3Int16, "Int16")
NO_TYPE(UInt16, fmi3UInt16, "UInt16")
NO_TYPE(UInt32, fmi3UInt32, "UInt32")
NO_TYPE(Int64, fmi3Int64, "Int64")
NO_TYPE(UInt64, fmi3UInt64, "UInt64")

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(c, vr, nvr, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(c, vr, nvr, "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)values;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)values;
    return no_such_type(c, vr, nvr, "Clock");
}

/* -- FMU state ----------------------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    void *s;
    NEED(c);
    if (!FMUState) return (fmi3Status)duet_fail(CORE(c), "fmi3GetFMUState without a pointer");
    if (!(s = duet_state_get(CORE(c), *FMUState))) return fmi3Error;
    *FMUState = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
    NEED(c);
    return (fmi3Status)duet_state_set(CORE(c), FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    NEED(c);
    if (FMUState) {
        duet_state_free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    NEED(c);
    if (!size) return (fmi3Status)duet_fail(CORE(c), "fmi3SerializedFMUStateSize without a size");
    *size = duet_state_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    NEED(c);
    return (fmi3Status)duet_state_serialize(CORE(c), FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    void *s;
    NEED(c);
    if (!FMUState) return (fmi3Status)duet_fail(CORE(c), "fmi3DeserializeFMUState without a pointer");
    if (!(s = duet_state_deserialize(CORE(c), serializedState, size, *FMUState)))
        return fmi3Error;
    *FMUState = s;
    return fmi3OK;
}

/* -- co-simulation ------------------------------------------------------------------------- */
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    double t_end = currentCommunicationPoint;
    int s;
    (void)noSetFMUStatePriorToCurrentPoint;
    NEED(c);
    s = duet_do_step(CORE(c), currentCommunicationPoint, communicationStepSize, &t_end);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = s == DUET_OK ? t_end : duet_time(CORE(c));
    return (fmi3Status)s;
}

/* -- what it does not offer ---------------------------------------------------------------- */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return unsupported(c, "getNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents,
        (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return unsupported(c, "getVariableDependencies");
}

#define DERIVATIVE(fn)                                                                       \
    fmi3Status fmi3##fn(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns, \
                        const fmi3ValueReference knowns[], size_t nKnowns,                  \
                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],  \
                        size_t nSensitivity) {                                              \
        (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed,           \
            (void)nSeed, (void)sensitivity, (void)nSensitivity;                             \
        return unsupported(c, #fn);                                                         \
    }

DERIVATIVE(GetDirectionalDerivative)
DERIVATIVE(GetAdjointDerivative)

#define PLAIN(fn) \
    fmi3Status fmi3##fn(fmi3Instance c) { return unsupported(c, #fn); }

PLAIN(EnterConfigurationMode)
PLAIN(ExitConfigurationMode)
PLAIN(EvaluateDiscreteStates)
PLAIN(EnterContinuousTimeMode)
PLAIN(EnterStepMode)

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)intervals, (void)qualifiers;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)counters, (void)resolutions, (void)qualifiers;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    (void)shifts;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)counters, (void)resolutions;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)intervals;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)counters, (void)resolutions;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    (void)shifts;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)counters, (void)resolutions;
    return no_such_type(c, vr, nvr, "Clock");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation,
        (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged,
        (void)nextEventTimeDefined, (void)nextEventTime;
    return unsupported(c, "updateDiscreteStates");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return unsupported(c, "completedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    (void)time;
    return unsupported(c, "setTime");
}

#define STATES(fn, ctype)                                                                  \
    fmi3Status fmi3##fn(fmi3Instance c, ctype values[], size_t n) {                        \
        (void)values, (void)n;                                                             \
        return unsupported(c, #fn);                                                        \
    }

STATES(SetContinuousStates, const fmi3Float64)
STATES(GetContinuousStateDerivatives, fmi3Float64)
STATES(GetEventIndicators, fmi3Float64)
STATES(GetContinuousStates, fmi3Float64)
STATES(GetNominalsOfContinuousStates, fmi3Float64)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(c, "getNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(c, "getNumberOfContinuousStates");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    return unsupported(c, "getOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return unsupported(c, "activateModelPartition");
}
