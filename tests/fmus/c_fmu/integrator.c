/*
 * A third-party FMI 2.0 co-simulation FMU written in C (not with pythonfmu) that takes its
 * input's derivative the standard way, for the test that the master sends it: an
 * integrator x' = u, stepped exactly for u(t0 + tau) = u + u' tau (fmi2SetRealInputDerivatives,
 * order 1; held when none is set for the step). Compiled with -DINTERPOLATES=0 it refuses
 * them (its model description, written by the test, then says canInterpolateInputs="false").
 *
 *   Real 0 u (input)  1 x (output)
 */
#ifndef INTERPOLATES
#define INTERPOLATES 1
#endif

typedef struct {
    double u, du, x;
} Data;

#include "real_unit.h"

static void unit_defaults(Data *d) { (void)d; }
static void unit_start(Data *d, double t0) { (void)d, (void)t0; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = d->u;
        else if (vr[i] == 1) v[i] = d->x;
        else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        d->u = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Data *d = &((Instance *)c)->d;
    d->x += d->u * h + 0.5 * d->du * h * h;
    d->du = 0.0; /* a derivative is for the coming step only */
    return fmi2OK;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    if (!INTERPOLATES) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0 || o[i] != 1) return fmi2Error;
        ((Instance *)c)->d.du = v[i];
    }
    return fmi2OK;
}
