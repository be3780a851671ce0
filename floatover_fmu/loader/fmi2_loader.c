/*
 * FMI 2.0 loader for pythonfmu units in hosts that are not Python processes.
 *
 * pythonfmu's export library is linked like a CPython extension: it expects the
 * interpreter's symbols to be in the process already. A C host (OMSimulator, a
 * compliance checker, the libcosim CLI) has none, so loading it fails with
 * "undefined symbol: _Py_NoneStruct". This library is the FMU's binary instead: on
 * first use it
 *
 *   1. finds the interpreter: when the process already has one (a Python host such
 *      as fmpy), it is used as it is; otherwise libpython is loaded with RTLD_GLOBAL
 *      from $FLOATOVER_LIBPYTHON, else from the path recorded when the FMU was built;
 *   2. initializes it on the calling thread, with its executable set to
 *      $FLOATOVER_PYTHON, else the one recorded at build time (so a virtual
 *      environment's site-packages are found), and releases the GIL;
 *   3. loads pythonfmu's export library, shipped beside this file as
 *      <modelIdentifier>_pythonfmu.so, and forwards every FMI call to it.
 *
 * The interpreter this loader starts is never finalized: it stays for the life of the
 * process, as an interpreter already present belongs to the host.
 *
 * pythonfmu's library destroys its interpreter guard (a static std::shared_ptr) twice
 * when the process exits: once from the static destructor that exit() runs, once more
 * from its own fini function that the dynamic loader runs afterwards, on memory already
 * freed; the heap corruption crashed hosts at exit. (The library is never unloaded before
 * that: its C++ unique symbols make it NODELETE.) This loader registers, right after
 * loading it, an exit handler that runs that fini function first (the last entry of the
 * library's DT_FINI_ARRAY): the guard is then destroyed once and the two later calls find
 * it empty.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <link.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2Functions.h"

#ifndef FLOATOVER_LIBPYTHON
#define FLOATOVER_LIBPYTHON ""
#endif
#ifndef FLOATOVER_PYTHON
#define FLOATOVER_PYTHON ""
#endif

/* The few CPython entry points used, resolved with dlsym (no link to libpython). */
typedef int (*is_initialized_t)(void);
typedef void (*initialize_ex_t)(int);
typedef void *(*save_thread_t)(void);
typedef wchar_t *(*decode_locale_t)(const char *, size_t *);
typedef void (*set_program_name_t)(const wchar_t *);

static pthread_once_t once = PTHREAD_ONCE_INIT;
static void *target = NULL; /* pythonfmu's export library */
static char failure[1024] = "";

static const char *setting(const char *name, const char *fallback) {
    const char *value = getenv(name);
    return (value && *value) ? value : fallback;
}

static void *python_symbol(void *lib, const char *name) {
    void *sym = lib ? dlsym(lib, name) : dlsym(RTLD_DEFAULT, name);
    if (!sym) snprintf(failure, sizeof failure, "libpython has no symbol %s", name);
    return sym;
}

static int start_python(void) {
    is_initialized_t present = (is_initialized_t)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (present && present()) return 0; /* a Python host: its interpreter is used */
    const char *path = setting("FLOATOVER_LIBPYTHON", FLOATOVER_LIBPYTHON);
    if (!*path) {
        snprintf(failure, sizeof failure,
                 "no libpython: set FLOATOVER_LIBPYTHON to the path of libpython3.x.so");
        return -1;
    }
    void *lib = dlopen(path, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    if (!lib) {
        snprintf(failure, sizeof failure, "cannot load libpython %s (%s); set FLOATOVER_LIBPYTHON",
                 path, dlerror());
        return -1;
    }
    present = (is_initialized_t)python_symbol(lib, "Py_IsInitialized");
    initialize_ex_t initialize = (initialize_ex_t)python_symbol(lib, "Py_InitializeEx");
    save_thread_t save_thread = (save_thread_t)python_symbol(lib, "PyEval_SaveThread");
    decode_locale_t decode = (decode_locale_t)python_symbol(lib, "Py_DecodeLocale");
    set_program_name_t set_name = (set_program_name_t)python_symbol(lib, "Py_SetProgramName");
    if (!present || !initialize || !save_thread || !decode || !set_name) return -1;
    if (present()) return 0;
    const char *exe = setting("FLOATOVER_PYTHON", FLOATOVER_PYTHON);
    if (*exe) {
        /* kept for the interpreter's lifetime, as Py_SetProgramName requires */
        wchar_t *name = decode(exe, NULL);
        if (name) set_name(name);
    }
    initialize(0); /* no signal handlers: they belong to the host */
    save_thread();  /* release the GIL; pythonfmu takes it for every call */
    return 0;
}

/* pythonfmu's own fini function, run from exit() before its static destructors (see the
 * header); the library's DT_FINI_ARRAY is read from its dynamic section. */
static void finalize_pythonfmu(void) {
    struct link_map *map = NULL;
    if (!target || dlinfo(target, RTLD_DI_LINKMAP, &map) != 0 || !map) return;
    ElfW(Addr) array = 0;
    size_t size = 0;
    for (const ElfW(Dyn) *d = map->l_ld; d->d_tag != DT_NULL; d++) {
        if (d->d_tag == DT_FINI_ARRAY) array = d->d_un.d_ptr;
        if (d->d_tag == DT_FINI_ARRAYSZ) size = d->d_un.d_val;
    }
    size_t n = size / sizeof(void (*)(void));
    if (!array || n < 2) return; /* only the compiler's own entry: nothing to order */
    void (**entries)(void) = (void (**)(void))(map->l_addr + array);
    entries[n - 1]();
}

static void load(void) {
    Dl_info self;
    if (!dladdr((void *)&load, &self) || !self.dli_fname) {
        snprintf(failure, sizeof failure, "cannot locate the loader library itself");
        return;
    }
    if (start_python() != 0) return;
    size_t n = strlen(self.dli_fname);
    const char *dot = strrchr(self.dli_fname, '.');
    size_t stem = dot ? (size_t)(dot - self.dli_fname) : n;
    char path[4096];
    if (stem + sizeof "_pythonfmu.so" > sizeof path) {
        snprintf(failure, sizeof failure, "path too long: %s", self.dli_fname);
        return;
    }
    memcpy(path, self.dli_fname, stem);
    strcpy(path + stem, "_pythonfmu.so");
    target = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!target)
        snprintf(failure, sizeof failure, "cannot load %s: %s", path, dlerror());
    else
        atexit(finalize_pythonfmu);
}

