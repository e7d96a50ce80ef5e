/* maggi_fmi2.c: FMI 2.0 Model Exchange and Co-Simulation interface of MaggiRobotNative.
 *
 * Hand-written for maggibot from the FMI 2.0.4 specification; the physics is in the generated
 * generated/maggi_model.c (see maggibot.symbolic.codegen_c). The FMI headers are the standard's (fmi2Functions.h).
 *
 * Co-Simulation: fmi2DoStep integrates with the classical 4th-order Runge-Kutta method in n
 * equal sub-steps, n = ceil(h / MAGGI_HMAX), so no sub-step exceeds MAGGI_HMAX = 1 ms. The
 * inputs M1, M2 are held constant over a communication step.
 * Model Exchange: 7 continuous states, no event indicators, no time or state events.
 *
 * Bad calls (non-finite inputs, non-physical parameters, wrong GUID, calls out of order, unknown
 * value references) return fmi2Error and log a message naming the problem; the instance is left
 * as it was, so the master may correct the call or restore a saved FMU state.
 */
#if defined(__unix__) || defined(__APPLE__)
#define _GNU_SOURCE /* dladdr, RTLD_NODELETE */
#include <dlfcn.h>
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "generated/maggi_model.h"

#define MAGGI_HMAX 1.0e-3           /* maximum RK4 sub-step of fmi2DoStep [s] */
#define MAGGI_MAX_SUBSTEPS 10000000 /* longest communication step: 1e4 s */
#define MAGGI_STATE_MAGIC 0x4d414747u /* "MAGG" */
/* Smooth rolling model near a zero wheel rate, where the tanh makes the ODE stiff: sub-steps
 * of h <= MAGGI_STIFF_STEP / stiffness while a wheel rate may come within
 * MAGGI_FLAT_TANH * rolling_eps of zero during the step.  The rule and its constants are those
 * of maggibot.core.integrator.smooth_substeps, and stiffness (maggi_setup) is printed from
 * maggibot.symbolic.derivation.smooth_stiffness, the expression MaggiRobot.fmu evaluates too
 * (maggibot.core.model.Dynamics.stiffness): one bound for both FMUs. */
#define MAGGI_STIFF_STEP 0.01
#define MAGGI_FLAT_TANH 8.0

typedef enum {
    MODE_INSTANTIATED,
    MODE_INIT,
    MODE_EVENT,      /* ME event mode */
    MODE_CONTINUOUS, /* ME continuous-time mode */
    MODE_STEP,       /* CS: initialised, between steps */
    MODE_TERMINATED,
    MODE_ERROR
} maggi_mode;

#define M_INSTANTIATED (1u << MODE_INSTANTIATED)
#define M_INIT (1u << MODE_INIT)
#define M_EVENT (1u << MODE_EVENT)
#define M_CONTINUOUS (1u << MODE_CONTINUOUS)
#define M_STEP (1u << MODE_STEP)
#define M_TERMINATED (1u << MODE_TERMINATED)
#define M_ERROR (1u << MODE_ERROR)
#define M_ANY 0xffu

/* Everything a snapshot (fmi2GetFMUstate) must hold. */
typedef struct {
    unsigned int magic;
    unsigned int size;
    maggi_mode mode;
    double value[MAGGI_NV]; /* Real variables by value reference: inputs and parameters */
    int rolling_model;
    double x[MAGGI_NX];
    double time;
    double t_start;
    int consts_valid;
    maggi_consts c;
    int slipping[2]; /* wheel i's slip_margin was negative at the last check (warn once per crossing) */
} maggi_data;

typedef struct {
    maggi_data d;
    fmi2Type type;
    char name[128];
    fmi2CallbackFunctions cb;
    int logging_on;
} maggi_instance;

