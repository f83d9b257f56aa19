/* What the project's C hosts of FMUs share (tests/fmu/native/host.c, tests/fmu/python_host.c):
 * the FMI headers of the version (-DFMI_VERSION=2|3); the FMU's binary, opened with dlopen
 * into ``lib``, whose functions ``sym`` looks up (exit 2 when one is missing); and the FMI
 * logger ``logger``, which hands each message, formatted, to the host's own ``on_message``. */
#ifndef DUET_HOST_COMMON_H
#define DUET_HOST_COMMON_H

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#if FMI_VERSION == 2
#include "fmi2FunctionTypes.h"
#else
#include "fmi3FunctionTypes.h"
#endif

static void *lib;

static void *sym(const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return p;
}

/* the host's use of a logged message (status: the FMI status as an int) */
static void on_message(int status, const char *message);

#if FMI_VERSION == 2
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    char text[2048];
    va_list ap;
    (void)env, (void)name, (void)category;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    on_message((int)status, text);
}
#else
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env, (void)category;
    on_message((int)status, message);
}
#endif

#endif