static void *resolve(const char *name) {
    pthread_once(&once, load);
    return target ? dlsym(target, name) : NULL;
}

/* A forwarded function: the target's symbol, looked up once. */
#define FORWARD(ret, name, fail, params, args)                                     \
    ret name params {                                                             \
        static name##TYPE *fn = NULL;                                             \
        if (!fn) fn = (name##TYPE *)resolve(#name);                               \
        if (!fn) return fail;                                                     \
        return fn args;                                                           \
    }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    fmi2InstantiateTYPE *fn = (fmi2InstantiateTYPE *)resolve("fmi2Instantiate");
    if (!fn) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal,
                              "logStatusFatal", "floatover loader: %s",
                              *failure ? failure : "pythonfmu library lacks fmi2Instantiate");
        else
            fprintf(stderr, "floatover loader: %s\n", failure);
        return NULL;
    }
    return fn(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

void fmi2FreeInstance(fmi2Component c) {
    static fmi2FreeInstanceTYPE *fn = NULL;
    if (!fn) fn = (fmi2FreeInstanceTYPE *)resolve("fmi2FreeInstance");
    if (fn) fn(c);
}

FORWARD(fmi2Status, fmi2SetDebugLogging, fmi2Error,
        (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]), (c, on, n, cats))
FORWARD(fmi2Status, fmi2SetupExperiment, fmi2Error,
        (fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
         fmi2Boolean stop_defined, fmi2Real stop),
        (c, tol_defined, tol, start, stop_defined, stop))
FORWARD(fmi2Status, fmi2EnterInitializationMode, fmi2Error, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2ExitInitializationMode, fmi2Error, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2Terminate, fmi2Error, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2Reset, fmi2Error, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2GetReal, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2Status, fmi2GetInteger, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v))
FORWARD(fmi2Status, fmi2GetBoolean, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v))
FORWARD(fmi2Status, fmi2GetString, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v))
FORWARD(fmi2Status, fmi2SetReal, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),
        (c, vr, n, v))
FORWARD(fmi2Status, fmi2SetInteger, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (c, vr, n, v))
FORWARD(fmi2Status, fmi2SetBoolean, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (c, vr, n, v))
FORWARD(fmi2Status, fmi2SetString, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2Status, fmi2GetFMUstate, fmi2Error, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2Status, fmi2SetFMUstate, fmi2Error, (fmi2Component c, fmi2FMUstate s), (c, s))
FORWARD(fmi2Status, fmi2FreeFMUstate, fmi2Error, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2Status, fmi2SerializedFMUstateSize, fmi2Error,
        (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))
FORWARD(fmi2Status, fmi2SerializeFMUstate, fmi2Error,
        (fmi2Component c, fmi2FMUstate s, fmi2Byte data[], size_t size), (c, s, data, size))
FORWARD(fmi2Status, fmi2DeSerializeFMUstate, fmi2Error,
        (fmi2Component c, const fmi2Byte data[], size_t size, fmi2FMUstate *s), (c, data, size, s))
FORWARD(fmi2Status, fmi2GetDirectionalDerivative, fmi2Error,
        (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
         size_t nz, const fmi2Real dv[], fmi2Real df[]),
        (c, u, nu, z, nz, dv, df))
FORWARD(fmi2Status, fmi2SetRealInputDerivatives, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         const fmi2Real v[]),
        (c, vr, n, order, v))
FORWARD(fmi2Status, fmi2GetRealOutputDerivatives, fmi2Error,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         fmi2Real v[]),
        (c, vr, n, order, v))
/* A step of negative or non-finite size is the caller's error: fmi2Error (pythonfmu took
 * it and answered fmi2OK). */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    static fmi2DoStepTYPE *fn = NULL;
    if (!(h >= 0.0) || h > 1e300) return fmi2Error;
    if (!fn) fn = (fmi2DoStepTYPE *)resolve("fmi2DoStep");
    if (!fn) return fmi2Error;
    return fn(c, t, h, no_prior);
}
FORWARD(fmi2Status, fmi2CancelStep, fmi2Error, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2GetStatus, fmi2Error,
        (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
FORWARD(fmi2Status, fmi2GetRealStatus, fmi2Error,
        (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
FORWARD(fmi2Status, fmi2GetIntegerStatus, fmi2Error,
        (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))
FORWARD(fmi2Status, fmi2GetBooleanStatus, fmi2Error,
        (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))
FORWARD(fmi2Status, fmi2GetStringStatus, fmi2Error,
        (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
