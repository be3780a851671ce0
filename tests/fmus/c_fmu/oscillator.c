/*
 * A third-party FMI 2.0 co-simulation FMU written in C (not with pythonfmu), for the
 * master's interop tests: an undamped oscillator x'' = -omega^2 x + u, stepped exactly
 * for an input held over the step, with Integer and Boolean outputs.
 *
 *   Real    0 omega (parameter)  1 x0 (parameter)  2 u (input)  3 x  4 v (outputs)
 *   Integer 0 crossings (sign changes of x at communication points, from first_count)
 *           1 steps  2 first_count (parameter)  3 gear (Enumeration parameter: the
 *           frequency is gear x omega; items Slow = 1, Fast = 2)
 *   Boolean 0 positive (x > 0, or x <= 0 when invert)  1 invert (parameter)
 *   String  0 label (parameter)  1 tag (output: the label)
 *
 * Compiled with -DWITH_STATE=1 it can get and set its state; with 0 it cannot, and
 * those calls return fmi2Error. Compiled with -DFATAL_AT=T, fmi2DoStep returns fmi2Fatal
 * once t >= T, and any FMI call after that aborts the process (FMI 2.0 allows none).
 * Compiled with -DTERMINATE_AT=T it ends its simulation as the Reference FMU Stair does: a
 * step past T returns fmi2Discard, after which fmi2GetBooleanStatus(fmi2Terminated) is
 * true and fmi2GetRealStatus(fmi2LastSuccessfulTime) is the step's start.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef WITH_STATE
#define WITH_STATE 1
#endif

static int fatal = 0;
#define GUARD \
    if (fatal) abort();

typedef struct {
    double omega, x0, u, x, v;
    int crossings, steps, first, invert, terminated, gear;
    double last_time;
    char label[64];
} Data;

typedef struct {
    Data d;
    fmi2CallbackFunctions cb;
    char name[128];
} Instance;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->cb = *cb;
    strncpy(m->name, name ? name : "", sizeof m->name - 1);
    m->d.omega = 1.0;
    m->d.gear = 1;
    m->d.x0 = 1.0;
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    GUARD
    free(c);
}
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String k[]) {
    GUARD
    return fmi2OK;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real stop) {
    GUARD
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    GUARD
    return fmi2OK;
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    GUARD
    Data *d = &((Instance *)c)->d;
    d->x = d->x0;
    d->v = 0.0;
    d->crossings = d->first;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) {
    GUARD
    return fmi2OK;
}
fmi2Status fmi2Reset(fmi2Component c) {
    GUARD
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = d->omega; break;
        case 1: v[i] = d->x0; break;
        case 2: v[i] = d->u; break;
        case 3: v[i] = d->x; break;
        case 4: v[i] = d->v; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: d->omega = v[i]; break;
        case 1: d->x0 = v[i]; break;
        case 2: d->u = v[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = d->crossings;
        else if (vr[i] == 1) v[i] = d->steps;
        else if (vr[i] == 2) v[i] = d->first;
        else if (vr[i] == 3) v[i] = d->gear;
        else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 2) d->first = v[i];
        else if (vr[i] == 3 && (v[i] == 1 || v[i] == 2)) d->gear = v[i];
        else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = (d->x > 0) != (d->invert != 0);
        else if (vr[i] == 1) v[i] = d->invert;
        else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 1) return fmi2Error;
        d->invert = v[i] != 0;
    }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 1) return fmi2Error;
        v[i] = d->label;
    }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    GUARD
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        strncpy(d->label, v[i] ? v[i] : "", sizeof d->label - 1);
        d->label[sizeof d->label - 1] = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    GUARD
#ifdef FATAL_AT
    if (t + h >= FATAL_AT) {
        fatal = 1;
        return fmi2Fatal;
    }
#endif
    Data *d = &((Instance *)c)->d;
#ifdef TERMINATE_AT
    if (d->terminated) return fmi2Error;
    if (t + h > TERMINATE_AT + 1e-9) {
        d->terminated = 1;
        d->last_time = t;
        return fmi2Discard;
    }
#endif
    double w = d->omega * d->gear, rest = d->u / (w * w), y = d->x - rest;
    double cs = cos(w * h), sn = sin(w * h);
    double x = rest + y * cs + d->v / w * sn;
    double v = -y * w * sn + d->v * cs;
    if ((x > 0) != (d->x > 0)) d->crossings++;
    d->x = x;
    d->v = v;
    d->steps++;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    GUARD
#if WITH_STATE
    Data *copy = *s ? (Data *)*s : malloc(sizeof(Data));
    if (!copy) return fmi2Error;
    *copy = ((Instance *)c)->d;
    *s = copy;
    return fmi2OK;
#else
    return fmi2Error;
#endif
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    GUARD
#if WITH_STATE
    ((Instance *)c)->d = *(Data *)s;
    return fmi2OK;
#else
    return fmi2Error;
#endif
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    GUARD
#if WITH_STATE
    free(*s);
    *s = NULL;
    return fmi2OK;
#else
    return fmi2Error;
#endif
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real df[]) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer o[], fmi2Real v[]) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    GUARD
    Data *d = &((Instance *)c)->d;
    if (k != fmi2LastSuccessfulTime || !d->terminated) return fmi2Error;
    *v = d->last_time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    GUARD
    return fmi2Error;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    GUARD
    if (k != fmi2Terminated) return fmi2Error;
    *v = ((Instance *)c)->d.terminated ? fmi2True : fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    GUARD
    return fmi2Error;
}
