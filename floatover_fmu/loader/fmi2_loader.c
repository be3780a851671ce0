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
 *      as fmpy), it is used as it is; otherwise it looks for a Python of the version the
 *      FMU was built for: $FLOATOVER_PYTHON, else the python of the active virtual
 *      environment ($VIRTUAL_ENV/bin), else python3.X on $PATH; and loads its libpython
 *      with RTLD_GLOBAL: $FLOATOVER_LIBPYTHON, else <base>/../lib/libpython3.X.so.1.0
 *      (or .so) where <base> is the virtual environment's "home" (its pyvenv.cfg) or the
 *      folder of that python, else libpython3.X.so.1.0 where the dynamic linker finds it.
 *      Nothing of the builder's paths is in the binary, so builds are the same bytes
 *      wherever they are made;
 *   2. initializes it on the calling thread, with its executable set to that python (so
 *      a virtual environment's site-packages are found), and releases the GIL;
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
 *
 * pythonfmu answers any exception of the Python unit with fmi2Fatal, having released the
 * unit's Python objects: a later call on that instance would use freed memory (and its
 * fmi2FreeInstance would free them again). So the loader answers the caller's mistakes
 * itself, with fmi2Error and without calling the unit, the instance as it was: a value
 * reference that is not the FMU's or not of the call's type, a value set on a variable the
 * host may not set (an output; a fixed parameter after initialisation), a step before
 * initialisation or of a negative or non-finite size. The FMU's variables come from
 * resources/floatover_variables.txt ("<valueReference> <kind R|I|B|S> <set a|i|n>", written
 * by floatover_fmu/build.py); without that file every call is forwarded as it is. A
 * serialized state that is not one the instance could have written (another FMU's or
 * build's, other variables, a unit state of another size or none, a non-finite value,
 * not floatover's format) is refused the same way, by comparing it with a serialization
 * of the instance's own state (below). After an
 * fmi2Fatal the loader calls nothing more on that instance: every call answers fmi2Error,
 * and freeing it frees nothing (the memory stays; a second free would crash the host).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <link.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <wchar.h>

#include "fmi2Functions.h"

/* the Python minor version the FMU was built for, "3.11": a version, not a path */
#ifndef FLOATOVER_PYTHON_VERSION
#define FLOATOVER_PYTHON_VERSION "3"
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

/* -- the FMU's variables and its instances' states (see the header) ------------------ */
static pthread_mutex_t guard_lock = PTHREAD_MUTEX_INITIALIZER;
static int table_state = 0;          /* 0: not read yet, 1: read, -1: none (forward all) */
static unsigned n_refs = 0;          /* one past the largest value reference */
static char *kind_of = NULL, *set_of = NULL;
static int *partner_of = NULL; /* the value reference of a variable's derivative, or -1 */

typedef struct Instance {
    fmi2Component c;
    int initialized, dead;
    double *derivatives; /* per value reference, orders 1 to 3, set for the coming step */
    int pending;         /* whether any is set */
    /* the rate inputs the loader sets before a step: those with derivatives, and those it
     * may have left nonzero back to 0, marked in moving (1: by the last step; 2: by any
     * step, which a state set may hold: any_moving 2) */
    char *moving;
    int any_moving;
    /* values a host set after sending derivatives for the coming step, forwarded with the
     * rates in one fmi2SetReal at the step, or before any other call (settle) */
    fmi2ValueReference *held_vrs;
    double *held_values;
    unsigned *held_at; /* per value reference: its position in held_vrs + 1, or 0 */
    size_t n_held;
    fmi2CallbackFunctions functions; /* the host's, for the loader's own messages */
    char name[256];
    struct Instance *next;
} Instance;
static Instance *instances = NULL; /* prepended under guard_lock, read without it */

static int from_hex(char h) {
    if (h >= '0' && h <= '9') return h - '0';
    if (h >= 'a' && h <= 'f') return h - 'a' + 10;
    if (h >= 'A' && h <= 'F') return h - 'A' + 10;
    return -1;
}

/* The variables table of the FMU whose resources folder the URI names. */
static void read_table(const char *uri) {
    char path[4096];
    size_t k = 0;
    const char *s = uri ? uri : "";
    if (strncmp(s, "file://", 7) == 0) {
        s += 7;
        if (strncmp(s, "localhost/", 10) == 0) s += 9;
    } else if (strncmp(s, "file:", 5) == 0) {
        s += 5;
    }
    for (; *s && k + 1 < sizeof path; s++) {
        if (*s == '%' && from_hex(s[1]) >= 0 && from_hex(s[2]) >= 0) {
            path[k++] = (char)(from_hex(s[1]) * 16 + from_hex(s[2]));
            s += 2;
        } else {
            path[k++] = *s;
        }
    }
    path[k] = 0;
    const char *name = (k && path[k - 1] == '/') ? "floatover_variables.txt"
                                                 : "/floatover_variables.txt";
    if (k + strlen(name) + 1 > sizeof path) { table_state = -1; return; }
    strcat(path, name);
    FILE *f = fopen(path, "r");
    if (!f) { table_state = -1; return; }
    unsigned vr, top = 0;
    char kind, when;
    int partner;
    while (fscanf(f, "%u %c %c %d", &vr, &kind, &when, &partner) == 4)
        if (vr + 1 > top) top = vr + 1;
    kind_of = calloc(top ? top : 1, 1);
    set_of = calloc(top ? top : 1, 1);
    partner_of = calloc(top ? top : 1, sizeof *partner_of);
    if (!kind_of || !set_of || !partner_of) { fclose(f); table_state = -1; return; }
    for (unsigned k = 0; k < top; k++) partner_of[k] = -1;
    rewind(f);
    while (fscanf(f, "%u %c %c %d", &vr, &kind, &when, &partner) == 4) {
        kind_of[vr] = kind;
        set_of[vr] = when;
        if (kind == 'R' && partner >= 0 && (unsigned)partner < top) partner_of[vr] = partner;
    }
    fclose(f);
    n_refs = top;
    table_state = 1;
}

static Instance *instance_of(fmi2Component c) {
    for (Instance *i = __atomic_load_n(&instances, __ATOMIC_ACQUIRE); i; i = i->next)
        if (i->c == c) return i;
    return NULL;
}

static void track(fmi2Component c, const char *name, const fmi2CallbackFunctions *functions) {
    Instance *i = calloc(1, sizeof *i);
    if (!i) return;
    i->c = c;
    if (table_state == 1) {
        size_t n = n_refs ? n_refs : 1;
        i->derivatives = calloc(3 * n, sizeof(double));
        i->moving = calloc(n, 1);
        i->held_vrs = calloc(2 * n, sizeof *i->held_vrs);
        i->held_values = calloc(2 * n, sizeof(double));
        i->held_at = calloc(n, sizeof *i->held_at);
        if (!i->moving || !i->held_vrs || !i->held_values || !i->held_at) {
            /* no derivatives then: refused, not a crash */
            free(i->derivatives);
            i->derivatives = NULL;
        }
    }
    if (functions) i->functions = *functions;
    snprintf(i->name, sizeof i->name, "%s", name ? name : "");
    pthread_mutex_lock(&guard_lock);
    i->next = instances;
    __atomic_store_n(&instances, i, __ATOMIC_RELEASE);
    pthread_mutex_unlock(&guard_lock);
}

/* Whether every value reference is a variable of this kind (and, setting, one the host
 * may set now). */
static int valid(fmi2Component c, const fmi2ValueReference vr[], size_t n, char kind, int set) {
    if (table_state != 1) return 1;
    Instance *inst = instance_of(c);
    for (size_t j = 0; j < n; j++) {
        if (vr[j] >= n_refs || kind_of[vr[j]] != kind) return 0;
        if (set && (set_of[vr[j]] == 'n' ||
                    (set_of[vr[j]] == 'i' && inst && inst->initialized)))
            return 0;
    }
    return 1;
}

/* The status of a forwarded call, an instance that answered fmi2Fatal marked dead. */
static fmi2Status after(fmi2Component c, fmi2Status status) {
    if (status == fmi2Fatal) {
        Instance *inst = instance_of(c);
        if (inst) inst->dead = 1;
    }
    return status;
}

static int dead(fmi2Component c) {
    Instance *inst = instance_of(c);
    return inst && inst->dead;
}

/* A value set kept for the coming step (a later set of the same variable replaces it). */
static void hold(Instance *inst, fmi2ValueReference vr, double value) {
    unsigned k = inst->held_at[vr];
    if (k) {
        inst->held_values[k - 1] = value;
        return;
    }
    inst->held_vrs[inst->n_held] = vr;
    inst->held_values[inst->n_held] = value;
    inst->held_at[vr] = (unsigned)++inst->n_held;
}

static void *resolve(const char *name);

/* The kept value sets forwarded, in one fmi2SetReal: before any call but a set or a step. */
static fmi2Status settle(fmi2Component c) {
    static fmi2SetRealTYPE *set = NULL;
    Instance *inst = instance_of(c);
    if (!inst || !inst->n_held) return fmi2OK;
    if (!set) set = (fmi2SetRealTYPE *)resolve("fmi2SetReal");
    if (!set) return fmi2Error;
    size_t n = inst->n_held;
    for (size_t k = 0; k < n; k++) inst->held_at[inst->held_vrs[k]] = 0;
    inst->n_held = 0;
    return after(c, set(c, inst->held_vrs, n, inst->held_values));
}

static void *python_symbol(void *lib, const char *name) {
    void *sym = lib ? dlsym(lib, name) : dlsym(RTLD_DEFAULT, name);
    if (!sym) snprintf(failure, sizeof failure, "libpython has no symbol %s", name);
    return sym;
}

/* Whether path names an executable regular file. */
static int executable(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode) && access(path, X_OK) == 0;
}

