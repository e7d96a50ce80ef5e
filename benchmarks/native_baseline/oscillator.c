/* oscillator.c: a trivial native FMI 2.0 Co-Simulation FMU, the baseline of bench_native.py.
 *
 * A 2-state damped oscillator x'' = u1 - u2 x' - x, stepped like MaggiRobotNative (RK4, sub-steps
 * <= 1 ms), with 2 inputs (vr 0, 1) and 2 outputs x, v (vr 2, 3). Only what a benchmark needs:
 * no checks beyond the GUID, no FMU state. Not part of the product.
 */
#include <math.h>
#include <string.h>

#include "fmi2Functions.h"

#define OSC_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"

typedef struct {
    double u[2], x[2], t;
    fmi2CallbackFunctions cb;
} osc;

static void rhs(const osc *o, const double x[2], double dx[2])
{
    dx[0] = x[1];
    dx[1] = o->u[0] - o->u[1] * x[1] - x[0];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean l, size_t n, const fmi2String cat[])
{
    (void)c, (void)l, (void)n, (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *f, fmi2Boolean vis, fmi2Boolean log)
{
    osc *o;
    (void)name, (void)type, (void)res, (void)vis, (void)log;
    if (f == NULL || f->allocateMemory == NULL || guid == NULL || strcmp(guid, OSC_GUID) != 0) return NULL;
    o = (osc *)f->allocateMemory(1, sizeof(osc));
    if (o == NULL) return NULL;
    memset(o, 0, sizeof *o);
    o->cb = *f;
    o->x[0] = 1.0;
    return o;
}

void fmi2FreeInstance(fmi2Component c)
{
    osc *o = (osc *)c;
    if (o) o->cb.freeMemory(o);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd,
                               fmi2Real t1)
{
    (void)td, (void)tol, (void)sd, (void)t1;
    ((osc *)c)->t = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    osc *o = (osc *)c;
    o->u[0] = o->u[1] = o->x[1] = o->t = 0.0;
    o->x[0] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    osc *o = (osc *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] > 3) return fmi2Error;
        v[i] = vr[i] < 2 ? o->u[vr[i]] : o->x[vr[i] - 2];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    osc *o = (osc *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] > 1 || !isfinite(v[i])) return fmi2Error;
        o->u[vr[i]] = v[i];
    }
    return fmi2OK;
}

#define UNSUPPORTED_GET(fn, T)                                                          \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[])     \
    {                                                                                   \
        (void)c, (void)vr, (void)v;                                                     \
        return n ? fmi2Error : fmi2OK;                                                  \
    }
#define UNSUPPORTED_SET(fn, T)                                                          \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) \
    {                                                                                   \
        (void)c, (void)vr, (void)v;                                                     \
        return n ? fmi2Error : fmi2OK;                                                  \
    }
UNSUPPORTED_GET(fmi2GetInteger, fmi2Integer)
UNSUPPORTED_GET(fmi2GetBoolean, fmi2Boolean)
UNSUPPORTED_GET(fmi2GetString, fmi2String)
UNSUPPORTED_SET(fmi2SetInteger, fmi2Integer)
UNSUPPORTED_SET(fmi2SetBoolean, fmi2Boolean)
UNSUPPORTED_SET(fmi2SetString, fmi2String)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    (void)c, (void)s, (void)n;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    (void)c, (void)s, (void)b, (void)n;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{
    (void)c, (void)s, (void)b, (void)n;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[],
                                        fmi2Real du[])
{
    (void)c, (void)u, (void)nu, (void)k, (void)nk, (void)dk, (void)du;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[])
{
    (void)c, (void)vr, (void)o, (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[])
{
    (void)c, (void)vr, (void)o, (void)v;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet)
{
    osc *o = (osc *)c;
    double k1[2], k2[2], k3[2], k4[2], xt[2], hs;
    long n, k;
    int i;
    (void)noSet;
    if (!(h > 0.0) || !isfinite(h) || h > 1e4) return fmi2Error;
    n = (long)ceil(h / 1e-3 - 1e-9);
    if (n < 1) n = 1;
    hs = h / (double)n;
    for (k = 0; k < n; k++) {
        rhs(o, o->x, k1);
        for (i = 0; i < 2; i++) xt[i] = o->x[i] + 0.5 * hs * k1[i];
        rhs(o, xt, k2);
        for (i = 0; i < 2; i++) xt[i] = o->x[i] + 0.5 * hs * k2[i];
        rhs(o, xt, k3);
        for (i = 0; i < 2; i++) xt[i] = o->x[i] + hs * k3[i];
        rhs(o, xt, k4);
        for (i = 0; i < 2; i++) o->x[i] += hs / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    o->t = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
    (void)c, (void)s, (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((osc *)c)->t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    (void)c, (void)s, (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    (void)c, (void)s, (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    (void)c, (void)s, (void)v;
    return fmi2Discard;
}
