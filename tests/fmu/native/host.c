/* A bare C host of a native FMU (FMI 2 or 3, -DFMI_VERSION=2|3): no Python anywhere.
 *
 *   host BINARY TOKEN IN_VRS OUT_VRS NSTEPS H BAD_H [BENCH_CALLS]  < inputs
 *
 * IN_VRS and OUT_VRS are comma-separated value references of reals; stdin holds NSTEPS lines
 * of the inputs' values. It instantiates, initializes, then per line sets the inputs, does
 * one step of H and prints "y K v..." (the outputs, %.17g). Then: the FMU state saved,
 * 5 steps, restored, 5 steps ("state same|differs"); the same through serialize and
 * deserialize ("serialized same|differs"); a step of BAD_H ("badstep STATUS ERRORS MSG"),
 * a restore that revives the instance ("revived STATUS"); a get of an unknown value
 * reference ("badvr STATUS ERRORS MSG"); a NaN input ("nan STATUS ERRORS MSG"); a step and
 * a get on no instance ("null STEP_STATUS GET_STATUS"); free. With
 * BENCH_CALLS, a fresh instance times that many (set inputs + step + get outputs):
 * "bench_ns NS" per call. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "host_common.h"

#define MAXV 256

static char last_msg[2048];
static int n_errors;

/* the function NAME of type T, looked up once (a GNU statement expression) */
#define FN(T, name) ({ static T *p_; if (!p_) p_ = (T *)sym(name); p_; })

static void on_message(int status, const char *message) {
    snprintf(last_msg, sizeof last_msg, "%s", message);
    if (status == 3) n_errors++;  /* fmi2Error, fmi3Error */
}

#if FMI_VERSION == 2
static void *new_instance(const char *token) {
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *f = (fmi2InstantiateTYPE *)sym("fmi2Instantiate");
    void *c = f("host", fmi2CoSimulation, token, "file:///tmp", &cb, fmi2False, fmi2True);
    if (!c) return NULL;
    FN(fmi2SetupExperimentTYPE, "fmi2SetupExperiment")(c, fmi2False, 0, 0.0, fmi2False, 0);
    if (FN(fmi2EnterInitializationModeTYPE, "fmi2EnterInitializationMode")(c)) return NULL;
    if (FN(fmi2ExitInitializationModeTYPE, "fmi2ExitInitializationMode")(c)) return NULL;
    return c;
}
#define SET(c, vr, n, v) FN(fmi2SetRealTYPE, "fmi2SetReal")(c, vr, n, v)
#define GET(c, vr, n, v) FN(fmi2GetRealTYPE, "fmi2GetReal")(c, vr, n, v)
#define STEP(c, t, h) FN(fmi2DoStepTYPE, "fmi2DoStep")(c, t, h, fmi2True)
#define GETSTATE(c, s) FN(fmi2GetFMUstateTYPE, "fmi2GetFMUstate")(c, s)
#define SETSTATE(c, s) FN(fmi2SetFMUstateTYPE, "fmi2SetFMUstate")(c, s)
#define FREESTATE(c, s) FN(fmi2FreeFMUstateTYPE, "fmi2FreeFMUstate")(c, s)
#define SERSIZE(c, s, n) FN(fmi2SerializedFMUstateSizeTYPE, "fmi2SerializedFMUstateSize")(c, s, n)
#define SERIALIZE(c, s, b, n) FN(fmi2SerializeFMUstateTYPE, "fmi2SerializeFMUstate")(c, s, b, n)
#define DESERIALIZE(c, b, n, s) FN(fmi2DeSerializeFMUstateTYPE, "fmi2DeSerializeFMUstate")(c, b, n, s)
#define FREE(c) FN(fmi2FreeInstanceTYPE, "fmi2FreeInstance")(c)
typedef fmi2FMUstate state_t;
typedef fmi2ValueReference vr_t;
typedef fmi2Byte byte_t;
#else
static void *new_instance(const char *token) {
    fmi3InstantiateCoSimulationTYPE *f =
        (fmi3InstantiateCoSimulationTYPE *)sym("fmi3InstantiateCoSimulation");
    void *c = f("host", token, "/tmp", fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL,
                logger, NULL);
    if (!c) return NULL;
    if (FN(fmi3EnterInitializationModeTYPE, "fmi3EnterInitializationMode")(
            c, fmi3False, 0, 0.0, fmi3False, 0))
        return NULL;
    if (FN(fmi3ExitInitializationModeTYPE, "fmi3ExitInitializationMode")(c)) return NULL;
    return c;
}

