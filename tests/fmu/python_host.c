/* A bare C host of one Python FMU (FMI 2 or 3, -DFMI_VERSION=2|3), as a tool that is not a
 * Python program loads it: the FMU's wrapper starts the interpreter itself.
 *
 *   python_host BINARY RESOURCES TOKEN NSTEPS H
 *
 * RESOURCES is the extracted FMU's resources folder. It instantiates, initializes, does
 * NSTEPS steps of H from t = 0, terminates, frees the instance and returns 0; any call that
 * fails prints "CALL STATUS" and the logged messages and returns 1. Run it with libpython
 * preloaded (LD_PRELOAD) and the FMU's packages on PYTHONPATH (README, "What the importing
 * tool needs"). */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_common.h"


#define CALL(T, name, ...)                                                                  \
    do {                                                                                    \
        int status_ = (int)((T *)sym(name))(__VA_ARGS__);                                   \
        if (status_ != 0) {                                                                 \
            printf("%s %d\n", name, status_);                                               \
            return 1;                                                                       \
        }                                                                                   \
    } while (0)

static void on_message(int status, const char *message) {
    printf("log %d: %s\n", status, message);
}

int main(int argc, char **argv) {
    int i, n;
    double h;
    char uri[4096];
    void *c;
    if (argc != 6) {
        fprintf(stderr, "usage: %s BINARY RESOURCES TOKEN NSTEPS H\n", argv[0]);
        return 2;
    }
    setvbuf(stdout, NULL, _IONBF, 0);  /* everything printed, whatever happens after */
    n = atoi(argv[4]);
    h = atof(argv[5]);
    if (!(lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL))) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
#if FMI_VERSION == 2
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    snprintf(uri, sizeof uri, "file://%s", argv[2]);
    c = ((fmi2InstantiateTYPE *)sym("fmi2Instantiate"))("host", fmi2CoSimulation, argv[3], uri,
                                                        &cb, fmi2False, fmi2True);
    if (!c) {
        printf("fmi2Instantiate NULL\n");
        return 1;
    }
    CALL(fmi2SetupExperimentTYPE, "fmi2SetupExperiment", c, fmi2False, 0.0, 0.0, fmi2False,
         0.0);
    CALL(fmi2EnterInitializationModeTYPE, "fmi2EnterInitializationMode", c);
    CALL(fmi2ExitInitializationModeTYPE, "fmi2ExitInitializationMode", c);
    for (i = 0; i < n; i++)
        CALL(fmi2DoStepTYPE, "fmi2DoStep", c, i * h, h, fmi2True);
    CALL(fmi2TerminateTYPE, "fmi2Terminate", c);
    ((fmi2FreeInstanceTYPE *)sym("fmi2FreeInstance"))(c);
#else
    snprintf(uri, sizeof uri, "%s/", argv[2]);
    c = ((fmi3InstantiateCoSimulationTYPE *)sym("fmi3InstantiateCoSimulation"))(
        "host", argv[3], uri, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL,
        logger, NULL);
    if (!c) {
        printf("fmi3InstantiateCoSimulation NULL\n");
        return 1;
    }
    CALL(fmi3EnterInitializationModeTYPE, "fmi3EnterInitializationMode", c, fmi3False, 0.0,
         0.0, fmi3False, 0.0);
    CALL(fmi3ExitInitializationModeTYPE, "fmi3ExitInitializationMode", c);
    for (i = 0; i < n; i++) {
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        CALL(fmi3DoStepTYPE, "fmi3DoStep", c, i * h, h, fmi3True, &event, &terminate, &early,
             &last);
    }
    CALL(fmi3TerminateTYPE, "fmi3Terminate", c);
    ((fmi3FreeInstanceTYPE *)sym("fmi3FreeInstance"))(c);
#endif
    printf("done %d steps\n", n);
    return 0;
}
