/*
 * A minimal FMI 2.0 co-simulation host in C, with no Python in the process: it loads
 * an unzipped FMU's binary, sets Real and String parameters, initializes, takes N steps of H
 * seconds, prints the requested Real outputs (one "%.17g" per line), frees the
 * instance and exits 0. Any failed call exits 1 with a message on stderr.
 *
 *     c_host UNZIPDIR MODEL_IDENTIFIER GUID H N [VR=VALUE ...] -- VR [VR ...]
 *
 * A VALUE of the form s:TEXT is a String parameter's.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

#define LOAD(name)                                                        \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name);                   \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 1; }
#define CHECK(call)                                                       \
    if ((call) > fmi2Warning) { fprintf(stderr, "%s failed\n", #call); return 1; }

int main(int argc, char **argv) {
    if (argc < 7) { fprintf(stderr, "usage: see the source\n"); return 2; }
    const char *dir = argv[1], *model = argv[2], *guid = argv[3];
    double h = atof(argv[4]);
    int n = atoi(argv[5]);
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance) LOAD(fmi2SetString)
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, guid, uri, &callbacks,
                                      fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate returned NULL\n"); return 1; }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0))
    CHECK(fmi2EnterInitializationMode(c))
    int i = 6;
    for (; i < argc && strcmp(argv[i], "--") != 0; i++) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        char *eq = strchr(argv[i], '=');
        if (!eq) { fprintf(stderr, "expected VR=VALUE, got %s\n", argv[i]); return 2; }
        if (strncmp(eq + 1, "s:", 2) == 0) {
            fmi2String text = eq + 3;
            CHECK(fmi2SetString(c, &vr, 1, &text))
            continue;
        }
        fmi2Real value = atof(eq + 1);
        CHECK(fmi2SetReal(c, &vr, 1, &value))
    }
    CHECK(fmi2ExitInitializationMode(c))
    for (int k = 0; k < n; k++) CHECK(fmi2DoStep(c, k * h, h, fmi2True))
    for (i++; i < argc; i++) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        fmi2Real value;
        CHECK(fmi2GetReal(c, &vr, 1, &value))
        printf("%.17g\n", value);
    }
    CHECK(fmi2Terminate(c))
    fmi2FreeInstance(c);
    return 0;
}