static void log_msg(maggi_instance *m, fmi2Status status, const char *category, const char *fmt, ...)
{
    char buf[512], esc[1024];
    size_t i, j;
    va_list ap;
    if (m == NULL || m->cb.logger == NULL) return;
    if (status == fmi2OK && !m->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* The message is passed as the format itself (with '%' doubled): loggers that cannot read
     * variadic arguments (e.g. Python hosts) still see the text. */
    for (i = 0, j = 0; buf[i] != '\0' && j + 2 < sizeof esc; i++) {
        if (buf[i] == '%') esc[j++] = '%';
        esc[j++] = buf[i];
    }
    esc[j] = '\0';
    m->cb.logger(m->cb.componentEnvironment, m->name, status, category, esc);
}

static fmi2Status fail(maggi_instance *m, const char *fmt, ...)
{
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_msg(m, fmi2Error, "logStatusError", "%s", buf);
    return fmi2Error;
}

static const char *mode_name(maggi_mode mode)
{
    static const char *const names[] = {"instantiated", "initialization mode", "event mode",
                                        "continuous-time mode", "step mode", "terminated", "error"};
    return names[mode];
}

/* 0 if the call is allowed in the current mode, else logs and returns -1. */
static int allowed(maggi_instance *m, const char *fn, unsigned int modes)
{
    if (modes & (1u << m->d.mode)) return 0;
    fail(m, "%s: not allowed in %s", fn, mode_name(m->d.mode));
    return -1;
}

static void set_defaults(maggi_data *d)
{
    unsigned int i;
    memset(d, 0, sizeof *d);
    d->magic = MAGGI_STATE_MAGIC;
    d->size = (unsigned int)sizeof *d;
    d->mode = MODE_INSTANTIATED;
    for (i = 0; i < MAGGI_NV; i++) d->value[i] = maggi_start[i];
    d->rolling_model = (int)maggi_start[MAGGI_VR_rolling_model];
    d->consts_valid = 0;
}

/* Check the parameters and compute the constants if needed; 0 on success. */
static int ensure_consts(maggi_instance *m)
{
    maggi_params p;
    char msg[256];
    if (m->d.consts_valid) return 0;
    maggi_params_from_values(m->d.value, m->d.rolling_model, &p);
    if (maggi_check_params(&p, msg, sizeof msg) != 0) {
        fail(m, "%s", msg);
        return -1;
    }
    maggi_setup(&p, &m->d.c);
    m->d.consts_valid = 1;
    return 0;
}

static void states_from_start(maggi_data *d)
{
    unsigned int i;
    for (i = 0; i < MAGGI_NX; i++) d->x[i] = d->value[maggi_vr_state0[i]];
}

static int before_exit_init(const maggi_data *d)
{
    return d->mode == MODE_INSTANTIATED || d->mode == MODE_INIT;
}

static int all_finite(const double *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* The slip check: a warning once per crossing when a wheel's slip_margin goes negative (the
 * no-slip model no longer holds; the outputs keep their values and the model goes on), an info
 * line (logging on) when it is back >= 0. At state x with cb, sb = cos, sin of x[2] and
 * dx = maggi_rhs_cs(x), time t. The test is mu_req^2 > mu^2 (maggi_mu_req_sq, no sqrt, none of
 * the other outputs); the outputs are computed only for the message of a crossing. */
static void check_slip(maggi_instance *m, const double x[MAGGI_NX], double cb, double sb,
                       const double dx[MAGGI_NX], double t)
{
    const double M1 = m->d.value[MAGGI_VR_M1], M2 = m->d.value[MAGGI_VR_M2], mu = m->d.value[MAGGI_VR_mu];
    double q[2], y[MAGGI_NY];
    int i, have_y = 0;
    maggi_mu_req_sq(&m->d.c, x, M1, M2, dx, q);
    for (i = 0; i < 2; i++) {
        const int slips = q[i] > mu * mu;
        if (isnan(q[i]) || slips == m->d.slipping[i]) continue;
        if (!have_y) {
            maggi_outputs_cs(&m->d.c, x, cb, sb, M1, M2, dx, y);
            have_y = 1;
        }
        m->d.slipping[i] = slips;
        if (slips)
            log_msg(m, fmi2Warning, "logStatusWarning",
                    "wheel %d slips at t=%.9g s: mu_req%d=%.6g exceeds the floor's mu=%.6g "
                    "(slip_margin%d=%.6g < 0); the no-slip model no longer holds",
                    i + 1, t, i + 1, y[MAGGI_Y_mu_req1 + i], mu, i + 1, y[MAGGI_Y_slip_margin1 + i]);
        else
            log_msg(m, fmi2OK, "logAll", "wheel %d grips again at t=%.9g s: mu_req%d=%.6g <= mu=%.6g", i + 1, t,
                    i + 1, y[MAGGI_Y_mu_req1 + i], mu);
    }
}

/* Model exchange: the slip check at the current state, time and inputs. */
static void check_slip_now(maggi_instance *m)
{
    double dx[MAGGI_NX];
    const double cb = cos(m->d.x[2]), sb = sin(m->d.x[2]);
    if (!m->d.consts_valid) return;
    maggi_rhs_cs(&m->d.c, m->d.x, cb, sb, m->d.value[MAGGI_VR_M1], m->d.value[MAGGI_VR_M2], dx);
    check_slip(m, m->d.x, cb, sb, dx, m->d.time);
}

/* ---------------------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    maggi_instance *m = (maggi_instance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    static const char *const known[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                        "logStatusFatal", "logAll"};
    for (i = 0; i < nCategories; i++) {
        size_t j;
        int ok = 0;
        for (j = 0; categories[i] != NULL && j < sizeof known / sizeof known[0]; j++)
            if (strcmp(categories[i], known[j]) == 0) ok = 1;
        if (!ok)
            return fail(m, "fmi2SetDebugLogging: unknown log category '%s'",
                        categories[i] ? categories[i] : "(null)");
    }
    m->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

/* Keep this library loaded for the life of the process (as MaggiRobot.fmu does): a host that
 * unloads it after fmi2FreeInstance (fmpy's freeInstance does) and then calls the function
 * pointers it still holds (a second fmi2Instantiate on the same FMU2Slave) would jump into
 * unmapped memory. Re-opening the loaded library with RTLD_NODELETE makes the unload a no-op. */
static void pin_library(void)
{
#if defined(RTLD_NODELETE) && defined(RTLD_NOLOAD)
    static int pinned = 0;
    Dl_info info;
    if (pinned) return;
    if (dladdr((void *)&pin_library, &info) != 0 && info.dli_fname != NULL &&
        dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) != NULL)
        pinned = 1;
#endif
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    maggi_instance *m;
    pin_library();
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, "MaggiRobotNative", fmi2Error,
                              "logStatusError", "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MAGGI_GUID) != 0) {
        if (functions->logger) {
            char buf[256];
            snprintf(buf, sizeof buf, "fmi2Instantiate: wrong GUID %.100s (this FMU is %s)",
                     fmuGUID ? fmuGUID : "(null)", MAGGI_GUID);
            if (strchr(buf, '%') == NULL)
                functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError", buf);
        }
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "fmi2Instantiate: unknown fmuType (neither Model Exchange nor Co-Simulation)");
        return NULL;
    }
    m = (maggi_instance *)functions->allocateMemory(1, sizeof(maggi_instance));
    if (m == NULL) return NULL;
    memset(m, 0, sizeof *m);
    m->cb = *functions;
    m->type = fmuType;
    m->logging_on = loggingOn ? 1 : 0;
    strncpy(m->name, instanceName, sizeof m->name - 1);
    set_defaults(&m->d);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return;
    m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    maggi_instance *m = (maggi_instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2SetupExperiment", M_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) return fail(m, "fmi2SetupExperiment: startTime=%g must be finite", startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(m, "fmi2SetupExperiment: stopTime=%g must be >= startTime=%g", stopTime, startTime);
    m->d.t_start = startTime;
    m->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2EnterInitializationMode", M_INSTANTIATED)) return fmi2Error;
    m->d.mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    maggi_instance *m = (maggi_instance *)c;
    unsigned int j;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2ExitInitializationMode", M_INIT)) return fmi2Error;
    if (ensure_consts(m)) return fmi2Error;
    for (j = 0; j < MAGGI_NX; j++) {
        unsigned int k = maggi_vr_state0[j];
        if (!isfinite(m->d.value[k]))
            return fail(m, "parameter %s=%g %s: must be finite", maggi_name[k], m->d.value[k], maggi_unit[k]);
    }
    states_from_start(&m->d);
    m->d.time = m->d.t_start;
    m->d.mode = m->type == fmi2ModelExchange ? MODE_EVENT : MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2Terminate", M_EVENT | M_CONTINUOUS | M_STEP)) return fmi2Error;
    m->d.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    set_defaults(&m->d);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------- */
static int check_vrs(maggi_instance *m, const char *fn, const fmi2ValueReference vr[], size_t nvr,
                     int type)
{
    size_t i;
    if (nvr > 0 && vr == NULL) {
        fail(m, "%s: vr is NULL", fn);
        return -1;
    }
    for (i = 0; i < nvr; i++) {
        unsigned int k = vr[i];
        int is_real = k >= MAGGI_NV ? (k < MAGGI_NV + 2) : maggi_type[k] == MAGGI_REAL;
        int ok = type == MAGGI_REAL ? is_real : (k < MAGGI_NV && maggi_type[k] == type);
        if (!ok) {
            fail(m, "%s: no %s variable with value reference %u", fn,
                 type == MAGGI_REAL ? "Real" : "Integer", k);
            return -1;
        }
    }
    return 0;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    maggi_instance *m = (maggi_instance *)c;
    double x[MAGGI_NX], y[MAGGI_NY], dx[MAGGI_NX];
    int have_y = 0;
    size_t i;
    unsigned int j;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2GetReal", M_ANY & ~M_INSTANTIATED)) return fmi2Error;
    if (check_vrs(m, "fmi2GetReal", vr, nvr, MAGGI_REAL)) return fmi2Error;
    if (nvr > 0 && value == NULL) return fail(m, "fmi2GetReal: value is NULL");
    memcpy(x, m->d.x, sizeof x);
    if (before_exit_init(&m->d))
        for (j = 0; j < MAGGI_NX; j++) x[j] = m->d.value[maggi_vr_state0[j]];
    for (i = 0; i < nvr; i++) {
        unsigned int k = vr[i];
        if (k < MAGGI_NV && maggi_causality[k] != MAGGI_OUTPUT) {
            value[i] = m->d.value[k];
            continue;
        }
        for (j = 0; j < MAGGI_NX; j++)
            if (maggi_vr_state[j] == k) break;
        if (j < MAGGI_NX) { /* a state: no need to evaluate the model */
            value[i] = x[j];
            if (!isfinite(value[i])) return fail(m, "fmi2GetReal: %s is not finite", maggi_name[k]);
            continue;
        }
        if (!have_y) {
            if (ensure_consts(m)) return fmi2Error;
            maggi_outputs(&m->d.c, x, m->d.value[MAGGI_VR_M1], m->d.value[MAGGI_VR_M2], y);
            maggi_rhs(&m->d.c, x, m->d.value[MAGGI_VR_M1], m->d.value[MAGGI_VR_M2], dx);
            have_y = 1;
        }
        if (k == MAGGI_VR_der_xA) {
            value[i] = dx[0];
        } else if (k == MAGGI_VR_der_yA) {
            value[i] = dx[1];
        } else {
            value[i] = NAN;
            for (j = 0; j < MAGGI_NY; j++)
                if (maggi_vr_derived[j] == k) value[i] = y[j];
        }
        if (!isfinite(value[i]))
            return fail(m, "fmi2GetReal: %s is not finite (state or inputs out of range)",
                        k < MAGGI_NV ? maggi_name[k] : "a derivative");
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    maggi_instance *m = (maggi_instance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2GetInteger", M_ANY & ~M_INSTANTIATED)) return fmi2Error;
    if (check_vrs(m, "fmi2GetInteger", vr, nvr, MAGGI_INTEGER)) return fmi2Error;
    if (nvr > 0 && value == NULL) return fail(m, "fmi2GetInteger: value is NULL");
    for (i = 0; i < nvr; i++) value[i] = m->d.rolling_model;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    maggi_instance *m = (maggi_instance *)c;
    (void)vr;
    (void)value;
    if (m == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return fail(m, "fmi2GetBoolean: no Boolean variable with value reference %u", vr ? vr[0] : 0u);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    maggi_instance *m = (maggi_instance *)c;
    (void)value;
    if (m == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return fail(m, "fmi2GetString: no String variable with value reference %u", vr ? vr[0] : 0u);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    maggi_instance *m = (maggi_instance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2SetReal", M_INSTANTIATED | M_INIT | M_EVENT | M_CONTINUOUS | M_STEP))
        return fmi2Error;
    if (check_vrs(m, "fmi2SetReal", vr, nvr, MAGGI_REAL)) return fmi2Error;
    if (nvr > 0 && value == NULL) return fail(m, "fmi2SetReal: value is NULL");
    /* check everything first, so a refused call changes nothing */
    for (i = 0; i < nvr; i++) {
        unsigned int k = vr[i];
        if (k >= MAGGI_NV || maggi_causality[k] == MAGGI_OUTPUT)
            return fail(m, "fmi2SetReal: %s is an output and cannot be set",
                        k < MAGGI_NV ? maggi_name[k] : "a derivative");
        if (maggi_causality[k] == MAGGI_PARAMETER && !before_exit_init(&m->d))
            return fail(m, "fmi2SetReal: parameter %s is fixed; set it before fmi2ExitInitializationMode",
                        maggi_name[k]);
        if (maggi_causality[k] == MAGGI_INPUT && !isfinite(value[i]))
            return fail(m, "fmi2SetReal: input %s=%g %s must be finite", maggi_name[k], value[i],
                        maggi_unit[k]);
    }
    for (i = 0; i < nvr; i++) {
        m->d.value[vr[i]] = value[i];
        if (maggi_causality[vr[i]] == MAGGI_PARAMETER) m->d.consts_valid = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    maggi_instance *m = (maggi_instance *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2SetInteger", M_INSTANTIATED | M_INIT)) return fmi2Error;
    if (check_vrs(m, "fmi2SetInteger", vr, nvr, MAGGI_INTEGER)) return fmi2Error;
    if (nvr > 0 && value == NULL) return fail(m, "fmi2SetInteger: value is NULL");
    for (i = 0; i < nvr; i++)
        if (value[i] != 0 && value[i] != 1)
            return fail(m, "parameter rolling_model=%d: must be one of 0 (paper), 1 (smooth)", (int)value[i]);
    for (i = 0; i < nvr; i++) m->d.rolling_model = value[i];
    m->d.consts_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    maggi_instance *m = (maggi_instance *)c;
    (void)value;
    if (m == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return fail(m, "fmi2SetBoolean: no Boolean variable with value reference %u", vr ? vr[0] : 0u);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    maggi_instance *m = (maggi_instance *)c;
    (void)value;
    if (m == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return fail(m, "fmi2SetString: no String variable with value reference %u", vr ? vr[0] : 0u);
}

/* ---------------------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    maggi_instance *m = (maggi_instance *)c;
    maggi_data *s;
    if (m == NULL) return fmi2Error;
    if (FMUstate == NULL) return fail(m, "fmi2GetFMUstate: FMUstate is NULL");
    s = (maggi_data *)*FMUstate;
    if (s == NULL) {
        s = (maggi_data *)m->cb.allocateMemory(1, sizeof(maggi_data));
        if (s == NULL) return fail(m, "fmi2GetFMUstate: out of memory");
    }
    *s = m->d;
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    maggi_instance *m = (maggi_instance *)c;
    const maggi_data *s = (const maggi_data *)FMUstate;
    if (m == NULL) return fmi2Error;
    if (s == NULL || s->magic != MAGGI_STATE_MAGIC || s->size != sizeof(maggi_data))
        return fail(m, "fmi2SetFMUstate: not a state of this FMU");
    m->d = *s;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (FMUstate == NULL) return fmi2OK;
    if (*FMUstate != NULL) m->cb.freeMemory(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    maggi_instance *m = (maggi_instance *)c;
    (void)FMUstate;
    if (m == NULL) return fmi2Error;
    if (size == NULL) return fail(m, "fmi2SerializedFMUstateSize: size is NULL");
    *size = sizeof(maggi_data);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    maggi_instance *m = (maggi_instance *)c;
    const maggi_data *s = (const maggi_data *)FMUstate;
    if (m == NULL) return fmi2Error;
    if (s == NULL || s->magic != MAGGI_STATE_MAGIC) return fail(m, "fmi2SerializeFMUstate: not a state of this FMU");
    if (serializedState == NULL || size < sizeof(maggi_data))
        return fail(m, "fmi2SerializeFMUstate: buffer of %zu bytes, need %zu", size, sizeof(maggi_data));
    memcpy(serializedState, s, sizeof(maggi_data));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    maggi_instance *m = (maggi_instance *)c;
    maggi_data tmp;
    if (m == NULL) return fmi2Error;
    if (serializedState == NULL || FMUstate == NULL || size != sizeof(maggi_data))
        return fail(m, "fmi2DeSerializeFMUstate: %zu bytes is not a serialized state of this FMU (%zu)",
                    size, sizeof(maggi_data));
    memcpy(&tmp, serializedState, sizeof tmp);
    if (tmp.magic != MAGGI_STATE_MAGIC || tmp.size != sizeof(maggi_data) || tmp.mode > MODE_ERROR)
        return fail(m, "fmi2DeSerializeFMUstate: not a serialized state of this FMU");
    if (*FMUstate == NULL) {
        *FMUstate = m->cb.allocateMemory(1, sizeof(maggi_data));
        if (*FMUstate == NULL) return fail(m, "fmi2DeSerializeFMUstate: out of memory");
    }
    memcpy(*FMUstate, &tmp, sizeof tmp);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fail((maggi_instance *)c, "fmi2GetDirectionalDerivative: not provided by this FMU");
}

/* ---------------------------------------------------------------------------------------- */
/* Model Exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2EnterEventMode", M_EVENT | M_CONTINUOUS)) return fmi2Error;
    m->d.mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2NewDiscreteStates", M_EVENT)) return fmi2Error;
    if (info == NULL) return fail(m, "fmi2NewDiscreteStates: fmi2EventInfo is NULL");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2EnterContinuousTimeMode", M_EVENT)) return fmi2Error;
    check_slip_now(m);
    m->d.mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    maggi_instance *m = (maggi_instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2CompletedIntegratorStep", M_CONTINUOUS)) return fmi2Error;
    check_slip_now(m);
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2SetTime", M_EVENT | M_CONTINUOUS)) return fmi2Error;
    if (!isfinite(time)) return fail(m, "fmi2SetTime: time=%g must be finite", time);
    m->d.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2SetContinuousStates", M_CONTINUOUS)) return fmi2Error;
    if (nx != MAGGI_NX || x == NULL) return fail(m, "fmi2SetContinuousStates: expected %d states, got %zu", MAGGI_NX, nx);
    if (!all_finite(x, nx)) return fail(m, "fmi2SetContinuousStates: states must be finite");
    memcpy(m->d.x, x, sizeof m->d.x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    maggi_instance *m = (maggi_instance *)c;
    double x[MAGGI_NX];
    unsigned int j;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2GetDerivatives", M_INIT | M_EVENT | M_CONTINUOUS | M_TERMINATED | M_ERROR))
        return fmi2Error;
    if (nx != MAGGI_NX || derivatives == NULL)
        return fail(m, "fmi2GetDerivatives: expected %d states, got %zu", MAGGI_NX, nx);
    if (ensure_consts(m)) return fmi2Error;
    memcpy(x, m->d.x, sizeof x);
    if (before_exit_init(&m->d))
        for (j = 0; j < MAGGI_NX; j++) x[j] = m->d.value[maggi_vr_state0[j]];
    maggi_rhs(&m->d.c, x, m->d.value[MAGGI_VR_M1], m->d.value[MAGGI_VR_M2], derivatives);
    if (!all_finite(derivatives, nx)) return fail(m, "fmi2GetDerivatives: derivatives are not finite");
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    maggi_instance *m = (maggi_instance *)c;
    (void)eventIndicators;
    if (m == NULL) return fmi2Error;
    if (ni != 0) return fail(m, "fmi2GetEventIndicators: this FMU has no event indicators, asked for %zu", ni);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    maggi_instance *m = (maggi_instance *)c;
    unsigned int j;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2GetContinuousStates", M_INIT | M_EVENT | M_CONTINUOUS | M_TERMINATED | M_ERROR))
        return fmi2Error;
    if (nx != MAGGI_NX || x == NULL) return fail(m, "fmi2GetContinuousStates: expected %d states, got %zu", MAGGI_NX, nx);
    for (j = 0; j < MAGGI_NX; j++) x[j] = before_exit_init(&m->d) ? m->d.value[maggi_vr_state0[j]] : m->d.x[j];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    maggi_instance *m = (maggi_instance *)c;
    size_t j;
    if (m == NULL) return fmi2Error;
    if (nx != MAGGI_NX || x_nominal == NULL)
        return fail(m, "fmi2GetNominalsOfContinuousStates: expected %d states, got %zu", MAGGI_NX, nx);
    for (j = 0; j < nx; j++) x_nominal[j] = 1.0;
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------- */
/* Co-Simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail((maggi_instance *)c, "fmi2SetRealInputDerivatives: inputs are held constant over a step "
                                     "(canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail((maggi_instance *)c, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)");
}

/* cos and sin of a stage heading beta0 + d from cb0 = cos(beta0), sb0 = sin(beta0) and the small
 * stage increment d = (h/2 or h) * beta_dot by the angle-addition formulas. For |d| <= MAGGI_TRIG_DMAX
 * the Taylor polynomials of sin d and 1 - cos d below are correctly rounded to within about 0.5 ulp
 * (truncation < 3e-18 relative), so the pair is within ~1 ulp of the exact value, closer than libm
 * applied to the rounded sum beta0 + d; larger |d| (and NaN) take libm. */
#define MAGGI_TRIG_DMAX 0.03125
static inline void stage_trig(double cb0, double sb0, double beta, double d, double *cb, double *sb)
{
    if (fabs(d) <= MAGGI_TRIG_DMAX) {
        const double d2 = d * d;
        const double sd = d + d * d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0 + d2 / 362880.0)));
        const double vd = d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (1.0 / 40320.0 - d2 / 3628800.0))));
        *sb = sb0 + (cb0 * sd - sb0 * vd);
        *cb = cb0 - (sb0 * sd + cb0 * vd);
    } else {
        *cb = cos(beta);
        *sb = sin(beta);
    }
}

/* One classical RK4 sub-step from x with cb0, sb0 = cos, sin of x[2] and k1 = maggi_rhs_cs at x;
 * one libm sine/cosine pair for the four stages (stage_trig). */
static void rk4_step_k1(const maggi_consts *c, double x[MAGGI_NX], double cb0, double sb0,
                        const double k1[MAGGI_NX], double M1, double M2, double h)
{
    double k2[MAGGI_NX], k3[MAGGI_NX], k4[MAGGI_NX], xt[MAGGI_NX];
    double cb, sb;
    int i;
    for (i = 0; i < MAGGI_NX; i++) xt[i] = x[i] + 0.5 * h * k1[i];
    stage_trig(cb0, sb0, xt[2], 0.5 * h * k1[2], &cb, &sb);
    maggi_rhs_cs(c, xt, cb, sb, M1, M2, k2);
    for (i = 0; i < MAGGI_NX; i++) xt[i] = x[i] + 0.5 * h * k2[i];
    stage_trig(cb0, sb0, xt[2], 0.5 * h * k2[2], &cb, &sb);
    maggi_rhs_cs(c, xt, cb, sb, M1, M2, k3);
    for (i = 0; i < MAGGI_NX; i++) xt[i] = x[i] + h * k3[i];
    stage_trig(cb0, sb0, xt[2], h * k3[2], &cb, &sb);
    maggi_rhs_cs(c, xt, cb, sb, M1, M2, k4);
    for (i = 0; i < MAGGI_NX; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

/* One classical RK4 sub-step. */
static void rk4_step(const maggi_consts *c, double x[MAGGI_NX], double M1, double M2, double h)
{
    double k1[MAGGI_NX];
    const double cb0 = cos(x[2]), sb0 = sin(x[2]);
    maggi_rhs_cs(c, x, cb0, sb0, M1, M2, k1);
    rk4_step_k1(c, x, cb0, sb0, k1, M1, M2, h);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    maggi_instance *m = (maggi_instance *)c;
    double x[MAGGI_NX], h, n_real;
    long n, k;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (m == NULL) return fmi2Error;
    if (allowed(m, "fmi2DoStep", M_STEP)) return fmi2Error;
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize))
        return fail(m, "fmi2DoStep: communicationStepSize=%g s must be positive and finite", communicationStepSize);
    if (!isfinite(currentCommunicationPoint) ||
        fabs(currentCommunicationPoint - m->d.time) > 1e-9 * fmax(1.0, fabs(m->d.time)))
        return fail(m, "fmi2DoStep: currentCommunicationPoint=%.17g s but the FMU is at t=%.17g s",
                    currentCommunicationPoint, m->d.time);
    n_real = ceil(communicationStepSize / MAGGI_HMAX - 1e-9);
    if (n_real > MAGGI_MAX_SUBSTEPS)
        return fail(m, "fmi2DoStep: communicationStepSize=%g s is longer than the maximum %g s",
                    communicationStepSize, MAGGI_MAX_SUBSTEPS * MAGGI_HMAX);
    if (m->d.c.rolling_model == 1) {
        double dx[MAGGI_NX], closest;
        maggi_rhs(&m->d.c, m->d.x, m->d.value[MAGGI_VR_M1], m->d.value[MAGGI_VR_M2], dx);
        closest = fmin(fabs(m->d.x[5]) - 2.0 * fabs(dx[5]) * communicationStepSize,
                       fabs(m->d.x[6]) - 2.0 * fabs(dx[6]) * communicationStepSize);
        if (closest < MAGGI_FLAT_TANH * m->d.value[MAGGI_VR_rolling_eps])
            n_real = fmax(n_real, ceil(communicationStepSize * m->d.c.stiffness / MAGGI_STIFF_STEP));
        if (n_real > MAGGI_MAX_SUBSTEPS)
            return fail(m, "fmi2DoStep: communicationStepSize=%g s needs more than %d sub-steps "
                           "(smooth rolling model near zero wheel rate); use shorter steps",
                        communicationStepSize, MAGGI_MAX_SUBSTEPS);
    }
    n = n_real < 1.0 ? 1 : (long)n_real;
    h = communicationStepSize / (double)n;
    memcpy(x, m->d.x, sizeof x);
    {
        /* the slip check at the communication point shares the first stage's derivatives */
        const double M1 = m->d.value[MAGGI_VR_M1], M2 = m->d.value[MAGGI_VR_M2];
        const double cb0 = cos(x[2]), sb0 = sin(x[2]);
        double k1[MAGGI_NX];
        maggi_rhs_cs(&m->d.c, x, cb0, sb0, M1, M2, k1);
        check_slip(m, x, cb0, sb0, k1, currentCommunicationPoint);
        rk4_step_k1(&m->d.c, x, cb0, sb0, k1, M1, M2, h);
        for (k = 1; k < n; k++) rk4_step(&m->d.c, x, M1, M2, h);
    }
    if (!all_finite(x, MAGGI_NX))
        return fail(m, "fmi2DoStep: the state became non-finite on [%g, %g] s; step refused",
                    currentCommunicationPoint, currentCommunicationPoint + communicationStepSize);
    memcpy(m->d.x, x, sizeof x);
    m->d.time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return fail((maggi_instance *)c, "fmi2CancelStep: fmi2DoStep is synchronous; nothing to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL || value == NULL) return fmi2Error;
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL || value == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->d.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    maggi_instance *m = (maggi_instance *)c;
    if (m == NULL || value == NULL) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}