static int step3(void *c, double t, double h) {
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    return FN(fmi3DoStepTYPE, "fmi3DoStep")(c, t, h, fmi3True, &event, &terminate, &early,
                                                 &last);
}
#define SET(c, vr, n, v) FN(fmi3SetFloat64TYPE, "fmi3SetFloat64")(c, vr, n, v, n)
#define GET(c, vr, n, v) FN(fmi3GetFloat64TYPE, "fmi3GetFloat64")(c, vr, n, v, n)
#define STEP(c, t, h) step3(c, t, h)
#define GETSTATE(c, s) FN(fmi3GetFMUStateTYPE, "fmi3GetFMUState")(c, s)
#define SETSTATE(c, s) FN(fmi3SetFMUStateTYPE, "fmi3SetFMUState")(c, s)
#define FREESTATE(c, s) FN(fmi3FreeFMUStateTYPE, "fmi3FreeFMUState")(c, s)
#define SERSIZE(c, s, n) FN(fmi3SerializedFMUStateSizeTYPE, "fmi3SerializedFMUStateSize")(c, s, n)
#define SERIALIZE(c, s, b, n) FN(fmi3SerializeFMUStateTYPE, "fmi3SerializeFMUState")(c, s, b, n)
#define DESERIALIZE(c, b, n, s) FN(fmi3DeserializeFMUStateTYPE, "fmi3DeserializeFMUState")(c, b, n, s)
#define FREE(c) FN(fmi3FreeInstanceTYPE, "fmi3FreeInstance")(c)
typedef fmi3FMUState state_t;
typedef fmi3ValueReference vr_t;
typedef fmi3Byte byte_t;
#endif

static size_t parse_vrs(char *text, vr_t *vr) {
    size_t n = 0;
    char *tok;
    for (tok = strtok(text, ","); tok && n < MAXV; tok = strtok(NULL, ",")) vr[n++] = (vr_t)atoi(tok);
    return n;
}

/* k steps from t with inputs u; the outputs of the last step in y */
static int run(void *c, double *t, double h, int k, const vr_t *ivr, size_t nin,
               const double *u, const vr_t *ovr, size_t nout, double *y) {
    int i;
    for (i = 0; i < k; i++) {
        if (SET(c, ivr, nin, u) || STEP(c, *t, h) || GET(c, ovr, nout, y)) return 1;
        *t += h;
    }
    return 0;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    vr_t ivr[MAXV], ovr[MAXV], bad = 999999;
    double u[MAXV], y[MAXV], a[MAXV], b[MAXV], t = 0.0, h, nan_value = NAN;
    size_t nin, nout, i, size;
    int nsteps, k, status, errors;
    void *c;
    state_t s = NULL, s2 = NULL;
    byte_t *bytes;
    if (argc < 8) return 2;
    if (!(lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL))) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    nin = parse_vrs(argv[3], ivr);
    nout = parse_vrs(argv[4], ovr);
    nsteps = atoi(argv[5]);
    h = atof(argv[6]);
    if (!(c = new_instance(argv[2]))) {
        fprintf(stderr, "instantiate: %s\n", last_msg);
        return 3;
    }
    for (k = 0; k < nsteps; k++) {
        for (i = 0; i < nin; i++)
            if (scanf("%lf", &u[i]) != 1) return 4;
        if (run(c, &t, h, 1, ivr, nin, u, ovr, nout, y)) {
            fprintf(stderr, "step %d: %s\n", k, last_msg);
            return 5;
        }
        printf("y %d", k);
        for (i = 0; i < nout; i++) printf(" %.17g", y[i]);
        printf("\n");
    }
    if (GETSTATE(c, &s) || run(c, &t, h, 5, ivr, nin, u, ovr, nout, a)) return 6;
    t -= 5 * h;
    if (SETSTATE(c, s) || run(c, &t, h, 5, ivr, nin, u, ovr, nout, b)) return 7;
    printf("state %s\n", memcmp(a, b, nout * sizeof *a) ? "differs" : "same");
    t -= 5 * h;
    if (SERSIZE(c, s, &size) || !(bytes = malloc(size)) || SERIALIZE(c, s, bytes, size)) return 8;
    if (DESERIALIZE(c, bytes, size, &s2) || SETSTATE(c, s2)) return 9;
    if (run(c, &t, h, 5, ivr, nin, u, ovr, nout, b)) return 10;
    printf("serialized %s %zu\n", memcmp(a, b, nout * sizeof *a) ? "differs" : "same", size);
    errors = n_errors;
    status = STEP(c, t, atof(argv[7]));
    printf("badstep %d %d %s\n", status, n_errors - errors, last_msg);
    printf("revived %d\n", SETSTATE(c, s) || STEP(c, t, h));
    errors = n_errors;
    status = GET(c, &bad, 1, y);
    printf("badvr %d %d %s\n", status, n_errors - errors, last_msg);
    SETSTATE(c, s);
    errors = n_errors;
    status = SET(c, ivr, 1, &nan_value);
    printf("nan %d %d %s\n", status, n_errors - errors, last_msg);
    printf("null %d %d\n", STEP(NULL, t, h), GET(NULL, ovr, nout, y));
    FREESTATE(c, &s);
    FREESTATE(c, &s2);
    free(bytes);
    FREE(c);
    if (argc > 8) {
        int calls = atoi(argv[8]);
        double t0;
        c = new_instance(argv[2]);
        t = 0.0;
        t0 = now();
        if (!c || run(c, &t, h, calls, ivr, nin, u, ovr, nout, y)) return 11;
        printf("bench_ns %.1f\n", (now() - t0) / calls * 1e9);
        FREE(c);
    }
    dlclose(lib);
    return 0;
}
