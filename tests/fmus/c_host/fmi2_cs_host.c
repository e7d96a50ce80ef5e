/* A minimal FMI 2.0 Co-Simulation host in C, with no Python in the process: it loads an
 * unzipped FMU's binary, runs constant torques and prints the outputs.  Used by
 * tests/test_fmu_c_host.py to check what a C host needs to run MaggiRobot.fmu.
 *
 * usage: fmi2_cs_host BINARY RESOURCE_URI GUID STEPS STEP_SIZE M1 M2 VR_M1 VR_M2 VR_OUT...
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

#define LOAD(type, name)                                                   \
    type *name = (type *)dlsym(lib, #name);                                \
    if (!name) {                                                           \
        fprintf(stderr, "missing symbol %s\n", #name);                     \
        return 3;                                                          \
    }

int main(int argc, char **argv) {
    if (argc < 11) {
        fprintf(stderr, "usage: %s BINARY RESOURCE_URI GUID STEPS STEP_SIZE M1 M2 VR_M1 VR_M2 VR_OUT...\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 4;
    }
    LOAD(fmi2InstantiateTYPE, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode)
    LOAD(fmi2SetRealTYPE, fmi2SetReal)
    LOAD(fmi2GetRealTYPE, fmi2GetReal)
    LOAD(fmi2DoStepTYPE, fmi2DoStep)
    LOAD(fmi2TerminateTYPE, fmi2Terminate)
    LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 5;
    }
    int steps = atoi(argv[4]);
    double h = atof(argv[5]);
    fmi2Real M[2] = {atof(argv[6]), atof(argv[7])};
    fmi2ValueReference vr_in[2] = {(fmi2ValueReference)atoi(argv[8]), (fmi2ValueReference)atoi(argv[9])};
    int n_out = argc - 10;
    fmi2ValueReference *vr_out = calloc((size_t)n_out, sizeof *vr_out);
    fmi2Real *out = calloc((size_t)n_out, sizeof *out);
    for (int i = 0; i < n_out; i++) vr_out[i] = (fmi2ValueReference)atoi(argv[10 + i]);

    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
        fmi2EnterInitializationMode(c) > fmi2Warning || fmi2SetReal(c, vr_in, 2, M) > fmi2Warning ||
        fmi2ExitInitializationMode(c) > fmi2Warning) {
        fprintf(stderr, "initialisation failed\n");
        return 6;
    }
    for (int k = 0; k < steps; k++) {
        if (fmi2SetReal(c, vr_in, 2, M) > fmi2Warning || fmi2DoStep(c, k * h, h, fmi2True) > fmi2Warning) {
            fprintf(stderr, "step %d failed\n", k);
            return 7;
        }
    }
    if (fmi2GetReal(c, vr_out, (size_t)n_out, out) > fmi2Warning) return 8;
    for (int i = 0; i < n_out; i++) printf("%.17g\n", out[i]);
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    free(vr_out);
    free(out);
    return 0;
}
