/* driver.c: our own C test driver of the native FMU, linked statically with its sources.
 *
 * Exercises Co-Simulation and Model Exchange, every bad-input path, FMU state get/set/serialize
 * and reset, so that valgrind and -fsanitize=address,undefined see all of the glue.
 * Usage:  driver            run the checks, print "driver: ok" and exit 0 (1 on a failed check)
 *         driver bench N    time N fmi2DoStep calls of 1 ms (one RK4 sub-step each), print ns/step
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "generated/maggi_model.h"

static int failures = 0;
static int errors_logged = 0;

#define CHECK(cond)                                                       \
    do {                                                                  \
        if (!(cond)) {                                                    \
            fprintf(stderr, "driver: check failed at line %d: %s\n", __LINE__, #cond); \
            failures++;                                                   \
        }                                                                 \
    } while (0)

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    char buf[1024];
    va_list ap;
    (void)env;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    if (status == fmi2Error) errors_logged++;
    if (getenv("DRIVER_VERBOSE")) fprintf(stderr, "[%s %s] %s\n", name, category, buf);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The paper's constant N*f rolling model, set explicitly (the FMU's default is the smooth one). */
static fmi2Status paper_rolling(fmi2Component c)
{
    const fmi2ValueReference vr = MAGGI_VR_rolling_model;
    const fmi2Integer paper = 0;
    return fmi2SetInteger(c, &vr, 1, &paper);
}

static fmi2Component cs_instance(const char *name)
{
    fmi2Component c = fmi2Instantiate(name, fmi2CoSimulation, MAGGI_GUID, "", &callbacks, fmi2False, fmi2False);
    if (c == NULL) return NULL;
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return NULL;
    if (fmi2EnterInitializationMode(c) != fmi2OK) return NULL;
    if (paper_rolling(c) != fmi2OK) return NULL;
    if (fmi2ExitInitializationMode(c) != fmi2OK) return NULL;
    return c;
}

/* An initialised instance of the given kind with wheel rates alpha1_dot_0, alpha2_dot_0. */
static fmi2Component rates_instance(const char *name, fmi2Type kind, double a1d, double a2d)
{
    const fmi2ValueReference vr[2] = {MAGGI_VR_alpha1_dot_0, MAGGI_VR_alpha2_dot_0};
    const fmi2Real v[2] = {a1d, a2d};
    fmi2Component c = fmi2Instantiate(name, kind, MAGGI_GUID, "", &callbacks, fmi2False, fmi2False);
    if (c == NULL) return NULL;
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return NULL;
    if (fmi2EnterInitializationMode(c) != fmi2OK) return NULL;
    if (fmi2SetReal(c, vr, 2, v) != fmi2OK) return NULL;
    if (paper_rolling(c) != fmi2OK) return NULL;
    if (fmi2ExitInitializationMode(c) != fmi2OK) return NULL;
    return c;
}

/* CS (whose RK4 gets the stage headings' cos/sin by angle addition, or from libm when a stage's
 * heading increment is large) against the same RK4 written here on ME derivatives (libm cos/sin
 * of every stage heading): 1 ms steps, agreement to rounding. Returns the largest difference. */