/* The Python whose environment the units import from (see the header): into exe. */
static int find_python(char *exe, size_t size) {
    const char *given = getenv("FLOATOVER_PYTHON");
    if (given && *given) {
        snprintf(exe, size, "%s", given);
        return 0;
    }
    const char *venv = getenv("VIRTUAL_ENV");
    if (venv && *venv) {
        const char *names[] = {"python" FLOATOVER_PYTHON_VERSION, "python3", "python"};
        for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
            snprintf(exe, size, "%s/bin/%s", venv, names[i]);
            if (executable(exe)) return 0;
        }
    }
    const char *path = getenv("PATH");
    while (path && *path) {
        const char *end = strchr(path, ':');
        size_t len = end ? (size_t)(end - path) : strlen(path);
        if (len) {
            snprintf(exe, size, "%.*s/python" FLOATOVER_PYTHON_VERSION, (int)len, path);
            if (executable(exe)) return 0;
        }
        path = end ? end + 1 : NULL;
    }
    exe[0] = '\0';
    return -1;
}

/* libpython of the Python exe (a virtual environment's base, from its pyvenv.cfg, or the
 * installation exe belongs to), else the one the dynamic linker finds by its soname. */
static void *open_libpython(const char *exe, char *tried, size_t size) {
    const char *given = getenv("FLOATOVER_LIBPYTHON");
    if (given && *given) {
        snprintf(tried, size, "%s", given);
        return dlopen(given, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    }
    char home[4096] = "";
    if (*exe) {
        char dir[4096];
        snprintf(dir, sizeof dir, "%s", exe);
        char *slash = strrchr(dir, '/');
        if (slash) {
            *slash = '\0';
            char cfg[4200];
            snprintf(cfg, sizeof cfg, "%s/../pyvenv.cfg", dir);
            FILE *f = fopen(cfg, "r");
            if (f) { /* a virtual environment: "home = <its base Python's bin folder>" */
                char line[4096];
                while (fgets(line, sizeof line, f)) {
                    char *v = line;
                    while (*v == ' ') v++;
                    if (strncmp(v, "home", 4) != 0) continue;
                    v += 4;
                    while (*v == ' ' || *v == '=') v++;
                    v[strcspn(v, "\r\n")] = '\0';
                    snprintf(home, sizeof home, "%s", v);
                    break;
                }
                fclose(f);
            } else {
                char real[PATH_MAX];
                if (realpath(exe, real)) {
                    char *s = strrchr(real, '/');
                    if (s) *s = '\0';
                    snprintf(home, sizeof home, "%s", real);
                } else {
                    snprintf(home, sizeof home, "%s", dir);
                }
            }
        }
    }
    const char *sonames[] = {"libpython" FLOATOVER_PYTHON_VERSION ".so.1.0",
                             "libpython" FLOATOVER_PYTHON_VERSION ".so"};
    if (*home) {
        for (size_t i = 0; i < 2; i++) {
            char candidate[4200];
            snprintf(candidate, sizeof candidate, "%s/../lib/%s", home, sonames[i]);
            void *lib = dlopen(candidate, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
            if (lib) return lib;
        }
    }
    snprintf(tried, size, "%s", sonames[0]);
    return dlopen(sonames[0], RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
}

static int start_python(void) {
    is_initialized_t present = (is_initialized_t)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (present && present()) return 0; /* a Python host: its interpreter is used */
    char exe[4096], tried[4096] = "";
    if (find_python(exe, sizeof exe) != 0) {
        snprintf(failure, sizeof failure,
                 "no Python " FLOATOVER_PYTHON_VERSION " found: set FLOATOVER_PYTHON to the "
                 "python of an environment with floatover's requirements (or activate it: "
                 "VIRTUAL_ENV)");
        return -1;
    }
    void *lib = open_libpython(exe, tried, sizeof tried);
    if (!lib) {
        snprintf(failure, sizeof failure,
                 "cannot load libpython %s for %s (%s); set FLOATOVER_LIBPYTHON", tried, exe,
                 dlerror());
        return -1;
    }
    present = (is_initialized_t)python_symbol(lib, "Py_IsInitialized");
    initialize_ex_t initialize = (initialize_ex_t)python_symbol(lib, "Py_InitializeEx");
    save_thread_t save_thread = (save_thread_t)python_symbol(lib, "PyEval_SaveThread");
    decode_locale_t decode = (decode_locale_t)python_symbol(lib, "Py_DecodeLocale");
    set_program_name_t set_name = (set_program_name_t)python_symbol(lib, "Py_SetProgramName");
    if (!present || !initialize || !save_thread || !decode || !set_name) return -1;
    if (present()) return 0;
    /* kept for the interpreter's lifetime, as Py_SetProgramName requires */
    wchar_t *name = decode(exe, NULL);
    if (name) set_name(name);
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

/* A forwarded call on an instance: nothing after its fmi2Fatal. */
#define FORWARD_ON(name, params, args)                                             \
    fmi2Status name params {                                                      \
        static name##TYPE *fn = NULL;                                             \
        if (dead(c)) return fmi2Error;                                            \
        if (!fn) fn = (name##TYPE *)resolve(#name);                               \
        if (!fn) return fmi2Error;                                                \
        fmi2Status held = settle(c);                                              \
        if (held > fmi2Warning) return held;                                      \
        return after(c, fn args);                                                 \
    }

/* A forwarded call that, when it succeeds, leaves the instance initialised (1) or not (0):
 * a step needs it initialised (see the header). */
#define FORWARD_STAGE(name, stage)                                                 \
    fmi2Status name(fmi2Component c) {                                            \
        static name##TYPE *fn = NULL;                                             \
        if (dead(c)) return fmi2Error;                                            \
        if (!fn) fn = (name##TYPE *)resolve(#name);                               \
        if (!fn) return fmi2Error;                                                \
        fmi2Status held = settle(c);                                              \
        if (held > fmi2Warning) return held;                                      \
        fmi2Status status = after(c, fn(c));                                      \
        Instance *inst = instance_of(c);                                          \
        if (inst && status <= fmi2Warning) inst->initialized = stage;             \
        return status;                                                            \
    }

/* A get or set of values: checked against the variables first (see the header). */
#define FORWARD_VALUES(name, kind, set, type)                                      \
    fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[]) { \
        static name##TYPE *fn = NULL;                                             \
        if (dead(c) || !valid(c, vr, n, kind, set)) return fmi2Error;             \
        if (!fn) fn = (name##TYPE *)resolve(#name);                               \
        if (!fn) return fmi2Error;                                                \
        fmi2Status held = settle(c);                                              \
        if (held > fmi2Warning) return held;                                      \
        return after(c, fn(c, vr, n, v));                                         \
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
    pthread_mutex_lock(&guard_lock);
    if (table_state == 0) read_table(fmuResourceLocation);
    pthread_mutex_unlock(&guard_lock);
    fmi2Component c =
        fn(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
    if (c) track(c, instanceName, functions);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    static fmi2FreeInstanceTYPE *fn = NULL;
    Instance *inst = instance_of(c);
    if (inst && inst->dead) return; /* pythonfmu freed its objects already (header) */
    if (inst) inst->n_held = 0; /* kept sets of an instance freed go nowhere */
    if (!fn) fn = (fmi2FreeInstanceTYPE *)resolve("fmi2FreeInstance");
    if (fn) fn(c);
    if (inst) inst->c = NULL; /* the record stays: readers hold no lock */
}

FORWARD_ON(fmi2SetDebugLogging,
        (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]), (c, on, n, cats))
FORWARD_ON(fmi2SetupExperiment,
        (fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
         fmi2Boolean stop_defined, fmi2Real stop),
        (c, tol_defined, tol, start, stop_defined, stop))
FORWARD_ON(fmi2EnterInitializationMode, (fmi2Component c), (c))
FORWARD_STAGE(fmi2ExitInitializationMode, 1)
FORWARD_ON(fmi2Terminate, (fmi2Component c), (c))
FORWARD_STAGE(fmi2Reset, 0)
FORWARD_VALUES(fmi2GetReal, 'R', 0, fmi2Real)
FORWARD_VALUES(fmi2GetInteger, 'I', 0, fmi2Integer)
FORWARD_VALUES(fmi2GetBoolean, 'B', 0, fmi2Boolean)
FORWARD_VALUES(fmi2GetString, 'S', 0, fmi2String)
/* A set of Real values after the host sent derivatives for the coming step is kept, and
 * forwarded with the rate inputs in one call at the step (or before any other call):
 * a host that sends derivatives then sets the inputs makes one call into Python per step,
 * as one setting the rate inputs itself; any other set goes through at once. */
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    static fmi2SetRealTYPE *fn = NULL;
    if (dead(c) || !valid(c, vr, n, 'R', 1)) return fmi2Error;
    Instance *inst = instance_of(c);
    if (inst && inst->pending && inst->held_vrs) {
        for (size_t j = 0; j < n; j++) hold(inst, vr[j], v[j]);
        return fmi2OK;
    }
    if (!fn) fn = (fmi2SetRealTYPE *)resolve("fmi2SetReal");
    if (!fn) return fmi2Error;
    fmi2Status held = settle(c);
    if (held > fmi2Warning) return held;
    return after(c, fn(c, vr, n, v));
}
FORWARD_VALUES(fmi2SetInteger, 'I', 1, const fmi2Integer)
FORWARD_VALUES(fmi2SetBoolean, 'B', 1, const fmi2Boolean)
FORWARD_VALUES(fmi2SetString, 'S', 1, const fmi2String)
FORWARD_ON(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
/* A state set may hold nonzero any rate input a step of this instance set: the next step
 * sets each of them again, to 0 where no derivative is sent (apply_derivatives). */
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    static fmi2SetFMUstateTYPE *fn = NULL;
    if (dead(c)) return fmi2Error;
    if (!fn) fn = (fmi2SetFMUstateTYPE *)resolve("fmi2SetFMUstate");
    if (!fn) return fmi2Error;
    fmi2Status held = settle(c); /* the host's sets come first: the state then replaces them */
    if (held > fmi2Warning) return held;
    fmi2Status status = after(c, fn(c, s));
    Instance *inst = instance_of(c);
    if (inst && inst->derivatives && status <= fmi2Warning) inst->any_moving = 2;
    return status;
}
FORWARD_ON(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD_ON(fmi2SerializedFMUstateSize,
        (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))
FORWARD_ON(fmi2SerializeFMUstate,
        (fmi2Component c, fmi2FMUstate s, fmi2Byte data[], size_t size), (c, s, data, size))
/* -- serialized states (see the header) ----------------------------------------------
 * A state to deserialize is read as floatover writes one (floatover_fmu/slaves/base.py):
 * the line "floatover-fmu-state", an 8-byte little-endian header length, a JSON header,
 * the unit's state as little-endian float64. It must be one this instance could have
 * written: its header is compared with that of a serialization of the instance's own
 * current state (the same format, model and GUID, the same variables, a unit state of
 * the same size, or none on both sides), and every value in it must be finite. */
#define STATE_MAGIC "floatover-fmu-state\n"

typedef struct {
    const char *p, *e;
    int bad; /* a NaN or an infinity seen */
} Cursor;

static void ws(Cursor *c) {
    while (c->p < c->e && (*c->p == ' ' || *c->p == '\n' || *c->p == '\t' || *c->p == '\r'))
        c->p++;
}

static int lit(Cursor *c, const char *s) {
    size_t n = strlen(s);
    if ((size_t)(c->e - c->p) >= n && memcmp(c->p, s, n) == 0) {
        c->p += n;
        return 1;
    }
    return 0;
}

/* A JSON string, copied into out (of n bytes; NULL: skipped); 0 when malformed. */
static int json_string(Cursor *c, char *out, size_t n) {
    if (c->p >= c->e || *c->p != '"') return 0;
    c->p++;
    size_t k = 0;
    while (c->p < c->e && *c->p != '"') {
        char ch = *c->p++;
        if (ch == '\\') {
            if (c->p >= c->e) return 0;
            ch = *c->p++;
            if (ch == 'u') {
                if (c->e - c->p < 4) return 0;
                c->p += 4;
                ch = '?';
            }
        }
        if (out && k + 1 < n) out[k++] = ch;
    }
    if (c->p >= c->e) return 0;
    c->p++;
    if (out) out[k] = '\0';
    return 1;
}

/* A JSON number into *x (NULL: skipped); NaN and the infinities are read but marked. */
static int json_number(Cursor *c, double *x) {
    if (lit(c, "NaN") || lit(c, "Infinity") || lit(c, "-Infinity")) {
        c->bad = 1;
        if (x) *x = 0.0;
        return 1;
    }
    char buf[64];
    size_t k = 0;
    while (c->p < c->e && k + 1 < sizeof buf && strchr("+-.eE0123456789", *c->p) && *c->p)
        buf[k++] = *c->p++;
    if (!k) return 0;
    buf[k] = '\0';
    char *end;
    double v = strtod(buf, &end);
    if (*end) return 0;
    if (x) *x = v;
    return 1;
}

static int json_skip(Cursor *c, int depth) {
    ws(c);
    if (depth > 16 || c->p >= c->e) return 0;
    char open = *c->p;
    if (open == '"') return json_string(c, NULL, 0);
    if (open == '{' || open == '[') {
        char close = open == '{' ? '}' : ']';
        c->p++;
        ws(c);
        if (c->p < c->e && *c->p == close) {
            c->p++;
            return 1;
        }
        for (;;) {
            if (open == '{') {
                ws(c);
                if (!json_string(c, NULL, 0)) return 0;
                ws(c);
                if (!lit(c, ":")) return 0;
            }
            if (!json_skip(c, depth + 1)) return 0;
            ws(c);
            if (lit(c, ",")) continue;
            if (c->p < c->e && *c->p == close) {
                c->p++;
                return 1;
            }
            return 0;
        }
    }
    if (lit(c, "true") || lit(c, "false") || lit(c, "null")) return 1;
    return json_number(c, NULL);
}

typedef struct {
    double format, size;
    char model[256], guid[128];
    char keys[16384]; /* the variables' names, each ended by a NUL */
    size_t keys_len;
    int n_keys, unit_null, has_unit, bad;
    size_t payload; /* where the unit's values start */
} StateHeader;

/* The header of a serialized state; 0 (with why) when it is not one floatover wrote. */
static int state_header(const fmi2Byte *data, size_t n, StateHeader *h, const char **why) {
    memset(h, 0, sizeof *h);
    size_t magic = sizeof STATE_MAGIC - 1;
    *why = "not a floatover FMU state";
    if (n < magic + 8 || memcmp(data, STATE_MAGIC, magic) != 0) return 0;
    unsigned long long length = 0;
    for (int i = 7; i >= 0; i--) length = (length << 8) | (unsigned char)data[magic + i];
    *why = "its header is cut short";
    if (length > n - magic - 8) return 0;
    Cursor c = {data + magic + 8, data + magic + 8 + length, 0};
    h->payload = magic + 8 + (size_t)length;
    *why = "its header is not the JSON floatover writes";
    ws(&c);
    if (!lit(&c, "{")) return 0;
    for (;;) {
        char key[64];
        ws(&c);
        if (!json_string(&c, key, sizeof key)) return 0;
        ws(&c);
        if (!lit(&c, ":")) return 0;
        ws(&c);
        if (strcmp(key, "format") == 0) {
            if (!json_number(&c, &h->format)) return 0;
        } else if (strcmp(key, "model") == 0) {
            if (!json_string(&c, h->model, sizeof h->model)) return 0;
        } else if (strcmp(key, "guid") == 0) {
            if (!json_string(&c, h->guid, sizeof h->guid)) return 0;
        } else if (strcmp(key, "vars") == 0) {
            if (!lit(&c, "{")) return 0;
            ws(&c);
            if (!lit(&c, "}")) {
                for (;;) {
                    char name[512];
                    ws(&c);
                    if (!json_string(&c, name, sizeof name)) return 0;
                    size_t len = strlen(name) + 1;
                    if (h->keys_len + len > sizeof h->keys) return 0;
                    memcpy(h->keys + h->keys_len, name, len);
                    h->keys_len += len;
                    h->n_keys++;
                    ws(&c);
                    if (!lit(&c, ":")) return 0;
                    ws(&c);
                    if (c.p < c.e && *c.p == '"') {
                        if (!json_string(&c, NULL, 0)) return 0;
                    } else if (!json_number(&c, NULL)) {
                        return 0; /* a variable's value is a number or a text */
                    }
                    ws(&c);
                    if (lit(&c, ",")) continue;
                    if (lit(&c, "}")) break;
                    return 0;
                }
            }
        } else if (strcmp(key, "unit") == 0) {
            if (lit(&c, "null")) {
                h->unit_null = 1;
            } else {
                if (!lit(&c, "{")) return 0;
                h->has_unit = 1;
                for (;;) {
                    char field[32];
                    ws(&c);
                    if (!json_string(&c, field, sizeof field)) return 0;
                    ws(&c);
                    if (!lit(&c, ":")) return 0;
                    ws(&c);
                    double x;
                    if (!json_number(&c, &x)) return 0;
                    if (strcmp(field, "size") == 0) h->size = x;
                    ws(&c);
                    if (lit(&c, ",")) continue;
                    if (lit(&c, "}")) break;
                    return 0;
                }
            }
        } else if (!json_skip(&c, 1)) {
            return 0;
        }
        ws(&c);
        if (lit(&c, ",")) continue;
        if (lit(&c, "}")) break;
        return 0;
    }
    ws(&c);
    if (c.p != c.e) return 0;
    h->bad = c.bad;
    return 1;
}

static int has_key(const StateHeader *h, const char *name) {
    for (size_t at = 0; at < h->keys_len; at += strlen(h->keys + at) + 1)
        if (strcmp(h->keys + at, name) == 0) return 1;
    return 0;
}

/* Why a state is not one this instance could have written (NULL: it is). */
static const char *foreign_state(fmi2Component c, const fmi2Byte data[], size_t size,
                                 char *why, size_t n) {
    static StateHeader theirs, ours; /* large: not on the stack (calls are serialised) */
    const char *reason;
    if (!state_header(data, size, &theirs, &reason)) {
        snprintf(why, n, "%s", reason);
        return why;
    }
    if (theirs.bad) {
        snprintf(why, n, "it holds a non-finite variable value");
        return why;
    }
    if (theirs.unit_null == theirs.has_unit) {
        snprintf(why, n, "its unit state is neither null nor one");
        return why;
    }
    size_t values = size - theirs.payload;
    if (theirs.has_unit ? (theirs.size < 0 || values != 8 * (size_t)theirs.size) : values) {
        snprintf(why, n, "%zu bytes of unit state, its header says %.0f values", values,
                 theirs.has_unit ? theirs.size : 0.0);
        return why;
    }
    for (size_t k = 0; k < values / 8; k++) {
        unsigned long long bits = 0;
        for (int i = 7; i >= 0; i--)
            bits = (bits << 8) | (unsigned char)data[theirs.payload + 8 * k + i];
        if (((bits >> 52) & 0x7ff) == 0x7ff) {
            snprintf(why, n, "unit value %zu is not finite", k);
            return why;
        }
    }
    /* this instance's own state, serialized, as the reference */
    fmi2GetFMUstateTYPE *get = (fmi2GetFMUstateTYPE *)resolve("fmi2GetFMUstate");
    fmi2SerializedFMUstateSizeTYPE *length =
        (fmi2SerializedFMUstateSizeTYPE *)resolve("fmi2SerializedFMUstateSize");
    fmi2SerializeFMUstateTYPE *put = (fmi2SerializeFMUstateTYPE *)resolve("fmi2SerializeFMUstate");
    fmi2FreeFMUstateTYPE *release = (fmi2FreeFMUstateTYPE *)resolve("fmi2FreeFMUstate");
    if (!get || !length || !put || !release) return NULL;
    fmi2FMUstate own = NULL;
    size_t own_size = 0;
    if (get(c, &own) != fmi2OK) return NULL;
    fmi2Byte *buf = NULL;
    if (length(c, own, &own_size) == fmi2OK && (buf = malloc(own_size ? own_size : 1)) &&
        put(c, own, buf, own_size) == fmi2OK && state_header(buf, own_size, &ours, &reason)) {
        if (theirs.format != ours.format)
            snprintf(why, n, "format %.0f, this FMU writes %.0f", theirs.format, ours.format);
        else if (strcmp(theirs.model, ours.model) || strcmp(theirs.guid, ours.guid))
            snprintf(why, n, "it belongs to %s %s, not to this FMU (%s %s)", theirs.model,
                     theirs.guid, ours.model, ours.guid);
        else if (theirs.has_unit != ours.has_unit)
            snprintf(why, n, theirs.has_unit ? "it holds a unit state and this instance has none yet"
                                             : "it holds no unit state and this instance has one");
        else if (theirs.has_unit && theirs.size != ours.size)
            snprintf(why, n, "%.0f unit values, this instance's unit has %.0f", theirs.size,
                     ours.size);
        else {
            int same = theirs.n_keys == ours.n_keys;
            for (size_t at = 0; same && at < theirs.keys_len; at += strlen(theirs.keys + at) + 1)
                same = has_key(&ours, theirs.keys + at);
            if (!same) snprintf(why, n, "its variables are not this FMU's");
            else why[0] = '\0';
        }
    } else {
        why[0] = '\0'; /* no reference to compare with: the unit checks it */
    }
    free(buf);
    release(c, &own);
    return *why ? why : NULL;
}

/* A state that is not one this instance could have written is refused with fmi2Error,
 * the instance as it was (pythonfmu's unit would raise: fmi2Fatal, the instance lost). */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte data[], size_t size,
                                   fmi2FMUstate *s) {
    static fmi2DeSerializeFMUstateTYPE *fn = NULL;
    if (dead(c)) return fmi2Error;
    if (!fn) fn = (fmi2DeSerializeFMUstateTYPE *)resolve("fmi2DeSerializeFMUstate");
    if (!fn) return fmi2Error;
    fmi2Status held = settle(c);
    if (held > fmi2Warning) return held;
    if (table_state == 1) {
        static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
        char why[512];
        pthread_mutex_lock(&lock);
        const char *refused = foreign_state(c, data, size, why, sizeof why);
        if (refused) {
            Instance *inst = instance_of(c);
            if (inst && inst->functions.logger)
                inst->functions.logger(inst->functions.componentEnvironment, inst->name,
                                       fmi2Error, "logStatusError",
                                       "serialized state refused: %s", refused);
        }
        pthread_mutex_unlock(&lock);
        if (refused) return fmi2Error;
    }
    return after(c, fn(c, data, size, s));
}

FORWARD_ON(fmi2GetDirectionalDerivative,
        (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
         size_t nz, const fmi2Real dv[], fmi2Real df[]),
        (c, u, nu, z, nz, dv, df))
/* -- the standard input and output derivatives (see fmus/README.md) -------------------
 * A unit takes an input X over a step as a line (its rate input dX) or, for a declared
 * Hermite pair, as the cubic through both ends. fmi2SetRealInputDerivatives(X, order k)
 * is kept for the coming step; fmi2DoStep then sets dX to the mean rate over the step of
 * the host's Taylor polynomial, X' + X'' h / 2 + X''' h^2 / 6 (so the unit's line, or the
 * cubic of a pair whose derivatives are both sent, has the polynomial's values at both
 * ends) and steps. dX keeps that value until the next step, which sets it back to 0 when
 * no derivative of X is sent for it (in the same call as the rates it sets). Values the
 * host sets after its derivatives go with the rates in that one call (fmi2SetReal above).
 * fmi2GetRealOutputDerivatives(Y, 1) reads Y_rate. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[], const fmi2Real v[]) {
    Instance *inst = instance_of(c);
    if (dead(c) || table_state != 1 || !inst || !inst->derivatives) return fmi2Error;
    for (size_t j = 0; j < n; j++)
        if (vr[j] >= n_refs || kind_of[vr[j]] != 'R' || set_of[vr[j]] != 'a' ||
            partner_of[vr[j]] < 0 || order[j] < 1 || order[j] > 3)
            return fmi2Error;
    for (size_t j = 0; j < n; j++) inst->derivatives[3 * vr[j] + (order[j] - 1)] = v[j];
    inst->pending = 1;
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[]) {
    static fmi2GetRealTYPE *get = NULL;
    if (dead(c) || table_state != 1) return fmi2Error;
    if (!get) get = (fmi2GetRealTYPE *)resolve("fmi2GetReal");
    if (!get) return fmi2Error;
    fmi2Status held = settle(c);
    if (held > fmi2Warning) return held;
    for (size_t j = 0; j < n; j++) {
        if (vr[j] >= n_refs || kind_of[vr[j]] != 'R' || set_of[vr[j]] != 'n' ||
            partner_of[vr[j]] < 0 || order[j] != 1)
            return fmi2Error;
        fmi2ValueReference rate = (fmi2ValueReference)partner_of[vr[j]];
        fmi2Status status = after(c, get(c, &rate, 1, &v[j]));
        if (status > fmi2Warning) return status;
    }
    return fmi2OK;
}

/* Before a step of h: the rate input of each input with derivatives set to the mean rate
 * over the step of the host's Taylor polynomial, and those a step before left nonzero set
 * back to 0, all with the host's kept sets in one fmi2SetReal (one call into Python, as a
 * host setting the rate inputs itself makes); the derivatives are then forgotten (they
 * hold for one step). */
static fmi2Status apply_derivatives(fmi2Component c, Instance *inst, double h) {
    int moving = 0;
    for (unsigned vr = 0; vr < n_refs; vr++) {
        double *d = inst->derivatives + 3 * (size_t)vr;
        if (partner_of[vr] < 0 || set_of[vr] != 'a') continue;
        int sent = d[0] != 0 || d[1] != 0 || d[2] != 0;
        if (!sent && inst->moving[vr] != 1 && !(inst->moving[vr] && inst->any_moving == 2))
            continue;
        double value = sent ? d[0] + d[1] * h / 2 + d[2] * h * h / 6 : 0.0;
        hold(inst, (fmi2ValueReference)partner_of[vr], value);
        inst->moving[vr] = value != 0 ? 1 : inst->moving[vr] ? 2 : 0;
        moving |= value != 0;
        d[0] = d[1] = d[2] = 0.0;
    }
    inst->pending = 0;
    inst->any_moving = moving;
    return settle(c);
}
/* A step of negative or non-finite size, or before initialisation, is the caller's error:
 * fmi2Error (pythonfmu took the first and answered fmi2OK). */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    static fmi2DoStepTYPE *fn = NULL;
    if (!(h >= 0.0) || h > 1e300 || dead(c)) return fmi2Error;
    Instance *inst = instance_of(c);
    if (table_state == 1 && inst && !inst->initialized) return fmi2Error; /* not yet */
    if (!fn) fn = (fmi2DoStepTYPE *)resolve("fmi2DoStep");
    if (!fn) return fmi2Error;
    fmi2Status set = inst && inst->derivatives && (inst->pending || inst->any_moving)
                         ? apply_derivatives(c, inst, h) /* the host's, for this step only */
                         : settle(c);
    if (set > fmi2Warning) return set;
    return after(c, fn(c, t, h, no_prior));
}
FORWARD_ON(fmi2CancelStep, (fmi2Component c), (c))
FORWARD_ON(fmi2GetStatus,
        (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
FORWARD_ON(fmi2GetRealStatus,
        (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
FORWARD_ON(fmi2GetIntegerStatus,
        (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))
FORWARD_ON(fmi2GetBooleanStatus,
        (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))
FORWARD_ON(fmi2GetStringStatus,
        (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
