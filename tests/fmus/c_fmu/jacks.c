/*
 * A third-party FMI 2.0 co-simulation FMU written in C (not with pythonfmu): a jacking
 * controller that lowers the DSU tops at a speed from a start time until a target stroke,
 * for the test that another tool's controller replaces floatover's Jacking unit in a
 * mating system. It integrates its stroke over each step (its state), and can get and set
 * that state (the event-locating master rolls steps back).
 *
 *   Real 0 speed [m/s] (parameter)  1 t_start [s] (parameter)  2 target [m] (parameter)
 *        3 position [m] (output)     4 velocity [m/s] (output)
 */
typedef struct {
    double speed, t_start, target, time, position;
} Data;

#include "real_unit.h"

static void unit_defaults(Data *d) {
    d->speed = 0.001;
    d->target = 1.0;
}
static void unit_start(Data *d, double t0) { d->time = t0; }

static int moving(const Data *d) { return d->time >= d->t_start && d->position < d->target; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = d->speed; break;
        case 1: v[i] = d->t_start; break;
        case 2: v[i] = d->target; break;
        case 3: v[i] = d->position; break;
        case 4: v[i] = moving(d) ? d->speed : 0.0; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Data *d = &((Instance *)c)->d;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: d->speed = v[i]; break;
        case 1: d->t_start = v[i]; break;
        case 2: d->target = v[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Data *d = &((Instance *)c)->d;
    double t1 = t + h, from = t > d->t_start ? t : d->t_start;
    if (t1 > from) {
        d->position += d->speed * (t1 - from);
        if (d->position > d->target) d->position = d->target;
    }
    d->time = t1;
    return fmi2OK;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    return fmi2Error; /* no inputs */
}