static double cs_vs_me_rk4(double a1d, double a2d, int steps)
{
    const fmi2ValueReference vu[2] = {MAGGI_VR_M1, MAGGI_VR_M2};
    const fmi2Real u[2] = {0.4, 0.3};
    const double h = 1e-3;
    fmi2Component cs = rates_instance("cs_rk4", fmi2CoSimulation, a1d, a2d);
    fmi2Component me = rates_instance("me_rk4", fmi2ModelExchange, a1d, a2d);
    double x[MAGGI_NX], xt[MAGGI_NX], k[4][MAGGI_NX], xc[MAGGI_NX], worst = 0.0;
    fmi2EventInfo info;
    int n, i, s;
    if (cs == NULL || me == NULL) return INFINITY;
    CHECK(fmi2SetReal(cs, vu, 2, u) == fmi2OK);
    CHECK(fmi2NewDiscreteStates(me, &info) == fmi2OK);
    CHECK(fmi2EnterContinuousTimeMode(me) == fmi2OK);
    CHECK(fmi2SetReal(me, vu, 2, u) == fmi2OK);
    CHECK(fmi2GetContinuousStates(me, x, MAGGI_NX) == fmi2OK);
    for (n = 0; n < steps; n++) {
        CHECK(fmi2DoStep(cs, n * h, h, fmi2True) == fmi2OK);
        for (s = 0; s < 4; s++) {
            const double f = s == 0 ? 0.0 : (s == 3 ? h : 0.5 * h);
            for (i = 0; i < MAGGI_NX; i++) xt[i] = s == 0 ? x[i] : x[i] + f * k[s - 1][i];
            CHECK(fmi2SetContinuousStates(me, xt, MAGGI_NX) == fmi2OK);
            CHECK(fmi2GetDerivatives(me, k[s], MAGGI_NX) == fmi2OK);
        }
        for (i = 0; i < MAGGI_NX; i++) x[i] += h / 6.0 * (k[0][i] + 2.0 * (k[1][i] + k[2][i]) + k[3][i]);
    }
    CHECK(fmi2GetReal(cs, maggi_vr_state, MAGGI_NX, xc) == fmi2OK);
    for (i = 0; i < MAGGI_NX; i++) worst = fmax(worst, fabs(xc[i] - x[i]) / (1.0 + fabs(x[i])));
    fmi2FreeInstance(cs);
    fmi2FreeInstance(me);
    return worst;
}

static int bench(long n)
{
    fmi2Component c = cs_instance("bench");
    const fmi2ValueReference vr[2] = {MAGGI_VR_M1, MAGGI_VR_M2};
    const fmi2Real u[2] = {0.35, 0.30};
    fmi2ValueReference vx = MAGGI_VR_xA;
    double t = 0.0, t0, t1, x = 0.0;
    long k;
    if (c == NULL) return 1;
    fmi2SetReal(c, vr, 2, u);
    t0 = now_s();
    for (k = 0; k < n; k++) {
        if (fmi2DoStep(c, t, 1e-3, fmi2True) != fmi2OK) return 1;
        t += 1e-3;
    }
    t1 = now_s();
    fmi2GetReal(c, &vx, 1, &x);
    printf("bench: %ld steps of 1 ms, %.1f ns per fmi2DoStep (xA=%.6f)\n", n, 1e9 * (t1 - t0) / (double)n, x);
    fmi2FreeInstance(c);
    return 0;
}

int main(int argc, char **argv)
{
    const fmi2ValueReference vu[2] = {MAGGI_VR_M1, MAGGI_VR_M2};
    fmi2ValueReference vr;
    fmi2Component c, c2, me;
    fmi2FMUstate s = NULL, s2 = NULL;
    double u[2] = {0.4, 0.3}, y[4], y2[4], x[MAGGI_NX], dx[MAGGI_NX], t = 0.0, val;
    fmi2ValueReference vys[4] = {MAGGI_VR_xA, MAGGI_VR_yA, MAGGI_VR_beta, MAGGI_VR_T_P};
    size_t size = 0;
    fmi2Byte *buf;
    fmi2EventInfo info;
    fmi2Boolean enter, term;
    int k, e0;
    fmi2Integer iv;

    if (argc >= 3 && strcmp(argv[1], "bench") == 0) return bench(atol(argv[2]));

    CHECK(strcmp(fmi2GetVersion(), "2.0") == 0);
    CHECK(strcmp(fmi2GetTypesPlatform(), "default") == 0);
    /* wrong GUID, missing name */
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, fmi2False, fmi2False) == NULL);
    CHECK(fmi2Instantiate("", fmi2CoSimulation, MAGGI_GUID, "", &callbacks, fmi2False, fmi2False) == NULL);

    /* calls out of order */
    c = fmi2Instantiate("cs", fmi2CoSimulation, MAGGI_GUID, "", &callbacks, fmi2False, fmi2True);
    CHECK(c != NULL);
    CHECK(fmi2DoStep(c, 0.0, 0.01, fmi2True) == fmi2Error);
    CHECK(fmi2GetReal(c, vys, 1, y) == fmi2Error);
    CHECK(fmi2ExitInitializationMode(c) == fmi2Error);
    /* non-physical parameter refused at initialisation, then corrected */
    vr = MAGGI_VR_m4;
    val = -1.0;
    CHECK(fmi2SetReal(c, &vr, 1, &val) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    e0 = errors_logged;
    CHECK(fmi2ExitInitializationMode(c) == fmi2Error);
    CHECK(errors_logged == e0 + 1);
    val = 5.67;
    CHECK(fmi2SetReal(c, &vr, 1, &val) == fmi2OK);
    iv = 2;
    vr = MAGGI_VR_rolling_model;
    CHECK(fmi2SetInteger(c, &vr, 1, &iv) == fmi2Error);
    vr = 9999;
    CHECK(fmi2SetReal(c, &vr, 1, &val) == fmi2Error);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    vr = MAGGI_VR_m4;
    CHECK(fmi2SetReal(c, &vr, 1, &val) == fmi2Error); /* fixed after initialisation */
    vr = MAGGI_VR_xA;
    CHECK(fmi2SetReal(c, &vr, 1, &val) == fmi2Error); /* output */
    /* non-finite input, bad steps */
    u[0] = NAN;
    CHECK(fmi2SetReal(c, vu, 2, u) == fmi2Error);
    u[0] = INFINITY;
    CHECK(fmi2SetReal(c, vu, 2, u) == fmi2Error);
    u[0] = 0.4;
    CHECK(fmi2SetReal(c, vu, 2, u) == fmi2OK);
    CHECK(fmi2DoStep(c, 0.0, 0.0, fmi2True) == fmi2Error);
    CHECK(fmi2DoStep(c, 0.0, -0.01, fmi2True) == fmi2Error);
    CHECK(fmi2DoStep(c, 0.0, NAN, fmi2True) == fmi2Error);
    CHECK(fmi2DoStep(c, 0.5, 0.01, fmi2True) == fmi2Error);
    CHECK(fmi2DoStep(c, 0.0, 1e9, fmi2True) == fmi2Error);
    /* steps, rollback */
    for (k = 0; k < 50; k++, t += 0.01) CHECK(fmi2DoStep(c, t, 0.01, fmi2True) == fmi2OK);
    CHECK(fmi2GetFMUstate(c, &s) == fmi2OK);
    for (k = 0; k < 20; k++, t += 0.01) CHECK(fmi2DoStep(c, t, 0.01, fmi2True) == fmi2OK);
    CHECK(fmi2GetReal(c, vys, 4, y) == fmi2OK);
    CHECK(fmi2SetFMUstate(c, s) == fmi2OK);
    t -= 0.2;
    for (k = 0; k < 20; k++, t += 0.01) CHECK(fmi2DoStep(c, t, 0.01, fmi2True) == fmi2OK);
    CHECK(fmi2GetReal(c, vys, 4, y2) == fmi2OK);
    CHECK(memcmp(y, y2, sizeof y) == 0);
    /* serialize, deserialize into a second instance */
    CHECK(fmi2SerializedFMUstateSize(c, s, &size) == fmi2OK);
    buf = (fmi2Byte *)malloc(size);
    CHECK(buf != NULL);
    CHECK(fmi2SerializeFMUstate(c, s, buf, size) == fmi2OK);
    CHECK(fmi2DeSerializeFMUstate(c, buf, size - 1, &s2) == fmi2Error);
    CHECK(fmi2DeSerializeFMUstate(c, buf, size, &s2) == fmi2OK);
    c2 = cs_instance("cs2");
    CHECK(c2 != NULL);
    CHECK(fmi2SetFMUstate(c2, s2) == fmi2OK);
    {
        double t2 = t - 0.2;
        for (k = 0; k < 20; k++, t2 += 0.01) CHECK(fmi2DoStep(c2, t2, 0.01, fmi2True) == fmi2OK);
    }
    CHECK(fmi2GetReal(c2, vys, 4, y2) == fmi2OK);
    CHECK(memcmp(y, y2, sizeof y) == 0);
    buf[0] ^= 0xff;
    CHECK(fmi2DeSerializeFMUstate(c, buf, size, &s2) == fmi2Error);
    free(buf);
    CHECK(fmi2FreeFMUstate(c, &s) == fmi2OK);
    CHECK(fmi2FreeFMUstate(c, &s2) == fmi2OK);
    CHECK(fmi2Terminate(c) == fmi2OK);
    CHECK(fmi2DoStep(c, t, 0.01, fmi2True) == fmi2Error);
    CHECK(fmi2Reset(c) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    CHECK(fmi2GetReal(c, vys, 1, y) == fmi2OK && y[0] == 0.0);
    fmi2FreeInstance(c);
    fmi2FreeInstance(c2);

    /* smooth rolling model from rest: the stiff sub-stepping path */
    c = fmi2Instantiate("smooth", fmi2CoSimulation, MAGGI_GUID, "", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    vr = MAGGI_VR_rolling_model;
    iv = 1;
    CHECK(fmi2SetInteger(c, &vr, 1, &iv) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    u[0] = 0.1;
    u[1] = -0.1;
    CHECK(fmi2SetReal(c, vu, 2, u) == fmi2OK);
    for (k = 0, t = 0.0; k < 20; k++, t += 0.01) CHECK(fmi2DoStep(c, t, 0.01, fmi2True) == fmi2OK);
    CHECK(fmi2GetReal(c, vys, 4, y) == fmi2OK && y[2] > 0.0 && isfinite(y[3]));
    fmi2FreeInstance(c);
    u[0] = 0.4;
    u[1] = 0.3;

    /* CS's stage headings: small increments (angle addition) and large ones (libm fallback) */
    {
        const double slow = cs_vs_me_rk4(20.0, -10.0, 300), fast = cs_vs_me_rk4(100.0, -100.0, 300);
        if (getenv("DRIVER_VERBOSE")) fprintf(stderr, "cs vs me rk4: %.3g %.3g\n", slow, fast);
        CHECK(slow <= 1e-14);
        CHECK(fast <= 1e-14);
    }

    /* Model Exchange */
    me = fmi2Instantiate("me", fmi2ModelExchange, MAGGI_GUID, "", &callbacks, fmi2False, fmi2False);
    CHECK(me != NULL);
    CHECK(fmi2SetContinuousStates(me, x, MAGGI_NX) == fmi2Error);
    CHECK(fmi2SetupExperiment(me, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(me) == fmi2OK);
    vr = MAGGI_VR_rolling_model;
    iv = 1;
    CHECK(fmi2SetInteger(me, &vr, 1, &iv) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(me) == fmi2OK);
    CHECK(fmi2NewDiscreteStates(me, &info) == fmi2OK && !info.newDiscreteStatesNeeded);
    CHECK(fmi2EnterContinuousTimeMode(me) == fmi2OK);
    CHECK(fmi2SetReal(me, vu, 2, u) == fmi2OK);
    CHECK(fmi2GetContinuousStates(me, x, MAGGI_NX) == fmi2OK);
    /* explicit Euler, just to exercise the calls */
    for (k = 0; k < 100; k++) {
        int i;
        CHECK(fmi2SetTime(me, 1e-3 * k) == fmi2OK);
        CHECK(fmi2SetContinuousStates(me, x, MAGGI_NX) == fmi2OK);
        CHECK(fmi2GetDerivatives(me, dx, MAGGI_NX) == fmi2OK);
        for (i = 0; i < MAGGI_NX; i++) x[i] += 1e-3 * dx[i];
        CHECK(fmi2CompletedIntegratorStep(me, fmi2True, &enter, &term) == fmi2OK && !enter && !term);
    }
    CHECK(x[5] > 0.0 && x[6] > 0.0);
    CHECK(fmi2GetDerivatives(me, dx, 3) == fmi2Error);
    x[0] = NAN;
    CHECK(fmi2SetContinuousStates(me, x, MAGGI_NX) == fmi2Error);
    CHECK(fmi2EnterEventMode(me) == fmi2OK);
    CHECK(fmi2DoStep(me, 0.0, 0.01, fmi2True) == fmi2Error);
    CHECK(fmi2Terminate(me) == fmi2OK);
    fmi2FreeInstance(me);

    if (failures) {
        fprintf(stderr, "driver: %d check(s) failed\n", failures);
        return 1;
    }
    printf("driver: ok (%d errors logged as expected)\n", errors_logged);
    return 0;
}
